"""Structural properties of the arm terms, checked by finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.model import Arm

H = 1e-6  # finite-difference step [rad, s]


@pytest.fixture(scope="module", params=["paper", "ur5"])
def arm(request, paper_arms):
    if request.param == "paper":
        return paper_arms[0]
    return Arm("ur5", task="spatial", name="ur5")


def test_mass_matrix_symmetric_positive_definite(arm, rng):
    for _ in range(50):
        D = arm.mass_matrix(rng.uniform(-np.pi, np.pi, arm.dof))
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        assert np.linalg.eigvalsh(D)[0] > 1e-6


def test_dD_minus_2C_is_skew(arm, rng):
    for _ in range(30):
        q = rng.uniform(-np.pi, np.pi, arm.dof)
        dq = rng.uniform(-2, 2, arm.dof)
        dD = (arm.mass_matrix(q + H * dq) - arm.mass_matrix(q - H * dq)) / (2 * H)
        N = dD - 2 * arm.coriolis_matrix(q, dq)
        scale = max(1.0, np.abs(dD).max())
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7 * scale)
        x = rng.normal(size=arm.dof)
        assert abs(x @ N @ x) < 1e-7 * scale * (x @ x)


def test_jacobian_time_derivative_by_finite_differences(arm, rng):
    for _ in range(30):
        q = rng.uniform(-np.pi, np.pi, arm.dof)
        dq = rng.uniform(-2, 2, arm.dof)
        fd = (arm.jacobian(q + H * dq) - arm.jacobian(q - H * dq)) / (2 * H)
        np.testing.assert_allclose(arm.jacobian_dot(q, dq), fd, atol=1e-7)


def test_jacobian_is_derivative_of_pose(arm, rng):
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, arm.dof)
        dq = rng.uniform(-1, 1, arm.dof)
        fd = arm.task.difference(arm.pose(q + H * dq), arm.pose(q - H * dq)) / (2 * H)
        np.testing.assert_allclose(arm.jacobian(q) @ dq, fd, atol=1e-7)


def test_gravity_is_gradient_of_potential(arm, rng):
    q = rng.uniform(-np.pi, np.pi, arm.dof)
    grad = np.array(
        [(arm.potential_energy(q + H * e) - arm.potential_energy(q - H * e)) / (2 * H) for e in np.eye(arm.dof)]
    )
    np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-6)


def test_kinetic_energy_is_quadratic_form(arm, rng):
    q = rng.uniform(-np.pi, np.pi, arm.dof)
    dq = rng.uniform(-2, 2, arm.dof)
    assert arm.kinetic_energy(q, dq) == pytest.approx(0.5 * dq @ arm.mass_matrix(q) @ dq, rel=1e-12)


def test_two_copies_coexist_and_base_moves_everything(paper_arms):
    arm1, arm2 = paper_arms
    assert set(arm1.joint_names).isdisjoint(arm2.joint_names)
    frames1 = {f.name for f in arm1.model.frames} - {"universe"}
    frames2 = {f.name for f in arm2.model.frames} - {"universe"}
    assert frames1.isdisjoint(frames2)
    q = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(arm2.pose(q)[:2] - arm1.pose(q)[:2], [2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(arm1.mass_matrix(q), arm2.mass_matrix(q), atol=1e-12)
    geom = arm1.visual_model()
    assert geom.ngeoms > 0 and all(g.name.startswith("arm1:") for g in geom.geometryObjects)


def test_rotated_base_rotates_the_task_frame():
    from cooppin.model import placement

    base = placement((0.5, -0.2, 0.0), (0.0, 0.0, 0.4))
    arm = Arm("planar_3r", base=base, name="rot")
    q = np.array([0.2, 0.1, -0.3])
    ref = Arm("planar_3r", name="ref")
    p = ref.pose(q)
    c, s = np.cos(0.4), np.sin(0.4)
    expected = np.array([0.5 + c * p[0] - s * p[1], -0.2 + s * p[0] + c * p[1], p[2] + 0.4])
    np.testing.assert_allclose(arm.pose(q), expected, atol=1e-12)
