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

:func:`bench_scaling` (``cooppin bench --arms 2,3,4,6``) times the same
configurations on m planar arms around one payload (:func:`ring_scenario`) and
compares the cost per simulated second with the fewest arms' against m / m_min.

:func:`bench_peer` (``cooppin bench --peer mujoco``) times cooppin's default
configuration against the same closed chain and controller in MuJoCo
(:mod:`cooppin.peers.mujoco`, the optional ``[bench]`` extra) at fixed steps.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from cooppin.runner import RunOptions, prepare
from cooppin.scenario import Scenario, load_scenario, scenario_from_dict, scenario_to_dict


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


def _run_once(controller: str, plant: str, duration: float, scenario: str | Scenario, case, log_rate):
    run = prepare(RunOptions(scenario=scenario, case=case, controller=controller, plant=plant, duration=duration,
                             log_rate=log_rate))
    result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=False)
    extra = result.extra
    counts = (result.nfev, extra.get("njev", 0), result.t.size,
              result.nfev + extra.get("jacobian_states", 0) + result.t.size)
    return run, result, counts


def interleaved(jobs: Mapping[Any, Callable[[], Any]], repeats: int,
                on_round: Callable[[int], None] | None = None) -> dict[Any, list]:
    """Each job's results over ``repeats`` rounds, every round running every job once, in order.

    A shared machine's slow spells then fall on all jobs alike, so that their ratios stay meaningful.
    ``on_round(k)`` is called after round k.
    """
    out: dict[Any, list] = {key: [] for key in jobs}
    for k in range(repeats):
        for key, job in jobs.items():
            out[key].append(job())
        if on_round is not None:
            on_round(k)
    return out


def _median_row(config: tuple[str, str], duration: float, runs: list) -> BenchRow:
    """The :class:`BenchRow` of one configuration's repeats (each ``(run, result, counts)``)."""
    walls = [result.wall_time_s for _, result, _ in runs]
    counts = [c for _, _, c in runs]
    failed = [result.message for _, result, _ in runs if not result.ok]
    wall = statistics.median(walls)
    nfev, njev, samples, states = (int(statistics.median(c[i] for c in counts)) for i in range(4))
    floor = pinocchio_floor(runs[-1][0], states)
    return BenchRow(*config, duration, wall, nfev, njev, samples, states, duration / wall, floor,
                    failed[-1] if failed else "ok")


def bench(configs: list[tuple[str, str]], duration: float, repeats: int, scenario: str | Scenario = "paper",
          case: str | None = None, log_rate: float | None = None, on_round=None) -> list[BenchRow]:
    """Medians over ``repeats`` runs of each (controller, plant) in ``configs``.

    The repeats are interleaved (each round runs every configuration once), so
    that a shared machine's slow spells fall on all configurations alike and
    their ratios stay meaningful. ``on_round(k)`` is called after round k.
    """
    jobs = {config: partial(_run_once, *config, duration, scenario, case, log_rate) for config in configs}
    runs = interleaved(jobs, repeats, on_round)
    return [_median_row(config, duration, runs[config]) for config in configs]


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


# ---------------------------------------------------------------- scaling
#: Numbers of arms ``cooppin bench --arms`` times by default.
SCALING_ARMS = (2, 3, 4, 6)
#: Configurations of the scaling and peer benches: the default controller and the linear PID, full-order plant.
DEFAULT_CONFIGS = (("npid", "full"), ("pid", "full"))


