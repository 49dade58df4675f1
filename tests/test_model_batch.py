"""The nominal model a controller may query, batched: equal row by row to its one-state path.

A controller with ``supports_batch = True`` receives a batch of states; ``model.terms``,
``model.response``, ``model.joint_velocities`` and ``ClosedChainTerms.inverse_dynamics``
take it whole. Each is held here to the one-state computation, and the example
computed-torque controller to the same controller evaluated once per state.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cooppin import RunOptions, prepare, simulate
from cooppin.errors import OptionError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def states():
    """Measurements of seven states near the paper's start (the plant's own, so the chain is closed)."""
    run = prepare(RunOptions(scenario="three_arms", duration=0.1))
    rng = np.random.default_rng(7)
    ic = run.initial
    y0 = run.plant.initial_state(ic.q0, ic.pose0, ic.velocity0)
    ys = y0 + 1e-3 * rng.standard_normal((7, y0.size))
    meas = [run.plant.prepare(0.0, y).measurement for y in ys]
    q, pose, v = (np.array([getattr(m, f) for m in meas]) for f in ("q", "pose", "velocity"))
    return run.nominal, q, pose, v, rng


def test_terms_of_a_batch_equal_each_state(states):
    system, q, pose, v, rng = states
    tau_d = rng.normal(0, 1, system.N)
    batch = system.terms(q, pose, v, tau_d=tau_d)
    for k in range(len(v)):
        one = system.terms(q[k], pose[k], v[k], tau_d=tau_d)
        for name in ("M_c", "C_c", "G_c", "J_o", "D_o", "C_o", "G_o"):
            np.testing.assert_allclose(getattr(batch, name)[k], getattr(one, name), rtol=1e-12, atol=1e-12,
                                       err_msg=name)
        for name in ("q", "dq", "J_oi", "dJ_oi", "A", "dA"):
            for part_b, part in zip(getattr(batch, name), getattr(one, name)):
                np.testing.assert_allclose(part_b[k], part, rtol=1e-12, atol=1e-12, err_msg=name)
        for arm_b, arm in zip(batch.arms, one.arms):
            np.testing.assert_allclose(arm_b.D[k], arm.D, rtol=1e-12, atol=1e-12)
        ddx = rng.normal(0, 1, system.n)
        np.testing.assert_allclose(batch.inverse_dynamics(ddx, v)[k], one.inverse_dynamics(ddx, v[k]),
                                   rtol=1e-12, atol=1e-12)


def test_response_and_joint_velocities_of_a_batch_equal_each_state(states):
    system, q, pose, v, rng = states
    tau = rng.normal(0, 5, (len(v), system.N))
    batch = system.response(system.terms(q, pose, v), v, tau)
    dq_batch = system.joint_velocities(q, pose, v)
    for k in range(len(v)):
        one = system.response(system.terms(q[k], pose[k], v[k]), v[k], tau[k])
        for name in ("ddx_o", "F_e", "F_I", "F_o"):
            np.testing.assert_allclose(getattr(batch, name)[k], getattr(one, name), rtol=1e-10, atol=1e-10,
                                       err_msg=name)
        # independent of the response: eq. (25) itself, M_c ddx_o + C_c dx_o + G_c = u
        t = system.terms(q[k], pose[k], v[k])
        np.testing.assert_allclose(t.inverse_dynamics(one.ddx_o, v[k]), t.u(system.split_joints(tau[k])),
                                   rtol=1e-10, atol=1e-10)
        for part_b, part in zip(dq_batch, system.joint_velocities(q[k], pose[k], v[k])):
            np.testing.assert_allclose(part_b[k], part, rtol=1e-12, atol=1e-12)


def test_a_batch_of_mismatched_shapes_is_one_line(states):
    system, q, pose, v, _ = states
    with pytest.raises(OptionError, match="a batch needs q of"):
        system.terms(q[:3], pose, v)


def test_the_computed_torque_example_batches_and_equals_its_per_state_run():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from custom_controller import ComputedTorque
    finally:
        sys.path.remove(str(ROOT / "examples"))

    class PerState(ComputedTorque):
        supports_batch = False

    runs = {cls: simulate(RunOptions(controller=cls, duration=0.3)) for cls in (ComputedTorque, PerState)}
    (_, batched, info_b), (_, per_state, info_s) = runs[ComputedTorque], runs[PerState]
    assert info_b["batching"] == "vectorised: plant and controller" and "per_state" not in batched.extra
    assert per_state.extra["per_state"]["states"] > 0 and "evaluated per state" in info_s["batching"]
    for key in ("ISE", "IAE", "ITAE"):
        np.testing.assert_allclose(info_b["metrics"][key], info_s["metrics"][key], rtol=1e-6)


def test_simulate_says_in_one_line_when_a_controller_runs_per_state(tmp_path):
    path = tmp_path / "slow.py"
    path.write_text("from cooppin import Controller\n\n\nclass Slow(Controller):\n"
                    "    def law(self, meas, ref, z):\n        e, de = self.tracking_error(meas, ref)\n"
                    "        return self.object_law(meas, ref, 800.0 * e + 200.0 * de, force_ki=100.0)\n")
    proc = subprocess.run([sys.executable, "-m", "cooppin", "simulate", "--controller", f"{path}:Slow",
                           "--duration", "0.2"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    notes = [line for line in proc.stderr.splitlines() if "once per state" in line]
    assert len(notes) == 1
    assert notes[0].startswith("cooppin: note: controller 'Slow' ran once per state of each batch (")
    assert "it does not set supports_batch" in notes[0]
