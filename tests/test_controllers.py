"""Controllers against hand-computed outputs, and the instantaneous force loop (62)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import states_along

from cooppin.control import (
    Kinematics,
    NPIDController,
    PIDController,
    PIDGains,
    Reference,
    scaled_error,
)
from cooppin.errors import OptionError
from cooppin.plants import FullOrderPlant, ReducedPlant
from cooppin.signals import Measurement
from cooppin.sim.disturbances import PaperDisturbance
from cooppin.sim.loop import Simulation


@pytest.fixture(scope="module")
def setup(paper_setup):
    _, system, traj, ic = paper_setup["2"]
    return system, traj, ic, Kinematics(system)


def measurement_at(system, traj, ic, t, offset):
    (_, q, x, dx, _), = states_along(system, traj, [t], branches=ic.branches)
    x = x + offset
    q = system.joint_positions(x, seeds=q, branches=ic.branches)
    dq = system.joint_velocities(q, x, dx)
    return Measurement(q=np.concatenate(q), dq=np.concatenate(dq), pose=x, velocity=dx)


def by_hand_law(system, meas, u, F_Id, k_force):
    """tau = J_e^T [(1 + K_I) F_Id + P u] - J_e^T K_I N F_e, assembled arm by arm."""
    J_o = np.vstack(system.grasps.jacobians(meas.pose))
    P = J_o @ np.linalg.inv(J_o.T @ J_o)
    N = np.eye(6) - P @ J_o.T
    qs = system.split_joints(meas.q)
    JT = np.zeros((6, 6))
    for i, (arm, qi) in enumerate(zip(system.arms, qs)):
        JT[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = arm.jacobian(qi).T
    return JT @ ((1 + k_force) * F_Id + P @ u), -JT @ (k_force * N)


def test_pid_law_by_hand(setup, rng):
    system, traj, ic, kin = setup
    meas = measurement_at(system, traj, ic, 0.8, np.array([0.01, -0.02, 0.005]))
    x, dx, ddx = traj.sample(0.8)
    F_Id = rng.normal(size=6)
    ref = Reference(0.8, x, dx + 0.1, ddx, F_Id)
    z = np.array([0.3, -0.1, 0.05])
    gains = PIDGains.make(3, 2, kp=[800, 700, 600], ki=[100, 90, 80], kd=[200, 150, 100], force_ki=50.0)
    law = PIDController(kin, gains).law(meas, ref, z)
    e, de = x - meas.pose, dx + 0.1 - meas.velocity
    u = np.array([200, 150, 100]) * de + np.array([800, 700, 600]) * e + np.array([100, 90, 80]) * z
    tau_free, gain = by_hand_law(system, meas, u, F_Id, 50.0)
    np.testing.assert_allclose(law.tau_free, tau_free, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(law.force_gain, gain, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(PIDController(kin, gains).state_derivative(meas, ref, z, np.zeros(6)), e, atol=1e-15)


def test_npid_scaled_error_and_derivative():
    k0, k1 = np.array([20.0, 5.0, 1.0]), np.array([200.0, 50.0, 0.0])
    e = lambda t: np.array([0.3 * np.sin(3 * t), -0.2 * t, 1.5 * np.cos(t)])  # noqa: E731
    de = lambda t: np.array([0.9 * np.cos(3 * t), -0.2, -1.5 * np.sin(t)])  # noqa: E731
    for t in np.linspace(0, 3, 13):
        g, dg = scaled_error(e(t), de(t), k0, k1)
        by_hand = (k0 + k1 * (1 - 1 / np.cosh(e(t)))) * e(t)
        np.testing.assert_allclose(g, by_hand, rtol=1e-14)
        h = 1e-6
        fd = (scaled_error(e(t + h), de(t + h), k0, k1)[0] - scaled_error(e(t - h), de(t - h), k0, k1)[0]) / (2 * h)
        np.testing.assert_allclose(dg, fd, rtol=1e-7, atol=1e-8)


def test_npid_law_by_hand(setup):
    system, traj, ic, kin = setup
    meas = measurement_at(system, traj, ic, 1.1, np.array([-0.003, 0.002, 0.01]))
    x, dx, ddx = traj.sample(1.1)
    ref = Reference(1.1, x, dx, ddx, np.zeros(6))
    z = np.array([0.01, 0.02, -0.03])
    ctrl = NPIDController(kin)
    law = ctrl.law(meas, ref, z)
    e, de = x - meas.pose, dx - meas.velocity
    k = 20 + 200 * (1 - 1 / np.cosh(e))
    g = k * e
    dg = (k + 200 / np.cosh(e) * np.tanh(e) * e) * de
    u = 800 * g + 100 * z + 200 * dg
    tau_free, gain = by_hand_law(system, meas, u, np.zeros(6), 100.0)
    np.testing.assert_allclose(law.tau_free, tau_free, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(law.force_gain, gain, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(ctrl.state_derivative(meas, ref, z, np.zeros(6)), g, rtol=1e-14)


def test_table1_parameter_counts(setup):
    _, _, _, kin = setup
    pid, npid = PIDController(kin), NPIDController(kin)
    assert set(pid.parameters()) == {"kp", "ki", "kd", "force_ki"}  # the keys of [controllers.pid]
    assert set(npid.parameters()) == {"kp", "ki", "kd", "force_ki", "k0", "k1"}
    assert pid.parameter_count() == 3 + 3 + 3 + 6
    assert npid.parameter_count() == 3 * 5 + 6


@pytest.mark.parametrize("bad", [dict(kp=-1.0), dict(kd=[1, 2]), dict(ki=float("nan")), dict(force_ki=-5.0)])
def test_bad_gains(bad):
    with pytest.raises(OptionError):
        PIDGains.make(3, 2, **bad)


@pytest.mark.parametrize("plant_cls", [FullOrderPlant, ReducedPlant])
def test_instantaneous_force_loop_gives_eq62(setup, plant_cls, rng):
    """The solved loop's F_I - F_Id equals (62), written as it follows from (1), (34), (35):

        F_I - F_Id = (I + K_I)^-1 N J_e^-T (tau_d - D ddq - C dq - G)   (K_I = k I).

    The paper prints (J_o^T)^+ (G_c + M_c ddx_o - u + C_c dx_o) for the bracket, which is
    zero by eq. (25); the test shows that this printed form does not give F_I.
    """
    system, traj, ic, kin = setup
    plant = plant_cls(system)
    ctrl = PIDController(kin)
    dist = PaperDisturbance(system.dofs)
    F_Id = np.zeros(6)
    sim = Simulation(plant, ctrl, traj, dist, F_Id=F_Id)
    x0 = plant.initial_state(ic.q0, ic.pose0)
    y = np.concatenate([x0, np.array([0.01, -0.02, 0.0])])
    t = 0.4
    ref, tau_d, prep, meas, tau, _ = sim.evaluate(t, y)
    out = prep.output(tau)
    F_e = prep.forces(tau)
    # Internal wrench from the plant's truth
    J_o = np.vstack(system.grasps.jacobians(out.pose))
    P = J_o @ np.linalg.inv(J_o.T @ J_o)
    N = np.eye(6) - P @ J_o.T
    F_I = N @ F_e
    # Right-hand side of (62), from the arms' terms at the logged state
    w = []
    for arm, qi, dqi, ddqi, tdi in zip(system.arms, system.split_joints(out.q), system.split_joints(out.dq),
                                       system.split_joints(out.ddq), system.split_joints(tau_d)):
        t_i = arm.terms(qi, dqi)
        w.append(np.linalg.solve(t_i.J.T, tdi - t_i.D @ ddqi - t_i.C @ dqi - t_i.G))
    expected = (N @ np.concatenate(w)) / (1.0 + 100.0)
    np.testing.assert_allclose(F_I - F_Id, expected, atol=1e-9 * max(1.0, np.abs(F_e).max()))
    assert np.abs(F_I).max() > 1e-3  # the disturbance really loads the internal-force space
    # The paper's printed bracket vanishes by (25): it cannot be the force error.
    terms = system.terms(system.split_joints(out.q), out.pose, out.velocity, tau_d)
    bracket = terms.G_c + terms.M_c @ out.acceleration - terms.u(system.split_joints(tau)) + terms.C_c @ out.velocity
    np.testing.assert_allclose(bracket, 0.0, atol=1e-8)


def test_stale_force_feedback_diverges(setup):
    """The first numerical trap (docs/design.md): feeding back the previous step's F_I is a discrete
    loop with gain about -K_I."""
    system, traj, ic, kin = setup
    plant = FullOrderPlant(system)
    ctrl = PIDController(kin)
    sim = Simulation(plant, ctrl, traj, PaperDisturbance(system.dofs))
    y = np.concatenate([plant.initial_state(ic.q0, ic.pose0), np.zeros(3)])
    ref, tau_d, prep, meas, tau_exact, _ = sim.evaluate(0.2, y)
    F_exact = prep.forces(tau_exact)
    law = ctrl.law(meas, ref, np.zeros(3))
    F = np.zeros(6)
    sizes = []
    for _ in range(6):  # tau_k from F_{k-1}, F_k from the plant at tau_k
        F = prep.forces(law.tau_free + law.force_gain @ F)
        sizes.append(np.linalg.norm(F - F_exact))
    assert sizes[-1] > 1e6 * sizes[0]  # grows by about K_I = 100 per step