def ring_scenario(m: int, base_radius: float = 3.25, rim: float = 0.5,
                  centre: tuple[float, float] = (0.0, 2.0)) -> Scenario:
    """The paper's scenario with ``m`` of its planar 3R arms evenly around the payload.

    Arm k's base sits at angle ``phi_k = -pi/2 + pi/m + 2 pi k/m`` on a circle of
    ``base_radius`` about ``centre`` (the mean of the Case 2 path x_od(t), which
    the payload follows as in the paper); its grasp is on the payload's rim, at
    ``rim`` from the payload's centre towards the base, the gripper's x axis
    pointing at the centre (as in ``scenarios/three_arms.toml``). Each wrist is
    then ``base_radius - rim - 0.5`` = 2.25 m from its base, as arm 1's is in the
    paper at the start, and the elbows start outward. For m = 2 the bases are
    level with the payload, at (-3.25, 2) and (3.25, 2); m = 3 is close to
    ``three_arms.toml``. The payload, gains, disturbance (98) on every arm and
    F_Id = 0 are the paper's (K_I one value for all 3m grasp wrench components).

    Args:
        m: Number of arms (1 to the scenario limit).
        base_radius: Distance of each base from ``centre`` [m].
        rim: Distance of each grasp from the payload's centre [m].
        centre: Centre of the ring of bases [m].

    Returns:
        A scenario built in code (``source`` None), Case 2's trajectory, initial state by IK.
    """
    raw = scenario_to_dict(load_scenario("paper", case=2))
    arms = []
    for k in range(int(m)):
        phi = -math.pi / 2 + math.pi / m + 2 * math.pi * k / m
        c, s = math.cos(phi), math.sin(phi)
        arms.append({"name": f"arm{k + 1}", "robot": "planar_3r", "ee_frame": "ee",
                     "base_xyz": [centre[0] + base_radius * c, centre[1] + base_radius * s, 0.0],
                     "base_rpy": [0.0, 0.0, 0.0], "grasp_xyz": [rim * c, rim * s, 0.0],
                     "grasp_rpy": [0.0, 0.0, math.atan2(-s, -c)], "elbow": "outward"})
    raw["arms"] = arms
    raw["scenario"] = {**raw["scenario"], "name": f"ring{m}"}
    raw["scenario"].pop("case", None)
    raw["initial"] = {"mode": "ik"}
    raw["internal_force"] = {"F_Id": [0.0] * (3 * m)}
    raw["controllers"] = {name: {**table, "force_ki": 100.0} for name, table in raw["controllers"].items()}
    raw["payload"] = {**raw["payload"], "size": [2 * rim, 2 * rim, 0.06]}
    return scenario_from_dict(raw)


@dataclass(frozen=True)
class ScalingRow:
    """One configuration on m arms, against the same configuration on the fewest arms timed.

    Attributes:
        arms: m.
        row: The bench row on m arms.
        base_arms: The fewest arms timed (2 by default).
        base: The same configuration's row on ``base_arms``.
    """

    arms: int
    row: BenchRow
    base_arms: int
    base: BenchRow

    @property
    def wall_per_s(self) -> float:
        """Wall time per simulated second [s/s]: the cost."""
        return self.row.wall_s / self.row.duration

    @property
    def cost_ratio(self) -> float:
        """cost(m) / cost(m_min)."""
        return self.wall_per_s / (self.base.wall_s / self.base.duration)

    @property
    def linear_ratio(self) -> float:
        """The cost ratio of linear growth, m / m_min."""
        return self.arms / self.base_arms

    @property
    def states_ratio(self) -> float:
        """States evaluated per simulated second, m arms over m_min arms."""
        return (self.row.states / self.row.duration) / (self.base.states / self.base.duration)

    @property
    def us_ratio(self) -> float:
        """Microseconds per state, m arms over m_min arms."""
        return self.row.us_per_state / self.base.us_per_state

    @property
    def linear(self) -> bool:
        """True when the cost grew at most linearly (within 5 % for timing noise)."""
        return self.cost_ratio <= 1.05 * self.linear_ratio


def scaling_rows(rows: Mapping[int, Sequence[BenchRow]]) -> list[ScalingRow]:
    """Rows per number of arms, each compared with its configuration on the fewest arms.

    Args:
        rows: m -> bench rows (one per (controller, plant)).

    Returns:
        One row per (configuration, m), grouped by configuration, m ascending.
    """
    base_arms = min(rows)
    base = {(r.controller, r.plant): r for r in rows[base_arms]}
    out = []
    for config, first in base.items():
        for m in sorted(rows):
            for r in rows[m]:
                if (r.controller, r.plant) == config:
                    out.append(ScalingRow(m, r, base_arms, first))
    return out


