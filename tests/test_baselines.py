"""The classic baselines ct, impedance and bonitz_hsia against closed forms and published properties.

Each closed-loop test runs the nominal reduced plant (the truth is the model) without tau_d, where
each law's error dynamics are linear and known (cooppin/control/ct.py, impedance.py,
bonitz_hsia.py say why); the rest check the laws' outputs at one state.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO, assert_one_line_error, run_cli, states_along
from scipy.linalg import expm

from cooppin import RunOptions, simulate
from cooppin.control import Kinematics, PIDController, PIDGains, Reference, build_controller, controller_names
from cooppin.control.bonitz_hsia import BonitzHsiaController
from cooppin.control.ct import (
    arm_inverse_dynamics,
    object_dynamics,
    operational_space_dynamics,
    operational_space_torques,
)
from cooppin.control.impedance import ImpedanceController
from cooppin.errors import OptionError
from cooppin.signals import Measurement

BASELINES = ("ct", "impedance", "bonitz_hsia")
#: The paper's Case 2 starts at rest at x_od(0); holding that pose keeps N constant.
HOLD = [0.0, 2.2498934, 0.0]
QUIET = {"disturbance.scale": 0.0}


@pytest.fixture(scope="module")
def setup(paper_setup):
    _, system, traj, ic = paper_setup["2"]
    return system, traj, ic, Kinematics(system)


def state(system, traj, ic, t: float, offset) -> tuple[Measurement, Reference]:
    """A measured state off the desired path at t, and a reference with some F_Id."""
    (_, q, x, dx, ddx), = states_along(system, traj, [t], branches=ic.branches)
    x = x + np.asarray(offset)
    q = system.joint_positions(x, seeds=q, branches=ic.branches)
    v = dx - 0.05
    dq = system.joint_velocities(q, x, v)
    meas = Measurement(q=np.concatenate(q), dq=np.concatenate(dq), pose=x, velocity=v)
    return meas, Reference(t, *traj.sample(t), np.array([3.0, 0.5, 0.2, -3.0, -0.5, -0.1]))


def linear_response(K, D, M, e0, de0, t):
    """The solution of M e'' + D e' + K e = 0 per coordinate from (e0, de0), at the times t (T x n)."""
    out = np.zeros((len(t), len(e0)))
    for j, (k, d, m) in enumerate(zip(K, D, M)):
        A = np.array([[0.0, 1.0], [-k / m, -d / m]])
        out[:, j] = [(expm(A * tk) @ [e0[j], de0[j]])[0] for tk in t]
    return out


def run(controller, duration: float, **overrides):
    _, result, info = simulate(RunOptions(controller=controller, plant="reduced", duration=duration,
                                          overrides={**QUIET, **overrides}))
    assert info["status"] == "ok", info
    return result


def check_error_dynamics(result, K, D, M) -> None:
    e = result.data["e"]
    de0 = result.data["dxd"][0] - result.data["dxo"][0]
    assert np.abs(de0).max() > 1.0  # Case 2 starts at rest, the path does not: a real transient
    expected = linear_response(K, D, M, e[0], de0, result.t)
    assert np.abs(e - expected).max() < 1e-3 * np.abs(expected).max()


def test_ct_error_obeys_its_linear_ode():
    kp, kd = [400.0, 900.0, 100.0], [20.0, 30.0, 40.0]  # under-, under-, over-damped
    result = run("ct", 0.5, **{"controllers.ct.kp": kp, "controllers.ct.kd": kd})
    check_error_dynamics(result, kp, kd, [1.0] * 3)


def test_impedance_object_error_obeys_the_impedance():
    M, D, K = [2.0, 1.0, 0.5], [40.0, 30.0, 10.0], [800.0, 900.0, 50.0]
    table = {"controllers.impedance.mass": M, "controllers.impedance.damping": D,
             "controllers.impedance.stiffness": K}
    check_error_dynamics(run("impedance", 0.5, **table), K, D, M)


class Displaced(ImpedanceController):
    """Starts with an internal displacement d(0) in the null space of J_o^T, at rest."""

    def initial_state(self):
        N = self.kin.grasps.force_matrices(np.array(HOLD)).N
        return np.concatenate([N @ np.array([0.02, -0.01, 0.005, 0.01, 0.03, -0.02]), np.zeros(6)])


class Integrated(BonitzHsiaController):
    """Starts with an internal-force integral xi(0) in the null space of J_o^T, at rest."""

    def initial_state(self):
        return self.kin.grasps.force_matrices(np.array(HOLD)).N @ np.array([2.0, -1.0, 0.5, 1.0, 3.0, -2.0])


