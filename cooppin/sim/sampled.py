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
   paper's law). The integral is projected onto the internal-force subspace N
   of the current pose, so that it never pushes the payload: a torque-space
   integral would, once the grasp geometry has turned;
3. the controller's state advances by forward Euler, ``z_k+1 = z_k + h dz/dt``;
4. the command enters a queue of ``delay_samples`` samples; the one leaving it
   is clipped to the torque limits and held until t_k+1 (zero-order hold);
5. the plant alone is integrated to t_k+1 by classical RK4 in equal steps of at
   most ``substep``, under the held torque and the continuous disturbance
   tau_d(t). The steps never straddle a sample, so the torque's jumps are
   handled exactly.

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
from collections.abc import Callable

import numpy as np

from cooppin.errors import CoopPinError, SimulationError, UserCodeError
from cooppin.linalg import solve
from cooppin.sim.digital import Sensors

#: A commanded joint torque above this [N m or N] means the sampled loop has diverged.
RUNAWAY_TORQUE = 1e8
#: Quantities a sampled run logs besides :data:`~cooppin.sim.loop.LOGGED`, and their widths.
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


def run_sampled(sim, initial, duration: float, log_rate: float, progress: bool | None,
                on_logged: Callable[[np.ndarray, dict[str, np.ndarray]], None] | None):
    """Simulate ``sim`` (a :class:`~cooppin.sim.loop.Simulation` whose ``digital.sampled``) for ``duration`` s.

    Same arguments and result as :meth:`~cooppin.sim.loop.Simulation.run`.
    """
    from cooppin.sim.loop import LOGGED, Evaluation, RunResult, progress_bar, stop_status

    spec, s, plant, ctrl = sim.digital, sim.system, sim.plant, sim.controller
    h = spec.period
    widths = {"n": s.n, "N": s.N, "mn": s.m * s.n}
    count = int(np.floor(duration * log_rate + 1e-9)) + 1
    times = np.arange(count) / log_rate
    columns = LOGGED + MEASURED
    buffers = {name: np.full((count, widths[w]), np.nan) for name, w in columns}
    worst = {"cp": 0.0, "cv": 0.0, "je": 0.0, "jo": 0.0}
    sensors = Sensors(spec, s, np.random.default_rng(spec.seed))
    limits = sim.torque_limits
    F_Id = sim.F_Id
    task = s.task
    ctrl.reset()
    x = plant.initial_state(initial.q0, initial.pose0, initial.velocity0)
    z = np.array(ctrl.state, dtype=float)
    nfev, nsteps, logged, samples = 0, 0, 0, 0
    psi = np.zeros(s.m * s.n)
    kin = ctrl.kin  # the controller's own (nominal) kinematics: the integral law is controller code
    seen: dict[str, np.ndarray] = {}
    calls = sim.calls  # the controller, or a user's controller through its guard
    held = np.zeros(s.N)
    queue: deque = deque()
    bar = progress_bar(duration, progress)
    failure: BaseException | None = None
    t = 0.0

    def deriv(tt: float, xx: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return plant.derivative(tt, xx, tau, sim.disturbance(tt))  # a plant may skip the torque gains here

    start = time.perf_counter()
    saved = np.seterr(over="ignore", invalid="ignore")  # a diverging loop is stopped below, not warned of
    try:
        held = sim.evaluate(0.0, np.concatenate([x, z])).tau  # the continuous loop's torque at t = 0
        queue.extend([held] * spec.delay_samples)
        for t_event, control, log in _events(duration, h, times):
            if t_event > t:  # the plant under the held torque, to this event
                steps = max(1, math.ceil((t_event - t) / spec.substep - 1e-9))
                dt = (t_event - t) / steps
                for i in range(steps):
                    ti = t + i * dt
                    k1 = deriv(ti, x, held)
                    k2 = deriv(ti + 0.5 * dt, x + 0.5 * dt * k1, held)
                    k3 = deriv(ti + 0.5 * dt, x + 0.5 * dt * k2, held)
                    k4 = deriv(ti + dt, x + dt * k3, held)
                    x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                nfev += 4 * steps
                nsteps += steps
                if not np.all(np.isfinite(x)):
                    raise SimulationError(f"non-finite plant state at t = {t_event:.6g} s")
                t = t_event
                if bar is not None:
                    bar.update(dt * steps)
            tau_d = sim.disturbance(t)
            prep = plant.prepare(t, x, tau_d) if log >= 0 else None  # the whole evaluation only to log it
            nfev += 1
            if control:
                true, F_true = (plant.sense(t, x, held, tau_d) if prep is None else
                                (prep.measurement, prep.forces(held)))
                meas, F = sensors.read(true, F_true)
                ref = sim.reference(t)
                law = calls.torque_law(meas, ref, z)
                if law.force_gain is None:
                    cmd = law.tau_free
                elif spec.force_law == "direct":
                    cmd = law.tau_free + law.force_gain @ F
                else:  # the integral law, in wrench space: psi integrates G (F - F_Id), G = J_e^-T L
                    JT = kin.joint_jacobian(meas.q).T
                    # G = J_e^-T L; for redundant arms J_e^T is tall and L lies in its range: least squares is exact
                    G = (solve(JT, law.force_gain) if JT.shape[0] == JT.shape[1]
                         else np.linalg.lstsq(JT, law.force_gain, rcond=None)[0])
                    if samples == 0:  # the integral starts where the continuous loop is at t = 0
                        psi = G @ (F_true - F_Id)
                    psi = psi + spec.force_integral_rate * h * (G @ (F - F_Id))
                    N_proj = kin.grasps.force_matrices(meas.pose)[2]
                    cmd = law.tau_free + law.force_gain @ F_Id + JT @ (N_proj @ psi)
                dz = law.state_rate if law.state_rate is not None else calls.state_derivative(meas, ref, z, F)
                peak = float(np.abs(cmd).max())
                peak = peak if math.isfinite(peak) else math.inf  # NaN too
                if not peak < RUNAWAY_TORQUE:
                    raise SimulationError(
                        "the sampled control loop diverged: commanded torque "
                        f"{peak:.3g} N m at {spec.rate_hz:g} Hz (a loop gain above 1; see docs/digital.md)")
                z = z + h * dz
                queue.append(cmd)
                applied = queue.popleft()
                held = applied if limits is None else np.clip(applied, -limits, limits)
                seen = {"qm": meas.q, "dqm": meas.dq, "xom": task.to_vector(meas.pose), "dxom": meas.velocity,
                        "Fem": F, "taucmd": cmd}
                samples += 1
            if prep is not None:
                ref = sim.reference(t)
                ev = Evaluation(ref, tau_d, prep, prep.measurement, held, None)  # the true state, the held torque
                rows, error = sim.logged_rows([t], ev, worst)
                if len(next(iter(rows.values()))):
                    for name, values in rows.items():
                        buffers[name][logged] = values[0]
                    for name, values in seen.items():
                        buffers[name][logged] = values
                    if on_logged is not None:
                        on_logged(times[logged : logged + 1],
                                  {name: buffers[name][logged : logged + 1] for name, _ in columns})
                    logged += 1
                if error is not None:
                    raise error
    except (CoopPinError, np.linalg.LinAlgError, KeyboardInterrupt) as exc:
        failure = exc
    finally:
        np.seterr(**saved)
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    status, message, t_stop = "ok", "", t
    if failure is not None:
        t_stop = getattr(failure, "sample_time", None) or t
        status, message = stop_status(failure, t_stop)
    ctrl.state = z
    extra: dict = {"batching": f"none: a sampled controller at {spec.rate_hz:g} Hz, one state per sample",
                   "control_samples": samples}
    if isinstance(failure, UserCodeError) and failure.user_traceback:
        extra["user_traceback"] = failure.user_traceback
    if isinstance(failure, KeyboardInterrupt):
        extra["exit_code"] = int(getattr(failure, "exit_code", 130))
    return RunResult.logged(times, buffers, logged, status, message, t_stop, nfev, nsteps, wall, worst, extra)
