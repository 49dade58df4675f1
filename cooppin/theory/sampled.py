"""Stability of the sampled (digital) internal-force and motion loops.

Pure numpy: nothing here knows a robot. The functions build the state matrix
of each sampled loop and return its spectral radius; a loop is stable when the
radius is below 1.

The discrete model (the one the digital simulation loop implements):

- Samples ``t_k = k h``, rate ``f_s = 1/h``. At ``t_k`` the F/T sensor reads
  ``F_k = F_e(t_k^-)``, the grasp wrench under the torque applied during
  ``[t_{k-1}, t_k)``.
- F/T filter: ``y_k = y_{k-1} + alpha (F_k - y_{k-1})`` with
  ``alpha = 1 - exp(-2 pi f_c h)`` (:func:`filter_coefficient`); no filter:
  ``alpha = 1``, ``y_k = F_k``.
- Direct law, (35) fed with the sampled reading: ``cmd_k = tau_free_k + L_k y_k``
  with ``L = -J_e^T K_I N``.
- Integral law: ``phi_k = phi_{k-1} + w_I h L_k (y_k - F_Id)``,
  ``cmd_k = tau_free_k + L_k F_Id + phi_k`` (``w_I`` the integral rate [1/s]).
- The torque applied during ``[t_k, t_{k+1})`` is ``cmd_{k-d}`` (d samples of
  computation delay).

In the rigid closed chain a torque ``J_e^T f`` with f in the internal subspace
changes the grasp wrench by exactly f, at once, and moves nothing. So for a
scalar K_I the internal-force loop is scalar, per internal direction:

- direct: ``F_{k+1} = c - K_I y_{k-d}``, so
  ``y_{k+1} = (1 - alpha) y_k - alpha K_I y_{k-d} + alpha c``, with the
  characteristic polynomial ``z^(d+1) - (1 - alpha) z^d + alpha K_I``;
- integral, with p the internal wrench that phi applies and ``g = w_I K_I h``:
  ``y_{k+1} = (1 - alpha) y_k + alpha (c + p_{k-d})``,
  ``p_{k+1} = p_k - g (y_{k+1} - F_Id)``, with the characteristic polynomial
  ``(z - 1)(z - 1 + alpha) z^d + alpha g z``.

Closed forms (checked against the matrices in ``tests/test_sampled_theory.py``):

- direct, ``alpha = 1``: roots of modulus ``K_I^(1/(d+1))``, unstable for every
  rate and delay when ``K_I > 1`` (the paper's ``K_I = 100`` cannot be sampled
  without a filter);
- direct, ``d = 0``: eigenvalue ``1 - alpha (1 + K_I)``, stable iff
  ``alpha < 2 / (1 + K_I)``; ``d = 1``: stable iff ``alpha K_I < 1``;
- integral, ``d = 0``: stable iff ``0 < g < 4 / alpha - 2`` (``0 < g < 2``
  without a filter); ``d = 1``: stable iff ``0 < g < 1``, whatever alpha.

The motion loop, per task coordinate with an inertia m: ``e'' = u / m``
discretised exactly under zero-order hold (``A = [[1, h], [0, 1]]``,
``B = [h^2 / (2 m), h / m]``), a digital PID ``u_k = -(kp e_k + kd de_k + ki s_k)``
with ``s_{k+1} = s_k + h e_k`` (forward Euler), ``u_{k-d}`` applied during
``[t_k, t_{k+1})``. As h -> 0 (d fixed) it is stable iff the continuous PID is:
kp, kd, ki > 0 and ``kd kp > ki m`` (Routh).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from cooppin.errors import OptionError
from cooppin.sim.digital import lowpass_coefficient

#: The internal-force laws of the digital controller.
Law = Literal["direct", "integral"]
LAWS: tuple[str, ...] = ("direct", "integral")


def _number(name: str, value: object) -> float:
    """``value`` as a finite float, else OptionError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise OptionError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise OptionError(f"{name} must be finite, got {out!r}")
    return out


def _positive(name: str, value: object) -> float:
    out = _number(name, value)
    if out <= 0.0:
        raise OptionError(f"{name} must be > 0, got {out!r}")
    return out


def _non_negative(name: str, value: object) -> float:
    out = _number(name, value)
    if out < 0.0:
        raise OptionError(f"{name} must be >= 0, got {out!r}")
    return out