def internal_error(result):
    return result.data["FI"] - result.data["FId"]


def test_impedance_internal_force_follows_the_internal_impedance():
    # M_I s^2 + D_I s + K_I = (s + 10)(s + 20): e_F(t) = e_F(0) (2 e^-10t - e^-20t), from de_F(0) = 0
    table = {"controllers.impedance.internal_mass": 1.0, "controllers.impedance.internal_damping": 30.0,
             "controllers.impedance.internal_stiffness": 200.0, "trajectory": {"kind": "constant", "value": HOLD}}
    result = run(Displaced, 0.5, **table)
    eF = internal_error(result)
    assert np.abs(eF[0]).max() > 1.0
    expected = eF[0] * (2 * np.exp(-10 * result.t) - np.exp(-20 * result.t))[:, None]
    assert np.abs(eF - expected).max() < 1e-3 * np.abs(eF[0]).max()
    assert np.abs(result.data["e"]).max() < 1e-9  # the internal loop leaves the object where it is


def test_bonitz_hsia_internal_force_error_decays():
    # K_F = 1, K_FI = 20: e_F decays as exp(-K_FI t / (1 + K_F)) = exp(-10 t)
    table = {"controllers.bonitz_hsia.force_kp": 1.0, "controllers.bonitz_hsia.force_ki": 20.0,
             "trajectory": {"kind": "constant", "value": HOLD}}
    result = run(Integrated, 0.5, **table)
    eF = internal_error(result)
    assert np.abs(eF[0]).max() > 1.0
    expected = eF[0] * np.exp(-10 * result.t)[:, None]
    assert np.abs(eF - expected).max() < 1e-3 * np.abs(eF[0]).max()
    assert np.abs(result.data["e"]).max() < 1e-9


def object_wrench(system, meas, tau):
    """J_o^T J_e^-T tau: the wrench torques apply to the payload through rigid grasps, eq. (25)."""
    A = np.vstack(system.terms(meas.q, meas.pose, meas.velocity).A)
    return A.T @ tau


def test_bonitz_hsia_force_feedback_leaves_the_object_wrench_unchanged(setup, rng):
    system, traj, ic, kin = setup
    meas, ref = state(system, traj, ic, 0.7, [0.01, -0.02, 0.01])
    gains = {"mass": [1, 2, 3, 1, 2, 0.5], "damping": [50, 60, 70, 20, 30, 40],
             "stiffness": [900, 800, 700, 600, 500, 400]}
    plain = BonitzHsiaController(kin, system, force_kp=0.0, force_ki=0.0, **gains)
    fed = BonitzHsiaController(kin, system, force_kp=[1, 5, 10, 20, 50, 3], force_ki=[10, 20, 30, 40, 50, 60], **gains)
    law0 = plain.law(meas, ref, np.zeros(6))
    law = fed.law(meas, ref, rng.normal(size=6))
    F_e = rng.normal(size=6) * 10
    assert np.abs(object_wrench(system, meas, law.force_gain)).max() < 1e-9  # J_o^T N = 0 on the output
    assert np.allclose(object_wrench(system, meas, law.tau_free + law.force_gain @ F_e),
                       object_wrench(system, meas, law0.tau_free), atol=1e-9)
    # and that wrench is the inverse dynamics of the object impedance: u = M_c ddx_r + C_c dx + G_c
    u = object_dynamics(system, meas).inverse_dynamics(fed.targets(meas, ref).ddx_r)
    assert np.allclose(object_wrench(system, meas, law0.tau_free), u, atol=1e-9)
    # the paper's (35) with a non-uniform K_I does move the object: the check can fail
    pid = PIDController(kin, PIDGains.make(3, 2, force_ki=[1, 5, 10, 20, 50, 3])).law(meas, ref, np.zeros(3))
    assert np.abs(object_wrench(system, meas, pid.force_gain)).max() > 1e-3


def test_operational_space_form_is_eq_25_for_square_arms(setup):
    system, traj, ic, _ = setup
    meas, _ = state(system, traj, ic, 1.3, [0.02, 0.01, -0.01])
    ddx = np.array([0.3, -1.0, 2.0])
    exact, general = object_dynamics(system, meas), operational_space_dynamics(system, meas)
    assert np.allclose(general.M_c, exact.M_c, rtol=1e-10, atol=1e-10)
    assert np.allclose(general.h, exact.h, rtol=1e-10, atol=1e-10)
    split, os_split = arm_inverse_dynamics(system, meas, ddx), operational_space_torques(system, meas, ddx)
    assert np.allclose(os_split.tau_arms, split.tau_arms, rtol=1e-9, atol=1e-9)
    assert np.allclose(os_split.payload, split.payload, rtol=1e-12, atol=1e-12)
    assert np.allclose(object_wrench(system, meas, split.tau_arms) + split.payload, exact.inverse_dynamics(ddx))


