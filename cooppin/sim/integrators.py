"""Integrators: SUNDIALS' CVODE (the default) and scipy's adaptive solvers, stepped, and a fixed-step RK4.

The paper's closed loop under the nonlinear PID is stiff (fastest eigenvalue
about -2400 1/s near zero error, docs/design.md, the second numerical trap): explicit RK4 is stable only
below about 1.2 ms steps. :data:`DEFAULT` is the method and tolerance chosen
by measurement, with the loop's batched Jacobian
(:meth:`~cooppin.sim.loop.Simulation.jacobian`, one vectorised pass of 22
states), as the cheapest that keeps the grasps closed to 1e-6 m/s and 1e-7 m
on the default run (Case 2, nonlinear PID, full-order plant, 6 s) and on
three and six arms. Per 6 s run: closed-loop evaluations, Jacobians, the
largest position and velocity gaps of the closed chain over the logged
samples, and the worst of ISE, IAE, ITAE against the converged values
(radau, rtol = atol = 1e-10):

    NPID, 2 arms (paper)  evaluations  Jacobians  position gap  velocity gap  worst metric
    cvode 1e-6 / 1e-6        1357         19        9.7e-7 m     3.2e-5 m/s     1e-4
    cvode 1e-7 / 1e-9        2128         29        6.8e-8       2.1e-6         3e-6
    cvode 3e-8 / 1e-9        1983         29        1.7e-8       4.5e-7         4e-6   <- DEFAULT
    lsoda 1e-6 / 1e-6        2086        117        3.5e-7       1.2e-5         5e-5   (the first default)
    lsoda 1e-7 / 1e-7       45643          0        1.5e-8       4.1e-7         3e-6   (never switches to BDF)
    lsoda 1e-8 / 1e-8        2869        167        7.1e-9       2.2e-7         7e-7   (on 3 arms: 30594, 0)
    lsoda 1e-7 / 1e-9        5760        611        2.5e-8       5.4e-7         3e-6
    bdf   1e-7 / 1e-9        3966        161        5.3e-8       1.5e-6         2e-6
    bdf   3e-8 / 1e-9        4470        125        1.9e-8       5.1e-7         2e-6
    radau 1e-6 / 1e-6        4472        411        9.0e-8       1.1e-6         9e-7
    radau 1e-7 / 1e-9       14101        469        1.6e-9       1.8e-8         4e-8

At the default, the linear PID takes 1656 evaluations and 26 Jacobians (gaps
2.3e-8 m, 6.8e-7 m/s), three arms 1840 and 30, six arms 1715 and 28 (gaps
at most 1.2e-8 m and 3.4e-7 m/s): the cost per simulated second follows the
cost of one evaluation. SUNDIALS' CVODE (variable-order BDF, through
scikit-sundae) keeps a Jacobian for many steps and refactors only its
iteration matrix, so it asks for 20 times fewer Jacobians than LSODA, each a
batch of 22 states; the tightest LSODA that meets the targets everywhere
(1e-7 / 1e-9, the only LSODA setting measured that switches to BDF on two,
three and six arms alike) costs 2.9 times the evaluations and 21 times the
Jacobians. LSODA's switching between Adams and BDF is a heuristic: at some
tolerances (1e-7 / 1e-7 above, or 1e-6 and 1e-8 on three or more arms) it
stays with Adams and takes tiny steps. The closure gaps are the integrator's
own error in the velocities (ten times stronger Baumgarte gains in the
full-order plant leave them unchanged), so only the tolerance closes them.
CVODE returns states at the logged sample times by its own interpolation;
the binding does not report its step count (``integrator_steps`` is null in
the run summary).

Integration runs step by step so that a run that must stop (non-finite
state, singular configuration, IK failure) keeps every sample logged before.

A solver's package is imported when a run first asks for it
(:func:`solver_class`), not with this module: scikit-sundae (which imports
scipy.optimize) or scipy.integrate (whose ``__init__`` imports scipy.special,
scipy.sparse and scipy.optimize) takes a few tenths of a second after numpy,
scipy.linalg and Pinocchio, which ``import cooppin``, ``--help`` and a run
with ``rk4`` do not need.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from cooppin.errors import OptionError, SimulationError
from cooppin.suggest import did_you_mean

#: Runaway guard: a run stops once it has made this many closed-loop evaluations per
#: simulated second (the default run needs about 350 per second; RK4 at 0.1 ms, 40,000).
MAX_EVALUATIONS_PER_SECOND = 200_000

#: The adaptive methods: name -> (module, class) of its solver (:func:`solver_class`): SUNDIALS'
#: CVODE (BDF) through scikit-sundae, and scipy.integrate's solvers.
ADAPTIVE = {"cvode": ("sksundae.cvode", "CVODE"), "lsoda": ("scipy.integrate", "LSODA"),
            "radau": ("scipy.integrate", "Radau"), "bdf": ("scipy.integrate", "BDF"),
            "rk45": ("scipy.integrate", "RK45"), "dop853": ("scipy.integrate", "DOP853")}
METHODS = tuple(ADAPTIVE) + ("rk4",)
#: The methods that use a Jacobian (given to them when the loop can compute one cheaply).
IMPLICIT = ("cvode", "lsoda", "radau", "bdf")
#: The largest state CVODE solves its Newton systems for with a dense matrix (and the loop's
#: Jacobian); a larger one (the CNN's 2,693 states) uses matrix-free GMRES, whose products with
#: the Jacobian are difference quotients of the right-hand side. Measured on the default run
#: (21 states): dense 1,983 evaluations, GMRES 7,770; on two_ur5 (43): 1,454 against 6,721.
CVODE_DENSE_MAX = 500
#: CVODE's cap on internal steps between two logged samples (its default, 500, is too few for
#: a slow log rate; the runaway guard, :data:`MAX_EVALUATIONS_PER_SECOND`, still applies).
CVODE_MAX_STEPS = 10**7


@dataclass(frozen=True)
class IntegratorSpec:
    """Which integrator, and how accurate.

    Attributes:
        method: One of :data:`METHODS`.
        rtol, atol: Relative and absolute tolerances (adaptive methods).
        step: Step [s] of ``rk4``; for adaptive methods the largest step (0: unbounded).
    """

    method: str = "cvode"
    rtol: float = 3e-8
    atol: float = 1e-9
    step: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise OptionError(f"unknown integrator {self.method!r}; choose one of: {', '.join(METHODS)}"
                              f"{did_you_mean(self.method, METHODS)}")
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise OptionError(f"integrator {name} must be > 0, got {v}")
        if not (np.isfinite(self.step) and self.step >= 0):
            raise OptionError(f"integrator step must be >= 0 s, got {self.step}")
        if self.method == "rk4" and self.step <= 0:
            raise OptionError("integrator rk4 needs a step > 0 s (e.g. --step 2e-4)")

    def to_dict(self) -> dict[str, Any]:
        """The method, tolerances and step as a plain dict (for run records)."""
        return asdict(self)


DEFAULT = IntegratorSpec()


@dataclass
class IntegrationStats:
    """What an integration did: evaluations, steps, and where it ended."""

    nfev: int = 0
    nsteps: int | None = 0  # None: the integrator does not report its steps (cvode)
    t_end: float = 0.0
    njev: int = 0  # Jacobians asked for by an implicit method (given ``jac``)
    jacobian_states: int = 0  # states evaluated for those Jacobians


def solver_class(method: str) -> Any:
    """The solver class of the adaptive ``method``: sksundae's ``CVODE`` or a scipy.integrate ``OdeSolver``.

    Imports its package (scikit-sundae, or the whole of scipy.integrate, whose
    submodules cannot be imported without it).

    Args:
        method: One of :data:`ADAPTIVE`.
    """
    import importlib

    module, name = ADAPTIVE[method]
    return getattr(importlib.import_module(module), name)


class Counted:
    """Wrap a right-hand side to count its evaluations, and stop a runaway integration.

    Args:
        fun: The right-hand side ``fun(t, y)``.
        limit: Evaluations after which the integration stops (None: no limit).
    """

    def __init__(self, fun: Callable[[float, np.ndarray], np.ndarray], limit: int | None = None):
        self.fun = fun
        self.count = 0
        self.limit = limit

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``fun(t, y)``, counted; SimulationError once the count passes ``limit``."""
        self.count += 1
        if self.limit is not None and self.count > self.limit:
            raise SimulationError(
                f"more than {self.limit} evaluations by t = {t:.6g} s ({MAX_EVALUATIONS_PER_SECOND} per simulated "
                "second): the closed loop is diverging or far stiffer than this integrator handles"
            )
        return self.fun(t, y)


