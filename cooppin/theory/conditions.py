"""Lemma 1 and Theorems 1-2 of the paper as pure functions of bounds and gains.

Nothing here knows a robot: every function takes the scalar bounds of
:class:`Bounds` (estimated for a real system by :mod:`cooppin.theory.bounds`)
and diagonal gains, and evaluates the paper's printed formulas. Every function
of ``mu`` broadcasts: pass a scalar or a 1-D array of values of mu.

Linear PID (28), Section 3.2:

- Lemma 1, (39)-(46): ``0 < mu < 1/2``, s1 > 0, s2 > 0; then P (37) is positive
  definite with the Gershgorin bounds lambda_min(P) (44), lambda_max(P) (43).
- Theorem 1, (57)-(61): psi0, psi1, psi2 of (57) from H (49), Q1 (50), Q2 (52),
  the bounds and beta0 (B5); conditions (58)-(60); ultimate bound varpi (61).

Nonlinear PID (63), (65), Section 4.2: the same with the effective gains
``Gamma_x = kbar_x (k_0 + k_1)`` of (68) (conditions (72)-(79), H (82), Q1 (83),
Q2 (84)), psi's of (87), conditions (88)-(90), varpi (91).

Readings of the printed formulas (the paper is ambiguous or has typos there):

- ``J_M`` in (85), (87) and (B5) is read as ``V_M``: (53), from which (85)
  follows, has V_M, and J_M is defined nowhere.
- ``kappa_l`` / ``kappa_f`` (printed in (49), Appendix I and Section 5) is
  kappa_I, the integral gain.
- ``Gamma_x = kbar_x (k_0 + k_1)`` is taken per task coordinate (a product of
  diagonal matrices); with the paper's multiples of the identity it is the
  paper's ``kbar_x (k_0 + k_1)`` with k_0, k_1 the largest eigenvalues.
- ``Kbar_p, Kbar_I, Kbar_d`` in (85), (87) are the gains kbar of (63), and
  ``lambda_max(k_1)`` the largest entry of k_1.
- The lambda_max(P), lambda_min(P) that enter Theorems 1-2 are the Lemma's
  Gershgorin values (43)-(44) / (78)-(79), as in the paper.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from cooppin.theory.inputs import Bounds as Bounds
from cooppin.theory.inputs import Gains as Gains
from cooppin.theory.inputs import LinearGains as LinearGains
from cooppin.theory.inputs import NonlinearGains as NonlinearGains
from cooppin.theory.matrices import H_matrix as H_matrix
from cooppin.theory.matrices import P_matrix as P_matrix
from cooppin.theory.matrices import Q1_matrix as Q1_matrix
from cooppin.theory.matrices import Q2_matrix as Q2_matrix
from cooppin.theory.psi import PsiValues as PsiValues
from cooppin.theory.psi import npid_psi as npid_psi
from cooppin.theory.psi import pid_psi as pid_psi
from cooppin.theory.psi import psi as psi
from cooppin.theory.psi import psi1_growth as psi1_growth

#: mu must lie strictly inside (0, MU_MAX), conditions (39) and (72).
MU_MAX = 0.5


#: Equation numbers of (mu range, s1 > 0, s2 > 0, theorem's three conditions) per controller.
EQUATIONS = {
    "pid": ("(39)", "(40)", "(41)", "(58)", "(59)", "(60)"),
    "npid": ("(72)", "(73)", "(74)", "(88)", "(89)", "(90)"),
}


# ------------------------------------------------------------------ Lemma 1
@dataclass(frozen=True)
class LemmaValues:
    """s1..s4 of (40), (41), (45), (46) and the Gershgorin bounds (43), (44) of P."""

    s1: np.ndarray
    s2: np.ndarray
    s3: np.ndarray
    s4: np.ndarray
    lambda_min_P: np.ndarray
    lambda_max_P: np.ndarray


def lemma(bounds: Bounds, kp: ArrayLike, ki: ArrayLike, kd: ArrayLike, mu: ArrayLike) -> LemmaValues:
    """Lemma 1, eqs. (40)-(46) (and (73)-(79) with the Gammas of the nonlinear PID).

    The values computed::

        s1 = mu (lmin(kp) - lmax(kd)) - mu xi_M - (1 - mu) lmax(kI)          (40)
        s2 = lmin(kp) - mu xi_M - lmax(kI)                                    (41)
        s3 = (1 + mu) lmax(kI) + mu (lmax(kp) + lmax(kd)) + (1 + 2 mu) mu xi_M (45)
        s4 = lmax(kp) + 2 mu lmax(kd) + lmax(kI) + (1 + 2 mu) mu xi_M         (46)
        lambda_max(P) = max{(1 + 2 mu) xi_M / 2, s3 / 2, s4 / 2}              (43)
        lambda_min(P) = min{(1 - 2 mu) xi_m / 2, s1 / 2, s2 / 2}              (44)

    Args:
        bounds: The bounds (:class:`Bounds`).
        kp: The proportional gains (Gamma_p for the nonlinear PID).
        ki: The integral gains (Gamma_I).
        kd: The derivative gains (Gamma_d).
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    mu = np.asarray(mu, dtype=float)
    kp, ki, kd = (np.asarray(k, dtype=float) for k in (kp, ki, kd))
    pmin, pmax, imax, dmax = kp.min(), kp.max(), ki.max(), kd.max()
    xm, xM = bounds.xi_m, bounds.xi_M
    s1 = mu * (pmin - dmax) - mu * xM - (1.0 - mu) * imax
    s2 = pmin - mu * xM - imax
    s3 = (1.0 + mu) * imax + mu * (pmax + dmax) + (1.0 + 2.0 * mu) * mu * xM
    s4 = pmax + 2.0 * mu * dmax + imax + (1.0 + 2.0 * mu) * mu * xM
    lmax = np.maximum(np.maximum((1.0 + 2.0 * mu) / 2.0 * xM, s3 / 2.0), s4 / 2.0)
    lmin = np.minimum(np.minimum((1.0 - 2.0 * mu) / 2.0 * xm, s1 / 2.0), s2 / 2.0)
    return LemmaValues(s1, s2 * np.ones_like(mu), s3, s4, lmin, lmax)


