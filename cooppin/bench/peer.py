"""``cooppin bench --peer mujoco``: cooppin against MuJoCo on the same closed chain and controller.

cooppin's default configuration, and MuJoCo (:mod:`cooppin.peers.mujoco`, the optional
``[bench]`` extra) at fixed steps, interleaved in one process.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from cooppin.bench.runs import interleaved, run_once
from cooppin.plants import DEFAULT_PLANT
from cooppin.runner import RunOptions, prepare


@dataclass(frozen=True)
class PeerRow:
    """Median wall time of one engine and configuration.

    Attributes:
        engine: ``"cooppin"`` or ``"mujoco"``.
        controller: The controller (the same Python object-space law in both engines).
        setting: cooppin's plant (``"pinocchio"``) or MuJoCo's step (``"dt=0.1ms"``).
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
               controllers: Sequence[str] = ("npid", "pid"), on_round: Callable[[int], None] | None = None,
               plant: str = DEFAULT_PLANT) -> list[PeerRow]:
    """Time cooppin (on ``plant``) and MuJoCo at each step, every controller: medians of interleaved repeats.

    MuJoCo runs :class:`~cooppin.peers.mujoco.MujocoPeer` on the paper's scenario (Case 2), the
    controller called before every ``mj_step``; its models are built before the timing.

    Args:
        duration: Simulated time per run [s].
        repeats: Rounds.
        steps: MuJoCo's time steps [s] (None: the peer's defaults).
        controllers: The controllers' names.
        on_round: Called with k after round k.
        plant: cooppin's plant.
    """
    from cooppin.peers.mujoco import DEFAULT_STEPS, MujocoPeer, import_mujoco

    import_mujoco()  # a missing extra is one line, before anything runs
    steps = tuple(DEFAULT_STEPS if steps is None else steps)
    jobs: dict[tuple[str, str, str], Callable[[], Any]] = {}
    for controller in controllers:
        jobs[("cooppin", controller, plant)] = partial(run_once, controller, plant, duration, "paper", None, None)
    for controller in controllers:
        run = prepare(RunOptions(controller=controller, plant=plant, duration=duration))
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
