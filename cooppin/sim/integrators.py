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

    def __post_init__(self):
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

    def to_dict(self) -> dict:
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


def solver_class(method: str) -> type:
    """The solver class of the adaptive ``method``: sksundae's ``CVODE`` or a scipy.integrate ``OdeSolver``.

    Imports its package (scikit-sundae, or the whole of scipy.integrate, whose
    submodules cannot be imported without it).
    """
    import importlib

    module, name = ADAPTIVE[method]
    return getattr(importlib.import_module(module), name)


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
        counted_jac = None
        if jac is not None and spec.method in IMPLICIT:
            y_size = len(y0)

            def counted_jac(t, y):
                stats.njev += 1
                stats.jacobian_states += y_size + 1
                return jac(t, y)

        if spec.method == "cvode":
            _cvode(cls, kwargs, counted, counted_jac, y0, duration, samples, on_sample, stats, on_progress)
            return stats
        if counted_jac is not None:
            kwargs["jac"] = counted_jac
        solver = cls(counted, 0.0, np.asarray(y0, dtype=float), duration, **kwargs)
        while k < len(samples) and samples[k] <= 0.0:
            on_sample(samples[k], np.array(y0, dtype=float))
            k += 1
        steps = 0
        while solver.status == "running":
            message = solver.step()
            steps += 1
            stats.nsteps = steps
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


def _cvode(cls, kwargs, fun, jac, y0, duration, samples, on_sample, stats, on_progress) -> None:
    """CVODE (BDF) from one logged sample to the next.

    Its Newton systems are solved densely with ``jac`` (or CVODE's own difference
    quotients) up to :data:`CVODE_DENSE_MAX` states, by GMRES beyond.

    CVODE steps past each sample time and interpolates to it; ``tstop`` keeps it from
    stepping past the run's end. Its arrays are SUNDIALS' memory: the right-hand side
    and the Jacobian write into them, and the states handed on are copies. scikit-sundae
    does not report CVODE's step count, so ``stats.nsteps`` stays None.
    """
    # An exception inside the right-hand side or the Jacobian would cross SUNDIALS' C code, which
    # loses its traceback (or prints it as ignored): it is kept here, CVODE is stopped, and it is
    # raised again, whole, once CVODE has returned.
    failure: list[BaseException] = []

    def kept(call, t, y):
        # call(t, y); an exception is kept aside, and CVODE stopped
        if failure:
            raise _Abort()
        try:
            return call(t, y)
        except BaseException as exc:  # noqa: BLE001 - interrupts too: raised again below, unchanged
            failure.append(exc)
            raise _Abort() from None

    def rhs(t, y, yp):  # sksundae checks these signatures: no *args
        yp[:] = kept(fun, t, y)

    options = dict(kwargs, method="BDF", max_num_steps=CVODE_MAX_STEPS)
    if len(y0) > CVODE_DENSE_MAX:
        options["linsolver"] = "gmres"
    elif jac is not None:

        def jacfn(t, y, yp, JJ):
            JJ[:, :] = kept(jac, t, y)

        options["jacfn"] = jacfn

    def checked(call, *args, **kw):
        # CVODE's call, then the right-hand side's own exception if there was one
        try:
            out = call(*args, **kw)
        except Exception:
            if not failure:
                raise
        if failure:
            stats.nfev = fun.count
            raise failure[0]
        return out

    solver = cls(rhs, **options)
    y = np.array(y0, dtype=float)
    checked(solver.init_step, 0.0, y)
    stats.nsteps = None
    for ts in samples:
        if ts <= 0.0:
            on_sample(ts, y.copy())
    logged = [ts for ts in samples if ts > 0.0]
    stops = logged + ([duration] if not logged or logged[-1] < duration else [])
    for i, ts in enumerate(stops):
        result = checked(solver.step, ts, tstop=duration)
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
        stats.nsteps = k + 1
        stats.nfev = fun.count
        stats.t_end = (k + 1) * h
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"non-finite state at t = {stats.t_end:.6g} s (rk4 step {h} s; try a smaller step)")
        for ts in index.get(k + 1, []):
            on_sample(ts, y.copy())
        if on_progress is not None:
            on_progress(stats.t_end)
