"""One run, end to end: scenario -> system, plant, controller -> simulation -> run record.

This is the public run path (``cooppin.prepare``, ``cooppin.simulate``) that
``cooppin simulate``, the paper reproduction, the sweeps and ``check-gains``
all use; it only assembles the layers below it.

A scenario describes the *nominal* system, which the controllers know. Its
``[truth]`` table (and :attr:`RunOptions.truth`) says where the plant differs:
the plant simulates the scenario with those dotted keys applied, its initial
state closes the plant's chain, and the run record states both.
"""


from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.control.base import Controller
from cooppin.errors import OptionError
from cooppin.model.task_space import task_space
from cooppin.plants import PLANTS, JointSpacePlant, PinocchioPlant, Plant
from cooppin.record.metrics import performance_indices
from cooppin.record.provenance import URDF_DIR, ArmRecord, portable, robot_files, versions
from cooppin.record.record import check_record_target, record_lock, write_record
from cooppin.scenario import (
    InitialCondition,
    Scenario,
    apply_overrides,
    build_system,
    build_trajectory,
    initial_condition,
    load_scenario,
)
from cooppin.scenario.controller import build_controller, null_space_term, where
from cooppin.sim import budget
from cooppin.sim import integrators as _integrators
from cooppin.sim.budget import MAX_RTOL, MAX_RUN_BYTES, MIN_ATOL, MIN_RTOL, available_memory, check_integrator
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import Disturbance, disturbance_from_dict
from cooppin.sim.integrators import DEFAULT, IntegratorSpec
from cooppin.sim.loop import RunResult, Simulation
from cooppin.sim.trajectories import Trajectory
from cooppin.suggest import did_you_mean
from cooppin.system.cooperative import CooperativeSystem

#: What a live viewer's hook sees as samples are logged: ``(t, rows)``.
OnLogged = Callable[[np.ndarray, dict[str, np.ndarray]], None]

__all__ = ["MAX_RTOL", "MAX_RUN_BYTES", "MIN_ATOL", "MIN_RTOL", "URDF_DIR", "ArmRecord", "PreparedRun", "RunOptions",
           "available_memory", "check_integrator", "check_log_size", "integrator_record", "make_plant",
           "null_space_term", "prepare", "run_prepared", "simulate", "summary", "versions"]