# ----------------------------------------------------------------- Theorem
@dataclass(frozen=True)
class TheoremValues:
    """Both sides of (58)-(60) / (88)-(90) and varpi of (61) / (91) (NaN where undefined)."""

    lhs: tuple[np.ndarray, np.ndarray, np.ndarray]
    rhs: tuple[np.ndarray, np.ndarray, np.ndarray]
    varpi: np.ndarray


def theorem(p: PsiValues, lambda_min_P: ArrayLike, lambda_max_P: ArrayLike, y0_norm: float) -> TheoremValues:
    """Theorem 1 (58)-(61), equally Theorem 2 (88)-(91), with r = sqrt(lambda_max(P) / lambda_min(P)).

    Both sides of each condition, and varpi::

        (58) psi1 > 2 sqrt(psi0 psi2)
        (59) psi1^2 + psi1 sqrt(psi1^2 - 4 psi0 psi2) > 2 psi0 psi2 (1 + r)
        (60) psi1 + sqrt(psi1^2 - 4 psi0 psi2) > 2 psi2 ||y0|| r
        (61) varpi = 2 psi0 / (psi1 + sqrt(psi1^2 - 4 psi0 psi2)) r

    A square root of a negative number (psi1^2 < 4 psi0 psi2, or lambda_min(P) <= 0)
    makes the side NaN, and the condition fails.

    Args:
        p: psi0, psi1, psi2 (:func:`psi`).
        lambda_min_P: The Lemma's lambda_min(P) (44) / (79).
        lambda_max_P: The Lemma's lambda_max(P) (43) / (78).
        y0_norm: ``||y(0)||`` of (60) / (90).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        lmin = np.asarray(lambda_min_P, dtype=float)
        lmax = np.asarray(lambda_max_P, dtype=float)
        r = np.where(lmin > 0.0, np.sqrt(np.abs(lmax / lmin)), np.nan)
        disc = p.psi1**2 - 4.0 * p.psi0 * p.psi2
        root = np.where(disc >= 0.0, np.sqrt(np.abs(disc)), np.nan)
        lhs = (p.psi1, p.psi1**2 + p.psi1 * root, p.psi1 + root)
        rhs = (2.0 * np.sqrt(p.psi0 * p.psi2), 2.0 * p.psi0 * p.psi2 * (1.0 + r), 2.0 * p.psi2 * y0_norm * r)
        denom = p.psi1 + root
        varpi = np.where((p.psi1 > 0.0) & (denom > 0.0), 2.0 * p.psi0 / denom * r, np.nan)
    return TheoremValues(lhs, rhs, varpi)


# ------------------------------------------------------- all at once, over mu
@dataclass(frozen=True)
class Scan:
    """Everything the Lemma and the Theorem say, for one gain set, at each mu of ``mu``.

    Attributes:
        mu: The values of mu.
        lemma: s1..s4 and the bounds on P's eigenvalues.
        psi: psi0..2 and the eigenvalues of H, Q1, Q2.
        theorem: Both sides of the Theorem's conditions and varpi.
        equations: The six equation numbers of the conditions, in order.
        lhs, rhs: Both sides of each condition, (6, len(mu)); a condition holds when lhs > rhs.
    """

    mu: np.ndarray
    lemma: LemmaValues
    psi: PsiValues
    theorem: TheoremValues
    equations: tuple[str, ...]
    lhs: np.ndarray
    rhs: np.ndarray

    @property
    def holds(self) -> np.ndarray:
        """(6, len(mu)) booleans (NaN sides fail)."""
        with np.errstate(invalid="ignore"):
            return np.asarray(self.lhs > self.rhs)

    @property
    def all_hold(self) -> np.ndarray:
        """len(mu) booleans: every condition of :attr:`holds` at that mu."""
        return cast(np.ndarray, np.all(self.holds, axis=0))

    @property
    def relative_margin(self) -> np.ndarray:
        """(lhs - rhs) / (|lhs| + |rhs|) in [-1, 1] per condition (-1 where a side is NaN)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.abs(self.lhs) + np.abs(self.rhs)
            rel = np.where(scale > 0.0, (self.lhs - self.rhs) / scale, 0.0)
        return np.where(np.isfinite(rel), rel, -1.0)