def bench_scaling(arms: Sequence[int] = SCALING_ARMS, configs: Sequence[tuple[str, str]] = DEFAULT_CONFIGS,
                  duration: float = 6.0, repeats: int = 3, on_round=None) -> list[ScalingRow]:
    """Medians of interleaved repeats of each configuration on :func:`ring_scenario` of each m.

    Every round runs every (m, controller, plant) once; the rows compare each m
    with the fewest arms (:func:`scaling_rows`).
    """
    scenarios = {m: ring_scenario(m) for m in arms}
    jobs = {(m, config): partial(_run_once, *config, duration, scenarios[m], None, None)
            for m in arms for config in configs}
    runs = interleaved(jobs, repeats, on_round)
    by_m: dict[int, list[BenchRow]] = {m: [] for m in arms}
    for (m, config), repeats_of in runs.items():
        by_m[m].append(_median_row(config, duration, repeats_of))
    return scaling_rows(by_m)


def format_scaling(rows: Sequence[ScalingRow]) -> str:
    """A plain-text table of :func:`bench_scaling`'s rows."""
    head = (f"{'arms':>4} {'controller':<10} {'plant':<7} {'wall s':>7} {'wall/sim s':>10} {'states':>7} "
            f"{'us/state':>8} {'wall/pin':>8} {'cost/cost0':>10} {'m/m0':>5} {'states/s0':>9} {'us/us0':>6} "
            f"{'linear':>6}  status")
    lines = [head, "-" * len(head)]
    for s in rows:
        r = s.row
        lines.append(f"{s.arms:>4d} {r.controller:<10} {r.plant:<7} {r.wall_s:>7.3f} {s.wall_per_s:>10.3f} "
                     f"{r.states:>7d} {r.us_per_state:>8.1f} {r.ratio:>8.1f} {s.cost_ratio:>10.2f} "
                     f"{s.linear_ratio:>5.2f} {s.states_ratio:>9.2f} {s.us_ratio:>6.2f} "
                     f"{'yes' if s.linear else 'NO':>6}  {r.status}")
    return "\n".join(lines)


# ---------------------------------------------------------------- peer simulators
@dataclass(frozen=True)
class PeerRow:
    """Median wall time of one engine and configuration.

    Attributes:
        engine: ``"cooppin"`` or ``"mujoco"``.
        controller: The controller (the same Python object-space law in both engines).
        setting: cooppin's plant (``"full"``) or MuJoCo's step (``"dt=0.1ms"``).
        duration: Simulated seconds per run.
        wall_s: Median wall time of a run [s].
        evaluations: Closed-loop states evaluated (cooppin) or steps, one controller call each (MuJoCo).
        physics_s: Median time in ``mj_step`` [s] (MuJoCo; None for cooppin).
        max_error: max |e_o| of the last run [m or rad].
        status: ``"ok"`` or why a run stopped.
    """

    engine: str
    controller: str
    setting: str
    duration: float
    wall_s: float
    evaluations: int
    physics_s: float | None
    max_error: float
    status: str

    @property
    def wall_per_10s(self) -> float:
        """Wall time per 10 simulated seconds [s]."""
        return 10.0 * self.wall_s / self.duration


def peer_ratios(rows: Sequence[PeerRow], physics: bool = False) -> dict[tuple[str, str], float]:
    """For each peer row that ran to the end, its wall time per simulated second over cooppin's.

    The cooppin row is the one with the same controller. With ``physics``, the peer's time in its
    physics step alone (``mj_step``) instead of its whole wall time.

    Returns:
        (controller, setting) -> ratio, for the rows whose engine is not cooppin and whose status is ok.
    """
    mine = {r.controller: r.wall_per_10s for r in rows if r.engine == "cooppin"}
    out = {}
    for r in rows:
        if r.engine == "cooppin" or r.controller not in mine or r.status != "ok":
            continue
        if physics and r.physics_s is None:
            continue
        cost = 10.0 * r.physics_s / r.duration if physics and r.physics_s is not None else r.wall_per_10s
        out[(r.controller, r.setting)] = cost / mine[r.controller]
    return out