@dataclass(frozen=True)
class RunOptions:
    """What a user may change for one run (None: the scenario's value).

    Attributes:
        scenario: A :class:`~cooppin.scenario.Scenario`, a scenario file, or a
            shipped name (default ``"paper"``).
        case: Case of the scenario.
        initial: Initial-state mode override (``ik``, ``paper``, ``q``).
        controller: A controller name, ``file.py:Class``, ``module:Class`` or
            class (see :func:`~cooppin.control.registry.controller_class`).
        plant: ``"pinocchio"``, ``"full"``, ``"reduced"`` (see :data:`~cooppin.plants.PLANTS`) or a
            :class:`~cooppin.plants.Plant` subclass; None: the scenario's.
        duration: Simulated time [s].
        integrator: Method override; ``rtol``, ``atol``, ``step`` its settings.
        urdf: Replace every arm's robot with this URDF (its only tip is the end effector).
        log_rate: Samples per second [Hz].
        overrides: Dotted keys into the scenario (``"payload.mass"``,
            ``"controllers.npid.k1"``) set for the controllers and the plant alike.
        truth: Dotted keys into ``payload`` and ``arms`` set for the plant only,
            on top of the scenario's own ``[truth]``.
    """

    scenario: str | Path | Scenario = "paper"
    case: str | None = None
    initial: str | None = None
    controller: str | type[Controller] | None = None
    plant: str | type[Plant] | None = None
    duration: float | None = None
    integrator: str | None = None
    rtol: float | None = None
    atol: float | None = None
    step: float | None = None
    urdf: str | None = None
    log_rate: float | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    truth: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PreparedRun:
    """Everything a run needs, built and checked, before simulating.

    Attributes:
        scenario: The resolved (nominal) scenario, with its ``truth``.
        nominal: The nominal system the controller knows.
        plant: The plant (``plant.system`` is the truth it simulates).
        controller: The controller.
        trajectory, disturbance, initial: x_od(t), tau_d(t) and the start.
        integrator, duration, log_rate: How the run is integrated and logged.
        options: The options it was prepared from.
        digital: How the controller is implemented (the scenario's ``[control]`` table).

    Swap the controller or the plant with :meth:`replace`; never by assignment.
    """

    scenario: Scenario
    nominal: CooperativeSystem
    plant: Plant
    controller: Controller
    trajectory: Trajectory
    disturbance: Disturbance
    initial: InitialCondition
    integrator: IntegratorSpec
    duration: float
    log_rate: float
    options: RunOptions = RunOptions()
    digital: DigitalControl = DigitalControl()

    @property
    def system(self) -> CooperativeSystem:
        """The system the plant simulates (the truth)."""
        return self.plant.system

    @cached_property
    def simulation(self) -> Simulation:
        """The simulation loop of this plant and controller."""
        F_Id = None if self.scenario.F_Id is None else np.asarray(self.scenario.F_Id)
        return Simulation(self.plant, self.controller, self.trajectory, self.disturbance, F_Id=F_Id,
                          digital=self.digital)

    def replace(self, controller: str | type[Controller] | Controller | None = None,
                plant: str | type[Plant] | Plant | None = None, **changes: Any) -> PreparedRun:
        """A copy with another controller and/or plant (names, classes or built objects), or other fields.

        A controller given by name or class is built on this run's nominal
        model with the scenario's gain table; the integrator is chosen again for
        it unless the options fixed it.
        """
        if plant is not None:
            changes["plant"] = plant if isinstance(plant, Plant) else make_plant(
                plant, self.system, self.scenario.simulation.proximal_mu)
        if controller is not None:
            if not isinstance(controller, Controller):
                controller = build_controller(controller, self.scenario, self.nominal)
            if controller.null_space is None:
                controller.null_space = null_space_term(self.scenario, self.nominal, self.initial)
            changes["controller"] = controller
            if "integrator" not in changes:
                changes["integrator"] = _integrator(self.scenario, self.options, controller)
        return dataclasses.replace(self, **changes)

    def run(self, progress: bool | None = None, on_logged: OnLogged | None = None) -> RunResult:
        """Simulate (see :meth:`~cooppin.sim.loop.Simulation.run`, also for ``progress`` and ``on_logged``)."""
        return self.simulation.run(self.initial, self.duration, self.integrator, self.log_rate, progress=progress,
                                   on_logged=on_logged)

    def summary(self, result: RunResult) -> dict[str, Any]:
        """The ``summary.json`` of this preparation's run ``result`` (see :func:`summary`)."""
        return summary(self, result)


def make_plant(spec: str | type[Plant], system: CooperativeSystem, proximal_mu: float | None = None) -> Plant:
    """The plant ``"pinocchio"``, ``"full"``, ``"reduced"`` (see :data:`~cooppin.plants.PLANTS`) or of a given class.

    Args:
        spec: The plant's name or class.
        system: The system it simulates (the truth).
        proximal_mu: The Pinocchio plant's solver damping (None: its default).
    """
    if isinstance(spec, type) and issubclass(spec, Plant):
        cls = spec
    elif spec in PLANTS:
        cls = PLANTS[spec]
    else:
        raise OptionError(f"unknown plant {spec!r}; choose one of: {', '.join(PLANTS)}{did_you_mean(spec, PLANTS)}")
    if proximal_mu is not None and issubclass(cls, PinocchioPlant):
        return cls(system, mu=proximal_mu)
    return cls(system)



def _integrator(scenario: Scenario, opts: RunOptions, controller: Controller) -> IntegratorSpec:
    """The scenario's integrator, else the controller's preferred one, with command-line overrides."""
    table = dict(controller.preferred_integrator or {})
    table.update(scenario.integrator)
    for key in ("rtol", "atol", "step"):
        value = getattr(opts, key)
        if value is not None:
            table[key] = value
    if opts.integrator is not None:
        table["method"] = opts.integrator
    fields = {f.name: getattr(DEFAULT, f.name) for f in dataclasses.fields(IntegratorSpec)}
    fields.update(table)
    try:
        return IntegratorSpec(method=str(fields["method"]), rtol=float(fields["rtol"]), atol=float(fields["atol"]),
                              step=float(fields["step"]))
    except (TypeError, ValueError) as exc:
        raise OptionError(f"bad integrator setting: {exc}") from None



