"""One run, end to end: scenario -> system, plant, controller -> simulation -> run record.

This is what ``scripts/simulate.py`` and ``python -m cooppin simulate`` call;
it only assembles the layers below it.
"""

from __future__ import annotations

import dataclasses
import platform
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from cooppin.control.base import Controller, Kinematics
from cooppin.control.registry import build_controller
from cooppin.errors import OptionError
from cooppin.plants import FullOrderPlant, Plant, ReducedPlant
from cooppin.record.metrics import performance_indices
from cooppin.record.record import write_record
from cooppin.scenario import (
    InitialCondition,
    Scenario,
    build_system,
    build_trajectory,
    initial_condition,
    load_scenario,
)
from cooppin.sim.disturbances import Disturbance, disturbance_from_dict
from cooppin.sim.integrators import DEFAULT, IntegratorSpec
from cooppin.sim.loop import RunResult, Simulation
from cooppin.sim.trajectories import Trajectory
from cooppin.system.cooperative import CooperativeSystem


@dataclass(frozen=True)
class RunOptions:
    """What a user may change on the command line (None: the scenario's value).

    Attributes:
        scenario: Scenario path or shipped name (default ``"paper"``).
        case: Case of the scenario.
        initial: Initial-state mode override (``ik``, ``paper``, ``q``).
        controller, plant: Overrides of the scenario's choice.
        duration: Simulated time [s].
        integrator: Method override; ``rtol``, ``atol``, ``step`` its settings.
        urdf: Replace every arm's robot with this URDF (its only tip is the end effector).
        log_rate: Samples per second [Hz].
    """

    scenario: str | Path = "paper"
    case: str | None = None
    initial: str | None = None
    controller: str | None = None
    plant: str | None = None
    duration: float | None = None
    integrator: str | None = None
    rtol: float | None = None
    atol: float | None = None
    step: float | None = None
    urdf: str | None = None
    log_rate: float | None = None


@dataclass
class PreparedRun:
    """Everything a run needs, built and checked, before simulating."""

    scenario: Scenario
    system: CooperativeSystem
    plant: Plant
    controller: Controller
    trajectory: Trajectory
    disturbance: Disturbance
    initial: InitialCondition
    integrator: IntegratorSpec
    duration: float
    log_rate: float
    simulation: Simulation


def make_plant(name: str, system: CooperativeSystem) -> Plant:
    """The plant ``"full"`` or ``"reduced"``."""
    if name == "full":
        return FullOrderPlant(system)
    if name == "reduced":
        return ReducedPlant(system)
    raise OptionError(f"unknown plant {name!r}; choose one of: full, reduced")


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