TABLES = {
    "ct": {"kp": [300.0, 400.0, 500.0], "kd": 35.0, "force_ki": [1, 2, 3, 4, 5, 6]},
    "impedance": {"mass": [1.0, 2.0, 3.0], "damping": 40.0, "stiffness": [500.0, 600.0, 700.0],
                  "internal_mass": 0.5, "internal_damping": [10, 20, 30, 40, 50, 60], "internal_stiffness": 300.0},
    "bonitz_hsia": {"mass": [1, 2, 3, 1, 2, 3], "damping": 60.0, "stiffness": 900.0, "force_kp": 3.0,
                    "force_ki": [5, 6, 7, 8, 9, 10]},
}


@pytest.mark.parametrize("name", BASELINES)
def test_parameters_rebuild_the_same_law(setup, rng, name):
    system, traj, ic, kin = setup
    meas, ref = state(system, traj, ic, 0.4, [-0.01, 0.02, 0.005])
    first = build_controller(name, kin, TABLES[name], model=system)
    again = build_controller(name, kin, first.parameters(), model=system)
    assert set(first.parameters()) == set(TABLES[name])
    z, F_e = rng.normal(size=first.state_dim), rng.normal(size=6)
    a, b = first.law(meas, ref, z), again.law(meas, ref, z)
    assert np.array_equal(a.tau_free, b.tau_free)
    assert (a.force_gain is None) == (b.force_gain is None)
    if a.force_gain is not None:
        assert np.array_equal(a.force_gain, b.force_gain)
    if first.state_dim:
        assert np.array_equal(first.state_derivative(meas, ref, z, F_e), again.state_derivative(meas, ref, z, F_e))


@pytest.mark.parametrize("name", BASELINES)
@pytest.mark.parametrize("bad", [-1.0, float("nan")])
def test_a_bad_gain_is_refused_in_one_line(setup, name, bad):
    system, _, _, kin = setup
    for key in TABLES[name]:
        with pytest.raises(OptionError) as err:
            build_controller(name, kin, {key: bad}, model=system)
        assert "\n" not in str(err.value) and "gain" in str(err.value)


def test_the_command_line_refuses_a_bad_gain_in_one_line(tmp_path):
    scenario = tmp_path / "bad.toml"
    scenario.write_text((REPO / "scenarios" / "paper.toml").read_text()
                        + "\n[controllers.bonitz_hsia]\nforce_ki = -5.0\n")
    proc = run_cli("simulate", "--scenario", str(scenario), "--controller", "bonitz_hsia", "--duration", "0.01")
    assert_one_line_error(proc, "K_FI", ">= 0")


@pytest.mark.parametrize("name", BASELINES)
def test_a_batch_gives_each_states_law(setup, rng, name):
    system, traj, ic, kin = setup
    ctrl = build_controller(name, kin, TABLES[name], model=system)
    assert ctrl.supports_batch
    rows = [state(system, traj, ic, t, rng.normal(scale=0.01, size=3)) for t in (0.2, 0.9, 1.7)]
    meas = Measurement(*(np.stack([np.asarray(r[0][k]) for r in rows]) for k in range(4)))
    ref = Reference(*(np.stack([np.asarray(r[1][k]) for r in rows]) for k in range(5)))
    z, F_e = rng.normal(size=(3, ctrl.state_dim)), rng.normal(size=(3, 6))
    batch = ctrl.law(meas, ref, z)
    for i, (m, r) in enumerate(rows):
        one = ctrl.law(m, r, z[i])
        assert np.allclose(batch.tau_free[i], one.tau_free, rtol=1e-12, atol=1e-10)
        if one.force_gain is not None:
            assert np.allclose(batch.force_gain[i], one.force_gain, rtol=1e-12, atol=1e-10)
        if ctrl.state_dim:
            assert np.allclose(ctrl.state_derivative(meas, ref, z, F_e)[i], ctrl.state_derivative(m, r, z[i], F_e[i]),
                               rtol=1e-12, atol=1e-10)


def test_baselines_are_registered():
    assert set(BASELINES) <= set(controller_names())


@pytest.mark.parametrize("name", BASELINES)
def test_redundant_spatial_arms_run(name):
    _, _, info = simulate(RunOptions(scenario="two_panda", controller=name, duration=0.02))
    assert info["status"] == "ok", info
