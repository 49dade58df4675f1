"""Redundant arms (n_i > n): closed forms of a planar 4R, the null-space term's properties, the
posture-regularised IK, eq. (1) with rectangular J_ei re-derived by check-record, self-motion
drift without the null-space term, and the refusals where square J_ei is assumed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import DATA, REPO, assert_one_line_error, run_cli

from cooppin.control.null_space import NullSpacePosture
from cooppin.errors import DOFMismatch, KinematicsError
from cooppin.model import Arm
from cooppin.model.arm import placement
from cooppin.record.check import check_record
from cooppin.runner import RunOptions, prepare, run_prepared
from cooppin.scenario import build_system, load_scenario

FOUR_R = DATA / "planar_4r.urdf"
LENGTHS = np.array([1.2, 1.2, 1.0, 0.5])  # [m], as written in planar_4r.urdf
BASE = (-1.0, 0.3)  # [m]
#: Start postures of the 4R pair on the paper's Case 2 path (elbows up).
SEEDS = ([1.9, -1.2, -0.6, -0.1], [1.2, 1.2, 0.6, 0.1])


def four_r_closed_form(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose [x, y, theta] and task Jacobian (3 x 4) of the planar 4R at BASE, by hand."""
    angles = np.cumsum(q)
    pose = np.array([BASE[0] + LENGTHS @ np.cos(angles), BASE[1] + LENGTHS @ np.sin(angles), angles[-1]])
    J = np.ones((3, 4))
    for j in range(4):
        J[0, j] = -LENGTHS[j:] @ np.sin(angles[j:])
        J[1, j] = LENGTHS[j:] @ np.cos(angles[j:])
    return pose, J


@pytest.fixture(scope="module")
def four_r() -> Arm:
    return Arm(FOUR_R, ee_frame="ee", base=placement((*BASE, 0.0)), name="a")


@pytest.fixture(scope="module")
def panda() -> Arm:
    return Arm("panda", task="spatial", name="p")


def four_r_scenario(trajectory: dict | None = None, null_kp: float = 25.0, null_kd: float = 10.0):
    """The paper's Case 2 bar, carried by two planar 4R arms (redundant in the planar task)."""
    sc = load_scenario("paper", case="2")
    arms = tuple(dataclasses.replace(a, robot=str(FOUR_R), ee_frame="ee", elbow=None, q_seed=tuple(s),
                                     null_kp=null_kp, null_kd=null_kd) for a, s in zip(sc.arms, SEEDS))
    return dataclasses.replace(sc, arms=arms, disturbance={"kind": "none"},
                               trajectory=trajectory if trajectory is not None else sc.trajectory)


def test_planar_4r_pose_and_jacobian_match_the_closed_form(four_r, rng):
    assert four_r.dof == 4 and four_r.task.dim == 3
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 4)
        pose, J = four_r_closed_form(q)
        np.testing.assert_allclose(four_r.pose(q), pose, atol=1e-12)
        np.testing.assert_allclose(four_r.jacobian(q), J, atol=1e-12)
        # the kinematic null space of the closed-form J is one direction: self-motion
        assert np.linalg.matrix_rank(J) == 3


def test_planar_4r_ik_is_the_posture_closest_to_rest(four_r, rng):
    """Without active limits, min |q - q_rest| on the pose has (I - J^+ J)(q - q_rest) = 0 (closed form)."""
    rest = np.array([1.5, -1.0, -0.5, 0.2])
    target, _ = four_r_closed_form(rest + rng.uniform(-0.2, 0.2, 4))
    q = four_r.ik(target, rest=rest)
    pose, J = four_r_closed_form(q)
    np.testing.assert_allclose(pose, target, atol=1e-9)
    null = np.eye(4) - np.linalg.pinv(J) @ J
    np.testing.assert_allclose(null @ (q - rest), 0.0, atol=1e-8)
    np.testing.assert_array_equal(q, four_r.ik(target, rest=rest))  # deterministic
    # from the joint-limit centres (the straight, singular arm) too
    np.testing.assert_allclose(four_r_closed_form(four_r.ik(target))[0], target, atol=1e-9)


