"""psi0, psi1, psi2 of Theorem 1 (57) and Theorem 2 (87), from the bounds, the gains and mu.

Every function of ``mu`` broadcasts (see :mod:`cooppin.theory.conditions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from cooppin.theory.inputs import Bounds, Gains, LinearGains, NonlinearGains
from cooppin.theory.matrices import extreme_eigenvalues


@dataclass(frozen=True)
class PsiValues:
    """psi0, psi1, psi2 of (57) / (87) and the eigenvalues they are built from."""

    psi0: np.ndarray
    psi1: np.ndarray
    psi2: np.ndarray
    lambda_min_H: np.ndarray
    lambda_max_Q1: np.ndarray
    lambda_max_Q2: np.ndarray


def pid_psi(bounds: Bounds, gains: LinearGains, mu: ArrayLike) -> PsiValues:
    """psi0, psi1, psi2 of eq. (57), linear PID.

    The values computed::

        psi2 = lmax(Q2) L0 + mu^-1 lmax(Q2) L0
        psi1 = lmin(H) - lmax(Q1) xi_M - lmax(Q2) L0 V_M - 2 mu^-1 L0 V_M lmax(Q2)
        psi0 = mu^-1 lmax(Q2) beta0

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The linear PID's gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    mu = np.asarray(mu, dtype=float)
    lH, lQ1, lQ2 = extreme_eigenvalues(*gains.effective(), gains.n, mu)
    L0, VM = bounds.L0, bounds.V_M
    psi2 = lQ2 * L0 + lQ2 * L0 / mu
    psi1 = lH - lQ1 * bounds.xi_M - lQ2 * L0 * VM - 2.0 * L0 * VM * lQ2 / mu
    psi0 = lQ2 * bounds.beta0 / mu
    return PsiValues(psi0, psi1, psi2, lH, lQ1, lQ2)


def npid_psi(bounds: Bounds, gains: NonlinearGains, mu: ArrayLike) -> PsiValues:
    """psi0, psi1, psi2 of eq. (87), nonlinear PID (J_M read as V_M; kp = lmax(kbar_p), ..., k1 = lmax(k_1)).

    The values computed::

        psi0 = mu^-1 lmax(Q2) beta0
        psi1 = lmin(H) - lmax(Q1) xi_M - lmax(Q2) L0 V_M
               - (2 L0 V_M + kp k1 + kd k1 + kI k1) mu^-1 lmax(Q2)
        psi2 = (L0 (1 + mu) + kd k1) mu^-1 lmax(Q2)

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The nonlinear PID's gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    mu = np.asarray(mu, dtype=float)
    lH, lQ1, lQ2 = extreme_eigenvalues(*gains.effective(), gains.n, mu)
    L0, VM = bounds.L0, bounds.V_M
    k1 = gains.k1.max()
    kp, ki, kd = gains.kp.max(), gains.ki.max(), gains.kd.max()
    psi0 = lQ2 * bounds.beta0 / mu
    psi1 = lH - lQ1 * bounds.xi_M - lQ2 * L0 * VM - (2.0 * L0 * VM + kp * k1 + kd * k1 + ki * k1) * lQ2 / mu
    psi2 = (L0 * (1.0 + mu) + kd * k1) * lQ2 / mu
    return PsiValues(psi0, psi1, psi2, lH, lQ1, lQ2)


def psi1_growth(gains: Gains, mu: ArrayLike) -> np.ndarray:
    """``lim_{c -> oo} psi1(c gains) / c`` at each mu: how psi1 grows when the gains are scaled together.

    Linear PID (57): ``lambda_min(H)``, positive where ``mu (kp - kd) > kI`` (there,
    scaling up always wins). Nonlinear PID
    (87): ``lambda_min(H-bar) - (kp + kd + kI) k1 mu^-1 lambda_max(Q2)``, which is
    negative for every mu when k_1 is large against k_0 (then no common scaling
    of kbar_p, kbar_I, kbar_d satisfies (88)).

    Args:
        gains: The gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    mu = np.asarray(mu, dtype=float)
    lH, _, lQ2 = extreme_eigenvalues(*gains.effective(), gains.n, mu)
    if isinstance(gains, LinearGains):
        return lH
    growth = lH - (gains.kp.max() + gains.kd.max() + gains.ki.max()) * gains.k1.max() * lQ2 / mu
    return cast(np.ndarray, growth)


def psi(bounds: Bounds, gains: Gains, mu: ArrayLike) -> PsiValues:
    """(57) for :class:`LinearGains`, (87) for :class:`NonlinearGains`.

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    return pid_psi(bounds, gains, mu) if isinstance(gains, LinearGains) else npid_psi(bounds, gains, mu)