def check_log_size(scenario: Scenario, duration: float, log_rate: float) -> None:
    """Refuse a run of ``scenario`` whose log buffers would not fit (:func:`cooppin.sim.budget.check_log_size`).

    Args:
        scenario: The scenario (its task and number of arms set the width of a row).
        duration: Simulated time [s].
        log_rate: Samples per second [Hz].
    """
    budget.check_log_size(task_space(scenario.task).dim, len(scenario.arms), duration, log_rate)


def _scenario(opts: RunOptions) -> Scenario:
    """The run's nominal scenario: loaded (or given), with the options' URDF, overrides and truth."""
    if isinstance(opts.scenario, Scenario):
        if opts.case is not None or opts.initial is not None:
            raise OptionError("case and initial apply to a scenario file; set them on the Scenario object instead")
        scenario = opts.scenario
    else:
        scenario = load_scenario(opts.scenario, case=opts.case, initial=opts.initial)
    if opts.urdf is not None:
        urdf = str(Path(opts.urdf).expanduser().resolve()) if Path(opts.urdf).exists() else str(opts.urdf)
        arms = tuple(dataclasses.replace(a, robot=urdf, ee_frame=None) for a in scenario.arms)
        scenario = dataclasses.replace(scenario, arms=arms)
    scenario = apply_overrides(scenario, opts.overrides, where="override")
    if opts.truth:
        scenario = dataclasses.replace(scenario, truth={**scenario.truth, **opts.truth})
    return scenario


def prepare(opts: RunOptions = RunOptions(), **options: Any) -> PreparedRun:
    """Load and build everything for one run of ``opts`` (raises cooppin errors on bad input).

    ``prepare(controller="pid", duration=2)`` is ``prepare(RunOptions(controller="pid", duration=2))``.

    Args:
        opts: What the run changes from the scenario.
        options: Fields of :class:`RunOptions` replaced in ``opts``.
    """
    if options:
        opts = dataclasses.replace(opts, **options)
    scenario = _scenario(opts)
    sim_spec = scenario.simulation
    duration = sim_spec.duration if opts.duration is None else float(opts.duration)
    if not (np.isfinite(duration) and duration > 0):
        raise OptionError(f"duration must be > 0 s, got {duration}")
    log_rate = sim_spec.log_rate if opts.log_rate is None else float(opts.log_rate)
    if not (np.isfinite(log_rate) and log_rate > 0):
        raise OptionError(f"log rate must be > 0 Hz, got {log_rate}")
    check_log_size(scenario, duration, log_rate)
    nominal = build_system(scenario)
    truth = scenario.plant_scenario() if scenario.truth else scenario
    system = nominal if truth is scenario else build_system(truth)
    trajectory = build_trajectory(scenario)
    initial = initial_condition(truth, system, trajectory)
    plant = make_plant(opts.plant or sim_spec.plant, system, sim_spec.proximal_mu)
    controller = build_controller(opts.controller or sim_spec.controller, scenario, nominal,
                                   from_scenario=opts.controller is None, overridden=tuple(map(str, opts.overrides)))
    controller.null_space = null_space_term(scenario, nominal, initial)
    disturbance = disturbance_from_dict(scenario.disturbance, system.dofs)
    integrator = _integrator(scenario, opts, controller)
    check_integrator(integrator, plant.state_dim + controller.state_dim)
    if integrator.method in _integrators.ADAPTIVE:
        _integrators.solver_class(integrator.method)  # imports scipy.integrate now, not inside the timed run
    run = PreparedRun(scenario, nominal, plant, controller, trajectory, disturbance, initial, integrator, duration,
                      log_rate, opts, _digital(scenario))
    run.simulation  # noqa: B018 - builds the loop now, so that a bad F_Id fails here
    return run


def _digital(scenario: Scenario) -> DigitalControl:
    """The scenario's ``[control]`` options (a bad one named with the scenario file)."""
    try:
        return DigitalControl.from_dict(scenario.control)
    except OptionError as exc:
        raise OptionError(f"{where(scenario)}{exc}") from None


