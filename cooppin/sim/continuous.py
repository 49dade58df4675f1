"""The continuous driver: the closed loop integrated as one ODE, its samples logged in batches.

The integrated state is ``[plant state, controller state z]`` and its rate is
:meth:`~cooppin.sim.closed_loop.ClosedLoop.closed_loop`; the implicit
integrators get the loop's batched Jacobian when the plant batches. Logged
samples are evaluated :data:`SAMPLE_BATCH` at a time. A cooppin error
(singular configuration, IK failure, non-finite state) stops the run cleanly:
the samples logged so far are kept, a bad sample is reported at its own time,
and the status says why and when.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from cooppin.errors import CoopPinError, InputError
from cooppin.sim.closed_loop import ClosedLoop, PerState, Start
from cooppin.sim.integrators import IntegrationStats, IntegratorSpec, integrate
from cooppin.sim.runlog import OnLogged, RunLog, RunResult, progress_bar

#: Logged samples evaluated together in one vectorised pass (when plant and controller support it).
#: At the default 200 Hz that is 0.2 s of simulated time; a failing sample among them is still
#: reported at its own time, with the samples before it kept.
SAMPLE_BATCH = 40


class SampleQueue:
    """The integrator's samples, waiting to be evaluated and logged :data:`SAMPLE_BATCH` at a time.

    Args:
        sim: The closed loop.
        log: The run's log.
        y0: The initial state (the latest logged one until a sample is logged).
    """

    def __init__(self, sim: ClosedLoop, log: RunLog, y0: np.ndarray):
        self.sim = sim
        self.log = log
        #: The state of the latest logged sample.
        self.last_y = y0
        self.pending: list[tuple[float, np.ndarray]] = []

    def add(self, t: float, y: np.ndarray) -> None:
        """Queue the sample (t, y), and log the queue once it is full.

        Args:
            t: The sample's time [s].
            y: Its state.
        """
        self.pending.append((t, y))
        if len(self.pending) >= SAMPLE_BATCH:
            self.flush()

    def flush(self) -> None:
        """Log the queued samples; on a bad one, keep those before it and raise its error."""
        if not self.pending:
            return
        ts = [t for t, _ in self.pending]
        ys = np.array([y for _, y in self.pending])
        self.pending.clear()
        rows, error, t_bad = self.sim.sample_rows(ts, ys, self.log.extremes)
        good = self.log.append(rows)
        if good:
            self.last_y = ys[good - 1]
        if error is not None:
            self.log.failed_at = t_bad
            raise error


class _Progress:
    """A progress bar fed with the time reached."""

    def __init__(self, bar: Any):
        self.bar = bar
        self.last = 0.0

    def __call__(self, t: float) -> None:
        self.bar.update(t - self.last)
        self.last = t


def run_continuous(sim: ClosedLoop, initial: Start, duration: float, integrator: IntegratorSpec, log_rate: float,
                   progress: bool | None = None, on_logged: OnLogged | None = None) -> RunResult:
    """Simulate the closed loop ``sim`` from ``initial`` for ``duration`` seconds, integrated continuously.

    Args:
        sim: The closed loop.
        initial: The start (joint angles closing the chain, payload pose and velocity).
        duration: Simulated time [s].
        integrator: Method and tolerances.
        log_rate: Samples per second logged [Hz].
        progress: Show a progress bar (None: when stderr is a terminal).
        on_logged: Called with ``(t, rows)`` as samples are logged.
    """
    log = RunLog(sim.system, duration, log_rate, on_logged=on_logged)
    sim.controller.reset()
    sim.per_state = PerState()
    y0 = np.concatenate([sim.plant.initial_state(initial.q0, initial.pose0, initial.velocity0),
                         sim.controller.state])
    queue = SampleQueue(sim, log, y0)
    bar = progress_bar(duration, progress)
    failure: BaseException | None = None
    stats = IntegrationStats()
    start = time.perf_counter()
    try:
        integrate(sim.closed_loop, y0, duration, integrator, log.times, queue.add,
                  _Progress(bar) if bar is not None else None, jac=sim.jacobian if sim.batched else None, stats=stats)
    except InputError:
        raise  # a bad option (e.g. an rk4 step that does not divide the duration), not a stopped run
    except (CoopPinError, np.linalg.LinAlgError, KeyboardInterrupt) as exc:  # Ctrl-C or SIGTERM: keep what was done
        failure = exc
    finally:
        if bar is not None:
            bar.close()
    try:
        queue.flush()  # the samples before a failure are kept; a bad one among them is the earlier cause
    except CoopPinError as exc:
        failure = exc
    t_stop = stats.t_end
    if failure is not None:
        t_stop = float(log.times[log.count - 1]) if log.count else 0.0
        t_stop = log.failed_at if log.failed_at is not None else max(t_stop, stats.t_end)
    wall = time.perf_counter() - start
    sim.controller.state = np.array(queue.last_y[sim.plant_dim :])
    extra: dict[str, object] = {"batching": sim.batching}
    if sim.per_state.states:
        extra["per_state"] = {"states": sim.per_state.states, "seconds": sim.per_state.seconds}
    extra.update(njev=stats.njev, jacobian_states=stats.jacobian_states)
    return log.result(failure, t_stop, stats.nfev, stats.nsteps, wall, extra)