#: A right-hand side ``f(t, y)`` (or its Jacobian) as the integrators call it.
RHS = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(fun: Callable[[float, np.ndarray], np.ndarray], t: float, y: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``dy/dt = fun(t, y)`` from (t, y) to t + h (a fresh array).

    The one RK4 of cooppin: the ``rk4`` integrator and the sampled loop's plant steps both take it.

    Args:
        fun: The right-hand side.
        t: Time at the start of the step [s].
        y: State at t.
        h: Step [s].
    """
    k1 = fun(t, y)
    k2 = fun(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = fun(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = fun(t + h, y + h * k3)
    out: np.ndarray = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out


def integrate(
    fun: RHS,
    y0: np.ndarray,
    duration: float,
    spec: IntegratorSpec,
    sample_times: Sequence[float] | np.ndarray,
    on_sample: Callable[[float, np.ndarray], None],
    on_progress: Callable[[float], None] | None = None,
    jac: RHS | None = None,
    stats: IntegrationStats | None = None,
) -> IntegrationStats:
    """Integrate ``dy/dt = fun(t, y)`` from 0 to ``duration`` [s].

    Exceptions from ``fun`` or ``on_sample`` propagate, interrupts included; ``stats`` (when given)
    then says how far the integration got.

    Args:
        fun: The right-hand side.
        y0: The state at t = 0.
        duration: End time [s].
        spec: Method and tolerances.
        sample_times: Where ``on_sample(t, y)`` is called (ascending, in [0, duration]).
        on_sample: Called with each sample's time and state.
        on_progress: Called with the time reached after each step, or None.
        jac: d fun / dy, given to the implicit methods (cvode, lsoda, radau, bdf), which otherwise
            make their own finite differences with ``fun``.
        stats: Filled in as the integration goes (a fresh one by default); returned.
    """
    counted = Counted(fun, limit=int(MAX_EVALUATIONS_PER_SECOND * max(duration, 0.05)))
    stats = IntegrationStats() if stats is None else stats
    samples = list(sample_times)
    try:
        if spec.method == "rk4":
            _rk4(counted, y0, duration, spec.step, samples, on_sample, stats, on_progress)
            return stats
        kwargs: dict[str, Any] = {"rtol": spec.rtol, "atol": spec.atol}
        if spec.step > 0:
            kwargs["max_step"] = spec.step
        counted_jac = _CountedJacobian(jac, len(y0), stats) if jac is not None and spec.method in IMPLICIT else None
        if spec.method == "cvode":
            _cvode(solver_class("cvode"), kwargs, counted, counted_jac, y0, duration, samples, on_sample, stats,
                   on_progress)
        else:
            if counted_jac is not None:
                kwargs["jac"] = counted_jac
            _scipy(spec.method, kwargs, counted, y0, duration, samples, on_sample, stats, on_progress)
        return stats
    except (Exception, KeyboardInterrupt):  # an interrupt also says how far the run got
        stats.nfev = counted.count
        raise


class _CountedJacobian:
    """A Jacobian function that counts its calls and the states they evaluate in ``stats``."""

    def __init__(self, jac: RHS, y_size: int, stats: IntegrationStats):
        self.jac, self.y_size, self.stats = jac, y_size, stats

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.stats.njev += 1
        self.stats.jacobian_states += self.y_size + 1
        return self.jac(t, y)


def _scipy(method: str, kwargs: dict[str, Any], fun: Counted, y0: np.ndarray, duration: float,
           samples: list[float], on_sample: Callable[[float, np.ndarray], None], stats: IntegrationStats,
           on_progress: Callable[[float], None] | None) -> None:
    """A scipy.integrate solver stepped to ``duration``, its dense output giving the samples between steps."""
    solver = solver_class(method)(fun, 0.0, np.asarray(y0, dtype=float), duration, **kwargs)
    k = 0
    while k < len(samples) and samples[k] <= 0.0:
        on_sample(samples[k], np.array(y0, dtype=float))
        k += 1
    steps = 0
    while solver.status == "running":
        message = solver.step()
        steps += 1
        stats.nsteps = steps
        stats.nfev = fun.count
        if solver.status == "failed":
            raise SimulationError(f"integrator {method} failed at t = {solver.t:.6g} s: {message}")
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


class _Kept:
    """CVODE's callbacks, with an exception kept aside (and CVODE stopped) instead of crossing its C code.

    An exception inside the right-hand side or the Jacobian would cross SUNDIALS' C code, which
    loses its traceback (or prints it as ignored): it is kept here, CVODE is stopped, and it is
    raised again, whole, once CVODE has returned (:meth:`checked`).
    """

    def __init__(self, fun: Counted, jac: RHS | None, stats: IntegrationStats):
        self.fun, self.jac, self.stats = fun, jac, stats
        self.failure: list[BaseException] = []

    def call(self, call: RHS, t: float, y: np.ndarray) -> np.ndarray:
        """``call(t, y)``; an exception is kept aside, and CVODE stopped."""
        if self.failure:
            raise _Abort()
        try:
            return call(t, y)
        except BaseException as exc:  # noqa: BLE001 - interrupts too: raised again below, unchanged
            self.failure.append(exc)
            raise _Abort() from None

    def rhs(self, t: float, y: np.ndarray, yp: np.ndarray) -> None:  # sksundae checks these signatures: no *args
        """CVODE's right-hand side, written into its array ``yp``."""
        yp[:] = self.call(self.fun, t, y)

    def jacfn(self, t: float, y: np.ndarray, yp: np.ndarray, JJ: np.ndarray) -> None:
        """CVODE's dense Jacobian, written into its array ``JJ``."""
        assert self.jac is not None
        JJ[:, :] = self.call(self.jac, t, y)

    def checked(self, call: Callable[..., Any], *args: Any, **kw: Any) -> Any:
        """CVODE's ``call(*args, **kw)``, then the right-hand side's own exception if there was one."""
        out = None
        try:
            out = call(*args, **kw)
        except Exception:
            if not self.failure:
                raise
        if self.failure:
            self.stats.nfev = self.fun.count
            raise self.failure[0]
        return out


def _cvode(cls: Any, kwargs: dict[str, Any], fun: Counted, jac: RHS | None, y0: np.ndarray, duration: float,
           samples: list[float], on_sample: Callable[[float, np.ndarray], None], stats: IntegrationStats,
           on_progress: Callable[[float], None] | None) -> None:
    """CVODE (BDF) from one logged sample to the next.

    Its Newton systems are solved densely with ``jac`` (or CVODE's own difference
    quotients) up to :data:`CVODE_DENSE_MAX` states, by GMRES beyond.

    CVODE steps past each sample time and interpolates to it; ``tstop`` keeps it from
    stepping past the run's end. Its arrays are SUNDIALS' memory: the right-hand side
    and the Jacobian write into them, and the states handed on are copies. scikit-sundae
    does not report CVODE's step count, so ``stats.nsteps`` stays None.
    """
    kept = _Kept(fun, jac, stats)
    options = dict(kwargs, method="BDF", max_num_steps=CVODE_MAX_STEPS)
    if len(y0) > CVODE_DENSE_MAX:
        options["linsolver"] = "gmres"
    elif jac is not None:
        options["jacfn"] = kept.jacfn
    solver = cls(kept.rhs, **options)
    y = np.array(y0, dtype=float)
    kept.checked(solver.init_step, 0.0, y)
    stats.nsteps = None
    for ts in samples:
        if ts <= 0.0:
            on_sample(ts, y.copy())
    logged = [ts for ts in samples if ts > 0.0]
    stops = logged + ([duration] if not logged or logged[-1] < duration else [])
    for i, ts in enumerate(stops):
        result = kept.checked(solver.step, ts, tstop=duration)
        stats.nfev = fun.count
        if not result.success:
            raise SimulationError(f"integrator cvode failed at t = {result.t:.6g} s: {result.message}")
        y = np.array(result.y, dtype=float).reshape(-1)
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"non-finite state at t = {result.t:.6g} s")
        stats.t_end = float(result.t)
        if i < len(logged):
            on_sample(ts, y)
        if on_progress is not None:
            on_progress(stats.t_end)


