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

:func:`bench_sweep` (``cooppin bench --sweep``) times study points instead:
N points of the default run through the study's own path (a local process
pool, :func:`~cooppin.study.worker.run_point`, one parquet row each) on 2
workers and on 1, and the ratio of their throughputs.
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
        """Microseconds of wall time per closed-loop state evaluated."""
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
    walls: dict[tuple[str, str], list[float]] = {c: [] for c in configs}
    counts: dict[tuple[str, str], list] = {c: [] for c in configs}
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


# ---------------------------------------------------------------- studies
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

    from cooppin.scenario import scenario_to_dict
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
