"""``cooppin bench --peer mujoco``: MuJoCo's model is cooppin's system, and tracks as cooppin does.

mujoco comes with the test extra (``cooppin[bench]``), so nothing here is skipped.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import run_cli

from cooppin.bench import PeerRow, bench_peer, format_peer, peer_ratios
from cooppin.peers.mujoco import MujocoPeer, agreement, mjcf
from cooppin.runner import prepare


@pytest.fixture(scope="module")
def pid_run():
    return prepare(controller="pid", duration=1.0)  # the paper's scenario, Case 2, full-order plant


def test_mjcf_has_cooppin_masses_inertias_and_closed_start(pid_run):
    peer = MujocoPeer(pid_run, dt=1e-4)
    model, data = peer.model, peer.data
    assert model.nv == 6 + 3 and model.neq == 2  # six arm hinges, the payload's x, y, theta; two welds
    assert list(model.eq_type) == [mujoco.mjtEq.mjEQ_WELD] * 2
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT  # contacts disabled
    assert np.allclose(model.opt.gravity, (0.0, -9.81, 0.0))
    assert model.opt.timestep == 1e-4
    peer.reset()
    gap, angle = peer.closure_gaps()
    assert gap < 1e-12 and angle < 1e-12  # cooppin's q(0) closes MuJoCo's welds too
    assert data.nefc == 12 and np.max(np.abs(data.efc_pos)) < 1e-12  # and the welds themselves see no error
    # The arms' mass matrices are cooppin's D_i(q0); the payload's is diag(m_o, m_o, I_o).
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)
    except TypeError:  # older MuJoCo: (model, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    system, q0 = pid_run.system, pid_run.initial.q0
    for k, arm in enumerate(system.arms):
        block = M[3 * k:3 * k + 3, 3 * k:3 * k + 3]
        assert np.allclose(block, arm.mass_matrix(q0[k]), atol=1e-12)
    assert np.allclose(M[6:, 6:], np.diag([0.2, 0.2, 0.1]), atol=1e-12)
    assert np.allclose(M[:6, 6:], 0.0)
    xml = mjcf(pid_run)
    assert xml.count("<weld ") == 2 and 'contact="disable"' in xml


def test_mujoco_tracks_as_cooppin_does(pid_run):
    """Linear PID, the paper's gains, Case 2, 1 s: the same max |e| within 20 %, the welds hold within mm."""
    a = agreement(pid_run, duration=1.0, dt=1e-4)
    assert a.cooppin_max_error > 0.01  # the start transient: a comparison of something
    assert a.relative_difference < 0.2, a
    assert a.max_difference < 0.2 * a.cooppin_max_error, a
    assert a.gap_position < 5e-3 and a.gap_angle < 1e-2, a  # soft welds: a few mm, a few mrad
    assert a.cooppin_gap < 1e-5, a


def test_peer_rows_and_ratios():
    rows = [PeerRow("cooppin", "npid", "full", 6.0, 0.6, 6000, None, 0.003, "ok"),
            PeerRow("cooppin", "pid", "full", 6.0, 0.3, 3000, None, 0.05, "ok"),
            PeerRow("mujoco", "npid", "dt=0.1ms", 6.0, 12.0, 60000, 1.2, 0.003, "ok"),
            PeerRow("mujoco", "pid", "dt=1ms", 2.0, 0.5, 2000, 0.05, 0.05, "ok"),
            PeerRow("mujoco", "npid", "dt=1ms", 6.0, 0.01, 25, 0.001, 11.6, "diverged at t = 0.025 s")]
    assert rows[0].wall_per_10s == pytest.approx(1.0)
    ratios = peer_ratios(rows)  # 20 s per 10 s over 1 s; 2.5 s per 10 s over 0.5 s; the diverged run left out
    assert ratios == {("npid", "dt=0.1ms"): pytest.approx(20.0), ("pid", "dt=1ms"): pytest.approx(5.0)}
    physics = peer_ratios(rows, physics=True)  # 2 s of mj_step per 10 s over 1 s; 0.25 s over 0.5 s
    assert physics == {("npid", "dt=0.1ms"): pytest.approx(2.0), ("pid", "dt=1ms"): pytest.approx(0.5)}
    lines = format_peer(rows).splitlines()
    assert lines[2 + 2].split()[-3:] == ["20.0", "2.00", "ok"]
    assert lines[2 + 3].split()[-3:] == ["5.0", "0.50", "ok"]
    columns, status = lines[2 + 4].split("  diverged")
    assert columns.split()[-2:] == ["0.002", "11.6000"]  # mj_step per 10 s, max|e|, and no ratios after them
    assert status == " at t = 0.025 s"


def test_bench_peer_runs_both_engines_interleaved():
    rows = bench_peer(duration=0.05, repeats=1, steps=(5e-4,), controllers=("pid",))
    assert [(r.engine, r.controller, r.setting) for r in rows] == [("cooppin", "pid", "pinocchio"),
                                                                  ("mujoco", "pid", "dt=0.5ms")]
    assert all(r.status == "ok" for r in rows)
    assert rows[1].evaluations == 100 and 0 < rows[1].physics_s < rows[1].wall_s


def test_bench_peer_command():
    proc = run_cli("bench", "--peer", "mujoco", "--duration", "0.05", "--repeats", "1", "--peer-dt", "1e-3")
    assert proc.returncode == 0, proc.stderr
    engines = [line.split()[:3] for line in proc.stdout.splitlines()[2:6]]
    assert engines == [["cooppin", "npid", "pinocchio"], ["cooppin", "pid", "pinocchio"], ["mujoco", "npid", "dt=1ms"],
                       ["mujoco", "pid", "dt=1ms"]]
