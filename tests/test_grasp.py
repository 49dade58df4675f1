"""Grasp algebra, eqs. (10)-(13), (20), (93), for m = 2 and m = 3, planar and spatial."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cooppin.model import PLANAR, SPATIAL
from cooppin.system import Grasp, GraspMap, Payload

H = 1e-6


def planar_map(m):
    if m == 2:  # the paper's bar
        return GraspMap([Grasp((-0.5, 0.0), 0.0), Grasp((0.5, 0.0), np.pi)], PLANAR)
    angles = 2 * np.pi * np.arange(m) / m  # a triangular plate
    return GraspMap([Grasp((0.4 * np.cos(a), 0.4 * np.sin(a)), a + np.pi) for a in angles], PLANAR)


def spatial_map(m):
    return GraspMap(
        [Grasp((0.3 * np.cos(a), 0.3 * np.sin(a), 0.05 * k), (0.1 * k, -0.2, a))
         for k, a in enumerate(np.linspace(0, 5, m))],
        SPATIAL,
    )


def random_pose(task, rng):
    if task is PLANAR:
        return rng.uniform(-2, 2, 3)
    return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))


CASES = [(planar_map, 2), (planar_map, 3), (spatial_map, 2), (spatial_map, 3)]
IDS = ["planar-m2", "planar-m3", "spatial-m2", "spatial-m3"]


@pytest.mark.parametrize("make,m", CASES, ids=IDS)
def test_force_split(make, m, rng):
    gm = make(m)
    for _ in range(20):
        J_o = gm.stacked(random_pose(gm.task, rng))
        pinv = gm.pinv_transpose(J_o)
        np.testing.assert_allclose(J_o.T @ pinv, np.eye(gm.n), atol=1e-12)  # right inverse of J_o^T
        F_e = rng.normal(size=m * gm.n)
        F_o, F_I, F_motion = gm.split(J_o, F_e)
        np.testing.assert_allclose(J_o.T @ F_I, 0.0, atol=1e-12)  # (13)
        np.testing.assert_allclose(F_I + F_motion, F_e, atol=1e-12)  # (12)
        assert abs(F_I @ F_motion) < 1e-10  # orthogonal parts
        N = gm.null_projector(J_o)
        np.testing.assert_allclose(N @ N, N, atol=1e-12)
        assert np.linalg.matrix_rank(N) == (m - 1) * gm.n  # internal-force space


@pytest.mark.parametrize("make,m", CASES, ids=IDS)
def test_grasp_jacobian_and_derivative_by_finite_differences(make, m, rng):
    gm = make(m)
    task = gm.task
    for _ in range(10):
        pose = random_pose(task, rng)
        vel = rng.normal(size=gm.n)
        plus, minus = task.integrate(pose, H * vel), task.integrate(pose, -H * vel)
        # (20): dx_ei = J_oi dx_o, the grippers' velocities by differencing their poses
        for Jo, gp, gm_ in zip(gm.jacobians(pose), gm.gripper_poses(plus), gm.gripper_poses(minus)):
            np.testing.assert_allclose(Jo @ vel, task.difference(gp, gm_) / (2 * H), atol=1e-7)
        fd = [(a - b) / (2 * H) for a, b in zip(gm.jacobians(plus), gm.jacobians(minus))]
        for dJ, ref in zip(gm.jacobian_derivatives(pose, vel), fd):
            np.testing.assert_allclose(dJ, ref, atol=1e-7)


def test_planar_matches_eq93():
    gm = planar_map(2)
    theta = 0.7
    J1, J2 = gm.jacobians(np.array([0.1, 2.0, theta]))
    for J, lever in ((J1, 0.5), (J2, -0.5)):  # l_1l = +0.5, l_2l = -0.5 (docs/design.md)
        expected = np.array([[1, 0, lever * np.sin(theta)], [0, 1, -lever * np.cos(theta)], [0, 0, 1]])
        np.testing.assert_allclose(J, expected, atol=1e-15)


def test_payload_pose_round_trip(rng):
    for make, m in CASES:
        gm = make(m)
        pose = random_pose(gm.task, rng)
        for i, g in enumerate(gm.gripper_poses(pose)):
            back = gm.payload_pose_from_gripper(i, g)
            np.testing.assert_allclose(gm.task.difference(back, pose), 0.0, atol=1e-12)


def test_spatial_payload_euler_and_skew(rng):
    p = Payload(mass=1.5, inertia=(0.02, 0.05, 0.07), gravity=(0, 0, -9.81), size=(0.3, 0.2, 0.1), task=SPATIAL)
    for _ in range(10):
        pose = random_pose(SPATIAL, rng)
        v = rng.normal(size=6)
        Iw = pose.rotation @ np.diag([0.02, 0.05, 0.07]) @ pose.rotation.T
        np.testing.assert_allclose(p.coriolis_matrix(pose, v) @ v, np.r_[0, 0, 0, np.cross(v[3:], Iw @ v[3:])],
                                   atol=1e-12)
        dD = (p.mass_matrix(SPATIAL.integrate(pose, H * v)) - p.mass_matrix(SPATIAL.integrate(pose, -H * v))) / (2 * H)
        N = dD - 2 * p.coriolis_matrix(pose, v)
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7)
    np.testing.assert_allclose(p.gravity_vector(), [0, 0, 1.5 * 9.81, 0, 0, 0])


def test_planar_payload_eq92():
    p = Payload(mass=0.2, inertia=0.1)
    np.testing.assert_allclose(p.mass_matrix(np.zeros(3)), np.diag([0.2, 0.2, 0.1]))
    np.testing.assert_allclose(p.gravity_vector(), [0.0, 0.2 * 9.81, 0.0])
    np.testing.assert_allclose(p.coriolis_matrix(np.zeros(3), np.ones(3)), 0.0)
