"""The simulation loop: one loop for every plant and controller.

The integrated state is ``[plant state, controller state z]``. At each
evaluation of the closed loop:

1. the reference x_od, dx_od, ddx_od and F_Id at t, and the disturbance tau_d(t);
2. the plant is *prepared* at its state (everything that depends on the state
   only), which gives the measurement and ``F_e = a + B tau``;
3. the controller gives ``tau = tau_free + L F_e`` from the measurement;
4. the two are solved together, ``(I - L B) tau = tau_free + L a`` (the
   instantaneous internal-force loop of eq. (35); docs/design.md, the first numerical trap);
5. the plant's derivative at tau, and the controller's dz/dt at the
   resulting F_e.

At every logged sample the same evaluation is made once more for the logged
quantities, and the run is checked: finite numbers, J_ei and J_o^T J_o not
singular (:data:`~cooppin.system.conditioning.JE_COND_MAX`,
:data:`~cooppin.system.conditioning.JOJ_COND_MAX`). A cooppin error (singular
configuration, IK failure, non-finite state) stops the run cleanly: the
samples logged so far are kept and the status says why and when.

Batches. When the plant accepts a batch of states (planar tasks: both
plants), the loop evaluates many states in one vectorised pass, so that
numpy's per-call cost is paid once for the batch rather than once per state
(only Pinocchio's calls stay per state):

- the implicit integrators get the closed loop's Jacobian from
  :meth:`Simulation.jacobian`, all forward-difference columns in one pass,
  instead of one full evaluation per column (an integrator's own finite
  differences cost 22 evaluations per Jacobian on the paper's system);
- logged samples are evaluated :data:`SAMPLE_BATCH` at a time. A bad sample is
  still reported at its own time, with every sample before it kept.

A controller that accepts batches too (``supports_batch``: the linear and
nonlinear PID, the CNN) is called once per batch; any other controller is called once
per state of the batch, and :attr:`Simulation.batching` (written to the run
summary) says so.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cooppin.control.base import Controller
from cooppin.control.guard import LawGuard, is_user_class
from cooppin.errors import CoopPinError, InputError, OptionError, SimulationError, UserCodeError
from cooppin.linalg import mv, solve
from cooppin.plants.base import Plant, Prepared
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import Disturbance
from cooppin.sim.integrators import DEFAULT, IntegrationStats, IntegratorSpec, integrate
from cooppin.sim.trajectories import Trajectory

#: Logged samples evaluated together in one vectorised pass (when plant and controller support it).
#: At the default 200 Hz that is 0.2 s of simulated time; a failing sample among them is still
#: reported at its own time, with the samples before it kept.
SAMPLE_BATCH = 40
#: Relative step of the finite-difference Jacobian (about sqrt of the machine epsilon).
FD_STEP = 1.5e-8

#: Quantities logged per sample, and their width per sample (n task, N joints, mn grasp wrenches).
LOGGED = (
    ("xd", "n"), ("dxd", "n"), ("ddxd", "n"), ("xo", "n"), ("dxo", "n"), ("ddxo", "n"), ("e", "n"),
    ("q", "N"), ("dq", "N"), ("ddq", "N"), ("tau", "N"), ("taud", "N"),
    ("Fe", "mn"), ("FI", "mn"), ("FId", "mn"),
)


@dataclass
class RunResult:
    """The outcome of a run: logged arrays, status and statistics.

    Attributes:
        t: Sample times (T).
        data: Quantity name (see :data:`LOGGED`) -> array T x width.
        status: ``"ok"``; ``"stopped"`` with ``message`` saying why; or ``"interrupted"``
            (Ctrl-C or SIGTERM; every sample before it is kept).
        message: Why the run stopped ("" when ok).
        t_stop: Time reached [s].
        nfev: Closed-loop evaluations made by the integrator.
        nsteps: Integrator steps (None when the integrator does not report them: cvode).
        wall_time_s: Wall-clock time of the integration [s].
        max_closure_position, max_closure_velocity: Largest grasp-constraint
            violation over the samples [m or rad, m/s or rad/s].
        max_cond_Je, max_cond_JoJ: Largest condition numbers seen.
    """

    t: np.ndarray
    data: dict[str, np.ndarray]
    status: str
    message: str
    t_stop: float
    nfev: int
    nsteps: int | None
    wall_time_s: float
    max_closure_position: float
    max_closure_velocity: float
    max_cond_Je: float
    max_cond_JoJ: float
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run reached its end (status ``"ok"``)."""
        return self.status == "ok"

    @classmethod
    def logged(cls, times: np.ndarray, buffers: dict[str, np.ndarray], count: int, status: str, message: str,
               t_stop: float, nfev: int, nsteps: int | None, wall: float, worst: dict, extra: dict) -> RunResult:
        """The result of a loop that filled the first ``count`` rows of ``buffers`` (``worst``: cp, cv, je, jo)."""
        return cls(t=times[:count], data={k: v[:count] for k, v in buffers.items()}, status=status, message=message,
                   t_stop=t_stop, nfev=nfev, nsteps=nsteps, wall_time_s=wall, max_closure_position=worst["cp"],
                   max_closure_velocity=worst["cv"], max_cond_Je=worst["je"], max_cond_JoJ=worst["jo"], extra=extra)


