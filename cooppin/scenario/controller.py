"""The controller a scenario names, built on its nominal model, and the redundant arms' null-space term.

A gain table the controller refuses is reported as one line naming the scenario file (or the
override that set the value) and ``[controllers.NAME].key``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cooppin.control.base import Controller
from cooppin.control.guard import is_user_class, plugin_error, source_site
from cooppin.control.kinematics import Kinematics
from cooppin.control.null_space import NullSpacePosture
from cooppin.control.registry import controller_class
from cooppin.errors import CoopPinError, OptionError, ScenarioError
from cooppin.scenario.build import InitialCondition
from cooppin.scenario.spec import Scenario
from cooppin.system.cooperative import CooperativeSystem


def null_space_term(scenario: Scenario, nominal: CooperativeSystem,
                    initial: InitialCondition) -> NullSpacePosture | None:
    """The redundant arms' null-space posture term: the scenario's ``null_kp``, ``null_kd``, ``q_rest`` (else q(0)).

    None when no arm is redundant.

    Args:
        scenario: The (nominal) scenario.
        nominal: The nominal system built from it.
        initial: The run's start (its q(0) is the rest posture where ``q_rest`` is not given).
    """
    if not nominal.redundant:
        return None
    rests = [np.asarray(spec.q_rest if spec.q_rest is not None else q0, dtype=float)
             for spec, q0 in zip(scenario.arms, initial.q0)]
    for spec, arm, rest in zip(scenario.arms, nominal.arms, rests):
        if rest.size != arm.dof:
            raise ScenarioError(f"{where(scenario)}[[arms]] ({spec.name}).q_rest has {rest.size} values; "
                                f"the arm has {arm.dof} joints")
    return NullSpacePosture(nominal, rests, [s.null_kp for s in scenario.arms], [s.null_kd for s in scenario.arms])



#: What a controller raises for a gain table it refuses; a user's controller (one not in cooppin)
#: may also raise Python's own types, which are reported the same way (in cooppin's they are bugs).
_GAIN_ERRORS = (OptionError, ScenarioError)
_USER_GAIN_ERRORS = (OptionError, ScenarioError, TypeError, ValueError, ArithmeticError)


def build_controller(spec: str | type[Controller], scenario: Scenario, nominal: CooperativeSystem,
                     from_scenario: bool = False, overridden: tuple[str, ...] = ()) -> Controller:
    """The controller ``spec`` built on the nominal model with the scenario's gain table.

    A refused gain table is one line naming the scenario file (or the override) and
    ``[controllers.NAME].key``, the key found by building with each key alone.

    Args:
        spec: A controller name, ``file.py:Class``, ``module:Class`` or class
            (:func:`~cooppin.control.registry.controller_class`).
        scenario: The (nominal) scenario: its gain tables (:meth:`Scenario.gain_table`).
        nominal: The nominal system the controller knows.
        from_scenario: The scenario named the controller (an unknown one is blamed on its file).
        overridden: The dotted keys set by overrides (a refused one is blamed on the override).

    Raises:
        OptionError, ScenarioError: An unknown controller or a refused gain table (one line).
    """
    try:
        cls = controller_class(spec)
    except OptionError as exc:
        if from_scenario and scenario.source is not None:  # the scenario named it: say where
            exc.args = (f"{scenario.source}: [simulation].controller: {exc}",)
        raise exc from None
    name = scenario.gain_table(spec, cls.label())
    table = scenario.controllers.get(name)
    kin = Kinematics(nominal)
    refused = _GAIN_ERRORS if cls.__module__.startswith("cooppin.") else _USER_GAIN_ERRORS
    try:
        return cls.from_parameters(kin, table, model=nominal)
    except refused as exc:
        raise _gain_error(cls, kin, nominal, table, name, scenario, exc, overridden) from None
    except MemoryError:
        raise OptionError(f"{where(scenario)}[controllers.{name}]: the controller's parameters ask for more "
                          "memory than this machine has") from None
    except Exception as exc:
        if not is_user_class(cls) or isinstance(exc, CoopPinError):
            raise  # a bug in cooppin's own controller (its whole traceback), or an error already one line
        raise plugin_error(f"controller {cls.__name__}: its __init__ ({source_site(cls.__init__)})", exc, cls) from None


def where(scenario: Scenario) -> str:
    """``"FILE: "``, the scenario's file in front of an error message ("" for a scenario built in code).

    Args:
        scenario: The scenario.
    """
    return "" if scenario.source is None else f"{scenario.source}: "


def _gain_error(cls: type[Controller], kin: Kinematics, nominal: CooperativeSystem, table: Any, name: str,
                scenario: Scenario, exc: Exception, overridden: tuple[str, ...] = ()) -> CoopPinError:
    """``exc`` (a refused gain table) as one line naming the scenario file and ``[controllers.NAME].key``.

    The key is found by building the controller with each key of the table alone.
    """
    place = where(scenario)
    message = str(exc) if isinstance(exc, CoopPinError) else f"{type(exc).__name__}: {exc}"
    kind = OptionError if type(exc) is OptionError else ScenarioError
    blamed = [k for k in overridden if k.startswith(f"controllers.{name}.")]
    if message.startswith("[controllers."):  # unknown keys: the table is already named
        return kind(f"{'override: ' if blamed else place}{message}")
    culprit = _culprit(cls, kin, nominal, table)
    at = f"[controllers.{name}].{culprit}" if culprit is not None else f"[controllers.{name}]"
    if f"controllers.{name}.{culprit}" in overridden:
        place = "override: "  # the override set the refused value, not the scenario file
    return kind(f"{place}{at}: {message}")



def _culprit(cls: type[Controller], kin: Kinematics, nominal: CooperativeSystem, table: Any) -> str | None:
    """The first key of ``table`` the controller refuses alone (None: none, or the defaults fail too)."""
    if not table:
        return None
    try:
        cls.from_parameters(kin, {}, model=nominal)
    except Exception:  # noqa: BLE001 - the defaults fail too: no single key is to blame
        return None
    for key, value in table.items():
        try:
            cls.from_parameters(kin, {key: value}, model=nominal)
        except Exception:  # noqa: BLE001 - this key alone is refused
            return str(key)
    return None
