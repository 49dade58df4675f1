"""Speed measurements: wall time, evaluations and the Pinocchio floor, side by side.

For each (controller, plant) the run is repeated and the median reported:
wall time of the integration, closed-loop evaluations, microseconds per
evaluation, real-time factor (simulated / wall seconds), and, measured in the
same process right after, the time the same number of evaluations spends in
the Pinocchio calls alone (the per-arm terms a closed-loop evaluation needs:
crba, Coriolis matrix, gravity, Jacobian and its time variation, frame
placements). The ratio of the two says how far the Python layer is from the
library's floor.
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
    nfev: int
    us_per_eval: float
    realtime_factor: float
    pinocchio_s: float
    status: str

    @property
    def ratio(self) -> float:
        """Wall time over the Pinocchio floor for the same evaluations."""
        return self.wall_s / self.pinocchio_s if self.pinocchio_s > 0 else float("inf")


def pinocchio_floor(run, evaluations: int, repeats: int = 3) -> float:
    """Seconds that ``evaluations`` closed-loop evaluations spend in Pinocchio calls alone."""
    arms = run.system.arms
    states = [(q, np.full(a.dof, 0.1)) for a, q in zip(arms, run.initial.q0)]
    lwa = pin.LOCAL_WORLD_ALIGNED
    calls = min(evaluations, 2000)

    def once() -> float:
        start = time.perf_counter()
        for _ in range(calls):
            for arm, (q, dq) in zip(arms, states):
                m, d = arm.model, arm.data
                pin.crba(m, d, q)
                pin.computeCoriolisMatrix(m, d, q, dq)
                pin.computeGeneralizedGravity(m, d, q)
                pin.computeJointJacobiansTimeVariation(m, d, q, dq)
                pin.updateFramePlacements(m, d)
                pin.getFrameJacobian(m, d, arm.ee_frame_id, lwa)
                pin.getFrameJacobianTimeVariation(m, d, arm.ee_frame_id, lwa)
        return (time.perf_counter() - start) / calls

    return statistics.median(once() for _ in range(repeats)) * evaluations


def bench(controller: str, plant: str, duration: float, repeats: int, scenario: str = "paper",
          case: str | None = None, log_rate: float | None = None) -> BenchRow:
    """Run one configuration ``repeats`` times; medians of wall time and evaluations."""
    walls, evals, status = [], [], "ok"
    run = None
    for _ in range(repeats):
        run = prepare(RunOptions(scenario=scenario, case=case, controller=controller, plant=plant,
                                 duration=duration, log_rate=log_rate))
        result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=False)
        walls.append(result.wall_time_s)
        evals.append(result.nfev + result.t.size)  # the integrator's, plus one per logged sample
        if not result.ok:
            status = result.message
    wall = statistics.median(walls)
    nfev = int(statistics.median(evals))
    floor = pinocchio_floor(run, nfev)
    return BenchRow(controller, plant, duration, wall, nfev, 1e6 * wall / max(nfev, 1), duration / wall, floor,
                    status)


def format_rows(rows: list[BenchRow]) -> str:
    """A plain-text table of bench rows."""
    head = (f"{'controller':<10} {'plant':<8} {'sim s':>6} {'wall s':>8} {'evals':>7} {'us/eval':>8} "
            f"{'x realtime':>10} {'pin s':>7} {'wall/pin':>8}  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r.controller:<10} {r.plant:<8} {r.duration:>6.2f} {r.wall_s:>8.3f} {r.nfev:>7d} "
                     f"{r.us_per_eval:>8.1f} {r.realtime_factor:>10.2f} {r.pinocchio_s:>7.3f} {r.ratio:>8.1f}  {r.status}")
    return "\n".join(lines)