class Evaluation(NamedTuple):
    """One closed-loop evaluation (:meth:`Simulation.evaluate`): of one state, or of a batch.

    Attributes:
        ref: The reference (x_od, dx_od, ddx_od, F_Id) at t.
        tau_d: The disturbance torque at t.
        prep: The prepared plant (:class:`~cooppin.plants.base.Prepared`) at the state.
        meas: What the controller reads (``prep.measurement``).
        tau: The joint torque applied.
        dz: The controller state's rate, or None where it is not wanted (a sampled loop's log).
    """

    ref: Reference
    tau_d: np.ndarray
    prep: Prepared
    meas: Measurement
    tau: np.ndarray
    dz: np.ndarray | None


@dataclass
class PerState:
    """The calls a controller without batch support took, once per state of a batch, and their time.

    Attributes:
        states: States evaluated one by one (law calls).
        seconds: Wall-clock time spent in those calls [s] (law and dz/dt).
    """

    states: int = 0
    seconds: float = 0.0

    def add(self, states: int, seconds: float) -> None:
        """Count ``states`` more calls that took ``seconds``."""
        self.states += states
        self.seconds += seconds


class _Evaluated(NamedTuple):
    """One evaluation's logged values (quantity -> values), condition numbers and closure gaps.

    Of one state, or of a batch (then every field has a leading batch axis).
    """

    values: dict
    conds: np.ndarray
    closure_position: np.ndarray
    closure_velocity: np.ndarray


def stop_status(failure: BaseException, t_stop: float) -> tuple[str, str]:
    """(status, message) of a run that ``failure`` stopped at ``t_stop`` [s]."""
    if isinstance(failure, KeyboardInterrupt):
        return "interrupted", f"interrupted at t = {t_stop:.6g} s"
    if isinstance(failure, np.linalg.LinAlgError):
        return "stopped", f"singular linear system at t = {t_stop:.6g} s: {failure}"
    return "stopped", f"{type(failure).__name__} at t = {t_stop:.6g} s: {failure}"


