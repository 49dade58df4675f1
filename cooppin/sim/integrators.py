"""Integrators: scipy's adaptive solvers (stepped one step at a time) and a fixed-step classical RK4.

The paper's closed loop under the nonlinear PID is stiff (fastest eigenvalue
about -2400 1/s near zero error, docs/design.md, the second numerical trap): explicit RK4 is stable only
below about 1.2 ms steps. :data:`DEFAULT` is the method and tolerance chosen
by measurement, with the loop's batched Jacobian
(:meth:`~cooppin.sim.loop.Simulation.jacobian`, one vectorised pass of 23
states), as the cheapest that keeps the grasps closed to 1e-6 m/s and 1e-7 m
on the default run (Case 2, nonlinear PID, full-order plant, 6 s) and on
three and six arms. Per 6 s run: closed-loop evaluations, Jacobians, the
largest position and velocity gaps of the closed chain over the logged
samples, and the worst of ISE, IAE, ITAE against the converged values
(radau, rtol = atol = 1e-10):

    NPID, 2 arms (paper)  evaluations  Jacobians  position gap  velocity gap  worst metric
    lsoda 1e-6 / 1e-6        2086        117        3.5e-7 m     1.2e-5 m/s     5e-5   (the previous default)
    lsoda 1e-7 / 1e-7       45643          0        1.5e-8       4.1e-7         3e-6   (never switches to BDF)
    lsoda 1e-8 / 1e-8        2869        167        7.1e-9       2.2e-7         7e-7   (but on 3 arms: 30594, 0)
    lsoda 1e-7 / 1e-8        3173        228        2.2e-8       6.0e-7         8e-6   (PID: velocity gap 1.0e-6)
    lsoda 1e-7 / 1e-9        5760        611        2.5e-8       5.4e-7         3e-6   <- DEFAULT
    bdf   1e-7 / 1e-9        3966        161        5.3e-8       1.5e-6         2e-6
    bdf   3e-8 / 1e-9        4470        125        1.9e-8       5.1e-7         2e-6
    radau 1e-6 / 1e-6        4472        411        9.0e-8       1.1e-6         9e-7
    radau 1e-7 / 1e-9       14101        469        1.6e-9       1.8e-8         4e-8

At the default, the linear PID takes 2094 evaluations and 126 Jacobians
(gaps 2.3e-8 m, 4.9e-7 m/s); three arms 3471 and 302, six arms 2690 and 186,
every gap within the targets. scipy's BDF (in Python) asks for far fewer
Jacobians: at 3e-8 / 1e-9, which meets the targets too, it was 30 % faster
than the default for the NPID on two arms (medians of 3 interleaved runs),
but 25 % and 7 % slower on three and six arms, and twice as slow for the
linear PID on two arms, so LSODA stays the one default. LSODA switches between Adams and BDF by
itself, which suits a loop that is stiff only near zero error; its switching
is a heuristic, though: at some tolerances (1e-7 / 1e-7 above, or 1e-6 and
1e-8 on three or more arms) it stays with Adams and takes tiny steps. The
tight atol is what makes it switch on every system measured. The closure
gaps are the integrator's own error in the velocities (the Baumgarte gains
of the full-order plant do not change them), so only a tighter tolerance
closes them; it costs 2.8 times the evaluations of the previous default.

Integration runs step by step so that a run that must stop (non-finite
state, singular configuration, IK failure) keeps every sample logged before.

scipy.integrate is imported when a run first asks for an adaptive solver
(:func:`solver_class`), not with this module: it takes about 0.23 s here after
numpy, scipy.linalg and Pinocchio (its ``__init__`` imports scipy.special,
scipy.sparse and scipy.optimize, and every solver module is inside it), which
``import cooppin``, ``--help`` and a run with ``rk4`` do not need.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from cooppin.errors import OptionError, SimulationError

#: Runaway guard: a run stops once it has made this many closed-loop evaluations per
#: simulated second (the default run needs about 350 per second; RK4 at 0.1 ms, 40,000).
MAX_EVALUATIONS_PER_SECOND = 200_000

#: The adaptive methods: name -> the scipy.integrate solver class (:func:`solver_class`).
ADAPTIVE = {"lsoda": "LSODA", "radau": "Radau", "bdf": "BDF", "rk45": "RK45", "dop853": "DOP853"}
METHODS = tuple(ADAPTIVE) + ("rk4",)
#: The methods that use a Jacobian (given to them when the loop can compute one cheaply).
IMPLICIT = ("lsoda", "radau", "bdf")


@dataclass(frozen=True)
class IntegratorSpec:
    """Which integrator, and how accurate.

    Attributes:
        method: One of :data:`METHODS`.
        rtol, atol: Relative and absolute tolerances (adaptive methods).
        step: Step [s] of ``rk4``; for adaptive methods the largest step (0: unbounded).
    """

    method: str = "lsoda"
    rtol: float = 1e-7
    atol: float = 1e-9
    step: float = 0.0

    def __post_init__(self):
        if self.method not in METHODS:
            raise OptionError(f"unknown integrator {self.method!r}; choose one of: {', '.join(METHODS)}")
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise OptionError(f"integrator {name} must be > 0, got {v}")
        if not (np.isfinite(self.step) and self.step >= 0):
            raise OptionError(f"integrator step must be >= 0 s, got {self.step}")
        if self.method == "rk4" and self.step <= 0:
            raise OptionError("integrator rk4 needs a step > 0 s (e.g. --step 2e-4)")

    def to_dict(self) -> dict:
        """The method, tolerances and step as a plain dict (for run records)."""
        return asdict(self)


DEFAULT = IntegratorSpec()


@dataclass
class IntegrationStats:
    """What an integration did: evaluations, steps, and where it ended."""

    nfev: int = 0
    nsteps: int = 0
    t_end: float = 0.0
    njev: int = 0  # Jacobians asked for by an implicit method (given ``jac``)
    jacobian_states: int = 0  # states evaluated for those Jacobians


def solver_class(method: str) -> type:
    """The scipy.integrate ``OdeSolver`` class of the adaptive ``method`` (imports scipy.integrate)."""
    from scipy import integrate  # the whole package: its submodules cannot be imported without it

    return getattr(integrate, ADAPTIVE[method])


class Counted:
    """Wrap a right-hand side to count its evaluations, and stop a runaway integration."""

    def __init__(self, fun: Callable[[float, np.ndarray], np.ndarray], limit: int | None = None):
        self.fun = fun
        self.count = 0
        self.limit = limit

    def __call__(self, t, y):
        """``fun(t, y)``, counted; SimulationError once the count passes ``limit``."""
        self.count += 1
        if self.limit is not None and self.count > self.limit:
            raise SimulationError(
                f"more than {self.limit} evaluations by t = {t:.6g} s ({MAX_EVALUATIONS_PER_SECOND} per simulated "
                "second): the closed loop is diverging or far stiffer than this integrator handles"
            )
        return self.fun(t, y)


def integrate(
    fun: Callable[[float, np.ndarray], np.ndarray],
    y0: np.ndarray,
    duration: float,
    spec: IntegratorSpec,
    sample_times: Sequence[float] | np.ndarray,
    on_sample: Callable[[float, np.ndarray], None],
    on_progress: Callable[[float], None] | None = None,
    jac: Callable[[float, np.ndarray], np.ndarray] | None = None,
) -> IntegrationStats:
    """Integrate ``dy/dt = fun(t, y)`` from 0 to ``duration`` [s].

    ``on_sample(t, y)`` is called at each of ``sample_times`` (ascending, in [0, duration]).
    ``jac(t, y)``, d fun / dy, is given to the implicit methods (lsoda, radau,
    bdf), which otherwise make their own finite differences with ``fun``.

    Exceptions from ``fun`` or ``on_sample`` propagate, interrupts included; each carries
    a ``stats`` attribute that says how far the integration got.
    """
    counted = Counted(fun, limit=int(MAX_EVALUATIONS_PER_SECOND * max(duration, 0.05)))
    stats = IntegrationStats()
    samples = list(sample_times)
    k = 0
    try:
        if spec.method == "rk4":
            _rk4(counted, y0, duration, spec.step, samples, on_sample, stats, on_progress)
            return stats
        cls = solver_class(spec.method)
        kwargs: dict[str, Any] = {"rtol": spec.rtol, "atol": spec.atol}
        if spec.step > 0:
            kwargs["max_step"] = spec.step
        if jac is not None and spec.method in IMPLICIT:
            y_size = len(y0)

            def counted_jac(t, y):
                stats.njev += 1
                stats.jacobian_states += y_size + 1
                return jac(t, y)

            kwargs["jac"] = counted_jac
        solver = cls(counted, 0.0, np.asarray(y0, dtype=float), duration, **kwargs)
        while k < len(samples) and samples[k] <= 0.0:
            on_sample(samples[k], np.array(y0, dtype=float))
            k += 1
        while solver.status == "running":
            message = solver.step()
            stats.nsteps += 1
            stats.nfev = counted.count
            if solver.status == "failed":
                raise SimulationError(f"integrator {spec.method} failed at t = {solver.t:.6g} s: {message}")
            if not np.all(np.isfinite(solver.y)):
                raise SimulationError(f"non-finite state at t = {solver.t:.6g} s")
            stats.t_end = solver.t
            if k < len(samples) and samples[k] <= solver.t:
                dense = solver.dense_output()
                while k < len(samples) and samples[k] <= solver.t:
                    ts = samples[k]
                    on_sample(ts, solver.y.copy() if ts == solver.t else dense(ts))
                    k += 1
            if on_progress is not None:
                on_progress(solver.t)
        return stats
    except (Exception, KeyboardInterrupt) as exc:  # an interrupt also says how far the run got
        stats.nfev = counted.count
        exc.stats = stats  # type: ignore[union-attr]
        raise


def _rk4(fun, y0, duration, h, samples, on_sample, stats, on_progress) -> None:
    steps = int(round(duration / h))
    if abs(steps * h - duration) > 1e-9 * max(1.0, duration):
        raise OptionError(f"rk4 step {h} s does not divide the duration {duration} s")
    index: dict[int, list[float]] = {}
    for ts in samples:
        k = ts / h
        if abs(k - round(k)) > 1e-6:
            raise OptionError(f"rk4 step {h} s does not divide the log period (sample at t = {ts} s)")
        index.setdefault(int(round(k)), []).append(ts)
    y = np.array(y0, dtype=float)
    for ts in index.get(0, []):
        on_sample(ts, y.copy())
    for k in range(steps):
        t = k * h
        k1 = fun(t, y)
        k2 = fun(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = fun(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = fun(t + h, y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        stats.nsteps += 1
        stats.nfev = fun.count
        stats.t_end = (k + 1) * h
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"non-finite state at t = {stats.t_end:.6g} s (rk4 step {h} s; try a smaller step)")
        for ts in index.get(k + 1, []):
            on_sample(ts, y.copy())
        if on_progress is not None:
            on_progress(stats.t_end)