def _delay(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise OptionError(f"delay must be a non-negative integer number of samples, got {value!r}")
    out = operator.index(value)
    if out < 0:
        raise OptionError(f"delay must be a non-negative integer number of samples, got {out!r}")
    return out


def _alpha(value: object) -> float:
    out = _number("alpha", value)
    if not 0.0 < out <= 1.0:
        raise OptionError(f"alpha must lie in (0, 1], got {out!r}")
    return out


def _law(value: object) -> Law:
    if value not in LAWS:
        raise OptionError(f"law must be one of {', '.join(LAWS)}, got {value!r}")
    return cast(Law, value)


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus of a square matrix.

    Args:
        matrix: Square array.

    Returns:
        ``max |lambda_i|``; the sampled loop it describes is stable iff this is < 1.
    """
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(matrix, dtype=float)))))


def filter_coefficient(cutoff_hz: float | None, rate_hz: float) -> float:
    """Coefficient alpha of the first-order low-pass F/T filter sampled at ``rate_hz``.

    Args:
        cutoff_hz: Cutoff f_c [Hz]; None or ``math.inf``: no filter.
        rate_hz: Sampling rate f_s [Hz].

    Returns:
        ``alpha = 1 - exp(-2 pi f_c / f_s)`` in (0, 1]; 1 without a filter.

    Raises:
        OptionError: A rate or cutoff that is not a number > 0.
    """
    rate = _positive("rate_hz", rate_hz)
    if cutoff_hz is None or (isinstance(cutoff_hz, int | float) and cutoff_hz == math.inf):
        return 1.0
    return lowpass_coefficient(_positive("cutoff_hz", cutoff_hz), rate)  # the sensor model's own formula


def integral_step(gain: float, integral_rate: float, rate_hz: float) -> float:
    """Step ``g = w_I K_I h`` of the integral internal-force law.

    Args:
        gain: K_I [-], >= 0.
        integral_rate: w_I [1/s], > 0.
        rate_hz: Sampling rate f_s = 1/h [Hz], > 0.

    Returns:
        ``integral_rate * gain / rate_hz``.

    Raises:
        OptionError: An argument out of its domain.
    """
    return (_non_negative("gain", gain) * _positive("integral_rate", integral_rate)
            / _positive("rate_hz", rate_hz))


def force_loop_matrix(gain: float, delay: int, alpha: float, law: Law = "direct",
                      integral_rate: float | None = None, rate_hz: float | None = None) -> np.ndarray:
    """State matrix of the sampled internal-force loop in one internal direction.

    Direct law: state ``[y_k, y_{k-1}, ..., y_{k-d}]`` (size d+1), with
    ``y_{k+1} = (1 - alpha) y_k - alpha K_I y_{k-d}``. Integral law: state
    ``[y_k, p_k, p_{k-1}, ..., p_{k-d}]`` (size d+2), p the internal wrench the
    integral term applies, with ``y_{k+1} = (1 - alpha) y_k + alpha p_{k-d}`` and
    ``p_{k+1} = p_k - g y_{k+1}``, ``g = w_I K_I h``. Constant terms (``tau_free``,
    ``F_Id``) set the equilibrium only and are left out.

    Args:
        gain: K_I [-], a scalar >= 0.
        delay: Computation delay d [samples], an integer >= 0.
        alpha: F/T filter coefficient in (0, 1] (:func:`filter_coefficient`; 1: no filter).
        law: ``"direct"`` (the paper's (35) on the sampled reading) or ``"integral"``.
        integral_rate: w_I [1/s], > 0; required by the integral law, unused by the direct one.
        rate_hz: Sampling rate [Hz], > 0; required by the integral law (h in g).

    Returns:
        The square state matrix; the loop is stable iff its spectral radius is < 1.

    Raises:
        OptionError: An argument out of its domain, or the integral law without
            ``integral_rate`` and ``rate_hz``.
    """
    k_i = _non_negative("gain", gain)
    d = _delay(delay)
    a = _alpha(alpha)
    which = _law(law)
    if which == "direct":
        m = np.zeros((d + 1, d + 1))
        m[0, 0] += 1.0 - a
        m[0, d] += -a * k_i
        for j in range(1, d + 1):
            m[j, j - 1] = 1.0
        return m
    if integral_rate is None or rate_hz is None:
        raise OptionError("the integral law needs integral_rate and rate_hz")
    g = integral_step(k_i, integral_rate, rate_hz)
    m = np.zeros((d + 2, d + 2))
    m[0, 0] = 1.0 - a
    m[0, 1 + d] += a
    m[1, :] = -g * m[0, :]
    m[1, 1] += 1.0
    for j in range(1, d + 1):
        m[1 + j, j] = 1.0
    return m


def force_loop_radius(gain: float, delay: int, alpha: float, law: Law = "direct",
                      integral_rate: float | None = None, rate_hz: float | None = None) -> float:
    """Spectral radius of :func:`force_loop_matrix` (same arguments).

    Args:
        gain: K_I [-], >= 0.
        delay: Computation delay d [samples], >= 0.
        alpha: F/T filter coefficient in (0, 1].
        law: ``"direct"`` or ``"integral"``.
        integral_rate: w_I [1/s] (integral law).
        rate_hz: Sampling rate [Hz] (integral law).

    Returns:
        The radius; < 1 means stable.

    Raises:
        OptionError: As :func:`force_loop_matrix`.
    """
    return spectral_radius(force_loop_matrix(gain, delay, alpha, law, integral_rate, rate_hz))


@dataclass(frozen=True)
class ForceLoopDesign:
    """The sampled internal-force loop of one design at one rate (:func:`force_loop_design`).

    Attributes:
        gain: K_I [-].
        rate_hz: Sampling rate f_s [Hz].
        cutoff_hz: F/T filter cutoff [Hz], None without a filter.
        delay: Computation delay [samples].
        law: ``"direct"`` or ``"integral"``.
        integral_rate: w_I [1/s] (integral law), else None.
        alpha: Filter coefficient (1 without a filter).
        integral_step: ``g = w_I K_I h`` (integral law), else None.
        radius: Spectral radius of the loop's state matrix.
    """

    gain: float
    rate_hz: float
    cutoff_hz: float | None
    delay: int
    law: str
    integral_rate: float | None
    alpha: float
    integral_step: float | None
    radius: float

    @property
    def stable(self) -> bool:
        """Whether the sampled loop is asymptotically stable (radius < 1)."""
        return self.radius < 1.0


def force_loop_design(gain: float, rate_hz: float, *, cutoff_hz: float | None = None, delay: int = 0,
                      law: Law = "direct", integral_rate: float | None = None) -> ForceLoopDesign:
    """The sampled internal-force loop of a design at a rate.

    Args:
        gain: K_I [-], >= 0.
        rate_hz: Sampling rate f_s [Hz], > 0.
        cutoff_hz: F/T filter cutoff [Hz]; None: no filter.
        delay: Computation delay [samples], >= 0.
        law: ``"direct"`` or ``"integral"``.
        integral_rate: w_I [1/s], required by the integral law.

    Returns:
        The :class:`ForceLoopDesign`, with its filter coefficient and spectral radius.

    Raises:
        OptionError: An argument out of its domain.
    """
    which = _law(law)
    alpha = filter_coefficient(cutoff_hz, rate_hz)
    if which == "integral" and integral_rate is None:
        raise OptionError("the integral law needs integral_rate")
    w_i = None if which == "direct" or integral_rate is None else _positive("integral_rate", integral_rate)
    radius = force_loop_radius(gain, delay, alpha, which, w_i, rate_hz)
    cutoff = None if cutoff_hz is None or cutoff_hz == math.inf else float(cutoff_hz)
    return ForceLoopDesign(gain=float(gain), rate_hz=float(rate_hz), cutoff_hz=cutoff, delay=int(delay), law=which,
                           integral_rate=w_i, alpha=alpha,
                           integral_step=None if w_i is None else integral_step(gain, w_i, rate_hz), radius=radius)


def motion_loop_matrix(mass: float, kp: float, kd: float, ki: float, rate_hz: float, delay: int = 0) -> np.ndarray:
    """State matrix of the sampled PID loop on one task coordinate, ``e'' = u / m``.

    State ``[e_k, de_k, s_k, u_{k-1}, ..., u_{k-d}]``: the double integrator
    discretised exactly under zero-order hold, the forward-Euler integral
    ``s_{k+1} = s_k + h e_k``, and the d commands computed but not yet applied.
    ``u_k = -(kp e_k + kd de_k + ki s_k)``; ``u_{k-d}`` is applied during
    ``[t_k, t_{k+1})``. With ``ki = 0`` (a PD) the integral state, then an
    uncontrolled mode of eigenvalue 1, is left out.

    Args:
        mass: Inertia m of the coordinate [kg or kg m^2], > 0.
        kp: Proportional gain, >= 0.
        kd: Derivative gain, >= 0.
        ki: Integral gain, >= 0.
        rate_hz: Sampling rate f_s = 1/h [Hz], > 0.
        delay: Computation delay d [samples], >= 0.

    Returns:
        The square state matrix (size 3+d, or 2+d for a PD).

    Raises:
        OptionError: An argument out of its domain.
    """
    m = _positive("mass", mass)
    gains = [_non_negative("kp", kp), _non_negative("kd", kd), _non_negative("ki", ki)]
    h = 1.0 / _positive("rate_hz", rate_hz)
    d = _delay(delay)
    n = 3 if gains[2] > 0.0 else 2  # the plant and controller states before the delay line
    a = np.zeros((n, n))
    a[:2, :2] = [[1.0, h], [0.0, 1.0]]
    if n == 3:
        a[2, 0] = h  # s_{k+1} = s_k + h e_k
        a[2, 2] = 1.0
    b = np.zeros(n)
    b[:2] = [h * h / (2.0 * m), h / m]
    k = -np.asarray(gains[:n])  # u_k = k @ x_k
    size = n + d
    out = np.zeros((size, size))
    out[:n, :n] = a
    if d == 0:
        out[:n, :n] += np.outer(b, k)
    else:
        out[:n, size - 1] = b  # u_{k-d}, the oldest command held
        out[n, :n] = k  # u_k enters the delay line
        for j in range(1, d):
            out[n + j, n + j - 1] = 1.0
    return out


def motion_loop_radius(mass: float, kp: float, kd: float, ki: float, rate_hz: float, delay: int = 0) -> float:
    """Spectral radius of :func:`motion_loop_matrix` (same arguments).

    Args:
        mass: Inertia m of the coordinate, > 0.
        kp: Proportional gain, >= 0.
        kd: Derivative gain, >= 0.
        ki: Integral gain, >= 0.
        rate_hz: Sampling rate [Hz], > 0.
        delay: Computation delay [samples], >= 0.

    Returns:
        The radius; < 1 means stable.

    Raises:
        OptionError: As :func:`motion_loop_matrix`.
    """
    return spectral_radius(motion_loop_matrix(mass, kp, kd, ki, rate_hz, delay))


def continuous_pid_stable(mass: float, kp: float, kd: float, ki: float) -> bool:
    """Routh condition of the continuous PID on ``e'' = u / m``.

    The closed loop is ``m s^3 + kd s^2 + kp s + ki``: stable iff kp, kd, ki > 0
    and ``kd kp > ki m``. With ``ki = 0`` (a PD, ``m s^2 + kd s + kp``): iff kp, kd > 0.

    Args:
        mass: Inertia m, > 0.
        kp: Proportional gain, >= 0.
        kd: Derivative gain, >= 0.
        ki: Integral gain, >= 0.

    Returns:
        Whether the continuous closed loop is asymptotically stable.

    Raises:
        OptionError: An argument out of its domain.
    """
    m = _positive("mass", mass)
    p, d, i = _non_negative("kp", kp), _non_negative("kd", kd), _non_negative("ki", ki)
    if i == 0.0:
        return p > 0.0 and d > 0.0
    return p > 0.0 and d > 0.0 and d * p > i * m


def lowest_stable_rate(radius_of_rate: Callable[[float], float], low: float = 1.0, high: float = 1e6,
                       rtol: float = 1e-6) -> float | None:
    """Lowest sampling rate in ``[low, high]`` at which a loop is stable, by bisection in log f_s.

    Assumes that the loop, once stable, stays stable at every higher rate: true
    of the loops of this module over the grids checked in
    ``tests/test_sampled_theory.py``, not proved in general.

    Args:
        radius_of_rate: Spectral radius as a function of the rate [Hz], e.g.
            ``lambda f: force_loop_design(100.0, f, cutoff_hz=10.0).radius``.
        low: Lower end of the bracket [Hz], > 0.
        high: Upper end of the bracket [Hz], > low.
        rtol: Relative width of the final bracket, > 0.

    Returns:
        A rate within ``rtol`` above the lowest stable one (``low`` if the loop is
        stable there already), or None if the loop is not stable at ``high``.

    Raises:
        OptionError: A bracket or tolerance out of its domain.
    """
    lo, hi = _positive("low", low), _positive("high", high)
    tol = _positive("rtol", rtol)
    if hi <= lo:
        raise OptionError(f"high must be > low, got low={lo!r}, high={hi!r}")
    if not radius_of_rate(hi) < 1.0:
        return None
    if radius_of_rate(lo) < 1.0:
        return lo
    while hi / lo > 1.0 + tol:
        mid = math.sqrt(lo * hi)
        if radius_of_rate(mid) < 1.0:
            hi = mid
        else:
            lo = mid
    return hi
