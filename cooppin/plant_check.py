"""The three plants held together: ``cooppin check-plants`` and :func:`check_plants`.

cooppin has three formulations of one closed chain (docs/design.md, "Three plants, one answer"):

- ``pinocchio``: Pinocchio's own constrained dynamics of one model of the whole
  chain (the default);
- ``full``: the same equations of motion assembled in numpy from each arm's
  D_i, C_i, G_i, J_ei, the payload's D_o, C_o, G_o and the grasp Jacobians;
- ``reduced``: eq. (25) in object space, q by inverse kinematics.

:func:`check_plants` compares them on any scenario, a user's own arms included:

1. *At an instant*: at random consistent states (the payload on the scenario's
   desired path, perturbed, q by inverse kinematics, dq from eq. (22), random
   torques), the joint and payload accelerations and the grasp wrenches F_e of
   each plant against the full-order plant's, as relative errors.
2. *Over a run*: the scenario simulated on every plant under each controller,
   the payload paths against the default plant's, the metrics (101)-(103) and
   the largest closure gaps.

The reduced model assumes square J_ei (the paper's Assumption 1); where a
scenario's arms are redundant it is left out, and the report says why.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.errors import CoopPinError, KinematicsError, OptionError
from cooppin.plants import DEFAULT_PLANT, PLANTS
from cooppin.runner import PreparedRun, RunOptions, prepare

#: The plant every other is compared with at an instant (the independent numpy KKT formulation).
REFERENCE_PLANT = "full"
#: Half-widths of the perturbation of the payload pose about x_od(t) [m, rad], and the scale of the
#: random payload velocity [m/s, rad/s] and torques [N m] at the sampled states.
POSITION_SPREAD, ANGLE_SPREAD, VELOCITY_SCALE, TORQUE_SCALE = 0.01, 0.02, 0.2, 5.0


@dataclass(frozen=True)
class InstantComparison:
    """Largest relative differences at consistent states, one plant against the reference.

    Attributes:
        plant: The plant compared with :data:`REFERENCE_PLANT`.
        ddq, ddx_o, F_e: Over the states, the largest ``max|a - b| / max|b|`` of the joint
            accelerations, the payload acceleration and the grasp wrenches.
    """

    plant: str
    ddq: float
    ddx_o: float
    F_e: float

    @property
    def worst(self) -> float:
        """The largest of the three."""
        return max(self.ddq, self.ddx_o, self.F_e)


@dataclass(frozen=True)
class RunComparison:
    """One controller's run on one plant, against the same run on the default plant.

    Attributes:
        controller, plant: What ran.
        status: The run's status.
        path: Largest distance of the payload's position from the default plant's run [m].
        metrics: ISE, IAE, ITAE of this run.
        metrics_relative: Largest relative difference of the metrics from the default plant's run.
        closure_position, closure_velocity: Largest closure gaps of the run [m or rad, m/s or rad/s].
        wall_time_s: Wall time of the integration [s].
    """

    controller: str
    plant: str
    status: str
    path: float
    metrics: dict[str, float | None]
    metrics_relative: float
    closure_position: float
    closure_velocity: float
    wall_time_s: float


@dataclass(frozen=True)
class PlantAgreement:
    """What :func:`check_plants` measured.

    Attributes:
        scenario: The scenario's name (and case).
        states: Number of consistent states compared.
        instant: Each plant against :data:`REFERENCE_PLANT` at those states.
        runs: Each controller's run on each plant.
        left_out: Plants not compared, with the reason.
    """

    scenario: str
    states: int
    instant: tuple[InstantComparison, ...]
    runs: tuple[RunComparison, ...]
    left_out: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return dataclasses.asdict(self)

    def format(self) -> str:
        """The comparison as text tables."""
        lines = [f"Plants of {self.scenario}: {', '.join(PLANTS)} (reference at an instant: {REFERENCE_PLANT})", ""]
        lines.append(f"At {self.states} consistent states (largest relative difference from {REFERENCE_PLANT}):")
        lines.append(f"  {'plant':10s} {'ddq':>10s} {'ddx_o':>10s} {'F_e':>10s}")
        for c in self.instant:
            lines.append(f"  {c.plant:10s} {c.ddq:10.2e} {c.ddx_o:10.2e} {c.F_e:10.2e}")
        lines += ["", f"Whole runs (payload path and metrics against the {DEFAULT_PLANT} plant's run):",
                  f"  {'controller':10s} {'plant':10s} {'status':8s} {'path [m]':>10s} {'ISE':>12s} "
                  f"{'metrics rel':>11s} {'gap [m]':>9s} {'gap [m/s]':>9s} {'wall [s]':>8s}"]
        for r in self.runs:
            ise = r.metrics.get("ISE")
            ise_text = "-" if ise is None else f"{ise:.6g}"
            lines.append(f"  {r.controller:10s} {r.plant:10s} {r.status[:8]:8s} {r.path:10.2e} {ise_text:>12s} "
                         f"{r.metrics_relative:11.2e} {r.closure_position:9.1e} {r.closure_velocity:9.1e} "
                         f"{r.wall_time_s:8.3f}")
        for plant, why in self.left_out.items():
            lines.append(f"  {plant}: left out: {why}")
        return "\n".join(lines)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = float(np.max(np.abs(b))) if np.size(b) else 0.0
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / max(scale, 1e-12)


def consistent_states(run: PreparedRun, count: int,
                      seed: int = 0) -> list[tuple[float, object, np.ndarray, tuple[np.ndarray, ...]]]:
    """``count`` consistent states of a run's system: (t, payload pose, payload velocity, per-arm q).

    The payload near x_od(t) for random t in the run (within :data:`POSITION_SPREAD` and
    :data:`ANGLE_SPREAD`), q by inverse kinematics seeded along the path, a random payload
    velocity about dx_od(t) (:data:`VELOCITY_SCALE`). Poses the arms cannot reach are drawn again.


    Args:
        run: The prepared run (its system and trajectory).
        count: How many states.
        seed: Seed of the random draws.

    Raises:
        KinematicsError: If fewer than ``count`` reachable states are found in 20 x ``count`` draws.
    """
    s, task = run.system, run.system.task
    rng = np.random.default_rng(seed)
    times = np.sort(rng.uniform(0.0, run.duration, size=20 * count))
    seeds = run.initial.q0
    out: list[tuple[float, object, np.ndarray, tuple[np.ndarray, ...]]] = []
    spread = np.array([POSITION_SPREAD] * task.position_dims + [ANGLE_SPREAD] * task.angle_dims)
    for t in times:
        x, dx, _ = run.trajectory.sample(float(t))
        pose = task.from_vector(np.asarray(x, dtype=float) + rng.uniform(-1.0, 1.0, size=s.n) * spread)
        try:
            q = s.joint_positions(pose, seeds=seeds, branches=run.initial.branches)
        except (KinematicsError, CoopPinError):
            continue
        seeds = q
        out.append((float(t), pose, np.asarray(dx, dtype=float) + VELOCITY_SCALE * rng.normal(size=s.n), q))
        if len(out) == count:
            return out
    raise KinematicsError(f"only {len(out)} of {count} sampled payload poses near the desired path are reachable")


def compare_instants(run: PreparedRun, count: int = 50, seed: int = 0,
                     plants: Sequence[str] | None = None) -> tuple[InstantComparison, ...]:
    """Every plant of ``plants`` (default: all but the reference) against :data:`REFERENCE_PLANT`.

    At :func:`consistent_states`, with random torques and the run's disturbance at each t.

    Args:
        run: The prepared run.
        count: How many states.
        seed: Seed of the random states and torques.
        plants: The plants compared (None: all).
    """
    s = run.system
    names = [p for p in (plants or PLANTS) if p != REFERENCE_PLANT]
    built = {name: run.replace(plant=name).plant for name in [REFERENCE_PLANT, *names]}
    rng = np.random.default_rng(seed + 1)
    worst = {name: [0.0, 0.0, 0.0] for name in names}
    for t, pose, v, q in consistent_states(run, count, seed):
        tau = TORQUE_SCALE * rng.normal(size=s.N)
        tau_d = run.disturbance(t)
        outputs = {}
        for name, plant in built.items():
            state = plant.initial_state(q, pose, v)
            outputs[name] = plant.prepare(t, state, tau_d).output(tau)
        ref = outputs[REFERENCE_PLANT]
        for name in names:
            out = outputs[name]
            for k, (a, b) in enumerate(((out.ddq, ref.ddq), (out.acceleration, ref.acceleration), (out.F_e, ref.F_e))):
                worst[name][k] = max(worst[name][k], _relative(a, b))
    return tuple(InstantComparison(name, *worst[name]) for name in names)


def compare_runs(run: PreparedRun, controllers: Sequence[str], plants: Sequence[str] | None = None
                 ) -> tuple[RunComparison, ...]:
    """Each controller's run of ``run``'s scenario on every plant, against the default plant's run.

    Args:
        run: The prepared run.
        controllers: The controllers run.
        plants: The plants run (None: all).
    """
    names = list(plants or PLANTS)
    if DEFAULT_PLANT in names:
        names.remove(DEFAULT_PLANT)
    names.insert(0, DEFAULT_PLANT)
    out = []
    task = run.system.task
    for controller in controllers:
        base = None
        for name in names:
            this = run.replace(controller=controller, plant=name)
            result = this.run(progress=False)
            summary = this.summary(result)
            metrics = summary["metrics"]
            xo = result.data["xo"][:, : task.position_dims]
            if base is None:
                base = (xo, metrics)
            k = min(len(xo), len(base[0]))
            path = float(np.max(np.linalg.norm(xo[:k] - base[0][:k], axis=1))) if k else math.nan
            rel = max((abs(metrics[m] - base[1][m]) / abs(base[1][m]) for m in ("ISE", "IAE", "ITAE")
                       if metrics.get(m) is not None and base[1].get(m)), default=math.nan)
            out.append(RunComparison(controller, name, result.status, path, metrics, rel,
                                     result.max_closure_position, result.max_closure_velocity, result.wall_time_s))
    return tuple(out)


def check_plants(scenario: str | Path = "paper", case: str | None = None, states: int = 50,
                 controllers: Sequence[str] | None = None, duration: float | None = None,
                 seed: int = 0) -> PlantAgreement:
    """The three plants compared on a scenario, at an instant and over whole runs (``cooppin/plant_check.py`` says how).

    Args:
        scenario: A scenario file or shipped name.
        case: Its case (None: the scenario's default).
        states: Consistent states compared at an instant (>= 1).
        controllers: Controllers of the whole runs (default: the scenario's); empty: no runs.
        duration: Simulated time of each run [s] (default: the scenario's).
        seed: Seed of the sampled states and torques.

    Raises:
        CoopPinError: On a bad scenario or option (one line).
    """
    if not (isinstance(states, int) and states >= 1):
        raise OptionError(f"states must be a whole number >= 1, got {states!r}")
    run = prepare(RunOptions(scenario=scenario, case=case, duration=duration))
    plants, left_out = [], {}
    for name in PLANTS:
        try:
            run.replace(plant=name)
        except CoopPinError as exc:
            left_out[name] = str(exc)
            continue
        plants.append(name)
    instant = compare_instants(run, states, seed, plants)
    chosen = [run.controller.label()] if controllers is None else list(controllers)
    runs = compare_runs(run, chosen, plants) if chosen else ()
    sc = run.scenario
    label = sc.name + (f" case {sc.case}" if sc.case else "")
    return PlantAgreement(label, states, instant, runs, left_out)