def test_panda_ik_within_limits_and_deterministic(panda):
    target = panda.pose(np.array([0.3, 0.2, -0.1, -2.0, 0.1, 2.2, 0.5]))
    q1, q2 = panda.ik(target), panda.ik(target)
    np.testing.assert_array_equal(q1, q2)
    assert np.all(q1 >= panda.lower) and np.all(q1 <= panda.upper)
    assert np.linalg.norm(panda.task.difference(target, panda.pose(q1))) < 1e-9


def test_unreachable_redundant_ik_names_the_arm_and_the_residual(panda):
    far = panda.pose(np.zeros(7))
    far = panda.task.integrate(far, np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(KinematicsError, match=r"^p: IK of the redundant arm did not reach .* residual task error"):
        panda.ik(far)


@pytest.mark.parametrize("which", ["four_r", "panda"])
def test_null_space_torque_makes_no_end_effector_acceleration(which, four_r, panda, rng):
    """J D^-1 (I - J^T Jbar^T) = 0 to 1e-9: the term cannot change a grasp wrench; and it is a projector."""
    arm = four_r if which == "four_r" else panda
    system = type("S", (), {"arms": (arm,), "n": arm.task.dim, "joint_slices": (slice(0, arm.dof),)})()
    term = NullSpacePosture(system, [np.zeros(arm.dof)], [25.0], [10.0])  # type: ignore[arg-type]
    for _ in range(3):
        q = np.clip(rng.uniform(-1.5, 1.5, arm.dof), arm.lower, arm.upper)
        P = term.projector(0, q)
        J, D = arm.jacobian(q), arm.mass_matrix(q)
        JDinv = J @ np.linalg.inv(D)
        assert np.abs(JDinv @ P).max() <= 1e-9 * np.abs(JDinv).max()
        np.testing.assert_allclose(P @ P, P, atol=1e-9)
        tau = term.torque(q, rng.normal(size=arm.dof))
        assert np.linalg.norm(tau) > 1e-3  # not trivially zero
        assert np.abs(JDinv @ tau).max() <= 1e-9 * np.abs(JDinv).max() * np.abs(tau).max()


@pytest.fixture(scope="module")
def four_r_record(tmp_path_factory):
    out = tmp_path_factory.mktemp("four_r") / "run"
    run = prepare(RunOptions(scenario=four_r_scenario(), controller="pid", duration=1.0))
    _, result, summary = run_prepared(run, out=out, progress=False)
    return run, result, summary, out


def test_planar_4r_pair_runs_and_check_record_rederives_eq1(four_r_record):
    run, result, summary, out = four_r_record
    assert summary["status"] == "ok" and summary["layout"]["dofs"] == [4, 4]
    assert summary["controller"]["null_space"]["arm1"]["null_kp"] == [25.0] * 4
    np.testing.assert_allclose(summary["initial"]["q0"][:4], run.initial.q0[0])
    worst = check_record(out)
    # eq. (9) takes each F_ei at its grasp point; the Pinocchio plant's weld force acts at the end
    # effector, a closure gap (1.5e-8 m here) away: the moment differs by the gap times the force
    assert worst["eq1"] < 1e-9 and worst["eq9"] < 1e-7 and worst["closure"] < 1e-6, worst


def test_null_space_term_leaves_the_wrench_and_payload_acceleration(four_r_record):
    """At logged states, tau_null changes neither F_e (B tau_null = 0) nor the payload's acceleration."""
    run, result, _, _ = four_r_record
    plant, term, s = run.plant, run.controller.null_space, run.system
    assert term is not None and term.active
    for k in (10, 100, 199):
        q, dq = result.data["q"][k], result.data["dq"][k]
        state = plant.initial_state(s.split_joints(q), s.task.from_vector(result.data["xo"][k]),
                                    result.data["dxo"][k])
        state[plant._idq] = dq
        prep = plant.prepare(0.0, state)
        tau = term.torque(q, dq)
        zero = np.zeros(s.N)
        scale = np.abs(prep.force_gain).max() * np.abs(tau).max()
        assert np.abs(prep.forces(tau) - prep.forces(zero)).max() <= 1e-9 * scale
        dv = prep.derivative(tau) - prep.derivative(zero)
        assert np.abs(dv[plant._iv]).max() <= 1e-9 * max(1.0, np.abs(dv).max())


def self_motion(null_kp: float, null_kd: float) -> float:
    """Largest joint motion of arm 1 [rad] while the payload is held still at x_od(0) for 2 s."""
    x0 = load_scenario("paper", case="2")
    start = prepare(RunOptions(scenario=four_r_scenario(), duration=0.01)).initial.pose0
    sc = four_r_scenario({"kind": "constant", "value": list(np.asarray(start, dtype=float))}, null_kp, null_kd)
    assert x0.task == sc.task
    run, result, summary = run_prepared(prepare(RunOptions(scenario=sc, controller="pid", duration=2.0)),
                                        progress=False)
    assert summary["status"] == "ok"
    q = result.data["q"][:, :4]
    return float(np.abs(q - q[0]).max())


def test_self_motion_drifts_without_the_null_space_term_and_stays_bounded_with_it():
    free, held = self_motion(0.0, 0.0), self_motion(25.0, 10.0)
    assert free > 0.05, free  # gravity moves the elbows through the null space
    assert held < free / 10, (held, free)


# ------------------------------------------------------------------ refusals, each one line


def test_reduced_plant_and_check_gains_refuse_redundant_arms():
    from cooppin.plants import ReducedPlant

    system = build_system(four_r_scenario())
    with pytest.raises(DOFMismatch, match="Assumption 1"):
        ReducedPlant(system)
    assert_one_line_error(run_cli("simulate", "--scenario", "two_panda", "--plant", "reduced", "--duration", "0.1"),
                          "arm left has 7 joints for a 6-D task (redundant)", "Assumption 1", "--plant full")
    assert_one_line_error(run_cli("check-gains", "--scenario", "two_panda"),
                          "check-gains", "Assumption 1")


@pytest.mark.parametrize("args, needles", [
    (("describe", "ur5"), ("not planar", "--task spatial")),
    (("describe", str(DATA / "two_link.urdf"), "--frame", "ee"), ("too few joints", "has 2 joints")),
    (("describe", "so101", "--task", "spatial"), ("too few joints", "has 5 joints", "needs at least 6")),
], ids=["six-joints-planar", "two-joints", "so101"])
def test_describe_tells_too_few_from_the_wrong_task(args, needles):
    proc = run_cli(*args)
    assert_one_line_error(proc, *needles)
    assert "inertia" not in proc.stderr and "non-redundant" not in proc.stderr


#: The left arm's first lines in two_panda.toml, where a test adds a key.
LEFT = 'ee_frame = "panda_hand"\nbase_xyz = [0.0, -0.65'


def _add(line: str) -> str:
    return LEFT.replace("\nbase_xyz", f"\n{line}\nbase_xyz")


def _two_panda(tmp_path, old: str, new: str):
    text = (REPO / "scenarios" / "two_panda.toml").read_text()
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


@pytest.mark.parametrize("old, new, needles", [
    ("base_xyz = [0.0, -0.65, 0.0]", "base_xyz = [0.0, -3.0, 0.0]",
     ("unreachable start", "left: IK of the redundant arm", "residual task error")),
    ("null_kp = 25.0", "null_kp = -1.0",
     ("null_kp",)),
    (LEFT, _add('root = "nowhere"'), ("no frame named 'nowhere'",)),
    (LEFT, _add("locked = { elbow = 1.0 }"), ("no joint 'elbow' to lock",)),
    (LEFT, _add("locked = { panda_joint4 = 1.0 }"), ("'panda_joint4' is on the arm's chain",)),
    (LEFT, _add('tip = "panda_link7"'), ("name two end effectors",)),
], ids=["unreachable", "negative-gain", "unknown-root", "unknown-locked", "chain-locked", "two-tips"])
def test_bad_redundant_scenarios_are_one_line(tmp_path, old, new, needles):
    assert_one_line_error(run_cli("simulate", "--scenario", _two_panda(tmp_path, old, new), "--duration", "0.05"),
                          *needles)
