"""What the conditions of Lemma 1 and Theorems 1-2 take: the scalar bounds of the system and the gains."""

from __future__ import annotations

from dataclasses import dataclass, fields

from cooppin.control.npid import NPIDGains
from cooppin.control.pid import PIDGains


@dataclass(frozen=True)
class Bounds:
    """The scalar bounds the Lemma and Theorems use (Section 2, Appendix II).

    Attributes:
        xi_m, xi_M: Property 1, ``xi_m I <= M_c(x_o) <= xi_M I``.
        sigma_min_Jo, sigma_max_Jo: Extreme singular values of J_o (18).
        xi_Je_min: Smallest singular value of every J_ei (7).
        xi_D: Largest eigenvalue of every D_i (4).
        xi_C: ``||C(q, dq)|| <= xi_C ||dq||`` (5).
        xi_G: ``||G(q)|| <= xi_G`` (6).
        xi_tau: ``||tau_d(t)|| <= xi_tau`` (8).
        xi_Do, xi_Co, xi_Go: The payload's (15)-(17).
        L0: ``||C_c(x_o, dx_o)|| <= L0 ||dx_o||`` (B3).
        V_M, A_M: ``sup ||dx_od||``, ``sup ||ddx_od||`` (27).
    """

    xi_m: float
    xi_M: float
    sigma_min_Jo: float
    sigma_max_Jo: float
    xi_Je_min: float
    xi_D: float
    xi_C: float
    xi_G: float
    xi_tau: float
    xi_Do: float
    xi_Co: float
    xi_Go: float
    L0: float
    V_M: float
    A_M: float

    @property
    def beta0(self) -> float:
        """beta0 of eq. (B5), with J_M read as V_M.

        ``beta0 = xi_M A_M + sigma_max(J_o)/xi_Je_min (xi_G + xi_tau) + xi_Go + L0 V_M^2``.
        """
        return (self.xi_M * self.A_M + self.sigma_max_Jo / self.xi_Je_min * (self.xi_G + self.xi_tau)
                + self.xi_Go + self.L0 * self.V_M**2)

    def to_dict(self) -> dict[str, float]:
        """Every bound and beta0, JSON-ready."""
        out = {f.name: float(getattr(self, f.name)) for f in fields(self)}
        out["beta0"] = float(self.beta0)
        return out


#: The gains the conditions take are the controllers' own (one definition of each gain set).
LinearGains = PIDGains
NonlinearGains = NPIDGains
Gains = LinearGains | NonlinearGains
