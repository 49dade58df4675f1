"""The closed-chain model (25): Properties 1 and 2, energy, and the force split."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import states_along

H = 1e-6  # [s] finite-difference step along the path


@pytest.fixture(params=["1", "2"], ids=["case1", "case2"])
def case(request, paper_setup):
    return paper_setup[request.param]


def test_Mc_symmetric_positive_definite(case):
    _, system, traj, ic = case
    for _, q, x, dx, _ in states_along(system, traj, np.linspace(0, 6, 60), branches=ic.branches):
        M = system.terms(q, x, dx).M_c
        np.testing.assert_allclose(M, M.T, atol=1e-10)
        assert np.linalg.eigvalsh(M)[0] > 1e-3


def test_property2_skew_symmetry(case, rng):
    """zeta^T (dM_c/dt - 2 C_c) zeta = 0, dM_c/dt by central differences along dx_o."""
    _, system, traj, ic = case
    for _, q, x, dx, _ in states_along(system, traj, np.linspace(0, 6, 40), branches=ic.branches):
        dx = dx + rng.normal(scale=0.3, size=3)  # any velocity, not only the desired one
        qp = system.joint_positions(x + H * dx, seeds=q, branches=ic.branches)
        qm = system.joint_positions(x - H * dx, seeds=q, branches=ic.branches)
        dM = (system.terms(qp, x + H * dx, dx).M_c - system.terms(qm, x - H * dx, dx).M_c) / (2 * H)
        N = dM - 2 * system.terms(q, x, dx).C_c
        scale = np.abs(dM).max() + 1.0
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * scale)
        for zeta in rng.normal(size=(5, 3)):
            assert abs(zeta @ N @ zeta) < 1e-6 * scale * (zeta @ zeta)


def test_kinetic_energy_in_object_space(case, rng):
    """1/2 dx_o^T M_c dx_o = arms' kinetic energy (Pinocchio) + payload's."""
    _, system, traj, ic = case
    for _, q, x, dx, _ in states_along(system, traj, np.linspace(0, 6, 30), branches=ic.branches):
        dx = dx + rng.normal(scale=0.5, size=3)
        terms = system.terms(q, x, dx)
        object_space = 0.5 * dx @ terms.M_c @ dx
        joint_space = system.kinetic_energy(q, terms.dq, x, dx)
        assert object_space == pytest.approx(joint_space, rel=1e-10)


def test_joint_accelerations_eq23_by_finite_differences(case):
    _, system, traj, ic = case
    path = states_along(system, traj, [1.3 - H, 1.3, 1.3 + H], branches=ic.branches)
    dqs = [np.concatenate(system.joint_velocities(q, x, dx)) for _, q, x, dx, _ in path]
    _, q, x, dx, ddx = path[1]
    terms = system.terms(q, x, dx)
    ddq = np.concatenate([A @ ddx + dA @ dx for A, dA in zip(terms.A, terms.dA)])
    np.testing.assert_allclose(ddq, (dqs[2] - dqs[0]) / (2 * H), atol=1e-5)


def test_response_satisfies_eqs_1_9_11_12_14(case, rng):
    _, system, traj, ic = case
    for _, q, x, dx, _ in states_along(system, traj, np.linspace(0, 6, 10), branches=ic.branches):
        tau = rng.normal(scale=20.0, size=system.N)
        tau_d = rng.normal(scale=2.0, size=system.N)
        terms = system.terms(q, x, dx, tau_d)
        r = system.response(terms, dx, tau, tau_d)
        p = system.payload
        # (9) with (11): the payload moves under F_o = J_o^T F_e.
        F_o = p.mass_matrix(x) @ r.ddx_o + p.coriolis_matrix(x, dx) @ dx + p.gravity_vector(x)
        np.testing.assert_allclose(terms.J_o.T @ r.F_e, F_o, atol=1e-9)
        # (1) for every arm, with Pinocchio's terms at (q_i, dq_i).
        for arm, qi, dqi, ddqi, ti, tdi, sl in zip(
            system.arms, q, terms.dq, r.ddq, system.split_joints(tau), system.split_joints(tau_d), system.joint_slices
        ):
            lhs = arm.mass_matrix(qi) @ ddqi + arm.coriolis_matrix(qi, dqi) @ dqi + arm.gravity(qi)
            lhs += arm.jacobian(qi).T @ r.F_e[sl.start : sl.stop]
            np.testing.assert_allclose(lhs, ti + tdi, atol=1e-9)
        # (13), (12), (14)
        np.testing.assert_allclose(terms.J_o.T @ r.F_I, 0.0, atol=1e-9)
        pinv = system.grasps.pinv_transpose(terms.J_o)
        np.testing.assert_allclose(r.F_e, r.F_I + pinv @ F_o, atol=1e-9)


def test_matrix_and_stacked_forms_of_eq25_agree(case, rng):
    """terms() builds C_c and G_c as matrices from each arm's Pinocchio terms; the reduced plant's
    hot path forms C_c dx_o + G_c from the stacked model without them. Both go through
    object_space_dynamics for M_c; the right sides must agree too."""
    from cooppin.system.cooperative import object_space_dynamics, velocity_map

    _, system, traj, ic = case
    p = system.payload
    for _, q, x, dx, _ in states_along(system, traj, np.linspace(0, 6, 8), branches=ic.branches):
        tau_d = rng.normal(scale=2.0, size=system.N)
        terms = system.terms(q, x, dx, tau_d)
        qq = np.concatenate(q)
        D, J, _ = system.stack.positions(qq, with_poses=False)
        J_o, dJ_o, _ = system.grasps.stacked_kinematics(np.asarray(x, dtype=float), dx)
        Jinv, A, dq = velocity_map(J, J_o, dx)
        h, dJdq = system.stack.rates(qq, dq)
        bias_o = p.coriolis_matrix(x, dx) @ dx + p.gravity_vector(x)
        dyn = object_space_dynamics(Jinv, A, dq, D, h, dJdq, dJ_o, dx, tau_d, p.mass_matrix(x), bias_o)
        scale = np.abs(terms.M_c).max()
        np.testing.assert_allclose(dyn.M_c, terms.M_c, rtol=0, atol=1e-12 * scale)
        rhs = terms.C_c @ dx + terms.G_c
        np.testing.assert_allclose(-dyn.rhs0, rhs, rtol=0, atol=1e-11 * max(1.0, np.abs(rhs).max()))
