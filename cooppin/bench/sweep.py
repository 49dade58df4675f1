"""``cooppin bench --sweep``: study points instead of single runs.

N points of the default run through the study's own path (a local process pool,
:func:`~cooppin.study.worker.run_point`, one parquet row each) on 2 workers and on 1,
and the ratio of their throughputs. The points are run in rounds, each round a
share of the points on the workers and then a share on one, so that a shared
machine's slow spells fall on both alike (the ratio of a 2-worker phase and a
1-worker phase run minutes apart can come out above 2 on 2 cores).
"""

from __future__ import annotations

import dataclasses
import functools
import operator
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cooppin.scenario import scenario_to_dict


@dataclass(frozen=True)
class SweepTiming:
    """Timed batches of study points on a local process pool, one per round, summed.

    Attributes:
        workers: Worker processes.
        points: Points run.
        wall_s: From creating each round's pool to its last row written, summed [s] (start-ups included).
        steady_s: From each worker's first finished point to the last one, summed over the rounds [s].
        steady_points: Points finished in ``steady_s``.
        failed: Points whose row is not ``ok``.
        round_throughputs: The throughput of each round [1/s].
    """

    workers: int
    points: int
    wall_s: float
    steady_s: float
    steady_points: int
    failed: int
    round_throughputs: tuple[float, ...] = ()

    @property
    def throughput(self) -> float:
        """Points per second once every worker is up [1/s]."""
        return self.steady_points / self.steady_s if self.steady_s > 0 else float("nan")

    @property
    def startup_s(self) -> float:
        """The wall time of one round beyond its steady throughput: the pool's start-up [s]."""
        beyond = self.wall_s - self.steady_s * self.points / max(self.steady_points, 1)
        return beyond / max(len(self.round_throughputs), 1)

    def __add__(self, other: SweepTiming) -> SweepTiming:
        """Two timings of the same pool size, summed."""
        return SweepTiming(self.workers, self.points + other.points, self.wall_s + other.wall_s,
                           self.steady_s + other.steady_s, self.steady_points + other.steady_points,
                           self.failed + other.failed, self.round_throughputs + other.round_throughputs)


def _time_sweep(task: dict[str, Any], workers: int, points: int, folder: str) -> SweepTiming:
    from cooppin.study.execute import execute, local_executor
    from cooppin.study.table import ResultsTable

    table = ResultsTable(folder)
    finished: list[float] = []
    failed = [0]

    def on_row(t: dict[str, Any], outcome: dict[str, Any]) -> None:
        table.append({"point": t["index"], "sample": t["index"], "point_id": t["point_id"],
                      "controller": t["controller"], **outcome})
        finished.append(time.perf_counter())
        failed[0] += outcome["status"] != "ok"

    start = time.perf_counter()
    with local_executor(workers, task["scenario"], task["case"]) as ex:
        execute(({**task, "index": i} for i in range(points)), ex, on_row, slots=workers + 2, progress=False)
    table.flush()
    wall = time.perf_counter() - start
    k = min(workers, len(finished) - 1)
    steady = finished[-1] - finished[k - 1] if k >= 1 else wall
    timing = SweepTiming(workers, points, wall, steady, len(finished) - k, failed[0])
    return dataclasses.replace(timing, round_throughputs=(timing.throughput,))


def bench_sweep(points: int = 1000, workers: int = 2, single_points: int | None = None, scenario: str = "paper",
                duration: float | None = None, rounds: int = 1,
                on_phase: Callable[[str], None] | None = None) -> tuple[SweepTiming, SweepTiming]:
    """Time ``points`` points of the default run on ``workers`` processes and ``single_points`` on one.

    In ``rounds`` rounds, each running its share of the points on ``workers`` processes, then its
    share on one (a fresh pool each time), so that both see the machine alike.

    Every point goes the way a study's does (:func:`cooppin.study.execute.execute`
    on a local pool, :func:`~cooppin.study.execute.run_point`, one row each
    appended to a parquet results table in a temporary folder); the points are
    all the scenario's default run (Case 2, nonlinear PID, full-order plant,
    6 s on the paper scenario; ``duration`` [s] overrides the 6 s). ``on_phase(text)``
    is called before each batch.

    Returns:
        (timing on ``workers``, timing on 1 worker).
    """
    import tempfile

    from cooppin.study.design import base_scenario, run_id

    base = base_scenario(scenario, None)
    sim = base.simulation
    settings = {"plant": sim.plant, "duration": sim.duration if duration is None else float(duration),
                "log_rate": None, "integrator": None, "rtol": None, "atol": None, "step": None, "diverge_error": 1.0}
    task = {"scenario": scenario, "case": None, "controller": sim.controller, "overrides": {}, "truth": {},
            "settings": settings, "point_id": run_id(scenario_to_dict(base), sim.controller, settings),
            "record": None}
    single_points = max(10, points // 4) if single_points is None else single_points
    rounds = max(1, min(rounds, points, single_points))
    out: dict[int, list[SweepTiming]] = {workers: [], 1: []}
    for r in range(rounds):
        for n_workers, total in ((workers, points), (1, single_points)):
            n = total // rounds + (r < total % rounds)  # the points spread evenly over the rounds
            if on_phase is not None:
                where = f" (round {r + 1}/{rounds})" if rounds > 1 else ""
                on_phase(f"{n} points on {n_workers} worker{'s' if n_workers > 1 else ''}{where}")
            with tempfile.TemporaryDirectory() as folder:
                out[n_workers].append(_time_sweep(task, n_workers, n, folder))
    many, one = (functools.reduce(operator.add, out[k]) for k in (workers, 1))
    return many, one


def format_sweep(many: SweepTiming, one: SweepTiming, duration: float) -> list[str]:
    """The lines ``cooppin bench --sweep`` prints.

    Args:
        many: The timing on several workers.
        one: The timing on one worker.
        duration: Simulated time per point [s].
    """
    lines = []
    for t in (many, one):
        lines.append(f"{t.workers} worker{'s' if t.workers > 1 else ' '}: {t.points:5d} points of the default "
                     f"{duration:g} s run in {t.wall_s:7.1f} s ({t.wall_s / t.points:.3f} s/point with start-up), "
                     f"{t.throughput:.2f} points/s steady, {t.failed} failed")
    ratio = f"throughput {many.workers} workers / 1 worker = {many.throughput / one.throughput:.2f}"
    if len(many.round_throughputs) > 1:
        each = [a / b for a, b in zip(many.round_throughputs, one.round_throughputs)]
        ratio += f" (rounds: {', '.join(f'{x:.2f}' for x in each)}; median {statistics.median(each):.2f})"
    lines.append(ratio)
    lines.append(f"{many.points} points on {many.workers} workers at once: about "
                 f"{many.points / many.throughput + many.startup_s:.0f} s (steady throughput plus one pool's "
                 "measured start-up)")
    return lines
