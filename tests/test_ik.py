"""Inverse kinematics round trips: FK(IK(x)) = x."""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.errors import KinematicsError
from cooppin.model import Arm

HALF_BAR = 0.5  # [m] grasp offset from the payload's centre (docs/design.md)


def case1(t):
    """Paper eq. (99)."""
    x = 0.5 * np.cos(t + 4) / (1 + np.sin(t) ** 2)
    y = 0.5 * np.cos(t) * np.sin(t) / (1 + np.sin(t + 4) * np.sin(t)) + 1.65
    return np.array([x, y, 0.0])


def case2(t):
    """Paper eq. (100)."""
    x = 0.125 * np.sin(11 * t) + 0.125 * np.sin(2 * t)
    y = 0.125 * np.sin(11 * t + 1.6) + 2 + 0.125 * np.sin(2 * t + 1.6)
    return np.array([x, y, 0.0])


def grasp_poses(xo):
    """End-effector poses of arm 1 and arm 2 holding the bar at x_o (docs/design.md)."""
    c, s = np.cos(xo[2]), np.sin(xo[2])
    p1 = np.array([xo[0] - HALF_BAR * c, xo[1] - HALF_BAR * s, xo[2]])
    p2 = np.array([xo[0] + HALF_BAR * c, xo[1] + HALF_BAR * s, xo[2] + np.pi])
    return p1, p2


@pytest.mark.parametrize("traj", [case1, case2], ids=["case1", "case2"])
@pytest.mark.parametrize("branch", [1, -1])
def test_planar_round_trip_along_paper_paths(paper_arms, traj, branch):
    arm1, arm2 = paper_arms
    seeds = [None, None]
    for t in np.linspace(0.0, 2 * np.pi, 400):
        for k, (arm, target) in enumerate(zip((arm1, arm2), grasp_poses(traj(t)))):
            q = arm.ik(target, seed=seeds[k], branch=branch)
            np.testing.assert_allclose(arm.pose(q), target, atol=1e-10)
            assert arm.elbow_branch(q) == branch
            if seeds[k] is not None:  # continuity: no jumps by whole turns
                assert np.max(np.abs(q - seeds[k])) < 0.5
            seeds[k] = q


def test_paper_case2_vector_is_the_outward_solution(paper_arms):
    """docs/design.md: the paper's Case 2 q(0) is exactly consistent with x_od(0)."""
    arm1, arm2 = paper_arms
    p1, p2 = grasp_poses(case2(0.0))
    q1 = arm1.ik(p1, branch=-1)
    q2 = arm2.ik(p2, branch=+1)
    np.testing.assert_allclose(np.concatenate([q1, q2]), [2.5607, -1.9798, -0.5809, 0.5809, 1.9798, 0.5809], atol=1e-4)


def test_paper_case1_vector_holds_the_mirrored_payload(paper_arms):
    """docs/design.md: the paper's Case 1 q(0) puts the payload at -x_od(0)."""
    arm1, arm2 = paper_arms
    q = np.array([-0.2272, -2.2961, 2.5233, -2.5233, 2.2961, 3.3688])
    g1, g2 = arm1.pose(q[:3]), arm2.pose(q[3:])
    centre = 0.5 * (g1[:2] + g2[:2])
    np.testing.assert_allclose(centre, -case1(0.0)[:2], atol=2e-3)


def test_unreachable_pose_is_refused(paper_arms):
    arm1, _ = paper_arms
    with pytest.raises(KinematicsError, match="out of reach"):
        arm1.ik(np.array([10.0, 0.0, 0.0]), branch=1)


def test_seeded_ik_picks_the_nearest_branch(paper_arms):
    arm1, _ = paper_arms
    q_true = np.array([2.5, -1.9, -0.6])
    q = arm1.ik(arm1.pose(q_true), seed=q_true + 0.05)
    np.testing.assert_allclose(q, q_true, atol=1e-9)


@pytest.fixture(scope="module")
def ur5():
    return Arm("ur5", task="spatial", name="ur5")


def test_ur5_numeric_round_trip(ur5, rng):
    solved = 0
    while solved < 25:
        q_true = rng.uniform(-np.pi, np.pi, 6)
        if np.linalg.cond(ur5.jacobian(q_true)) > 1e3:
            continue  # keep away from singular poses
        target = ur5.pose(q_true)
        q = ur5.ik(target, seed=q_true + rng.normal(scale=0.3, size=6))
        err = ur5.task.difference(target, ur5.pose(q))
        assert np.linalg.norm(err) < 1e-9
        solved += 1


def test_ur5_numeric_ik_reports_unreachable(ur5):
    import pinocchio as pin

    far = pin.SE3(np.eye(3), np.array([3.0, 0.0, 0.5]))  # UR5 reaches about 0.85 m
    with pytest.raises(KinematicsError, match="did not converge"):
        ur5.ik(far, max_iter=50)
