"""One configuration's speed: wall time, evaluations and the Pinocchio floor, side by side.

For each (controller, plant) the run is repeated and the median reported:
wall time of the integration; the closed-loop evaluations, split into the
integrator's one-state calls, the Jacobians it asked for (each one batch of
state_dim + 1 states, :meth:`~cooppin.sim.loop.Simulation.jacobian`) and the
logged samples; the states evaluated in all; microseconds per state; the
real-time factor (simulated / wall seconds); and, measured in the same process
right after, the time the same number of states spends in the Pinocchio calls
alone: for the Pinocchio plant, ``pin.constraintDynamics`` and the
factorisation's solve for the torque gains; for the numpy plants, those one
evaluation of the stacked arm model needs (crba, non-linear effects, the
Jacobians and their time variation, the frame placements). The ratio of the
two says how far the Python layer is from the library's floor.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from cooppin.plants import PinocchioPlant
from cooppin.runner import PreparedRun, RunOptions, prepare
from cooppin.scenario import Scenario
from cooppin.sim.loop import RunResult


@dataclass(frozen=True)
class BenchRow:
    """Medians over the repeats of one configuration."""

    controller: str
    plant: str
    duration: float
    wall_s: float
    nfev: int  # the integrator's one-state evaluations
    njev: int  # Jacobians (batches of state_dim + 1 states)
    samples: int  # logged samples (evaluated in batches)
    states: int  # every state evaluated: nfev + the Jacobians' states + samples
    realtime_factor: float
    pinocchio_s: float
    status: str

    @property
    def us_per_state(self) -> float:
        """Microseconds of wall time per closed-loop state evaluated."""
        return 1e6 * self.wall_s / max(self.states, 1)

    @property
    def ratio(self) -> float:
        """Wall time over the Pinocchio floor for the same states."""
        return self.wall_s / self.pinocchio_s if self.pinocchio_s > 0 else float("inf")


def pinocchio_floor(run: PreparedRun, states: int, repeats: int = 3) -> float:
    """Seconds that ``states`` closed-loop evaluations spend in Pinocchio calls alone.

    Args:
        run: The prepared run whose model is timed.
        states: Closed-loop evaluations to account for.
        repeats: Timings, of which the median is taken.
    """
    if isinstance(run.plant, PinocchioPlant):
        return _constrained_floor(run.plant, run, states, repeats)
    stack = run.system.stack
    m, d = stack.model, stack.data
    q = np.concatenate([np.asarray(q, dtype=float) for q in run.initial.q0])
    dq = np.full(stack.N, 0.1)
    lwa = pin.LOCAL_WORLD_ALIGNED
    calls = min(states, 2000)

    def once() -> float:
        start = time.perf_counter()
        for _ in range(calls):
            pin.crba(m, d, q)
            pin.nonLinearEffects(m, d, q, dq)
            pin.computeJointJacobiansTimeVariation(m, d, q, dq)
            pin.updateFramePlacements(m, d)
            for f in stack.frame_ids:
                pin.getFrameJacobian(m, d, f, lwa)
                pin.getFrameJacobianTimeVariation(m, d, f, lwa)
        return (time.perf_counter() - start) / calls

    return statistics.median(once() for _ in range(repeats)) * states


def _constrained_floor(plant: PinocchioPlant, run: PreparedRun, states: int, repeats: int) -> float:
    """:func:`pinocchio_floor` of the Pinocchio plant: its two calls per state, on its own model."""
    chain = plant.chain
    pose = run.initial.pose0
    q = chain.configuration(np.concatenate([np.asarray(q, dtype=float) for q in run.initial.q0]), pose)
    v = chain.velocity(np.full(run.system.N, 0.1), pose, np.zeros(run.system.n))
    tau = np.zeros(chain.model.nv)
    unit = np.zeros((chain.nc + chain.model.nv, run.system.N))
    unit[chain.nc : chain.nc + run.system.N] = np.eye(run.system.N)
    m, d, cms, cds, settings = chain.model, chain.data, chain.constraint_models, chain.constraint_datas, chain.settings
    calls = min(states, 2000)

    def once() -> float:
        start = time.perf_counter()
        for _ in range(calls):
            pin.constraintDynamics(m, d, q, v, tau, cms, cds, settings)
            d.constraint_chol.solve(unit)
        return (time.perf_counter() - start) / calls

    return statistics.median(once() for _ in range(repeats)) * states


def run_once(controller: str, plant: str, duration: float, scenario: str | Scenario, case: str | None,
             log_rate: float | None) -> tuple[PreparedRun, RunResult, tuple[int, int, int, int]]:
    """One run: ``(prepared run, result, (evaluations, Jacobians, samples, states evaluated))``.

    Args:
        controller: The controller's name.
        plant: The plant's name.
        duration: Simulated time [s].
        scenario: A scenario, a file or a shipped name.
        case: Its case (None: the scenario's default).
        log_rate: Samples per second [Hz] (None: the scenario's).
    """
    run = prepare(RunOptions(scenario=scenario, case=case, controller=controller, plant=plant, duration=duration,
                             log_rate=log_rate))
    result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=False)
    extra = result.extra
    counts = (result.nfev, extra.get("njev", 0), result.t.size,
              result.nfev + extra.get("jacobian_states", 0) + result.t.size)
    return run, result, counts


def interleaved(jobs: Mapping[Any, Callable[[], Any]], repeats: int,
                on_round: Callable[[int], None] | None = None) -> dict[Any, list[Any]]:
    """Each job's results over ``repeats`` rounds, every round running every job once, in order.

    A shared machine's slow spells then fall on all jobs alike, so that their ratios stay meaningful.
    ``on_round(k)`` is called after round k.
    """
    out: dict[Any, list[Any]] = {key: [] for key in jobs}
    for k in range(repeats):
        for key, job in jobs.items():
            out[key].append(job())
        if on_round is not None:
            on_round(k)
    return out


def median_row(config: tuple[str, str], duration: float, runs: list[Any]) -> BenchRow:
    """The :class:`BenchRow` of one configuration's repeats (each ``(run, result, counts)``).

    Args:
        config: (controller, plant).
        duration: Simulated time per run [s].
        runs: :func:`run_once`'s results, one per repeat.
    """
    walls = [result.wall_time_s for _, result, _ in runs]
    counts = [c for _, _, c in runs]
    failed = [result.message for _, result, _ in runs if not result.ok]
    wall = statistics.median(walls)
    nfev, njev, samples, states = (int(statistics.median(c[i] for c in counts)) for i in range(4))
    floor = pinocchio_floor(runs[-1][0], states)
    return BenchRow(*config, duration, wall, nfev, njev, samples, states, duration / wall, floor,
                    failed[-1] if failed else "ok")


def bench(configs: list[tuple[str, str]], duration: float, repeats: int, scenario: str | Scenario = "paper",
          case: str | None = None, log_rate: float | None = None,
          on_round: Callable[[int], None] | None = None) -> list[BenchRow]:
    """Medians over ``repeats`` runs of each (controller, plant) in ``configs``.

    The repeats are interleaved (each round runs every configuration once), so
    that a shared machine's slow spells fall on all configurations alike and
    their ratios stay meaningful. ``on_round(k)`` is called after round k.

    Args:
        configs: (controller, plant) pairs.
        duration: Simulated time per run [s].
        repeats: Rounds.
        scenario: A scenario, a file or a shipped name.
        case: Its case (None: the scenario's default).
        log_rate: Samples per second [Hz] (None: the scenario's).
        on_round: Called with k after round k.
    """
    jobs = {config: partial(run_once, *config, duration, scenario, case, log_rate) for config in configs}
    runs = interleaved(jobs, repeats, on_round)
    return [median_row(config, duration, runs[config]) for config in configs]


def bench_scenarios(scenarios: list[str], configs: list[tuple[str, str]], duration: float, repeats: int,
                    case: str | None = None,
                    on_round: Callable[[int], None] | None = None) -> dict[str, list[BenchRow]]:
    """:func:`bench` on several scenarios, every (scenario, configuration) interleaved in each round.

    So that the scenarios' costs are compared under the same load: ``{scenario: rows}``.

    Args:
        scenarios: Scenario files or shipped names.
        configs: (controller, plant) pairs.
        duration: Simulated time per run [s].
        repeats: Rounds.
        case: The scenarios' case (None: each one's default).
        on_round: Called with k after round k.
    """
    jobs = {(sc, config): partial(run_once, *config, duration, sc, case, None)
            for sc in scenarios for config in configs}
    runs = interleaved(jobs, repeats, on_round)
    return {sc: [median_row(config, duration, runs[(sc, config)]) for config in configs] for sc in scenarios}


def scenario_ratios(rows: dict[str, list[BenchRow]]) -> list[str]:
    """Each later scenario's wall time over the first's, per configuration, from ``rows`` (:func:`bench_scenarios`)."""
    names = list(rows)
    out = []
    for sc in names[1:]:
        for first, other in zip(rows[names[0]], rows[sc]):
            out.append(f"{other.controller} on {other.plant}: {sc} / {names[0]} wall time = "
                       f"{other.wall_s / first.wall_s:.2f}")
    return out


def plant_ratios(rows: list[BenchRow], reference: str = "full") -> list[str]:
    """For each controller in ``rows``: the ``reference`` plant's wall time over each other plant's (its speed-up)."""
    by = {(r.controller, r.plant): r for r in rows}
    out = []
    for controller in dict.fromkeys(r.controller for r in rows):
        ref = by.get((controller, reference))
        if ref is None:
            continue
        for r in rows:
            if r.controller == controller and r.plant != reference:
                out.append(f"{controller}: {reference} / {r.plant} wall time = {ref.wall_s / r.wall_s:.2f} "
                           f"(the {r.plant} plant is {ref.wall_s / r.wall_s:.2f}x as fast)")
    return out


def format_rows(rows: list[BenchRow]) -> str:
    """A plain-text table of bench rows."""
    head = (f"{'controller':<10} {'plant':<8} {'sim s':>6} {'wall s':>7} {'evals':>6} {'jacs':>5} {'samples':>7} "
            f"{'states':>7} {'us/state':>8} {'x realtime':>10} {'pin s':>6} {'wall/pin':>8}  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r.controller:<10} {r.plant:<8} {r.duration:>6.2f} {r.wall_s:>7.3f} {r.nfev:>6d} {r.njev:>5d} "
                     f"{r.samples:>7d} {r.states:>7d} {r.us_per_state:>8.1f} {r.realtime_factor:>10.2f} "
                     f"{r.pinocchio_s:>6.3f} {r.ratio:>8.1f}  {r.status}")
    return "\n".join(lines)
