"""Speed measurements: wall time, evaluations and the Pinocchio floor, side by side.

For each (controller, plant) the run is repeated and the median reported:
wall time of the integration; the closed-loop evaluations, split into the
integrator's one-state calls, the Jacobians it asked for (each one batch of
state_dim + 1 states, :meth:`~cooppin.sim.loop.Simulation.jacobian`) and the
logged samples; the states evaluated in all; microseconds per state; the
real-time factor (simulated / wall seconds); and, measured in the same process
right after, the time the same number of states spends in the Pinocchio calls
alone (those one evaluation of the stacked arm model needs: crba, non-linear
effects, the Jacobians and their time variation, the frame placements). The
ratio of the two says how far the Python layer is from the library's floor.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cooppin.runner import RunOptions, prepare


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
        return 1e6 * self.wall_s / max(self.states, 1)

    @property
    def ratio(self) -> float:
        """Wall time over the Pinocchio floor for the same states."""
        return self.wall_s / self.pinocchio_s if self.pinocchio_s > 0 else float("inf")


def pinocchio_floor(run, states: int, repeats: int = 3) -> float:
    """Seconds that ``states`` closed-loop evaluations spend in Pinocchio calls alone."""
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


def _run_once(controller: str, plant: str, duration: float, scenario: str, case, log_rate):
    run = prepare(RunOptions(scenario=scenario, case=case, controller=controller, plant=plant, duration=duration,
                             log_rate=log_rate))
    result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=False)
    extra = result.extra
    counts = (result.nfev, extra.get("njev", 0), result.t.size,
              result.nfev + extra.get("jacobian_states", 0) + result.t.size)
    return run, result, counts


def bench(configs: list[tuple[str, str]], duration: float, repeats: int, scenario: str = "paper",
          case: str | None = None, log_rate: float | None = None, on_round=None) -> list[BenchRow]:
    """Medians over ``repeats`` runs of each (controller, plant) in ``configs``.

    The repeats are interleaved (each round runs every configuration once), so
    that a shared machine's slow spells fall on all configurations alike and
    their ratios stay meaningful. ``on_round(k)`` is called after round k.
    """
    walls = {c: [] for c in configs}
    counts = {c: [] for c in configs}
    status = {c: "ok" for c in configs}
    runs = {}
    for k in range(repeats):
        for config in configs:
            run, result, count = _run_once(*config, duration, scenario, case, log_rate)
            runs[config] = run
            walls[config].append(result.wall_time_s)
            counts[config].append(count)
            if not result.ok:
                status[config] = result.message
        if on_round is not None:
            on_round(k)
    rows = []
    for config in configs:
        wall = statistics.median(walls[config])
        nfev, njev, samples, states = (int(statistics.median(c[i] for c in counts[config])) for i in range(4))
        floor = pinocchio_floor(runs[config], states)
        rows.append(BenchRow(*config, duration, wall, nfev, njev, samples, states, duration / wall, floor,
                             status[config]))
    return rows


def plant_ratios(rows: list[BenchRow]) -> list[str]:
    """For each controller with both plants: the reduced plant's wall time over the full plant's."""
    by = {(r.controller, r.plant): r for r in rows}
    out = []
    for controller in dict.fromkeys(r.controller for r in rows):
        full, reduced = by.get((controller, "full")), by.get((controller, "reduced"))
        if full and reduced:
            out.append(f"{controller}: reduced / full wall time = {reduced.wall_s / full.wall_s:.2f}")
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
