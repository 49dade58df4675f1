"""The simulation loop: one loop for every plant and controller.

The integrated state is ``[plant state, controller state z]``. At each
evaluation of the closed loop:

1. the reference x_od, dx_od, ddx_od and F_Id at t, and the disturbance tau_d(t);
2. the plant is *prepared* at its state (everything that depends on the state
   only), which gives the measurement and ``F_e = a + B tau``;
3. the controller gives ``tau = tau_free + L F_e`` from the measurement;
4. the two are solved together, ``(I - L B) tau = tau_free + L a`` (the
   instantaneous internal-force loop of eq. (35); DESIGN.md trap 1);
5. the plant's derivative at tau, and the controller's dz/dt at the
   resulting F_e.

At every logged sample the same evaluation is made once more for the logged
quantities, and the run is checked: finite numbers, J_ei and J_o^T J_o not
singular (:data:`~cooppin.system.cooperative.JE_COND_MAX`,
:data:`~cooppin.system.grasp.JOJ_COND_MAX`). A cooppin error (singular
configuration, IK failure, non-finite state) stops the run cleanly: the
samples logged so far are kept and the status says why and when.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from cooppin.control.base import Controller, Reference
from cooppin.errors import CoopPinError, InputError, OptionError, SimulationError
from cooppin.linalg import solve
from cooppin.plants.base import Plant, Prepared
from cooppin.sim.disturbances import Disturbance
from cooppin.sim.integrators import DEFAULT, IntegratorSpec, integrate
from cooppin.sim.trajectories import Trajectory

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
        status: ``"ok"``, or ``"stopped"`` with ``message`` saying why.
        message: Why the run stopped ("" when ok).
        t_stop: Time reached [s].
        nfev: Closed-loop evaluations made by the integrator.
        nsteps: Integrator steps.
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
    nsteps: int
    wall_time_s: float
    max_closure_position: float
    max_closure_velocity: float
    max_cond_Je: float
    max_cond_JoJ: float
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class Simulation:
    """A plant, a controller, a desired trajectory and a disturbance, in one loop.

    Args:
        plant: The plant (its state is set by ``initial_state``).
        controller: The controller (reset at the start of each run).
        trajectory: x_od(t).
        disturbance: tau_d(t).
        F_Id: Desired internal wrenches (mn), constant; zeros by default (the paper).
    """

    def __init__(self, plant: Plant, controller: Controller, trajectory: Trajectory, disturbance: Disturbance,
                 F_Id: np.ndarray | None = None):
        self.plant = plant
        self.controller = controller
        self.trajectory = trajectory
        self.disturbance = disturbance
        s = plant.system
        self.system = s
        self.F_Id = np.zeros(s.m * s.n) if F_Id is None else np.asarray(F_Id, dtype=float).reshape(-1)
        if self.F_Id.shape != (s.m * s.n,) or not np.all(np.isfinite(self.F_Id)):
            raise OptionError(f"F_Id needs {s.m * s.n} finite values")
        self._np = plant.state_dim
        self._eye = np.eye(s.N)

    # ----------------------------------------------------------- one instant
    def reference(self, t: float) -> Reference:
        x, dx, ddx = self.trajectory.sample(t)
        return Reference(t=t, x=self.system.task.from_vector(x), dx=dx, ddx=ddx, F_Id=self.F_Id)

    def _solve(self, t: float, y: np.ndarray):
        xp, z = y[: self._np], y[self._np :]
        ref = self.reference(t)
        tau_d = self.disturbance(t)
        prep: Prepared = self.plant.prepare(t, xp, tau_d)
        meas = prep.measurement
        law = self.controller.law(meas, ref, z)
        if law.force_gain is None:
            tau = law.tau_free
        else:
            L = law.force_gain
            tau = solve(self._eye - L @ prep.force_gain, law.tau_free + L @ prep.force_offset)
        F_e = prep.forces(tau)
        dz = law.state_rate if law.state_rate is not None else self.controller.state_derivative(meas, ref, z, F_e)
        return ref, tau_d, prep, meas, tau, F_e, dz

    def closed_loop(self, t: float, y: np.ndarray) -> np.ndarray:
        """d/dt [plant state, z] (a fresh array)."""
        _, _, prep, _, tau, _, dz = self._solve(t, y)
        return np.concatenate([prep.derivative(tau), dz])

    # -------------------------------------------------------------- a run
    def run(self, initial, duration: float, integrator: IntegratorSpec = DEFAULT, log_rate: float = 200.0,
            progress: bool | None = None) -> RunResult:
        """Simulate from ``initial`` (an InitialCondition) for ``duration`` seconds.

        Args:
            log_rate: Samples per second logged [Hz] (samples at k / log_rate).
            progress: Show a tqdm bar (after 1 s of wall time); default when
                stderr is a terminal.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise OptionError(f"duration must be > 0 s, got {duration}")
        if not (np.isfinite(log_rate) and log_rate > 0):
            raise OptionError(f"log rate must be > 0 Hz, got {log_rate}")
        s = self.system
        widths = {"n": s.n, "N": s.N, "mn": s.m * s.n}
        count = int(np.floor(duration * log_rate + 1e-9)) + 1
        times = np.arange(count) / log_rate
        self.controller.reset()
        y0 = np.concatenate([self.plant.initial_state(initial.q0, initial.pose0, initial.velocity0),
                             self.controller.state])
        buffers = {name: np.full((count, widths[w]), np.nan) for name, w in LOGGED}
        logged = 0
        worst = {"cp": 0.0, "cv": 0.0, "je": 0.0, "jo": 0.0}

        last_y = [y0]

        def on_sample(t: float, y: np.ndarray) -> None:
            nonlocal logged
            row = self._sample(t, y, worst)
            last_y[0] = y
            for name, values in row.items():
                buffers[name][logged] = values
            logged += 1

        bar = self._progress_bar(duration, progress)
        last = [0.0]

        def on_progress(t: float) -> None:
            bar.update(t - last[0])
            last[0] = t

        status, message = "ok", ""
        start = time.perf_counter()
        try:
            stats = integrate(self.closed_loop, y0, duration, integrator, times, on_sample,
                              on_progress if bar is not None else None)
            nfev, nsteps, t_stop = stats.nfev, stats.nsteps, stats.t_end
        except InputError:
            raise  # a bad option (e.g. an rk4 step that does not divide the duration), not a stopped run
        except CoopPinError as exc:
            stats = getattr(exc, "stats", None)
            nfev = stats.nfev if stats else 0
            nsteps = stats.nsteps if stats else 0
            t_stop = float(times[logged - 1]) if logged else 0.0
            if stats is not None:
                t_stop = max(t_stop, stats.t_end)
            status, message = "stopped", f"{type(exc).__name__} at t = {t_stop:.6g} s: {exc}"
        except np.linalg.LinAlgError as exc:
            stats = getattr(exc, "stats", None)
            nfev, nsteps = (stats.nfev, stats.nsteps) if stats else (0, 0)
            t_stop = float(times[logged - 1]) if logged else 0.0
            status, message = "stopped", f"singular linear system at t = {t_stop:.6g} s: {exc}"
        finally:
            if bar is not None:
                bar.close()
        wall = time.perf_counter() - start
        self.controller.state = np.array(last_y[0][self._np :])
        return RunResult(
            t=times[:logged],
            data={k: v[:logged] for k, v in buffers.items()},
            status=status,
            message=message,
            t_stop=t_stop,
            nfev=nfev,
            nsteps=nsteps,
            wall_time_s=wall,
            max_closure_position=worst["cp"],
            max_closure_velocity=worst["cv"],
            max_cond_Je=worst["je"],
            max_cond_JoJ=worst["jo"],
        )

    def _sample(self, t: float, y: np.ndarray, worst: dict) -> dict[str, np.ndarray]:
        ref, tau_d, prep, meas, tau, F_e, _ = self._solve(t, y)
        out = prep.output(tau)
        s = self.system
        kin = self.controller.kin
        cond_je, cond_jo = kin.check_conditioning(meas.q, meas.pose)
        worst["je"] = max(worst["je"], cond_je)
        worst["jo"] = max(worst["jo"], cond_jo)
        worst["cp"] = max(worst["cp"], out.closure_position)
        worst["cv"] = max(worst["cv"], out.closure_velocity)
        task = s.task
        row = {
            "xd": task.to_vector(ref.x), "dxd": ref.dx, "ddxd": ref.ddx,
            "xo": task.to_vector(out.pose), "dxo": out.velocity, "ddxo": out.acceleration,
            "e": task.difference(ref.x, out.pose),
            "q": out.q, "dq": out.dq, "ddq": out.ddq, "tau": tau, "taud": tau_d,
            "Fe": out.F_e, "FI": out.F_I, "FId": ref.F_Id,
        }
        if not np.all(np.isfinite(np.concatenate([np.ravel(v) for v in row.values()]))):
            bad = [name for name, values in row.items() if not np.all(np.isfinite(values))]
            raise SimulationError(f"non-finite {', '.join(bad)} at t = {t:.6g} s")
        return row

    @staticmethod
    def _progress_bar(duration: float, progress: bool | None):
        if progress is None:
            progress = sys.stderr.isatty()
        if not progress:
            return None
        from tqdm import tqdm

        return tqdm(total=duration, unit="s", unit_scale=False, delay=1.0, leave=False,
                    bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]")

