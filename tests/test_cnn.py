"""The Chebyshev neural-network controller (94)-(97), checked against independent hand computations."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev
from numpy.testing import assert_allclose
from scipy.linalg import block_diag

from cooppin.control.base import Kinematics, Reference
from cooppin.control.cnn import ChebyshevBasis, CNNController, CNNParameters
from cooppin.control.registry import build_controller
from cooppin.errors import OptionError
from cooppin.signals import Measurement

#: The paper's basis dimensions (Section 5): Z_M 126 x 3, Z_C 234 x 3, Z_G and Z_tau 42.
PAPER_ZM, PAPER_ZC, PAPER_ZG = (126, 3), (234, 3), 42
#: Joints N, task dimension n and grasp-wrench components mn of the paper's system.
N, n, MN = 6, 3, 6


def random_instant(paper_setup, seed: int):
    """A measurement near the Case 2 start and a reference at t = 0.3 s, both perturbed."""
    rng = np.random.default_rng(seed)
    _, system, traj, ic = paper_setup["2"]
    x, dx, ddx = traj.sample(0.3)
    meas = Measurement(q=ic.q0_stacked + rng.normal(0, 0.05, N), dq=rng.normal(0, 0.5, N),
                       pose=x + rng.normal(0, 0.01, n), velocity=dx + rng.normal(0, 0.1, n))
    ref = Reference(t=0.3, x=x, dx=dx, ddx=ddx, F_Id=rng.normal(0, 1.0, MN))
    return meas, ref


def by_hand(kin: Kinematics, p: CNNParameters, meas: Measurement, ref: Reference):
    """Everything of (94)-(97) written out from the paper, with numpy's Chebyshev series and pinv."""
    e = meas.pose - ref.x  # (95)
    de = meas.velocity - ref.dx
    s = de + p.lam * e  # (96)
    v = ref.dx - p.lam * e
    dv = ref.ddx - p.lam * de
    J_e = block_diag(*kin.arm_jacobians(meas.q))
    J_o = kin.grasp_matrix(meas.pose)
    Lambda_phi = J_e.T @ np.linalg.pinv(J_o.T)
    phi_q = chebyshev.chebvander(np.tanh(meas.q / p.angle_scale), p.order).reshape(-1)
    phi_dq = chebyshev.chebvander(np.tanh(meas.dq / p.velocity_scale), p.order - 1).reshape(-1)
    phi_c = np.concatenate([phi_q, phi_dq])
    Z_M = block_diag(*[phi_q[:, None]] * n)
    Z_C = block_diag(*[phi_c[:, None]] * n)
    return dict(e=e, s=s, v=v, dv=dv, J_e=J_e, J_o=J_o, Lambda_phi=Lambda_phi, Z_M=Z_M, Z_C=Z_C, Z_G=phi_q,
                Z_tau=phi_q)