def _step_label(dt: float) -> str:
    return f"dt={1e3 * dt:g}ms"


def bench_peer(duration: float = 6.0, repeats: int = 3, steps: Sequence[float] | None = None,
               controllers: Sequence[str] = ("npid", "pid"), on_round=None) -> list[PeerRow]:
    """Time cooppin (full-order plant) and MuJoCo at each step, every controller: medians of interleaved repeats.

    MuJoCo runs :class:`~cooppin.peers.mujoco.MujocoPeer` on the paper's scenario (Case 2), the
    controller called before every ``mj_step``; its models are built before the timing.
    """
    from cooppin.peers.mujoco import DEFAULT_STEPS, MujocoPeer, import_mujoco

    import_mujoco()  # a missing extra is one line, before anything runs
    steps = tuple(DEFAULT_STEPS if steps is None else steps)
    jobs: dict[tuple[str, str, str], Callable[[], Any]] = {}
    for controller in controllers:
        jobs[("cooppin", controller, "full")] = partial(_run_once, controller, "full", duration, "paper", None, None)
    for controller in controllers:
        run = prepare(RunOptions(controller=controller, plant="full", duration=duration))
        for dt in steps:
            peer = MujocoPeer(run, dt)
            jobs[("mujoco", controller, _step_label(dt))] = partial(peer.simulate, duration)
    results = interleaved(jobs, repeats, on_round)
    rows = []
    for (engine, controller, setting), runs in results.items():
        if engine == "cooppin":
            last = runs[-1][1]
            failed = [res.message for _, res, _ in runs if not res.ok]
            rows.append(PeerRow(engine, controller, setting, duration,
                                statistics.median(res.wall_time_s for _, res, _ in runs),
                                int(statistics.median(c[3] for _, _, c in runs)), None,
                                float(np.max(np.abs(last.data["e"]))), failed[-1] if failed else "ok"))
        else:
            failed = [p.message for p in runs if not p.ok]
            rows.append(PeerRow(engine, controller, setting, duration, statistics.median(p.wall_s for p in runs),
                                int(statistics.median(p.steps for p in runs)),
                                statistics.median(p.physics_s for p in runs), runs[-1].max_error,
                                failed[-1] if failed else "ok"))
    return rows


def format_peer(rows: Sequence[PeerRow]) -> str:
    """A plain-text table of :func:`bench_peer`'s rows, with MuJoCo / cooppin per controller.

    ``/cooppin`` is the peer's wall time over cooppin's with the same controller, ``step/cooppin`` the
    peer's time in ``mj_step`` alone over the same; both are left empty for a run that stopped.
    """
    ratios, physics = peer_ratios(rows), peer_ratios(rows, physics=True)
    head = (f"{'engine':<8} {'controller':<10} {'setting':<11} {'sim s':>6} {'wall s':>8} {'wall/10 s':>9} "
            f"{'evals':>7} {'us/eval':>8} {'mj_step/10 s':>12} {'max|e|':>8} {'/cooppin':>8} {'step/cooppin':>12}"
            "  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        step = "" if r.physics_s is None else f"{10.0 * r.physics_s / r.duration:.3f}"
        key = (r.controller, r.setting)
        ratio = f"{ratios[key]:.1f}" if key in ratios else ""
        alone = f"{physics[key]:.2f}" if key in physics else ""
        lines.append(f"{r.engine:<8} {r.controller:<10} {r.setting:<11} {r.duration:>6.2f} {r.wall_s:>8.3f} "
                     f"{r.wall_per_10s:>9.3f} {r.evaluations:>7d} {1e6 * r.wall_s / max(r.evaluations, 1):>8.1f} "
                     f"{step:>12} {r.max_error:>8.4f} {ratio:>8} {alone:>12}  {r.status}")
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
