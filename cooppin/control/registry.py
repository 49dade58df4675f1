"""Build a controller by name from a gain table (a scenario's ``[controllers.NAME]``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from cooppin.control.base import Controller, Kinematics
from cooppin.control.npid import NPIDController, NPIDGains
from cooppin.control.pid import PIDController, PIDGains
from cooppin.errors import OptionError, ScenarioError


def _pid(kin: Kinematics, table: dict) -> Controller:
    return PIDController(kin, PIDGains.make(kin.n, kin.m, **table))


def _npid(kin: Kinematics, table: dict) -> Controller:
    return NPIDController(kin, NPIDGains.make(kin.n, kin.m, **table))


def _cnn(kin: Kinematics, table: dict) -> Controller:
    from cooppin.control.cnn import CNNController, CNNParameters

    return CNNController(kin, CNNParameters.make(kin, **table))


#: name -> (builder, accepted keys of its gain table)
BUILDERS: dict[str, tuple[Callable[[Kinematics, dict], Controller], tuple[str, ...]]] = {
    "pid": (_pid, ("kp", "ki", "kd", "force_ki")),
    "npid": (_npid, ("kp", "ki", "kd", "k0", "k1", "force_ki")),
    "cnn": (_cnn, ("lam", "kd", "force_ki", "q_m", "q_c", "q_g", "q_tau", "sigma_m", "sigma_c", "sigma_g",
                   "sigma_tau", "angle_scale", "velocity_scale", "order")),
}


def build_controller(name: str, kin: Kinematics, table: Mapping | None = None) -> Controller:
    """The controller ``name`` with gains from ``table`` (defaults: the paper's).

    Raises:
        OptionError: Unknown controller name or a bad gain value.
        ScenarioError: Unknown keys in the gain table.
    """
    if name not in BUILDERS:
        raise OptionError(f"unknown controller {name!r}; choose one of: {', '.join(BUILDERS)}")
    builder, keys = BUILDERS[name]
    table = dict(table or {})
    unknown = set(table) - set(keys)
    if unknown:
        raise ScenarioError(f"[controllers.{name}]: unknown key(s) {', '.join(sorted(unknown))}; "
                            f"known keys: {', '.join(keys)}")
    return builder(kin, table)