def _listed(values: np.ndarray | None) -> list[float] | None:
    return None if values is None else [float(v) for v in values]

def _robots(run: PreparedRun) -> tuple[dict[str, dict[str, Any]], dict[str, Path]]:
    """Per URDF of the run (nominal and plant): its record copy; and the files to copy (``robot_files``)."""
    return robot_files((*run.nominal.arms, *run.system.arms))


def _outcome(result: RunResult) -> dict[str, Any]:
    """How the run ended, and the metrics (101)-(103) over what it ran."""
    # The integrals need an interval: with fewer than two samples there is none to integrate over.
    metrics = (performance_indices(result.t, result.data["e"]) if result.t.size >= 2
               else {"ISE": None, "IAE": None, "ITAE": None})
    return {
        "status": result.status if result.status in ("ok", "interrupted") else f"stopped: {result.message}",
        "stop_reason": None if result.ok else result.message,
        "stopped_at_s": None if result.ok else result.t_stop,
        "metrics": metrics,
        # a run that stopped early has its integrals over its start only: they compare with no finished run's
        "metrics_partial": not result.ok,
        "metrics_over_s": float(result.t[-1] - result.t[0]) if result.t.size >= 2 else 0.0,
    }


def _plant_record(plant: Plant) -> dict[str, Any]:
    """The plant's name and its solver settings."""
    out: dict[str, Any] = {"name": plant.name}
    if isinstance(plant, JointSpacePlant):
        out["baumgarte_kp"], out["baumgarte_kd"] = plant.baumgarte
    if isinstance(plant, PinocchioPlant):
        out["proximal_mu"] = plant.mu
    return out


def _setup(run: PreparedRun, result: RunResult) -> dict[str, Any]:
    """What ran: controller, plant, integrator, digital control, batching, duration and log rate."""
    return {
        "controller": run.controller.describe(),
        "plant": _plant_record(run.plant),
        "integrator": integrator_record(run),
        "control": {**run.digital.to_dict(), "torque_limits": _listed(run.simulation.torque_limits)},
        "batching": result.extra.get("batching"),
        "duration_s": run.duration,
        "log_rate_hz": run.log_rate,
    }


def _effort(result: RunResult) -> dict[str, Any]:
    """What the run took and how well it held: samples, time, evaluations, closure and conditioning."""
    return {
        "samples": int(result.t.size),
        "wall_time_s": result.wall_time_s,
        "rhs_evaluations": result.nfev,
        "jacobians": result.extra.get("njev", 0),  # each one batch of state_dim + 1 states
        "jacobian_states": result.extra.get("jacobian_states", 0),
        "integrator_steps": result.nsteps,
        "max_constraint_violation": {"position": result.max_closure_position, "velocity": result.max_closure_velocity},
        "max_condition_number": {"J_e": result.max_cond_Je, "JoT_Jo": result.max_cond_JoJ},
    }


