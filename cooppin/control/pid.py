"""The linear PID controller, eq. (28), with the internal-force law (34)-(35).

    u(t) = kappa_d de_o + kappa_p e_o + kappa_I int_0^t e_o ds        (28)
    tau  = J_e^T [K_I (F_Id - F_I) + F_Id + (J_o^T)^+ u]               (34), (35)

with e_o = x_od - x_o (26). The controller's state is the integral of e_o.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.control.base import Controller, keyword_names, tracking_error
from cooppin.control.gains import diagonal, finite_diagonal
from cooppin.control.internal_force import InternalForceLaw
from cooppin.control.kinematics import Kinematics
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.system.cooperative import CooperativeSystem

#: The paper's gains (Section 5), diagonals.
PAPER_KP, PAPER_KI, PAPER_KD, PAPER_FORCE_KI = 800.0, 100.0, 200.0, 100.0


@dataclass(frozen=True)
class PIDGains:
    """Gains of eq. (28) and (35).

    kappa_p [N/m], kappa_I [N/(m s)], kappa_d [N s/m] (per task coordinate, n values)
    and K_I [-] (per grasp wrench component, mn values; None: no internal-force feedback).

    The same object carries the gains into the stability conditions of
    :mod:`cooppin.theory` (Lemma 1, Theorem 1), which use kappa_p, kappa_I, kappa_d.
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    force_ki: np.ndarray | None = None

    #: Which theorem covers these gains (Theorem 1: the linear PID).
    kind = "pid"

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            object.__setattr__(self, name, finite_diagonal(name, getattr(self, name)))

    @classmethod
    def make(cls, n: int, m: int, kp: ArrayLike = PAPER_KP, ki: ArrayLike = PAPER_KI, kd: ArrayLike = PAPER_KD,
             force_ki: ArrayLike = PAPER_FORCE_KI) -> PIDGains:
        """Validated gains (scalars broadcast); the paper's by default.

        kp, ki, kd: kappa_p, kappa_I, kappa_d (1 or n values, n the task dimension); force_ki: K_I
        (1 or m n values, m the number of arms).
        """
        return cls(diagonal("kappa_p", kp, n), diagonal("kappa_I", ki, n), diagonal("kappa_d", kd, n),
                   diagonal("K_I", force_ki, m * n, allow_zero=True))

    @property
    def n(self) -> int:
        """Task dimension (number of diagonal entries)."""
        return self.kp.size

    def effective(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (kappa_p, kappa_I, kappa_d) that enter P (37), H (49) and Lemma 1."""
        return self.kp, self.ki, self.kd

    def scaled(self, c: float) -> PIDGains:
        """kappa_p, kappa_I, kappa_d times c (K_I unchanged)."""
        return dataclasses.replace(self, kp=c * self.kp, ki=c * self.ki, kd=c * self.kd)

    def with_kp(self, kp: ArrayLike) -> PIDGains:
        """The same gains with another kappa_p, ``kp`` (a scalar or n values)."""
        return dataclasses.replace(self, kp=np.broadcast_to(np.asarray(kp, dtype=float), self.kp.shape).copy())

    def to_dict(self) -> dict[str, list[float]]:
        """kappa_p, kappa_I, kappa_d by the paper's names."""
        return {"kappa_p": self.kp.tolist(), "kappa_I": self.ki.tolist(), "kappa_d": self.kd.tolist()}


class PIDController(Controller):
    """Linear PID (28) with the internal-force law (34)-(35).

    The nonlinear PID (63) has the same structure on a scaled error g(e):
    :class:`~cooppin.control.npid.NPIDController` overrides :meth:`scaled`.

    Args:
        kinematics: What the controller knows of the system.
        gains: Its gains (a :attr:`gains_type`); the paper's if None.
    """

    name = "pid"
    #: The gains' type: its ``make(n, m, **table)`` validates a ``[controllers.NAME]`` table.
    gains_type: Any = PIDGains  # NPIDGains for the nonlinear PID (not a subclass: other fields)

    def __init__(self, kinematics: Kinematics, gains: Any = None) -> None:
        super().__init__(kinematics)
        self.supports_batch = kinematics.task.batchable  # every operation below broadcasts
        self.gains: Any = gains if gains is not None else self.gains_type.make(kinematics.n, kinematics.m)
        self._force_law = InternalForceLaw(self.gains.force_ki)

    @classmethod
    def accepted_parameters(cls) -> tuple[str, ...] | None:
        """The keyword names of ``gains_type.make`` less ``n`` and ``m`` (the gains, K_I included)."""
        return keyword_names(cls.gains_type.make, skip=("n", "m"))

    @classmethod
    def from_parameters(cls, kinematics: Kinematics, table: Mapping[str, Any] | None = None,
                        model: CooperativeSystem | None = None) -> PIDController:
        """Build with ``gains_type.make(n, m, **table)`` once :meth:`checked_table` passes (no model used)."""
        return cls(kinematics, cls.gains_type.make(kinematics.n, kinematics.m, **cls.checked_table(table)))

    @property
    def state_dim(self) -> int:
        """n: z is the integral of the (scaled) tracking error, one entry per task coordinate."""
        return self.kin.n

    def scaled(self, e: np.ndarray, de: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The error the PID acts on and its rate, from the tracking error ``e`` and its rate ``de``.

        e and de themselves for the linear PID.
        """
        return e, de

    def command(self, g: np.ndarray, dg: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The wrench u = kappa_d dg + kappa_p g + kappa_I z [N, N m]: eq. (28) with g = e, (63) with g = k(e) e."""
        gains = self.gains
        u: np.ndarray = gains.kd * dg + gains.kp * g + gains.ki * z
        return u

    def law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """The :meth:`command` on the scaled error, applied through (34)-(35), with dz/dt = g as ``state_rate``."""
        g, dg = self.scaled(*tracking_error(self.kin, ref, meas))
        return self._force_law(self.kin, meas, ref, self.command(g, dg, z), state_rate=g)

    def state_derivative(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray) -> np.ndarray:
        """The rate dz/dt = g, the scaled tracking error (e itself for the linear PID); F_e is not used."""
        return self.scaled(*tracking_error(self.kin, ref, meas))[0]

    def parameters(self) -> dict[str, list[Any]]:
        """The gains by the keys of a ``[controllers.pid]`` table, ``force_ki`` when force feedback is on.

        kp, ki, kd are the paper's kappa_p, kappa_I, kappa_d of (28); force_ki its K_I (35).
        """
        g = self.gains
        out = {"kp": g.kp.tolist(), "ki": g.ki.tolist(), "kd": g.kd.tolist()}
        return out if g.force_ki is None else {**out, "force_ki": g.force_ki.tolist()}