class _Abort(Exception):
    """Raised through CVODE to stop it once the right-hand side has failed (the failure is kept aside)."""


def _rk4_index(h: float, duration: float, samples: list[float]) -> tuple[int, dict[int, list[float]]]:
    """The number of rk4 steps of ``h`` in ``duration``, and the samples at each step's end (by step index)."""
    steps = int(round(duration / h))
    if abs(steps * h - duration) > 1e-9 * max(1.0, duration):
        raise OptionError(f"rk4 step {h} s does not divide the duration {duration} s")
    index: dict[int, list[float]] = {}
    for ts in samples:
        k = ts / h
        if abs(k - round(k)) > 1e-6:
            raise OptionError(f"rk4 step {h} s does not divide the log period (sample at t = {ts} s)")
        index.setdefault(int(round(k)), []).append(ts)
    return steps, index


def _rk4(fun: Counted, y0: np.ndarray, duration: float, h: float, samples: list[float],
         on_sample: Callable[[float, np.ndarray], None], stats: IntegrationStats,
         on_progress: Callable[[float], None] | None) -> None:
    """Fixed steps of :func:`rk4_step`; the samples must fall on steps."""
    steps, index = _rk4_index(h, duration, samples)
    y = np.array(y0, dtype=float)
    for ts in index.get(0, []):
        on_sample(ts, y.copy())
    for k in range(steps):
        y = rk4_step(fun, k * h, y, h)
        stats.nsteps = k + 1
        stats.nfev = fun.count
        stats.t_end = (k + 1) * h
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"non-finite state at t = {stats.t_end:.6g} s (rk4 step {h} s; try a smaller step)")
        for ts in index.get(k + 1, []):
            on_sample(ts, y.copy())
        if on_progress is not None:
            on_progress(stats.t_end)
