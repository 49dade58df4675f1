"""``cooppin bench --sweep``: study points instead of single runs.

N points of the default run through the study's own path (a local process pool,
:func:`~cooppin.study.worker.run_point`, one parquet row each) on 2 workers and on 1,
and the ratio of their throughputs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from cooppin.scenario import scenario_to_dict


@dataclass(frozen=True)
class SweepTiming:
    """One timed batch of study points on a local process pool.

    Attributes:
        workers: Worker processes.
        points: Points run.
        wall_s: From creating the pool to the last row written [s] (start-up included).
        steady_s: From each worker's first finished point to the last one [s].
        steady_points: Points finished in ``steady_s``.
        failed: Points whose row is not ``ok``.
    """

    workers: int
    points: int
    wall_s: float
    steady_s: float
    steady_points: int
    failed: int

    @property
    def throughput(self) -> float:
        """Points per second once every worker is up [1/s]."""
        return self.steady_points / self.steady_s if self.steady_s > 0 else float("nan")


def _time_sweep(task: dict, workers: int, points: int, folder) -> SweepTiming:
    from cooppin.study.execute import execute, local_executor
    from cooppin.study.table import ResultsTable

    table = ResultsTable(folder)
    finished: list[float] = []
    failed = [0]

    def on_row(t: dict, outcome: dict) -> None:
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
    return SweepTiming(workers, points, wall, steady, len(finished) - k, failed[0])


def bench_sweep(points: int = 1000, workers: int = 2, single_points: int | None = None, scenario: str = "paper",
                duration: float | None = None, on_phase=None) -> tuple[SweepTiming, SweepTiming]:
    """Time ``points`` points of the default run on ``workers`` processes, then ``single_points`` on one.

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
    out = []
    for n_workers, n in ((workers, points), (1, single_points)):
        if on_phase is not None:
            on_phase(f"{n} points on {n_workers} worker{'s' if n_workers > 1 else ''}")
        with tempfile.TemporaryDirectory() as folder:
            out.append(_time_sweep(task, n_workers, n, folder))
    return out[0], out[1]


def format_sweep(many: SweepTiming, one: SweepTiming, duration: float) -> list[str]:
    """The lines ``cooppin bench --sweep`` prints."""
    lines = []
    for t in (many, one):
        lines.append(f"{t.workers} worker{'s' if t.workers > 1 else ' '}: {t.points:5d} points of the default "
                     f"{duration:g} s run in {t.wall_s:7.1f} s ({t.wall_s / t.points:.3f} s/point with start-up), "
                     f"{t.throughput:.2f} points/s steady, {t.failed} failed")
    lines.append(f"throughput {many.workers} workers / 1 worker = {many.throughput / one.throughput:.2f}")
    startup = many.wall_s - many.steady_s * many.points / max(many.steady_points, 1)
    lines.append(f"1000 points on {many.workers} workers: about {1000 / many.throughput + startup:.0f} s "
                 "(steady throughput plus the measured start-up)")
    return lines
