"""The nonlinear PID controller, eqs. (63) and (65), with the internal-force law (34)-(35).

    g(t) = k(e_o) e_o,   k(e_o) = k_0 + k_1 (I - sech(e_o))               (65)
    u(t) = kbar_p g + kbar_I int_0^t g ds + kbar_d dg/dt                 (63)

k is diagonal, acting per task coordinate. dg/dt is written in closed form from
the measured de_o: for each coordinate,

    dg/dt = [k_0 + k_1 (1 - sech e) + k_1 e sech(e) tanh(e)] de/dt,

since d sech(e)/de = -sech(e) tanh(e). The effective gains reach
(k_0 + k_1) kbar = 220 x 800 with the paper's values: the closed loop is stiff
(docs/design.md, the second numerical trap). The controller's state is the integral of g.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.control.gains import diagonal, finite_diagonal
from cooppin.control.pid import PAPER_FORCE_KI, PAPER_KD, PAPER_KI, PAPER_KP, PIDController

#: The paper's nonlinear-gain parameters (Section 5), diagonals.
PAPER_K0, PAPER_K1 = 20.0, 200.0


@dataclass(frozen=True)
class NPIDGains:
    """Gains of eqs. (63), (65) and (35).

    kbar_p, kbar_I, kbar_d, k_0, k_1 (n values each), K_I (mn; None: no internal-force feedback).
    The same object carries them into Theorem 2 (:mod:`cooppin.theory`).
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    k0: np.ndarray
    k1: np.ndarray
    force_ki: np.ndarray | None = None

    #: Which theorem covers these gains (Theorem 2: the nonlinear PID).
    kind = "npid"

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "k0", "k1"):
            object.__setattr__(self, name, finite_diagonal(name, getattr(self, name)))

    @classmethod
    def make(cls, n: int, m: int, kp: ArrayLike = PAPER_KP, ki: ArrayLike = PAPER_KI, kd: ArrayLike = PAPER_KD,
             k0: ArrayLike = PAPER_K0, k1: ArrayLike = PAPER_K1, force_ki: ArrayLike = PAPER_FORCE_KI) -> NPIDGains:
        """Validated gains (scalars broadcast); the paper's by default.

        kp, ki, kd, k0, k1: kbar_p, kbar_I, kbar_d, k_0, k_1 (1 or n values, n the task dimension);
        force_ki: K_I (1 or m n values, m the number of arms).
        """
        return cls(diagonal("kbar_p", kp, n), diagonal("kbar_I", ki, n), diagonal("kbar_d", kd, n),
                   diagonal("k_0", k0, n), diagonal("k_1", k1, n, allow_zero=True),
                   diagonal("K_I", force_ki, m * n, allow_zero=True))

    @property
    def n(self) -> int:
        """Task dimension (number of diagonal entries)."""
        return self.kp.size

    def effective(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Gamma_p, Gamma_I, Gamma_d) of (68): ``Gamma_x = kbar_x (k_0 + k_1)``, per coordinate."""
        kmax = self.k0 + self.k1
        return self.kp * kmax, self.ki * kmax, self.kd * kmax

    def scaled(self, c: float) -> NPIDGains:
        """kbar_p, kbar_I, kbar_d times c (k_0, k_1 and K_I unchanged)."""
        return dataclasses.replace(self, kp=c * self.kp, ki=c * self.ki, kd=c * self.kd)

    def with_kp(self, kp: ArrayLike) -> NPIDGains:
        """The same gains with another kbar_p, ``kp`` (a scalar or n values)."""
        return dataclasses.replace(self, kp=np.broadcast_to(np.asarray(kp, dtype=float), self.kp.shape).copy())

    def to_dict(self) -> dict[str, list[float]]:
        """kbar_p, kbar_I, kbar_d, k_0, k_1 by the paper's names, and the Gamma's of (68)."""
        gp, gi, gd = self.effective()
        return {"kbar_p": self.kp.tolist(), "kbar_I": self.ki.tolist(), "kbar_d": self.kd.tolist(),
                "k_0": self.k0.tolist(), "k_1": self.k1.tolist(),
                "Gamma_p": gp.tolist(), "Gamma_I": gi.tolist(), "Gamma_d": gd.tolist()}


def scaled_error(e: np.ndarray, de: np.ndarray, k0: np.ndarray, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scaled error g = k(e) e of (65) and its time derivative dg/dt (closed form).

    From the tracking error ``e``, its rate ``de`` and the diagonals ``k0``, ``k1`` of k(e).
    """
    k1_sech = k1 / np.cosh(e)
    k = (k0 + k1) - k1_sech  # k_0 + k_1 (1 - sech e)
    return k * e, (k + k1_sech * np.tanh(e) * e) * de  # dk/de = k_1 sech(e) tanh(e)


class NPIDController(PIDController):
    """Nonlinear PID (63), (65) with the internal-force law (34)-(35).

    The PID of :class:`~cooppin.control.pid.PIDController` acting on g = k(e) e, with z = int g.
    """

    name = "npid"
    gains_type = NPIDGains

    def scaled(self, e: np.ndarray, de: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The scaled error g = k(e) e of (65) and dg/dt, per task coordinate (``de``: the rate of ``e``)."""
        return scaled_error(e, de, self.gains.k0, self.gains.k1)

    def parameters(self) -> dict[str, list[Any]]:
        """The gains by the keys of a ``[controllers.npid]`` table (no Gammas), ``force_ki`` when it is set.

        kp, ki, kd, k0, k1 are the paper's kbar_p, kbar_I, kbar_d, k_0, k_1 of (63), (65); force_ki its K_I (35).
        """
        g = self.gains
        out = {"kp": g.kp.tolist(), "ki": g.ki.tolist(), "kd": g.kd.tolist(), "k0": g.k0.tolist(),
               "k1": g.k1.tolist()}
        return out if g.force_ki is None else {**out, "force_ki": g.force_ki.tolist()}
