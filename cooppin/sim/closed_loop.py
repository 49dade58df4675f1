"""The closed loop at one instant: plant and controller evaluated together, and the rows a sample logs.

At each evaluation of the closed loop:

1. the reference x_od, dx_od, ddx_od and F_Id at t, and the disturbance tau_d(t);
2. the plant is *prepared* at its state (everything that depends on the state
   only), which gives the measurement and ``F_e = a + B tau``;
3. the controller gives ``tau = tau_free + L F_e`` from the measurement;
4. the two are solved together, ``(I - L B) tau = tau_free + L a`` (the
   instantaneous internal-force loop of eq. (35); docs/design.md, the first numerical trap);
5. the plant's derivative at tau, and the controller's dz/dt at the
   resulting F_e.

A logged sample is the same evaluation once more, for the logged quantities,
and is checked: finite numbers, J_ei and J_o^T J_o not singular
(:data:`~cooppin.system.conditioning.JE_COND_MAX`,
:data:`~cooppin.system.conditioning.JOJ_COND_MAX`).

Batches. When the plant accepts a batch of states (planar tasks: both
plants), many states are evaluated in one vectorised pass, so that numpy's
per-call cost is paid once for the batch rather than once per state (only
Pinocchio's calls stay per state): the implicit integrators' Jacobian
(:meth:`ClosedLoop.jacobian`, all forward-difference columns in one pass) and
the logged samples (:meth:`ClosedLoop.sample_rows`). A controller that accepts
batches too (``supports_batch``) is called once per batch; any other
controller once per state of the batch, and :attr:`ClosedLoop.batching` says so.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from cooppin.control.base import Controller
from cooppin.control.guard import LawGuard, is_user_class
from cooppin.errors import CoopPinError, OptionError, SimulationError
from cooppin.linalg import mv, solve
from cooppin.plants.base import Plant, Prepared
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import Disturbance
from cooppin.sim.runlog import LOGGED, Extremes
from cooppin.sim.trajectories import Trajectory

#: Relative step of the finite-difference Jacobian (about sqrt of the machine epsilon).
FD_STEP = 1.5e-8


class Start(Protocol):
    """Where a run starts (a scenario's ``InitialCondition``): joint angles closing the chain, pose, velocity."""

    @property
    def q0(self) -> tuple[np.ndarray, ...]:
        """Per-arm joint angles at t = 0 [rad]."""

    @property
    def pose0(self) -> Any:
        """The payload pose x_o(0)."""

    @property
    def velocity0(self) -> np.ndarray:
        """The payload velocity dx_o(0)."""


class Evaluation(NamedTuple):
    """One closed-loop evaluation (:meth:`ClosedLoop.evaluate`): of one state, or of a batch.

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
        """Count ``states`` more calls that took ``seconds``.

        Args:
            states: Law calls made.
            seconds: Their wall-clock time [s].
        """
        self.states += states
        self.seconds += seconds


class Rows(NamedTuple):
    """Logged rows up to the first bad sample, that sample's error, and its time.

    Attributes:
        rows: Quantity (of :data:`~cooppin.sim.runlog.LOGGED`) -> good rows x width.
        error: The error of the first bad sample, None when every one was good.
        t_bad: That sample's time [s] (None when there is none).
    """

    rows: dict[str, np.ndarray]
    error: BaseException | None
    t_bad: float | None


class _Evaluated(NamedTuple):
    """One evaluation's logged values (quantity -> values), condition numbers and closure gaps.

    Of one state, or of a batch (then every field has a leading batch axis).
    """

    values: dict[str, Any]
    conds: np.ndarray
    closure_position: np.ndarray
    closure_velocity: np.ndarray


def _rows_of(values: Any, b: int) -> np.ndarray:
    """``b`` states' values (b x width), from b rows or from one value for all (one state, or F_Id)."""
    v = np.asarray(values, dtype=float)
    v = v.reshape(b if v.ndim > 1 else 1, -1)
    return np.broadcast_to(v, (b, v.shape[1]))


def _stacked(values: list[np.ndarray | None]) -> np.ndarray | None:
    """The rows' values stacked (a leading batch axis), or None when a row has none."""
    arrays = [v for v in values if v is not None]
    return np.stack(arrays) if len(arrays) == len(values) else None


class ClosedLoop:
    """A plant, a controller, a desired trajectory and a disturbance, evaluated together at an instant.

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
        #: Length of the plant's part of the integrated state ``[plant state, z]``.
        self.plant_dim = plant.state_dim
        self._eye = np.eye(s.N)
        self._instant: tuple[Any, Any, Any] = (None, None, None)  # (t, reference, tau_d) of the latest evaluation
        self._calls: tuple[Controller | None, Controller | LawGuard | None] = (None, None)
        #: What evaluating the controller once per state of a batch cost in the latest run.
        self.per_state = PerState()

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
        calls = self._calls[1]
        if self._calls[0] is not ctrl or calls is None:  # decided once per controller
            s = self.system
            calls = LawGuard(ctrl, s.N, s.m * s.n) if is_user_class(type(ctrl)) else ctrl
            self._calls = (ctrl, calls)
        return calls

    def _law(self, meas: Measurement, ref: Reference, z: np.ndarray, shared_ref: bool) -> ControlLaw:
        """The controller's law; for a batch and a controller without batch support, row by row."""
        calls = self.calls
        if np.ndim(z) < 2 or self.controller.supports_batch:
            return calls.torque_law(meas, ref, z)
        start = time.perf_counter()
        laws = [calls.torque_law(*self._row(meas, ref, i, shared_ref), z[i]) for i in range(z.shape[0])]
        self.per_state.add(len(laws), time.perf_counter() - start)
        return ControlLaw(np.stack([law.tau_free for law in laws]), _stacked([law.force_gain for law in laws]),
                          _stacked([law.state_rate for law in laws]))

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
        """The reference at t [s]: x_od as a task-space pose, dx_od, ddx_od of the trajectory, and F_Id.

        Args:
            t: Time [s].
        """
        x, dx, ddx = self.trajectory.sample(t)
        return Reference(t=t, x=self.system.task.from_vector(x), dx=dx, ddx=ddx, F_Id=self.F_Id)

    def _references(self, times: Sequence[float]) -> tuple[Reference, np.ndarray]:
        """The reference and tau_d at each of ``times``, stacked (B x ...), for a batch."""
        samples = [self.trajectory.sample(t) for t in times]
        x, dx, ddx = (np.array([sample[k] for sample in samples]) for k in range(3))
        tau_d = np.array([self.disturbance(t) for t in times])
        return Reference(t=np.asarray(times, dtype=float), x=x, dx=dx, ddx=ddx, F_Id=self.F_Id), tau_d

    def evaluate(self, t: float, y: np.ndarray, ref: Reference | None = None,
                 tau_d: np.ndarray | None = None) -> Evaluation:
        """One closed-loop evaluation at (t, y) = (time, [plant state, controller state]).

        Args:
            t: Time [s].
            y: The state; a batch (B x dim) when :attr:`batched`.
            ref: The reference, one for all rows or stacked per row; by default the one at t.
            tau_d: The disturbance, likewise; by default the one at t.
        """
        xp, z = y[..., : self.plant_dim], y[..., self.plant_dim :]
        shared_ref = ref is None
        if ref is None:
            if t != self._instant[0]:  # implicit methods evaluate several states at one t
                self._instant = (t, self.reference(t), self.disturbance(t))
            _, ref, tau_d = self._instant
        elif tau_d is None:
            tau_d = self.disturbance(t)
        assert ref is not None and tau_d is not None  # the instant's, or the caller's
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
        """d/dt [plant state, z] (a fresh array).

        Args:
            t: Time [s].
            y: The state [plant state, controller state z].
        """
        _, _, prep, _, tau, dz = self.evaluate(t, y)
        return np.concatenate([prep.derivative(tau), dz])

    def closed_loop_batch(self, t: float, ys: np.ndarray) -> np.ndarray:
        """:meth:`closed_loop` at one t for each row of ``ys`` (B x dim).

        One vectorised pass when :attr:`batched`, else row by row.

        Args:
            t: Time [s].
            ys: The states, one per row.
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

        Args:
            t: Time [s].
            y: The state.
        """
        y = np.asarray(y, dtype=float)
        step = FD_STEP * np.maximum(np.abs(y), 1.0)
        ys = np.repeat(y[None, :], y.size + 1, axis=0)
        ys[1:] += np.diag(step)
        step = ys[1:].diagonal() - y  # the increments as represented in floating point
        f = self.closed_loop_batch(t, ys)
        return np.asarray(((f[1:] - f[0]) / step[:, None]).T)

    # ------------------------------------------------------------- logged samples
    def sample_rows(self, ts: Sequence[float], ys: np.ndarray, extremes: Extremes) -> Rows:
        """Logged rows (B x width per quantity) for the states ``ys`` at times ``ts``, up to the first bad one.

        A bad state is non-finite, or has J_ei or J_o^T J_o singular, or cannot be
        evaluated. Without batches the states are evaluated one by one, then checked together.

        Args:
            ts: The samples' times [s].
            ys: Their states, one per row.
            extremes: Updated with the closure gaps and condition numbers of the good rows.
        """
        if self.batched:
            ref, tau_d = self._references(ts)
            return self._checked(ts, [self._logged_row(self.evaluate(ts[0], ys, ref, tau_d))], extremes)
        parts: list[_Evaluated] = []
        for t, y in zip(ts, ys):
            try:
                parts.append(self._logged_row(self.evaluate(t, y)))
            except (CoopPinError, np.linalg.LinAlgError) as exc:  # kept for after the good rows before it
                if isinstance(exc, CoopPinError):
                    exc.sample_time = t
                return self._checked(ts, parts, extremes, Rows({}, exc, t))
        return self._checked(ts, parts, extremes)

    def logged_rows(self, ts: Sequence[float], ev: Evaluation,
                    extremes: Extremes) -> tuple[dict[str, np.ndarray], BaseException | None]:
        """The logged rows of ``ev`` (one state at ``ts[0]``, or a batch at ``ts``), up to the first bad one.

        Args:
            ts: The evaluation's times.
            ev: The evaluation (:meth:`evaluate`; a loop of its own may swap in the torque it applied).
            extremes: Largest closure gaps and condition numbers so far, updated with those of the good rows.

        Returns:
            ``{quantity: rows x width}`` of :data:`~cooppin.sim.runlog.LOGGED`, and the error of the first bad
            row (non-finite, or J_ei or J_o^T J_o singular; its ``sample_time`` says when), None when every
            row is good.
        """
        rows, error, _ = self._checked(ts, [self._logged_row(ev)], extremes)
        return rows, error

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

    def _checked(self, ts: Sequence[float], parts: list[_Evaluated], extremes: Extremes,
                 after: Rows | None = None) -> Rows:
        """The rows of the evaluated ``parts`` (see :meth:`_logged_row`) up to the first bad one, and its error.

        ``after`` holds the error and time of the state after the parts (None if there is none).
        """
        error, t_bad = (None, None) if after is None else (after.error, after.t_bad)
        if not parts:
            return Rows({name: np.empty((0, 0)) for name, _ in LOGGED}, error, t_bad)  # nothing before it
        conds = np.concatenate([p.conds for p in parts])
        B = conds.shape[0]
        row = {name: np.concatenate([_rows_of(p.values[name], len(p.conds)) for p in parts]) for name, _ in LOGGED}
        finite = np.all(np.isfinite(np.concatenate(list(row.values()), axis=1)), axis=1)
        good = finite & self.system.regular(conds)
        k = B if good.all() else int(np.argmin(good))
        if k < B:
            t_bad = float(ts[k])
            bad: CoopPinError | None
            if not finite[k]:
                names = [name for name, values in row.items() if not np.all(np.isfinite(values[k]))]
                bad = SimulationError(f"non-finite {', '.join(names)} at t = {t_bad:.6g} s")
            else:
                bad = self.system.singularity(conds[k])
            assert bad is not None  # the row is bad: non-finite or singular
            bad.sample_time = t_bad
            error = bad
        if k:
            extremes.add(conds[:k], np.concatenate([p.closure_position for p in parts])[:k],
                         np.concatenate([p.closure_velocity for p in parts])[:k])
        return Rows({name: values[:k] for name, values in row.items()}, error, t_bad)