def prepare(opts: RunOptions = RunOptions()) -> PreparedRun:
    """Load and build everything for one run (raises cooppin errors on bad input)."""
    scenario = load_scenario(opts.scenario, case=opts.case, initial=opts.initial)
    if opts.urdf is not None:
        arms = tuple(dataclasses.replace(a, robot=str(opts.urdf), ee_frame=None) for a in scenario.arms)
        scenario = dataclasses.replace(scenario, arms=arms)
    sim_spec = scenario.simulation
    duration = sim_spec.duration if opts.duration is None else float(opts.duration)
    if not (np.isfinite(duration) and duration > 0):
        raise OptionError(f"duration must be > 0 s, got {duration}")
    log_rate = sim_spec.log_rate if opts.log_rate is None else float(opts.log_rate)
    system = build_system(scenario)
    trajectory = build_trajectory(scenario)
    initial = initial_condition(scenario, system, trajectory)
    plant = make_plant(opts.plant or sim_spec.plant, system)
    name = opts.controller or sim_spec.controller
    controller = build_controller(name, Kinematics(system), scenario.controllers.get(name))
    disturbance = disturbance_from_dict(scenario.disturbance, system.dofs)
    integrator = _integrator(scenario, opts, controller)
    F_Id = None if scenario.F_Id is None else np.asarray(scenario.F_Id)
    simulation = Simulation(plant, controller, trajectory, disturbance, F_Id=F_Id)
    return PreparedRun(scenario, system, plant, controller, trajectory, disturbance, initial, integrator, duration,
                       log_rate, simulation)


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for dist in ("cooppin", "pin", "example-robot-data", "yourdfpy", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def summary(run: PreparedRun, result: RunResult) -> dict:
    """The ``summary.json`` of a run (DESIGN.md: enough to check and re-run it)."""
    s = run.system
    sc = run.scenario
    arms = []
    for spec, arm in zip(sc.arms, s.arms):
        arms.append({
            "name": arm.name,
            "robot": spec.robot,
            "urdf": str(Path(arm.source.urdf).resolve()),
            "ee_frame": arm.ee_frame,
            "dof": arm.dof,
            "base_xyz": list(spec.base_xyz),
            "base_rpy": list(spec.base_rpy),
            "grasp_xyz": list(spec.grasp_xyz),
            "grasp_rpy": list(spec.grasp_rpy),
            "elbow": spec.elbow,
            "joints": arm.joint_names,
        })
    ic = run.initial
    metrics = (performance_indices(result.t, result.data["e"]) if result.t.size
               else {"ISE": None, "IAE": None, "ITAE": None})
    plant = {"name": run.plant.name}
    if isinstance(run.plant, FullOrderPlant):
        plant["baumgarte_kp"], plant["baumgarte_kd"] = run.plant.baumgarte
    return {
        "status": result.status if result.ok else f"stopped: {result.message}",
        "stopped_at_s": None if result.ok else result.t_stop,
        "metrics": metrics,
        "controller": run.controller.describe(),
        "plant": plant,
        "integrator": run.integrator.to_dict(),
        "duration_s": run.duration,
        "log_rate_hz": run.log_rate,
        "samples": int(result.t.size),
        "wall_time_s": result.wall_time_s,
        "rhs_evaluations": result.nfev,
        "jacobians": result.extra.get("njev", 0),  # each one batch of state_dim + 1 states
        "jacobian_states": result.extra.get("jacobian_states", 0),
        "integrator_steps": result.nsteps,
        "max_constraint_violation": {"position": result.max_closure_position, "velocity": result.max_closure_velocity},
        "max_condition_number": {"J_e": result.max_cond_Je, "JoT_Jo": result.max_cond_JoJ},
        "versions": versions(),
        "layout": {"n": s.n, "m": s.m, "dofs": list(s.dofs), "task": s.task.name},
        "scenario": {
            "name": sc.name,
            "source": None if sc.source is None else str(Path(sc.source).resolve()),
            "case": sc.case,
            "task": sc.task,
            "gravity": list(sc.gravity),
            "payload": dataclasses.asdict(sc.payload),
            "arms": arms,
            "trajectory": run.trajectory.to_dict(),
            "disturbance": run.disturbance.to_dict(),
            "F_Id": run.simulation.F_Id.tolist(),
            "initial": {
                "mode": ic.mode,
                "q0": ic.q0_stacked.tolist(),
                "given_q0": None if ic.given_q0 is None else ic.given_q0.tolist(),
                "pose0": s.task.to_vector(ic.pose0).tolist(),
                "velocity0": ic.velocity0.tolist(),
                "elbow_branches": list(ic.branches),
            },
        },
        "command": sys.argv,
    }


def simulate(opts: RunOptions = RunOptions(), out: str | Path | None = None,
             progress: bool | None = None) -> tuple[PreparedRun, RunResult, dict]:
    """Prepare, run and (with ``out``) write the record. Returns (run, result, summary)."""
    run = prepare(opts)
    result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=progress)
    info = summary(run, result)
    if out is not None:
        write_record(out, result.t, result.data, run.system.n, run.system.dofs, info)
    return run, result, info