class Simulation:
    """A plant, a controller, a desired trajectory and a disturbance, in one loop.

    Args:
        plant: The plant (its state is set by ``initial_state``).
        controller: The controller (reset at the start of each run).
        trajectory: x_od(t).
        disturbance: tau_d(t).
        F_Id: Desired internal wrenches (mn), constant; zeros by default (the paper).
        digital: How the controller is implemented (rate, delay, sensors, torque limits);
            None is the continuous loop with exact sensors (:mod:`cooppin.sim.digital`).
    """

    def __init__(self, plant: Plant, controller: Controller, trajectory: Trajectory, disturbance: Disturbance,
                 F_Id: np.ndarray | None = None, digital: DigitalControl | None = None):
        self.plant = plant
        self.controller = controller
        self.trajectory = trajectory
        self.disturbance = disturbance
        s = plant.system
        self.system = s
        self.F_Id = np.zeros(s.m * s.n) if F_Id is None else np.asarray(F_Id, dtype=float).reshape(-1)
        if self.F_Id.shape != (s.m * s.n,) or not np.all(np.isfinite(self.F_Id)):
            raise OptionError(f"F_Id needs {s.m * s.n} finite values")
        self.digital = DigitalControl() if digital is None else digital
        #: Joint torque limits (N), or None: the torques are clipped to them.
        self.torque_limits = self.digital.torque_limits(s)
        self._np = plant.state_dim
        self._eye = np.eye(s.N)
        self._instant: tuple = (None, None, None)  # (t, reference, tau_d) of the latest evaluation
        self._calls: tuple = (None, None)  # (controller, what the loop calls for it)
        #: What evaluating the controller once per state of a batch cost in the latest run.
        self.per_state = PerState()

    # ----------------------------------------------------------- one instant
    @property
    def batched(self) -> bool:
        """True when the plant evaluates a batch of states in one vectorised pass.

        The controller too, or else once per state of the batch: see :attr:`batching`.
        """
        return self.plant.supports_batch

    @property
    def batching(self) -> str:
        """How a batch of states flows, as the run summary states it."""
        if not self.plant.supports_batch:
            return f"none: the {self.plant.name} plant evaluates one state at a time here"
        if not self.controller.supports_batch:
            return (f"plant vectorised; controller {self.controller.label()!r} evaluated per state "
                    "(it does not set supports_batch)")
        return "vectorised: plant and controller"

    @staticmethod
    def _row(meas: Measurement, ref: Reference, i: int, shared_ref: bool) -> tuple[Measurement, Reference]:
        """State i of a batch: its measurement and reference (``shared_ref``: one reference for all rows)."""
        row_ref = ref if shared_ref else Reference(ref.t[i], ref.x[i], ref.dx[i], ref.ddx[i], ref.F_Id)
        return Measurement(*(f[i] for f in meas)), row_ref

    @property
    def calls(self) -> Controller | LawGuard:
        """What the loop calls for the law: the controller, or a user's controller through a :class:`LawGuard`."""
        ctrl = self.controller
        if self._calls[0] is not ctrl:  # decided once per controller
            s = self.system
            self._calls = (ctrl, LawGuard(ctrl, s.N, s.m * s.n) if is_user_class(type(ctrl)) else ctrl)
        return self._calls[1]

    def _law(self, meas: Measurement, ref: Reference, z: np.ndarray, shared_ref: bool) -> ControlLaw:
        """The controller's law; for a batch and a controller without batch support, row by row."""
        calls = self.calls
        if np.ndim(z) < 2 or self.controller.supports_batch:
            return calls.torque_law(meas, ref, z)
        start = time.perf_counter()
        laws = [calls.torque_law(*self._row(meas, ref, i, shared_ref), z[i]) for i in range(z.shape[0])]
        self.per_state.add(len(laws), time.perf_counter() - start)
        return ControlLaw(*(None if any(getattr(law, f) is None for law in laws)  # type: ignore[arg-type]
                            else np.stack([getattr(law, f) for law in laws]) for f in ControlLaw._fields))

    def _state_rate(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray,
                    shared_ref: bool) -> np.ndarray:
        """The controller's dz/dt; row by row as :meth:`_law`."""
        calls = self.calls
        if np.ndim(z) < 2 or self.controller.supports_batch:
            return calls.state_derivative(meas, ref, z, F_e)
        start = time.perf_counter()
        rates = [calls.state_derivative(*self._row(meas, ref, i, shared_ref), z[i], F_e[i]) for i in range(z.shape[0])]
        self.per_state.add(0, time.perf_counter() - start)
        return np.stack(rates)

    def reference(self, t: float) -> Reference:
        """The reference at t [s]: x_od as a task-space pose, dx_od, ddx_od of the trajectory, and F_Id."""
        x, dx, ddx = self.trajectory.sample(t)
        return Reference(t=t, x=self.system.task.from_vector(x), dx=dx, ddx=ddx, F_Id=self.F_Id)

    def _references(self, times) -> tuple[Reference, np.ndarray]:
        """The reference and tau_d at each of ``times``, stacked (B x ...), for a batch."""
        samples = [self.trajectory.sample(t) for t in times]
        x, dx, ddx = (np.array([sample[k] for sample in samples]) for k in range(3))
        tau_d = np.array([self.disturbance(t) for t in times])
        return Reference(t=np.asarray(times, dtype=float), x=x, dx=dx, ddx=ddx, F_Id=self.F_Id), tau_d

    def evaluate(self, t: float, y: np.ndarray, ref: Reference | None = None,
                 tau_d: np.ndarray | None = None) -> Evaluation:
        """One closed-loop evaluation at (t, y) = (time, [plant state, controller state]).

        ``y`` may be a batch (B x dim) when :attr:`batched`, with ``ref`` and ``tau_d`` then one
        for all rows or stacked per row; by default the reference and disturbance at t.
        """
        xp, z = y[..., : self._np], y[..., self._np :]
        shared_ref = ref is None
        if ref is None:
            if t != self._instant[0]:  # implicit methods evaluate several states at one t
                self._instant = (t, self.reference(t), self.disturbance(t))
            _, ref, tau_d = self._instant
        elif tau_d is None:
            tau_d = self.disturbance(t)
        assert tau_d is not None  # the instant's disturbance, or the caller's
        prep: Prepared = self.plant.prepare(t, xp, tau_d)
        meas = prep.measurement
        law = self._law(meas, ref, z, shared_ref)
        if law.force_gain is None:
            tau = law.tau_free
        else:
            L = law.force_gain
            tau = solve(self._eye - L @ prep.force_gain, law.tau_free + mv(L, prep.force_offset))
        if self.torque_limits is not None:  # a saturating drive: the plant gets the clipped torque
            tau = np.clip(tau, -self.torque_limits, self.torque_limits)
        if law.state_rate is not None:
            dz = law.state_rate
        else:
            dz = self._state_rate(meas, ref, z, prep.forces(tau), shared_ref)
        return Evaluation(ref, tau_d, prep, meas, tau, dz)

    def closed_loop(self, t: float, y: np.ndarray) -> np.ndarray:
        """d/dt [plant state, z] (a fresh array)."""
        _, _, prep, _, tau, dz = self.evaluate(t, y)
        return np.concatenate([prep.derivative(tau), dz])

    def closed_loop_batch(self, t: float, ys: np.ndarray) -> np.ndarray:
        """:meth:`closed_loop` at one t for each row of ``ys`` (B x dim).

        One vectorised pass when :attr:`batched`, else row by row.
        """
        if not self.batched:
            return np.stack([self.closed_loop(t, y) for y in ys])
        _, _, prep, _, tau, dz = self.evaluate(t, ys)
        return np.concatenate([prep.derivative(tau), dz], axis=-1)

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """d/dy of :meth:`closed_loop` by forward differences, all columns in one :meth:`closed_loop_batch`.

        This is what the implicit integrators' Newton iterations need.
        Column j uses the step ``sqrt(eps) max(|y_j|, 1)``: the truncation error
        is then about that step times the second derivative, the rounding error
        about ``sqrt(eps) |f|``, both far below what a Newton iteration notices.
        """
        y = np.asarray(y, dtype=float)
        step = FD_STEP * np.maximum(np.abs(y), 1.0)
        ys = np.repeat(y[None, :], y.size + 1, axis=0)
        ys[1:] += np.diag(step)
        step = ys[1:].diagonal() - y  # the increments as represented in floating point
        f = self.closed_loop_batch(t, ys)
        return ((f[1:] - f[0]) / step[:, None]).T

    # -------------------------------------------------------------- a run
    def run(self, initial, duration: float, integrator: IntegratorSpec = DEFAULT, log_rate: float = 200.0,
            progress: bool | None = None,
            on_logged: Callable[[np.ndarray, dict[str, np.ndarray]], None] | None = None) -> RunResult:
        """Simulate from ``initial`` (an InitialCondition) for ``duration`` seconds.

        Args:
            initial: The start (joint angles closing the chain, payload pose and velocity).
            duration: Simulated time [s].
            integrator: Method and tolerances.
            log_rate: Samples per second logged [Hz] (samples at k / log_rate).
            progress: Show a tqdm bar (after 1 s of wall time); default when
                stderr is a terminal.
            on_logged: Called with ``(t, rows)`` each time samples are logged: their
                times (1-D) and ``{quantity: len(t) x width}`` (see :data:`LOGGED`), as
                they enter the record; for watching a run while it is simulated.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise OptionError(f"duration must be > 0 s, got {duration}")
        if not (np.isfinite(log_rate) and log_rate > 0):
            raise OptionError(f"log rate must be > 0 Hz, got {log_rate}")
        if self.digital.sampled:
            from cooppin.sim.sampled import run_sampled

            return run_sampled(self, initial, duration, log_rate, progress, on_logged)
        s = self.system
        widths = {"n": s.n, "N": s.N, "mn": s.m * s.n}
        count = int(np.floor(duration * log_rate + 1e-9)) + 1
        times = np.arange(count) / log_rate
        self.controller.reset()
        self.per_state = PerState()
        y0 = np.concatenate([self.plant.initial_state(initial.q0, initial.pose0, initial.velocity0),
                             self.controller.state])
        buffers = {name: np.full((count, widths[w]), np.nan) for name, w in LOGGED}
        logged = 0
        worst = {"cp": 0.0, "cv": 0.0, "je": 0.0, "jo": 0.0}
        last_y = [y0]
        pending: list[tuple[float, np.ndarray]] = []
        chunk = SAMPLE_BATCH

        def flush() -> None:
            # Log the pending samples; on a bad one, keep those before it and raise its error.
            nonlocal logged
            if not pending:
                return
            ts = [t for t, _ in pending]
            ys = np.array([y for _, y in pending])
            pending.clear()
            rows, error = self._samples(ts, ys, worst)
            good = len(next(iter(rows.values())))
            if good:
                for name, values in rows.items():
                    buffers[name][logged : logged + good] = values
            if good and on_logged is not None:
                on_logged(times[logged : logged + good], {name: buffers[name][logged : logged + good] for name in rows})
            logged += good
            if good:
                last_y[0] = ys[good - 1]
            if error is not None:
                raise error

        def on_sample(t: float, y: np.ndarray) -> None:
            pending.append((t, y))
            if len(pending) >= chunk:
                flush()

        bar = progress_bar(duration, progress)
        last = [0.0]

        def on_progress(t: float) -> None:
            bar.update(t - last[0])
            last[0] = t

        status, message = "ok", ""
        jac = self.jacobian if self.batched else None
        failure: BaseException | None = None
        stats: IntegrationStats | None = None
        start = time.perf_counter()
        try:
            stats = integrate(self.closed_loop, y0, duration, integrator, times, on_sample,
                              on_progress if bar is not None else None, jac=jac)
        except InputError:
            raise  # a bad option (e.g. an rk4 step that does not divide the duration), not a stopped run
        except (CoopPinError, np.linalg.LinAlgError) as exc:
            failure, stats = exc, getattr(exc, "stats", None)
        except KeyboardInterrupt as exc:  # Ctrl-C (or SIGTERM, which cooppin.cli turns into one): keep what was done
            failure, stats = exc, getattr(exc, "stats", None)
        finally:
            if bar is not None:
                bar.close()
        try:
            flush()  # the samples before a failure are kept; a bad one among them is the earlier cause
        except CoopPinError as exc:
            failure = exc
        nfev = stats.nfev if stats else 0
        nsteps = stats.nsteps if stats else 0
        t_stop = stats.t_end if stats else 0.0
        if failure is not None:
            t_stop = float(times[logged - 1]) if logged else 0.0
            sample_time = getattr(failure, "sample_time", None)
            if sample_time is not None:
                t_stop = sample_time  # a logged sample was bad: the run stops there
            elif stats is not None:
                t_stop = max(t_stop, stats.t_end)
            status, message = stop_status(failure, t_stop)
        wall = time.perf_counter() - start
        self.controller.state = np.array(last_y[0][self._np :])
        extra: dict = {"batching": self.batching}
        if isinstance(failure, UserCodeError) and failure.user_traceback:
            extra["user_traceback"] = failure.user_traceback
        if self.per_state.states:
            extra["per_state"] = {"states": self.per_state.states, "seconds": self.per_state.seconds}
        if isinstance(failure, KeyboardInterrupt):
            extra["exit_code"] = int(getattr(failure, "exit_code", 130))  # 130 for SIGINT, 143 for SIGTERM
        if stats is not None:
            extra.update(njev=stats.njev, jacobian_states=stats.jacobian_states)
        return RunResult.logged(times, buffers, logged, status, message, t_stop, nfev, nsteps, wall, worst, extra)

    def _samples(self, ts: list[float], ys: np.ndarray, worst: dict) -> tuple[dict[str, np.ndarray], Exception | None]:
        """Logged rows (B x width per quantity) for the states ``ys`` at times ``ts``, up to the first bad one.

        A bad state is non-finite, or has J_ei or J_o^T J_o singular, or cannot be
        evaluated; its error is returned with the rows (None when every state is good).
        Without batches the states are evaluated one by one, then checked together.
        """
        if self.batched:
            ref, tau_d = self._references(ts)
            return self.logged_rows(ts, self.evaluate(ts[0], ys, ref, tau_d), worst)
        parts: list[_Evaluated] = []
        failure: Exception | None = None
        for t, y in zip(ts, ys):
            try:
                parts.append(self._logged_row(self.evaluate(t, y)))
            except (CoopPinError, np.linalg.LinAlgError) as exc:  # kept for after the good rows before it
                exc.sample_time = t  # type: ignore[union-attr]
                failure = exc
                break
        return self._checked(ts, parts, worst, failure)

    def logged_rows(self, ts, ev: Evaluation, worst: dict) -> tuple[dict[str, np.ndarray], Exception | None]:
        """The logged rows of ``ev`` (one state at ``ts[0]``, or a batch at ``ts``), up to the first bad one.

        Args:
            ts: The evaluation's times.
            ev: The evaluation (:meth:`evaluate`; a loop of its own may swap in the torque it applied).
            worst: Largest closure gaps and condition numbers so far (``cp``, ``cv``, ``je``, ``jo``),
                updated with those of the good rows.

        Returns:
            ``{quantity: rows x width}`` of :data:`LOGGED`, and the error of the first bad row
            (non-finite, or J_ei or J_o^T J_o singular), None when every row is good.
        """
        return self._checked(ts, [self._logged_row(ev)], worst, None)

    def _logged_row(self, ev: Evaluation) -> _Evaluated:
        """The logged values, condition numbers and closure gaps of one evaluation (of a batch, or one state)."""
        ref, tau_d, prep, meas, tau = ev.ref, ev.tau_d, ev.prep, ev.meas, ev.tau
        out = prep.output(tau)
        task = self.system.task
        values = {
            "xd": task.to_vector(ref.x), "dxd": ref.dx, "ddxd": ref.ddx,
            "xo": task.to_vector(out.pose), "dxo": out.velocity, "ddxo": out.acceleration,
            "e": task.difference(ref.x, out.pose),
            "q": out.q, "dq": out.dq, "ddq": out.ddq, "tau": tau, "taud": tau_d,
            "Fe": out.F_e, "FI": out.F_I, "FId": ref.F_Id,
        }
        conds = np.atleast_2d(self.system.condition_numbers(meas.q, meas.pose))
        return _Evaluated(values, conds, np.atleast_1d(out.closure_position), np.atleast_1d(out.closure_velocity))

    def _checked(self, ts, parts: list[_Evaluated], worst: dict, failure: Exception | None):
        """The rows of the evaluated ``parts`` (see :meth:`_logged_row`) up to the first bad one, and its error.

        ``failure`` is the error of the state after the parts (None if there is none).
        """
        if not parts:
            return {name: np.empty((0, 0)) for name, _ in LOGGED}, failure  # nothing to log before it
        conds = np.concatenate([p.conds for p in parts])
        B = conds.shape[0]

        def rows_of(values, b: int) -> np.ndarray:
            # b states' values (b x width), or one value for all b of them (one state, or F_Id)
            v = np.asarray(values, dtype=float)
            v = v.reshape(b if v.ndim > 1 else 1, -1)
            return np.broadcast_to(v, (b, v.shape[1]))

        row = {name: np.concatenate([rows_of(p.values[name], len(p.conds)) for p in parts]) for name, _ in LOGGED}
        finite = np.all(np.isfinite(np.concatenate(list(row.values()), axis=1)), axis=1)
        good = finite & self.system.regular(conds)
        k = B if good.all() else int(np.argmin(good))
        error: Exception | None = failure
        if k < B:
            t_bad = float(ts[k])
            if not finite[k]:
                bad = [name for name, values in row.items() if not np.all(np.isfinite(values[k]))]
                error = SimulationError(f"non-finite {', '.join(bad)} at t = {t_bad:.6g} s")
            else:
                error = self.system.singularity(conds[k])
            assert error is not None  # the row is bad: non-finite or singular
            error.sample_time = t_bad  # type: ignore[union-attr]
        if k:
            cp = np.concatenate([p.closure_position for p in parts])
            cv = np.concatenate([p.closure_velocity for p in parts])
            worst["je"] = max(worst["je"], float(conds[:k, :-1].max()))
            worst["jo"] = max(worst["jo"], float(conds[:k, -1].max()))
            worst["cp"] = max(worst["cp"], float(cp[:k].max()))
            worst["cv"] = max(worst["cv"], float(cv[:k].max()))
        return {name: values[:k] for name, values in row.items()}, error


def progress_bar(duration: float, progress: bool | None):
    """A tqdm bar over ``duration`` simulated seconds, shown after 1 s of wall time; None when not wanted.

    ``progress`` None shows it when stderr is a terminal.
    """
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=duration, unit="s", unit_scale=False, delay=1.0, leave=False,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]")
