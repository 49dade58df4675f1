"""The bounds take eq. (25) from the closed chain: the same numbers as the per-arm assembly they used to write.

:func:`cooppin.theory.tube.pose_sample` reads M_c, G_c and the C_c basis from
:meth:`CooperativeSystem.terms`; until issue 26 it summed ``A_i^T D_i A_i``,
``A_i^T G_i`` and ``A_i^T (D_i dA_i + C_i A_i)`` over the arms itself. That
formulation is kept here (``_per_arm_assembly``) as the reference: both must agree
to round-off, on a planar task (one batch of states) and a spatial one (state by state).
"""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.linalg import solve

REL = 1e-12


@pytest.fixture(scope="module", params=[("paper", 2), ("three_arms", None), ("two_ur5", None)],
                ids=["paper", "three_arms", "two_ur5"])
def case(request):
    from cooppin.scenario import build_system, build_trajectory, initial_condition, load_scenario

    name, number = request.param
    sc = load_scenario(name, case=number) if number else load_scenario(name)
    system = build_system(sc)
    trajectory = build_trajectory(sc)
    initial = initial_condition(sc, system, trajectory)
    task = system.task
    x, _, _ = trajectory.sample(0.2)
    offset = np.linspace(0.004, -0.006, task.dim) * np.r_[np.ones(task.position_dims), 2 * np.ones(task.angle_dims)]
    pose = task.integrate(task.from_vector(x), offset)
    q = system.joint_positions(pose, seeds=initial.q0, branches=initial.branches)
    return system, pose, q


def _per_arm_assembly(system, pose, q):
    """M_c, G_c (tau_d = 0), the C_c basis and the dJ_o basis as ``pose_sample`` assembled them before issue 26."""
    n = system.n
    payload, grasps = system.payload, system.grasps
    eye = np.eye(n)
    J_oi = grasps.jacobians(pose)
    dJo = np.array([grasps.jacobian_derivatives(pose, eye[k]) for k in range(n)])
    M_c = payload.mass_matrix(pose).copy()
    Co_basis = np.array([payload.coriolis_matrix(pose, eye[k]) for k in range(n)])
    Cc_basis = Co_basis.copy()
    Gc0 = payload.gravity_vector(pose).copy()
    for i, (arm, qi, Jo) in enumerate(zip(system.arms, q, J_oi)):
        ni = arm.dof
        terms = [arm.terms(qi, np.eye(ni)[j]) for j in range(ni)]
        D, G, J = terms[0].D, terms[0].G, terms[0].J
        Cb = np.array([tj.C for tj in terms])
        dJb = np.array([tj.dJ for tj in terms])
        A = solve(J, Jo)
        M_c += A.T @ D @ A
        Gc0 += A.T @ G
        Cs = (A.T @ Cb.reshape(ni, -1)).reshape(n, ni, ni)
        dJs = (A.T @ dJb.reshape(ni, -1)).reshape(n, n, ni)
        rhs = dJo[:, i] - dJs @ A
        dA = solve(J, rhs.transpose(1, 0, 2).reshape(n, n * n)).reshape(ni, n, n).transpose(1, 0, 2)
        Cc_basis += A.T @ (D @ dA + Cs @ A)
    return M_c, Gc0, Cc_basis, Co_basis, dJo.reshape(n, -1, n)


def _close(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    scale = max(float(np.max(np.abs(b))), 1e-300)
    assert float(np.max(np.abs(a - b))) <= REL * scale


def test_pose_sample_equals_the_per_arm_assembly(case):
    from cooppin.theory.tube import pose_sample

    system, pose, q = case
    sample = pose_sample(system, pose, q)
    M_c, Gc0, Cc, Co, dJo = _per_arm_assembly(system, pose, q)
    _close(sample.M_c, M_c)
    _close(sample.Gc0, Gc0)
    _close(sample.bases["L0"][0], Cc)
    _close(sample.bases["xi_Co"][0], Co)
    _close(sample.bases["xi_dJo"][0], dJo)


def test_C_c_is_linear_in_the_payload_velocity(case):
    """What the basis relies on: ``C_c(x, a u + b w) = a C_c(x, u) + b C_c(x, w)``, and so on the unit vectors."""
    system, pose, q = case
    rng = np.random.default_rng(3)
    u, w = rng.normal(size=system.n), rng.normal(size=system.n)
    a, b = 0.7, -1.9

    def C_c(v):
        return system.terms(q, pose, v, check=False).C_c

    _close(C_c(a * u + b * w), a * C_c(u) + b * C_c(w))
    basis = np.array([C_c(e) for e in np.eye(system.n)])
    _close(C_c(u), np.tensordot(u, basis, axes=1))


def test_pose_sample_G_c_takes_the_disturbance_through_AT(case):
    from cooppin.theory.tube import pose_sample

    system, pose, q = case
    sample = pose_sample(system, pose, q)
    tau_d = np.random.default_rng(4).normal(size=system.N)
    _close(sample.Gc0 - sample.AT @ tau_d, system.terms(q, pose, np.zeros(system.n), tau_d=tau_d).G_c)