def scan(bounds: Bounds, gains: Gains, mu: ArrayLike, y0_norm: float) -> Scan:
    """Lemma 1 / Theorem 1 (linear) or their nonlinear versions at each mu.

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
        y0_norm: ``||y(0)||`` of (60) / (90).
    """
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    lem = lemma(bounds, *gains.effective(), mu)
    ps = psi(bounds, gains, mu)
    th = theorem(ps, lem.lambda_min_P, lem.lambda_max_P, y0_norm)
    zero = np.zeros_like(mu)
    lhs = np.stack([np.minimum(mu, MU_MAX - mu), lem.s1, lem.s2, *th.lhs])
    rhs = np.stack([zero, zero, zero, *th.rhs])
    return Scan(mu, lem, ps, th, EQUATIONS[gains.kind], lhs, rhs)


def mu_grid(points: int = 2000) -> np.ndarray:
    """Values of mu spread over (0, 1/2): half linear, half logarithmic near 0 (sorted).

    Args:
        points: How many values.
    """
    lin = np.linspace(0.0, MU_MAX, points // 2 + 2)[1:-1]
    log = np.geomspace(1e-6, 1e-2, points - lin.size)
    return np.unique(np.concatenate([log, lin]))


@dataclass(frozen=True)
class Choice:
    """The chosen mu and whether every condition holds there.

    ``feasible``: some mu satisfies all conditions; mu is then the one with the
    smallest varpi. Otherwise mu is the "best mu anyway": the one where the most
    conditions hold, and among those the largest ``psi1 / (2 sqrt(psi0 psi2))``
    (condition (58)/(88) asks for more than 1; (59)-(60) need it first).
    """

    mu: float
    feasible: bool


def _pick(s: Scan) -> tuple[int, bool]:
    ok = s.all_hold & np.isfinite(s.theorem.varpi)
    if np.any(ok):
        return int(np.argmin(np.where(ok, s.theorem.varpi, np.inf))), True
    count = s.holds.sum(axis=0)
    p = s.psi
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = 2.0 * np.sqrt(np.abs(p.psi0 * p.psi2))
        ratio = np.where(denom > 0.0, p.psi1 / denom, np.sign(p.psi1) * np.inf)
    ratio = np.nan_to_num(ratio, nan=-np.inf)
    top = count == count.max()
    return int(np.argmax(np.where(top, ratio, -np.inf))), False


def choose_mu(bounds: Bounds, gains: Gains, y0_norm: float, grid: np.ndarray | None = None) -> Choice:
    """Pick mu in (0, 1/2) (see :class:`Choice`).

    First on ``grid`` (default :func:`mu_grid`), then again on 201 points between the
    best grid point's neighbours.

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The gains.
        y0_norm: ``||y(0)||`` of (60) / (90).
        grid: The values of mu tried (default: :func:`mu_grid`).
    """
    grid = mu_grid() if grid is None else np.asarray(grid, dtype=float)
    i, ok = _pick(scan(bounds, gains, grid, y0_norm))
    lo = grid[i - 1] if i > 0 else grid[i] / 2.0
    hi = grid[i + 1] if i < grid.size - 1 else (grid[i] + MU_MAX) / 2.0
    fine = np.unique(np.concatenate([np.linspace(lo, hi, 201), [grid[i]]]))
    fine = fine[(fine > 0.0) & (fine < MU_MAX)]
    j, ok_fine = _pick(scan(bounds, gains, fine, y0_norm))
    if ok and not ok_fine:  # cannot happen: grid[i] is in fine
        return Choice(float(grid[i]), True)
    return Choice(float(fine[j]), ok_fine)


def feasible(bounds: Bounds, gains: Gains, y0_norm: float, grid: np.ndarray | None = None) -> bool:
    """True if some mu of the grid satisfies every condition of the Lemma and the Theorem.

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The gains.
        y0_norm: ``||y(0)||`` of (60) / (90).
        grid: The values of mu tried (default: :func:`mu_grid`).
    """
    s = scan(bounds, gains, mu_grid() if grid is None else grid, y0_norm)
    return bool(np.any(s.all_hold & np.isfinite(s.theorem.varpi)))


def smallest_feasible(make: Callable[[float], Gains], bounds: Bounds, y0_norm: float, lo: float = 1e-3, hi: float = 1e6,
                      per_decade: int = 8, rtol: float = 1e-3, grid: np.ndarray | None = None
                      ) -> float | None:
    """Smallest c in [lo, hi] for which the gains ``make(c)`` satisfy every condition.

    A log grid (``per_decade`` points a decade) finds the first feasible c; bisection
    (in log c) between it and the grid point below refines it to ``rtol``. None if no
    grid point up to ``hi`` is feasible; ``lo`` if ``lo`` itself is.

    Args:
        make: The gains for a factor c.
        bounds: The bounds (:class:`Bounds`).
        y0_norm: ``||y(0)||`` of (60) / (90).
        lo: The smallest factor tried.
        hi: The largest factor tried.
        per_decade: Grid points a decade.
        rtol: Relative tolerance of the bisection.
        grid: The values of mu tried (default: :func:`mu_grid`).
    """
    grid = mu_grid() if grid is None else grid
    cs = np.geomspace(lo, hi, int(round(per_decade * math.log10(hi / lo))) + 1)
    prev = None
    for c in cs:
        if feasible(bounds, make(float(c)), y0_norm, grid):
            if prev is None:
                return float(c)
            a, b = prev, float(c)
            while b / a - 1.0 > rtol:
                mid = math.sqrt(a * b)
                if feasible(bounds, make(mid), y0_norm, grid):
                    b = mid
                else:
                    a = mid
            return b
        prev = float(c)
    return None


# -------------------------------------------------------------- one mu, all out
@dataclass(frozen=True)
class Evaluation:
    """The Lemma and the Theorem at one mu, JSON-ready through :meth:`to_dict`."""

    kind: str
    mu: float
    s1: float
    s2: float
    s3: float
    s4: float
    lambda_min_P: float
    lambda_max_P: float
    psi0: float
    psi1: float
    psi2: float
    lambda_min_H: float
    lambda_max_Q1: float
    lambda_max_Q2: float
    conditions: dict[str, dict[str, Any]]
    varpi: float | None

    @property
    def all_hold(self) -> bool:
        """True if every condition holds at this mu."""
        return all(c["holds"] for c in self.conditions.values())

    def to_dict(self) -> dict[str, Any]:
        """The values (not ``kind``), the conditions, varpi and ``all_hold``, JSON-ready."""
        out = {k: getattr(self, k) for k in ("mu", "s1", "s2", "s3", "s4", "lambda_min_P", "lambda_max_P",
                                             "psi0", "psi1", "psi2", "lambda_min_H", "lambda_max_Q1",
                                             "lambda_max_Q2")}
        out["conditions"] = self.conditions
        out["varpi"] = self.varpi
        out["all_hold"] = self.all_hold
        return out


def _num(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def evaluate(bounds: Bounds, gains: Gains, mu: float, y0_norm: float) -> Evaluation:
    """Every quantity of the Lemma and the Theorem at one mu.

    Each condition is ``{"value": lhs - rhs, "lhs", "rhs", "holds": lhs > rhs}``;
    a value is None (JSON null) where a side is undefined (a negative square root).

    Args:
        bounds: The bounds (:class:`Bounds`).
        gains: The gains.
        mu: The mu of Lemma 1.
        y0_norm: ``||y(0)||`` of (60) / (90).
    """
    s = scan(bounds, gains, [mu], y0_norm)
    conditions = {}
    for k, eq in enumerate(s.equations):
        lhs, rhs = float(s.lhs[k, 0]), float(s.rhs[k, 0])
        conditions[eq] = {"value": _num(lhs - rhs), "lhs": _num(lhs), "rhs": _num(rhs), "holds": bool(s.holds[k, 0])}
    lem, ps = s.lemma, s.psi
    return Evaluation(
        kind=gains.kind, mu=float(mu),
        s1=float(lem.s1[0]), s2=float(lem.s2[0]), s3=float(lem.s3[0]), s4=float(lem.s4[0]),
        lambda_min_P=float(lem.lambda_min_P[0]), lambda_max_P=float(lem.lambda_max_P[0]),
        psi0=float(ps.psi0[0]), psi1=float(ps.psi1[0]), psi2=float(ps.psi2[0]),
        lambda_min_H=float(ps.lambda_min_H[0]), lambda_max_Q1=float(ps.lambda_max_Q1[0]),
        lambda_max_Q2=float(ps.lambda_max_Q2[0]),
        conditions=conditions, varpi=_num(s.theorem.varpi[0]),
    )
