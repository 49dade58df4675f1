"""The two plants agree: full-order (constraints, KKT) and reduced (eq. (25) in x_o).

The full-order plant never uses M_c, C_c, G_c; agreement under the same
feedback law is the project's main evidence that eq. (25) is right.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cooppin.plants import FullOrderPlant, ReducedPlant

KP, KD = 400.0, 40.0  # object-space PD gains [N/m, N s/m] of the test law
TOL = 1e-10  # integrator rtol = atol


def pd_torque(system, traj, t, meas):
    """A PD law in object space with gravity feed-forward, mapped to torques by (34)."""
    xd, dxd, _ = traj.sample(t)
    F = KP * (xd - meas.pose) + KD * (dxd - meas.velocity) + system.payload.gravity_vector()
    J_o = system.grasps.stacked(meas.pose)
    F_e = system.grasps.pinv_transpose(J_o) @ F
    taus = []
    for arm, qi, sl in zip(system.arms, system.split_joints(meas.q), system.joint_slices):
        taus.append(arm.jacobian(qi).T @ F_e[sl] + arm.gravity(qi))
    return np.concatenate(taus)


def disturbance(t, m):
    """Eq. (98) on every arm."""
    one = np.array([2 + np.cos(2 * t), np.sin(t) + np.cos(t), 2 + 2 * np.sin(2 * t)])
    return np.tile(one, m)


def simulate(plant, system, traj, ic, duration, times):
    x0 = plant.initial_state(ic.q0, ic.pose0)

    def rhs(t, x):
        return plant.derivative(t, x, pd_torque(system, traj, t, plant.measure(x)), disturbance(t, system.m))

    sol = solve_ivp(rhs, (0.0, duration), x0, method="DOP853", rtol=TOL, atol=TOL, t_eval=times)
    assert sol.status == 0, sol.message
    outputs = []
    for t, x in zip(sol.t, sol.y.T):
        tau = pd_torque(system, traj, t, plant.measure(x))
        outputs.append(plant.evaluate(t, x, tau, disturbance(t, system.m)))
    return outputs


@pytest.fixture(scope="module")
def both_runs(paper_setup):
    _, system, traj, ic = paper_setup["2"]
    times = np.linspace(0.0, 2.0, 101)
    full = simulate(FullOrderPlant(system), system, traj, ic, 2.0, times)
    reduced = simulate(ReducedPlant(system), system, traj, ic, 2.0, times)
    return system, full, reduced


def test_payload_trajectories_agree(both_runs):
    _, full, reduced = both_runs
    diff = max(np.max(np.abs(f.pose - r.pose)) for f, r in zip(full, reduced))
    assert diff < 1e-6
    diff_v = max(np.max(np.abs(f.velocity - r.velocity)) for f, r in zip(full, reduced))
    assert diff_v < 1e-5


def test_joint_states_agree(both_runs):
    _, full, reduced = both_runs
    assert max(np.max(np.abs(f.q - r.q)) for f, r in zip(full, reduced)) < 1e-6
    assert max(np.max(np.abs(f.ddq - r.ddq)) for f, r in zip(full, reduced)) < 1e-3


def test_grasp_forces_agree(both_runs):
    _, full, reduced = both_runs
    scale = max(np.max(np.abs(f.F_e)) for f in full)
    assert scale > 1.0  # the bar is really being carried
    assert max(np.max(np.abs(f.F_e - r.F_e)) for f, r in zip(full, reduced)) < 1e-5 * scale
    assert max(np.max(np.abs(f.F_I - r.F_I)) for f, r in zip(full, reduced)) < 1e-5 * scale


def test_full_order_constraint_violation_small(both_runs):
    _, full, _ = both_runs
    assert max(f.closure_position for f in full) < 1e-8
    assert max(f.closure_velocity for f in full) < 1e-7


def test_energy_conserved_without_torques(paper_setup):
    """tau = 0, no disturbance: kinetic + potential energy is constant (2 s, Case 1 start)."""
    _, system, _, ic = paper_setup["1"]
    plant = FullOrderPlant(system)
    x0 = plant.initial_state(ic.q0, ic.pose0)
    zero = np.zeros(system.N)
    sol = solve_ivp(lambda t, x: plant.derivative(t, x, zero), (0, 2), x0, method="DOP853", rtol=TOL, atol=TOL)
    assert sol.status == 0

    def energy(x):
        q, xc, dq, v = plant.split_state(x)
        pose = system.task.from_coords(xc)
        return (system.kinetic_energy(q, dq, pose, v) + system.potential_energy(q, pose),
                system.kinetic_energy(q, dq, pose, v))

    E = np.array([energy(x) for x in sol.y.T])
    assert E[:, 1].max() > 10.0  # the chain really falls and swings
    assert np.max(np.abs(E[:, 0] - E[0, 0])) < 1e-6 * abs(E[0, 0])
    assert max(plant.evaluate(t, x, zero).closure_position for t, x in zip(sol.t, sol.y.T)) < 1e-8