def unpack(z: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """The documented state layout: W_M, W_C, W_G, W_tau row by row (rows x N), then the force integral."""
    weights, start = [], 0
    for rows in (126, 234, 42, 42):
        weights.append(z[start : start + rows * N].reshape(rows, N))
        start += rows * N
    return weights, z[start:]


def test_chebyshev_basis_matches_numpy():
    """T_k = cos(k arccos x) against numpy's Chebyshev series, on [-1, 1] ends included, and on a batch."""
    x = np.concatenate([np.random.default_rng(1).uniform(-1.0, 1.0, 50), [-1.0, 0.0, 1.0]])
    for degree in (0, 1, 2, 6, 11):
        T = ChebyshevBasis(degree)(x)
        assert T.shape == (x.size, degree + 1)
        for k in range(degree + 1):
            assert_allclose(T[:, k], chebyshev.chebval(x, np.eye(degree + 1)[k]), rtol=0, atol=1e-12)
        assert_allclose(ChebyshevBasis(degree)(x.reshape(1, -1))[0], T, rtol=0, atol=0)


def test_dimensions_are_the_papers(kin, paper_setup):
    ctrl = CNNController(kin)
    q = paper_setup["2"][3].q0_stacked
    f = ctrl.features
    assert f.Z_M(q).shape == PAPER_ZM
    assert f.Z_C(q, np.zeros(N)).shape == PAPER_ZC
    assert f.angle_terms(q).shape == (PAPER_ZG,)  # Z_G = Z_tau
    assert {k: w.shape for k, w in ctrl.layout.weights(ctrl.state).items()} == {
        "M": (126, N), "C": (234, N), "G": (42, N), "tau": (42, N)}
    assert ctrl.state_dim == (126 + 234 + 42 + 42) * N + MN == 2670
    assert not ctrl.state.any()  # the paper: weights start at zero
    # Table 1 with diagonal Q's (their diagonals counted), plus 4 sigmas, 2 x 6 scales and the order.
    table1 = 3 + 3 + 6 + 126 + 234 + 42 + 42
    assert ctrl.parameter_count() == table1 + 4 + 2 * N + 1 == 473
    assert len(ctrl.parameters()["q_c"]) == 234


def test_sizes_follow_the_order(kin):
    ctrl = CNNController(kin, CNNParameters.make(kin, order=3))
    assert ctrl.features.Z_M(np.zeros(N)).shape == (3 * N * 4, n)
    assert ctrl.features.Z_C(np.zeros(N), np.zeros(N)).shape == (3 * N * (4 + 3), n)


def test_torque_with_zero_weights_is_damping_plus_force_terms(kin, paper_setup, nondefault):
    meas, ref = random_instant(paper_setup, seed=11)
    ctrl = CNNController(kin, nondefault)
    z = ctrl.initial_state()
    integral = np.random.default_rng(3).normal(0, 0.1, MN)
    z[-MN:] = integral
    law = ctrl.law(meas, ref, z)
    h = by_hand(kin, nondefault, meas, ref)
    expected = -h["Lambda_phi"] @ (nondefault.kd * h["s"]) + h["J_e"].T @ (ref.F_Id + nondefault.force_ki * integral)
    assert law.force_gain is None  # the internal-force term is an integral state, not an algebraic loop
    assert_allclose(law.tau_free, expected, rtol=1e-10, atol=1e-9)


def test_damping_acts_on_the_payload_as_minus_KD_s(kin, paper_setup):
    """J_o^T J_e^-T Lambda_phi = I: the damping torque maps to -K_D s on the payload (25)."""
    meas, ref = random_instant(paper_setup, seed=12)
    h = by_hand(kin, CNNParameters.make(kin), meas, ref)
    assert_allclose(h["J_o"].T @ np.linalg.solve(h["J_e"].T, h["Lambda_phi"]), np.eye(n), atol=1e-10)


def test_law_and_adaptation_match_eqs_94_and_97(kin, paper_setup, nondefault):
    meas, ref = random_instant(paper_setup, seed=13)
    rng = np.random.default_rng(14)
    ctrl = CNNController(kin, nondefault)
    z = rng.normal(0, 0.05, ctrl.state_dim)
    F_e = rng.normal(0, 5.0, MN)
    (W_M, W_C, W_G, W_tau), integral = unpack(z)
    p, h = nondefault, by_hand(kin, nondefault, meas, ref)
    # (94)
    tau = (W_M.T @ h["Z_M"] @ h["dv"] + W_C.T @ h["Z_C"] @ h["v"] + W_G.T @ h["Z_G"] + W_tau.T @ h["Z_tau"]
           - h["Lambda_phi"] @ (p.kd * h["s"]) + h["J_e"].T @ (ref.F_Id + p.force_ki * integral))
    assert_allclose(ctrl.law(meas, ref, z).tau_free, tau, rtol=1e-10, atol=1e-9)
    # (97), Q diagonal
    sLT = h["s"][None, :] @ h["Lambda_phi"].T  # s^T Lambda_phi^T, 1 x N
    dW = [-(1.0 / p.q_m)[:, None] * ((h["Z_M"] @ h["dv"])[:, None] @ sLT + p.sigma_m * W_M),
          -(1.0 / p.q_c)[:, None] * ((h["Z_C"] @ h["v"])[:, None] @ sLT + p.sigma_c * W_C),
          -(1.0 / p.q_g)[:, None] * (h["Z_G"][:, None] @ sLT + p.sigma_g * W_G),
          -(1.0 / p.q_tau)[:, None] * (h["Z_tau"][:, None] @ sLT + p.sigma_tau * W_tau)]
    F_I = (np.eye(MN) - np.linalg.pinv(h["J_o"].T) @ h["J_o"].T) @ F_e  # (13)
    expected = np.concatenate([d.reshape(-1) for d in dW] + [ref.F_Id - F_I])
    got = ctrl.state_derivative(meas, ref, z, F_e)
    for (W_got, W_exp), name in zip(zip(unpack(got)[0], unpack(expected)[0]), ("M", "C", "G", "tau")):
        assert_allclose(W_got, W_exp, rtol=1e-9, atol=1e-9 * np.abs(W_exp).max(), err_msg=f"dW_{name}")
    assert_allclose(unpack(got)[1], unpack(expected)[1], rtol=1e-10, atol=1e-10)


def test_adaptation_reduces_s_on_the_payload(kin, paper_setup):
    """Each weight update (97) changes the payload wrench of its term along -s (the law's sign)."""
    meas, ref = random_instant(paper_setup, seed=15)
    ctrl = CNNController(kin)
    z = ctrl.initial_state()
    dz = ctrl.state_derivative(meas, ref, z, np.zeros(MN))
    sig = ctrl.signals(meas, ref)
    to_payload = sig.J_o.T @ np.linalg.solve(by_hand(kin, ctrl.params, meas, ref)["J_e"].T, np.eye(N))
    for name, W_dot in ctrl.layout.weights(dz).items():
        rate = to_payload @ (W_dot.T @ sig.regressors[name])  # d/dt of the payload wrench of this term
        cos = rate @ sig.s / (np.linalg.norm(rate) * np.linalg.norm(sig.s))
        assert cos == pytest.approx(-1.0, abs=1e-9), name


@pytest.mark.parametrize("key, value, named", [
    ("lam", 0.0, "Lambda"), ("lam", [1.0, 2.0], "Lambda"), ("kd", -5.0, "K_D"), ("kd", float("nan"), "K_D"),
    ("force_ki", -1.0, "K_I"), ("q_m", 0.0, "Q_M"), ("q_c", [1.0] * 233, "Q_C"), ("q_g", float("inf"), "Q_G"),
    ("q_tau", -1e-3, "Q_tau"), ("sigma_m", -1.0, "sigma_M"), ("sigma_c", [0.1, 0.2], "sigma_C is a scalar"),
    ("sigma_g", float("nan"), "sigma_G"), ("sigma_tau", -1e-9, "sigma_tau"), ("angle_scale", 0.0, "angle_scale"),
    ("velocity_scale", [1.0] * 5, "velocity_scale"), ("order", 0, "order"), ("order", 2.5, "order"),
    ("order", True, "order"), ("order", "6", "order"), ("order", float("nan"), "order"),
])
def test_bad_parameters_raise_option_error(kin, key, value, named):
    with pytest.raises(OptionError, match=named) as info:
        CNNParameters.make(kin, **{key: value})
    assert "\n" not in str(info.value)


def test_shipped_scenario_table_builds_the_defaults(paper_setup, kin):
    scenario = paper_setup["2"][0]
    assert "cnn" in scenario.controllers
    built = build_controller("cnn", kin, scenario.controllers["cnn"]).parameters()
    defaults = CNNController(kin).parameters()
    assert built.keys() == defaults.keys()
    for key in defaults:
        assert_allclose(built[key], defaults[key], rtol=1e-12, err_msg=key)


def test_short_closed_loop_run_tracks(paper_setup):
    """0.5 s of Case 2 (full-order plant, disturbance (98), preferred integrator).

    Bound on |e|: the payload starts at rest while |dx_od(0)| = 1.63 m/s, so
    s(0) = -dx_od(0); under M_c ds/dt = -K_D s + f, s decays within
    m_max / K_D, which moves the payload by at most |s(0)| m_max / K_D, and a
    load f not yet learned adds at most |f| / (K_D Lambda). With m_max the
    largest eigenvalue of M_c at the start and |f| <= 70 N (the largest
    |M_c ddx_od + C_c dx_od + G_c| on Case 2 is 64 N), this is about 2 cm.
    After 0.25 s the weights must do what the damping alone cannot: the PD part
    alone stays near the static bound |f| / (K_D Lambda) (about 4 mm measured
    with the weights frozen at zero); with adaptation |e| must be below a
    quarter of it (0.3 mm measured).
    """
    from cooppin.runner import RunOptions, simulate

    _, system, traj, ic = paper_setup["2"]
    params = CNNParameters.make(Kinematics(system))
    K_D, lam = params.kd.min(), params.lam.min()
    _, dx0, _ = traj.sample(0.0)
    m_max = np.linalg.eigvalsh(system.terms(ic.q0_stacked, ic.pose0, np.zeros(n)).M_c).max()
    load = 70.0  # [N]
    bound = np.linalg.norm(dx0) * m_max / K_D + load / (K_D * lam)
    _, result, info = simulate(RunOptions(controller="cnn", case="2", duration=0.5), progress=False)
    assert result.ok, info["status"]
    assert info["integrator"] == {**CNNController.preferred_integrator, "step": 0.0}
    assert info["integrator"]["method"] == "cvode"
    assert info["jacobians"] == 0  # 2,693 states: Newton by matrix-free GMRES, no Jacobian asked for
    e = np.linalg.norm(result.data["e"], axis=1)
    assert e.max() < bound
    assert e[result.t >= 0.25].max() < 0.25 * load / (K_D * lam)
