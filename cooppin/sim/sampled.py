"""The sampled-data loop: a digital controller at a fixed rate, the plant integrated between samples.

At each control sample t_k = k h (h = 1 / ``rate_hz``):

1. the sensors read the true state: joint encoders, the velocity estimate,
   and the wrist F/T sensors, which see ``F_e(t_k-)``, the grasp wrenches
   under the torque held over the last period (:class:`~cooppin.sim.digital.Sensors`);
2. the controller's law is evaluated on those readings, *not* solved with the
   plant: ``cmd_k = tau_free + L y_k`` (``force_law = "direct"``, the paper's
   (35) fed with the sampled reading y_k), or, for ``"integral"``, ``cmd_k =
   tau_free + L F_Id + J_e^T N psi_k`` with the wrench integral ``psi_k =
   psi_k-1 + w_I h G (y_k - F_Id)``, ``G = J_e^-T L`` (``-K_I N`` for the
   paper's law; :class:`~cooppin.control.internal_force.IntegralForceLaw`).
   The integral is projected onto the internal-force subspace N of the
   current pose, so that it never pushes the payload: a torque-space integral
   would, once the grasp geometry has turned;
3. the controller's state advances by forward Euler, ``z_k+1 = z_k + h dz/dt``;
4. the command enters a queue of ``delay_samples`` samples; the one leaving it
   is clipped to the torque limits and held until t_k+1 (zero-order hold);
5. the plant alone is integrated to t_k+1 by classical RK4 in equal steps of at
   most ``substep``, under the held torque and the continuous disturbance
   tau_d(t) (:func:`~cooppin.sim.integrators.rk4_step`, the ``rk4`` integrator's step).
   The steps never straddle a sample, so the torque's jumps are handled exactly.

Before the first sample the torque is the continuous loop's at t = 0, so that
the first F/T reading, the delay queue and the integral law's phi start from a
consistent state (psi_0 gives the continuous torque).

Logged samples (at the log rate) hold the true quantities, the applied torque
``tau`` among them, and what the controller saw at its latest sample:
``qm``, ``dqm``, ``xom``, ``dxom``, ``Fem`` and its command ``taucmd``. A
command above :data:`RUNAWAY_TORQUE` or not finite stops the run: the sampled
loop diverged (docs/digital.md).
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np

from cooppin.control.internal_force import IntegralForceLaw
from cooppin.errors import CoopPinError, SimulationError
from cooppin.plants.base import Prepared
from cooppin.signals import Measurement
from cooppin.sim.closed_loop import ClosedLoop, Evaluation, Start
from cooppin.sim.digital import Sensors
from cooppin.sim.integrators import rk4_step
from cooppin.sim.runlog import LOGGED, OnLogged, RunLog, RunResult, progress_bar

#: A commanded joint torque above this [N m or N] means the sampled loop has diverged.
RUNAWAY_TORQUE = 1e8
#: Quantities a sampled run logs besides :data:`~cooppin.sim.runlog.LOGGED`, and their widths.
MEASURED = (("qm", "N"), ("dqm", "N"), ("xom", "n"), ("dxom", "n"), ("Fem", "mn"), ("taucmd", "N"))


def _events(duration: float, h: float, log_times: np.ndarray) -> list[tuple[float, bool, int]]:
    """(time, is a control sample, log index or -1) in time order; times within 1e-9 h merged."""
    samples = int(math.floor(duration / h + 1e-9)) + 1
    raw = [(k * h, 0, -1) for k in range(samples)] + [(float(t), 1, j) for j, t in enumerate(log_times)]
    raw.sort()
    out: list[tuple[float, bool, int]] = []
    for t, kind, j in raw:
        if out and t - out[-1][0] <= 1e-9 * h:
            t0, control, log = out[-1]
            out[-1] = (t0, control or kind == 0, j if kind == 1 else log)
        else:
            out.append((t, kind == 0, j if kind == 1 else -1))
    if out[-1][0] < duration - 1e-9 * h:
        out.append((duration, False, -1))  # integrate to the end even when no sample falls there
    return out


class SampledRun:
    """One sampled-data run: the plant's state, the digital controller's, and the log.

    Args:
        sim: The closed loop (its ``digital.sampled``).
        log: The run's log (columns :data:`~cooppin.sim.runlog.LOGGED` and :data:`MEASURED`).
        x: The plant's initial state.
        z: The controller's initial state.
    """

    def __init__(self, sim: ClosedLoop, log: RunLog, x: np.ndarray, z: np.ndarray):
        spec = sim.digital
        self.sim, self.log, self.spec, self.h = sim, log, spec, spec.period
        self.sensors = Sensors(spec, sim.system, np.random.default_rng(spec.seed))
        self.x, self.z, self.t = x, z, 0.0
        self.nfev, self.nsteps, self.samples = 0, 0, 0
        self.integral = IntegralForceLaw(sim.controller.kin, spec.force_integral_rate, self.h, sim.F_Id)
        self.calls = sim.calls  # the controller, or a user's controller through its guard
        #: The torque the plant gets, held until the next control sample.
        self.held = np.zeros(sim.system.N)
        self.queue: deque[np.ndarray] = deque()
        #: What the controller saw at its latest sample (the MEASURED columns).
        self.seen: dict[str, np.ndarray] = {}

    def start(self) -> None:
        """Hold the continuous loop's torque at t = 0, and fill the delay queue with it."""
        self.held = self.sim.evaluate(0.0, np.concatenate([self.x, self.z])).tau
        self.queue.extend([self.held] * self.spec.delay_samples)

    def advance(self, t_event: float) -> float:
        """Integrate the plant alone under the held torque to ``t_event``; returns the simulated time covered."""
        sim, held = self.sim, self.held
        steps = max(1, math.ceil((t_event - self.t) / self.spec.substep - 1e-9))
        dt = (t_event - self.t) / steps

        def rate(tt: float, xx: np.ndarray) -> np.ndarray:  # a plant may skip the torque gains here
            return sim.plant.derivative(tt, xx, held, sim.disturbance(tt))

        x = self.x
        for i in range(steps):
            x = rk4_step(rate, self.t + i * dt, x, dt)
        self.x = x
        self.nfev += 4 * steps
        self.nsteps += steps
        if not np.all(np.isfinite(x)):
            raise SimulationError(f"non-finite plant state at t = {t_event:.6g} s")
        self.t = t_event
        return dt * steps

    def control(self, prep: Prepared | None, tau_d: np.ndarray) -> None:
        """One control sample at the current time: read the sensors, command, advance z, hold the next torque.

        Args:
            prep: The plant prepared at this instant (when the instant is logged too), or None.
            tau_d: The disturbance now.
        """
        sim, t, spec = self.sim, self.t, self.spec
        true, F_true = (sim.plant.sense(t, self.x, self.held, tau_d) if prep is None else
                        (prep.measurement, prep.forces(self.held)))
        meas, F = self.sensors.read(true, F_true)
        ref = sim.reference(t)
        law = self.calls.torque_law(meas, ref, self.z)
        if law.force_gain is None:
            cmd = law.tau_free
        elif spec.force_law == "direct":
            cmd = law.tau_free + law.force_gain @ F
        else:  # the integral law, in wrench space; it starts where the continuous loop is at t = 0
            cmd = self.integral.command(meas, law, F, F_true if self.samples == 0 else None)
        dz = law.state_rate if law.state_rate is not None else self.calls.state_derivative(meas, ref, self.z, F)
        peak = float(np.abs(cmd).max())
        peak = peak if math.isfinite(peak) else math.inf  # NaN too
        if not peak < RUNAWAY_TORQUE:
            raise SimulationError(
                "the sampled control loop diverged: commanded torque "
                f"{peak:.3g} N m at {spec.rate_hz:g} Hz (a loop gain above 1; see docs/digital.md)")
        self.z = self.z + self.h * dz
        self.queue.append(cmd)
        applied = self.queue.popleft()
        limits = sim.torque_limits
        self.held = applied if limits is None else np.clip(applied, -limits, limits)
        self.seen = self._seen(meas, F, cmd)
        self.samples += 1

    def _seen(self, meas: Measurement, F: np.ndarray, cmd: np.ndarray) -> dict[str, np.ndarray]:
        """The MEASURED columns of a control sample."""
        return {"qm": meas.q, "dqm": meas.dq, "xom": self.sim.system.task.to_vector(meas.pose),
                "dxom": meas.velocity, "Fem": F, "taucmd": cmd}

    def record(self, prep: Prepared, tau_d: np.ndarray) -> None:
        """Log the current instant: the true state under the held torque, and what the controller saw.

        Args:
            prep: The plant prepared at this instant.
            tau_d: The disturbance now.
        """
        ev = Evaluation(self.sim.reference(self.t), tau_d, prep, prep.measurement, self.held, None)
        rows, error = self.sim.logged_rows([self.t], ev, self.log.extremes)
        self.log.append(rows, self.seen)
        if error is not None:
            raise error

    def run(self, duration: float, bar: Any) -> None:
        """Every event to ``duration``: plant steps, control samples and logged samples, in time order.

        Args:
            duration: Simulated time [s].
            bar: A progress bar to update, or None.
        """
        self.start()
        for t_event, control, log in _events(duration, self.h, self.log.times):
            if t_event > self.t:
                covered = self.advance(t_event)
                if bar is not None:
                    bar.update(covered)
            tau_d = self.sim.disturbance(self.t)
            prep = self.sim.plant.prepare(self.t, self.x, tau_d) if log >= 0 else None  # only to log it
            self.nfev += 1
            if control:
                self.control(prep, tau_d)
            if prep is not None:
                self.record(prep, tau_d)


