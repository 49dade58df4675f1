"""``cooppin bench --arms``: the m-arm ring scenarios close and run; the scaling rows' arithmetic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import run_cli

from cooppin.bench import BenchRow, format_scaling, interleaved, ring_scenario, scaling_rows
from cooppin.runner import RunOptions, prepare


@pytest.mark.parametrize("m", [2, 3, 4, 6])
def test_ring_scenario_closes_the_chain_and_runs(m):
    sc = ring_scenario(m)
    assert len(sc.arms) == m and sc.source is None
    run = prepare(RunOptions(scenario=sc, duration=0.05))  # the default controller (npid), full-order plant
    system, ic = run.system, run.initial
    gaps = system.closure_errors(list(ic.q0), ic.pose0)
    assert np.max(np.abs(gaps)) < 1e-9
    # the bases are evenly spaced on one circle about (0, 2), every grasp on the rim pointing at the centre
    bases = np.array([a.base_xyz[:2] for a in sc.arms]) - (0.0, 2.0)
    assert np.allclose(np.linalg.norm(bases, axis=1), 3.25)
    angles = np.sort(np.mod(np.arctan2(bases[:, 1], bases[:, 0]), 2 * math.pi))
    assert np.allclose(np.diff(np.r_[angles, angles[0] + 2 * math.pi]), 2 * math.pi / m)
    for a in sc.arms:
        grasp = np.array(a.grasp_xyz[:2])
        assert math.isclose(np.linalg.norm(grasp), 0.5)
        yaw = a.grasp_rpy[2]
        assert np.allclose((math.cos(yaw), math.sin(yaw)), -grasp / 0.5)  # the gripper's x axis: to the centre
    result = run.run(progress=False)
    assert result.ok, result.message
    assert result.t[-1] == pytest.approx(0.05)
    assert result.max_closure_position < 1e-6


def _row(controller: str, wall: float, states: int, duration: float = 6.0) -> BenchRow:
    return BenchRow(controller, "full", duration, wall, states, 0, 1201, states, duration / wall, 0.01, "ok")


def test_scaling_rows_arithmetic_on_fake_timings():
    rows = {
        2: [_row("npid", 1.0, 5000), _row("pid", 0.5, 3000)],
        3: [_row("npid", 3.0, 10000), _row("pid", 0.6, 3000)],
        6: [_row("npid", 2.4, 6000, duration=2.0), _row("pid", 1.2, 4500)],
    }
    out = scaling_rows(rows)
    assert [(s.row.controller, s.arms) for s in out] == [("npid", 2), ("npid", 3), ("npid", 6),
                                                          ("pid", 2), ("pid", 3), ("pid", 6)]
    by = {(s.row.controller, s.arms): s for s in out}
    first = by["npid", 2]
    assert first.cost_ratio == pytest.approx(1.0) and first.linear_ratio == 1.0 and first.linear
    s = by["npid", 3]  # 3 s per 6 s against 1 s per 6 s
    assert s.wall_per_s == pytest.approx(0.5)
    assert s.cost_ratio == pytest.approx(3.0) and s.linear_ratio == pytest.approx(1.5) and not s.linear
    assert s.states_ratio == pytest.approx(2.0)
    assert s.us_ratio == pytest.approx((1e6 * 3.0 / 10000) / (1e6 * 1.0 / 5000))
    s = by["npid", 6]  # 2.4 s per 2 s simulated = 1.2 s/s against 1/6 s/s: per simulated second, not per run
    assert s.wall_per_s == pytest.approx(1.2)
    assert s.cost_ratio == pytest.approx(7.2) and s.linear_ratio == pytest.approx(3.0)
    assert s.states_ratio == pytest.approx((6000 / 2.0) / (5000 / 6.0))
    s = by["pid", 6]
    assert s.cost_ratio == pytest.approx(2.4) and s.linear_ratio == pytest.approx(3.0) and s.linear
    assert by["pid", 3].cost_ratio == pytest.approx(1.2) and by["pid", 3].linear
    table = format_scaling(out)
    assert len(table.splitlines()) == 2 + 6
    line = next(x for x in table.splitlines() if x.split()[:2] == ["6", "npid"])
    assert "7.20" in line and "3.00" in line and "NO" in line


def test_interleaved_runs_every_job_once_per_round_in_order():
    calls = []
    jobs = {key: (lambda k=key: calls.append(k) or len(calls)) for key in ("a", "b", "c")}
    rounds = []
    out = interleaved(jobs, 3, on_round=rounds.append)
    assert calls == ["a", "b", "c"] * 3
    assert rounds == [0, 1, 2]
    assert out == {"a": [1, 4, 7], "b": [2, 5, 8], "c": [3, 6, 9]}


def test_bench_arms_command():
    proc = run_cli("bench", "--arms", "2,3", "--duration", "0.05", "--repeats", "1", "--controllers", "pid")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split()[:3] == ["arms", "controller", "plant"]
    assert [x.split()[:3] for x in lines[2:]] == [["2", "pid", "pinocchio"], ["3", "pid", "pinocchio"]]
    assert all(x.rstrip().endswith("ok") for x in lines[2:])
