"""The controller interface: the seam a researcher's own controller plugs into.

A controller sees only what a real controller would measure: q, dq, x_o,
dx_o (:class:`~cooppin.signals.Measurement`), the grasp wrenches F_e, and the
desired trajectory (:class:`~cooppin.signals.Reference`). It knows the arms'
kinematics and the grasp geometry (the paper's Assumption 3) through
:class:`~cooppin.control.kinematics.Kinematics`, never the plant's dynamics or
tau_d. A controller that needs a dynamic model says so (``needs_model =
True``) and receives the *nominal* :class:`~cooppin.system.cooperative.CooperativeSystem`
named by the scenario, which may differ from the plant's truth (a scenario's
``[truth]`` table).

Only :meth:`Controller.law` must be written. A controller's own state
(integrals, adaptive weights) is a vector ``z`` integrated with the plant's;
stateless controllers need nothing for it. The output is a
:class:`~cooppin.signals.ControlLaw`, affine in the measured grasp wrenches,
``tau = tau_free + force_gain @ F_e``: that is how the paper's internal-force
feedback (35), which has no filter, is closed instantaneously by the
simulation loop (see ``docs/design.md``, the first numerical trap).

Gains are the keyword arguments of ``__init__`` after ``kinematics`` (and
``model``); a scenario's ``[controllers.NAME]`` table supplies them, and
:meth:`Controller.parameters` reads them back for the run record.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.control.gains import diagonal as diagonal  # public here too
from cooppin.control.gains import finite_diagonal as finite_diagonal  # public here too
from cooppin.control.internal_force import InternalForceLaw
from cooppin.control.kinematics import Kinematics
from cooppin.control.null_space import NullSpacePosture
from cooppin.errors import OptionError, ScenarioError, name_list
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.suggest import suggestions
from cooppin.system.cooperative import CooperativeSystem

#: Arguments of a controller's ``__init__`` that are not its parameters.
_NOT_PARAMETERS = ("self", "kinematics", "model")
#: eq. (34) without force feedback, shared by every controller that asks for it.
_OBJECT_LAW = InternalForceLaw(None)


def keyword_names(function: Callable[..., Any], skip: tuple[str, ...] = ()) -> tuple[str, ...] | None:
    """The names ``function`` takes by keyword, less ``skip`` (None when it takes ``**kwargs``)."""
    params = inspect.signature(function).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return tuple(p.name for p in params if p.name not in skip and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def tracking_error(kin: Kinematics, ref: Reference, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
    """e_o = x_od - x_o and de_o = dx_od - dx_o, eq. (26) (SO(3) log for spatial poses).

    x_od, dx_od from ``ref``, x_o, dx_o from ``meas``, the difference in ``kin``'s task space.
    """
    return kin.task.difference(ref.x, meas.pose), ref.dx - meas.velocity


class Controller(ABC):
    """Base class of every controller (explained at the top of ``cooppin/control/base.py``).

    Args:
        kinematics: The arms' kinematics and the grasps (always given).
        model: The nominal closed-chain model, for controllers with
            ``needs_model = True`` (None otherwise).

    A subclass writes :meth:`law`; the rest has defaults: no state, no force
    feedback, :meth:`parameters` from the ``__init__`` keyword arguments.
    """

    #: Name used in records, on the command line and in scenario files (default: the class name).
    name: str = ""
    #: Integrator settings this controller runs best with (``method``, ``rtol``,
    #: ``atol``, ``step``), used unless the scenario or the user says otherwise;
    #: None for the package default.
    preferred_integrator: dict[str, Any] | None = None
    #: True when :meth:`law` and :meth:`state_derivative` also accept a batch of
    #: measurements and states (leading axis B, planar task). Otherwise the loop
    #: evaluates this controller once per state of a batch (and says so in the record).
    supports_batch: bool = False
    #: True when the controller needs the nominal dynamic model (``model`` argument).
    needs_model: bool = False
    #: The null-space posture term of redundant arms (:mod:`cooppin.control.null_space`), set by the
    #: run for a system with redundant arms and added by :meth:`torque_law`; None: no term.
    null_space: NullSpacePosture | None = None

    def __init__(self, kinematics: Kinematics, model: CooperativeSystem | None = None) -> None:
        if self.needs_model and model is None:
            raise OptionError(f"controller {self.label()!r} needs a model (needs_model = True) and got none")
        self.kin = kinematics
        self.model = model
        self._state: np.ndarray | None = None

    # ------------------------------------------------------------ building
    @classmethod
    def label(cls) -> str:
        """The controller's name: :attr:`name`, or the class name when that is empty."""
        return cls.name or cls.__name__

    @classmethod
    def accepted_parameters(cls) -> tuple[str, ...] | None:
        """The keys a ``[controllers.NAME]`` table may hold (None: any, for ``**kwargs``)."""
        return keyword_names(cls.__init__, skip=_NOT_PARAMETERS)

    @classmethod
    def checked_table(cls, table: Mapping[str, Any] | None) -> dict[str, Any]:
        """``table`` as a dict, once every key is one of :meth:`accepted_parameters`.

        Raises:
            ScenarioError: A key the controller does not take.
        """
        table = dict(table or {})
        keys = cls.accepted_parameters()
        unknown = [] if keys is None else sorted(set(table) - set(keys))
        if unknown:
            raise ScenarioError(f"[controllers.{cls.label()}]: unknown key(s) {name_list(unknown)}"
                                f"{suggestions(unknown, keys or ())}; known keys: {', '.join(keys or ()) or 'none'}")
        return table

    @classmethod
    def from_parameters(cls, kinematics: Kinematics, table: Mapping[str, Any] | None = None,
                        model: CooperativeSystem | None = None) -> Controller:
        """Build from a gain table (a scenario's ``[controllers.NAME]``); unknown keys are refused.

        Args:
            kinematics: The arms' kinematics and the grasps.
            table: The gains by keyword (None: the defaults).
            model: The nominal closed-chain model (used when ``needs_model``).

        Raises:
            ScenarioError: A key the controller does not take.
            OptionError: A value it refuses.
        """
        table = cls.checked_table(table)
        if cls.needs_model:
            return cls(kinematics, model=model, **table)
        return cls(kinematics, **table)

    # --------------------------------------------------------------- state
    @property
    def state_dim(self) -> int:
        """Length of the controller's state vector z (0: stateless)."""
        return 0

    def initial_state(self) -> np.ndarray:
        """The state z at t = 0 (zeros: integrals and adaptive weights start at zero)."""
        return np.zeros(self.state_dim)

    @property
    def state(self) -> np.ndarray:
        """The controller's state z (set to :meth:`initial_state` until a run changes it)."""
        if self._state is None:
            self._state = self.initial_state()
        return self._state

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self._state = np.asarray(value, dtype=float)

    def reset(self) -> None:
        """Forget the integrals and adapted weights."""
        self._state = self.initial_state()

    # ----------------------------------------------------------------- law
    @abstractmethod
    def law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """The torque law at this instant (see :class:`~cooppin.signals.ControlLaw`).

        Args:
            meas: What the sensors read (q, dq, x_o, dx_o).
            ref: The desired motion and internal wrenches at this instant.
            z: The controller's state (length :attr:`state_dim`; B x state_dim for a batch).
        """

    def torque_law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """:meth:`law` plus the null-space posture term of redundant arms (what the simulation loop applies).

        The term does not depend on F_e, so it only adds to ``tau_free``; every controller gets it
        without code of its own. ``meas``, ``ref`` and ``z`` as for :meth:`law`.
        """
        return self.with_null_space(self.law(meas, ref, z), meas)

    def with_null_space(self, law: ControlLaw, meas: Measurement) -> ControlLaw:
        """``law`` with the null-space posture term of redundant arms at ``meas`` added to ``tau_free``.

        Without a term: ``law`` itself.
        """
        if self.null_space is None or not self.null_space.active:
            return law
        return law._replace(tau_free=law.tau_free + self.null_space.torque(meas.q, meas.dq))

    def state_derivative(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray) -> np.ndarray:
        """dz/dt given the measured grasp wrenches F_e (needed only when :meth:`law` gives no ``state_rate``).

        ``meas``, ``ref`` and ``z`` as for :meth:`law`.
        """
        if self.state_dim:
            raise NotImplementedError(f"{self.label()}: a controller with state must return ControlLaw.state_rate "
                                      "or define state_derivative")
        return np.zeros(np.shape(meas.q)[:-1] + (0,))

    # ------------------------------------------------------------- helpers
    def tracking_error(self, meas: Measurement, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        """e_o = x_od - x_o and de_o = dx_od - dx_o, eq. (26), from ``ref`` and ``meas`` (SO(3) log, spatial)."""
        return tracking_error(self.kin, ref, meas)

    def object_law(self, meas: Measurement, ref: Reference, u: np.ndarray, force_ki: ArrayLike | None = None,
                   state_rate: np.ndarray | None = None) -> ControlLaw:
        """The torques that apply the object-space wrench ``u`` [N, N m] through the grasps, eq. (34).

        ``tau = J_e^T [F_Id + (J_o^T)^+ u]``; with ``force_ki`` (K_I, 1 or mn values) also the
        internal-force feedback (35), ``- J_e^T K_I (F_I - F_Id)``. ``meas`` and ``ref`` as for
        :meth:`law`; ``state_rate`` is passed on as the law's (see :class:`~cooppin.signals.ControlLaw`).
        """
        if force_ki is None:
            law = _OBJECT_LAW
        else:
            law = InternalForceLaw(diagonal("K_I", force_ki, self.kin.m * self.kin.n, allow_zero=True))
        return law(self.kin, meas, ref, u, state_rate=state_rate)

    # -------------------------------------------------------------- record
    def parameters(self) -> dict[str, list[Any]]:
        """The adjustable parameters (Table 1), name -> values.

        By default the ``__init__`` keyword arguments, read back from the attributes of the same name.
        """
        out: dict[str, list[Any]] = {}
        for key in self.accepted_parameters() or ():
            if hasattr(self, key):
                value = getattr(self, key)
                try:
                    out[key] = np.asarray(value, dtype=float).reshape(-1).tolist()
                except (TypeError, ValueError):
                    out[key] = [str(value)]
        return out

    def parameter_count(self) -> int:
        """Number of adjustable scalars (Table 1, counted from :meth:`parameters`)."""
        return int(sum(np.asarray(v).size for v in self.parameters().values()))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description for run records (``null_space``: the redundant arms' posture terms)."""
        return {"name": self.label(), "class": f"{type(self).__module__}.{type(self).__qualname__}",
                "parameters": {k: np.asarray(v).tolist() for k, v in self.parameters().items()},
                "parameter_count": self.parameter_count(), "state_dim": self.state_dim,
                "needs_model": self.needs_model,
                "null_space": None if self.null_space is None else self.null_space.describe()}