def _system_record(run: PreparedRun, robots: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The plant's resolved task, gravity, payload and arms (what ``check-record`` re-derives from)."""
    sc = run.scenario
    truth = sc.plant_scenario() if sc.truth else sc
    arms = [ArmRecord.of(spec, arm, robots[str(Path(arm.source.urdf).resolve())]).to_dict()
            for spec, arm in zip(truth.arms, run.system.arms)]
    return {"task": truth.task, "gravity": list(truth.gravity), "payload": dataclasses.asdict(truth.payload),
            "arms": arms, "differs_from_nominal": bool(sc.truth)}


def _initial_record(run: PreparedRun) -> dict[str, Any]:
    """The consistent start: mode, q(0), the q(0) given, pose and velocity, IK branches."""
    ic = run.initial
    return {
        "mode": ic.mode,
        "q0": ic.q0_stacked.tolist(),
        "given_q0": None if ic.given_q0 is None else ic.given_q0.tolist(),
        "pose0": run.system.task.to_vector(ic.pose0).tolist(),
        "velocity0": ic.velocity0.tolist(),
        "elbow_branches": list(ic.branches),
    }


def summary(run: PreparedRun, result: RunResult, robots: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """The ``summary.json`` of a run: enough to check, replay and re-run it on another machine.

    ``scenario`` is the resolved nominal scenario in the layout of a scenario
    file (:func:`~cooppin.scenario.scenario_to_dict`; URDF paths point at the
    record's copies), ``system`` the plant's resolved arms, payload and grasps
    (what :func:`~cooppin.record.check.check_record` re-derives from), and
    ``initial`` the consistent start.

    Args:
        run: The prepared run.
        result: What it produced.
        robots: Its URDFs' record copies (:func:`~cooppin.record.provenance.robot_files`; None: found here).
    """
    if robots is None:
        robots = _robots(run)[0]
    s, sc = run.system, run.scenario
    return {
        **_outcome(result),
        **_setup(run, result),
        **_effort(result),
        "versions": versions(),
        "layout": {"n": s.n, "m": s.m, "dofs": list(s.dofs), "task": s.task.name, "measured": run.digital.sampled},
        "scenario": portable(sc.to_dict(), robots, run.nominal.arms),
        "scenario_file": None if sc.source is None else Path(sc.source).name,
        "system": _system_record(run, robots),
        "trajectory": run.trajectory.to_dict(),
        "disturbance": run.disturbance.to_dict(),
        "F_Id": run.simulation.F_Id.tolist(),
        "initial": _initial_record(run),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else [],
    }

def integrator_record(run: PreparedRun) -> dict[str, Any]:
    """The integrator that ran, for the record: a sampled run's plant is stepped by RK4 between samples.

    A sampled run (``[control].rate_hz > 0``) never uses the adaptive integrator: the plant is
    integrated by classical RK4 in equal steps of at most ``[control].substep`` within each
    control period (:mod:`cooppin.sim.sampled`).
    """
    if not run.digital.sampled:
        return run.integrator.to_dict()
    return {"method": "rk4", "rtol": None, "atol": None, "step": run.digital.substep,
            "between_samples_of_s": run.digital.period}


def simulate(opts: RunOptions = RunOptions(), out: str | Path | None = None,
             progress: bool | None = None, overwrite: bool = False,
             **options: Any) -> tuple[PreparedRun, RunResult, dict[str, Any]]:
    """Prepare, run and (with ``out``) write the record. Returns (run, result, summary).

    ``simulate(controller="pid", out="runs/pid")`` is ``simulate(RunOptions(controller="pid"), out=...)``.
    An existing record in ``out`` is refused unless ``overwrite`` (see :func:`run_prepared`).

    Args:
        opts: What the run changes from the scenario.
        out: The record folder (None: no record).
        progress: Show the run's tqdm bar (None: when stderr is a terminal).
        overwrite: Replace a record already in ``out``.
        options: Fields of :class:`RunOptions` replaced in ``opts``.
    """
    run = prepare(opts, **options)
    return run_prepared(run, out=out, progress=progress, overwrite=overwrite)


def run_prepared(run: PreparedRun, out: str | Path | None = None, progress: bool | None = None,
                 overwrite: bool = False,
                 on_logged: OnLogged | None = None) -> tuple[PreparedRun, RunResult, dict[str, Any]]:
    """Run a :class:`PreparedRun` and (with ``out``) write its record, URDF copies included.

    ``on_logged(t, rows)`` sees the logged samples as they are taken (a live viewer's hook,
    see :meth:`~cooppin.sim.loop.Simulation.run`).

    The record is written atomically (see :func:`~cooppin.record.record.write_record`). ``out``
    is checked and locked before the run starts: a folder that holds a record is refused unless
    ``overwrite`` (which replaces the whole folder), and so is a folder another run is writing.

    Args:
        run: The prepared run.
        out: The record folder (None: no record).
        progress: Show the run's tqdm bar (None: when stderr is a terminal).
        overwrite: Replace a record already in ``out``.
        on_logged: The hook that sees the logged samples, or None.
    """
    if out is None:
        result = run.run(progress=progress, on_logged=on_logged)
        robots, files = _robots(run)
        return run, result, summary(run, result, robots)
    with record_lock(out):
        check_record_target(out, overwrite)
        result = run.run(progress=progress, on_logged=on_logged)
        robots, files = _robots(run)
        info = summary(run, result, robots)
        write_record(out, result.t, result.data, run.system.n, run.system.dofs, info, files=files,
                     overwrite=overwrite)
    return run, result, info