def run_sampled(sim: ClosedLoop, initial: Start, duration: float, log_rate: float, progress: bool | None = None,
                on_logged: OnLogged | None = None) -> RunResult:
    """Simulate ``sim`` (a closed loop whose ``digital.sampled``) for ``duration`` s, its controller sampled.

    Args:
        sim: The closed loop.
        initial: The start (joint angles closing the chain, payload pose and velocity).
        duration: Simulated time [s].
        log_rate: Samples per second logged [Hz].
        progress: Show a progress bar (None: when stderr is a terminal).
        on_logged: Called with ``(t, rows)`` as samples are logged.
    """
    log = RunLog(sim.system, duration, log_rate, LOGGED + MEASURED, on_logged)
    ctrl = sim.controller
    ctrl.reset()
    x = sim.plant.initial_state(initial.q0, initial.pose0, initial.velocity0)
    run = SampledRun(sim, log, x, np.array(ctrl.state, dtype=float))
    bar = progress_bar(duration, progress)
    failure: BaseException | None = None
    start = time.perf_counter()
    saved = np.seterr(over="ignore", invalid="ignore")  # a diverging loop is stopped below, not warned of
    try:
        run.run(duration, bar)
    except (CoopPinError, np.linalg.LinAlgError, KeyboardInterrupt) as exc:
        failure = exc
    finally:
        np.seterr(**saved)
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    ctrl.state = run.z
    extra: dict[str, object] = {"batching": f"none: a sampled controller at {sim.digital.rate_hz:g} Hz, one state "
                                "per sample", "control_samples": run.samples}
    return log.result(failure, run.t, run.nfev, run.nsteps, wall, extra)
