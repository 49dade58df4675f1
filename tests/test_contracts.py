"""The laws every plug-in keeps: every task space, every plant and every registered controller.

Parametrised over the registries themselves (``TASK_SPACES``, ``PLANTS``, ``controller_names()``), so a
new task space, plant or controller is added by registering it and passing this file, without reading
the package. Each law is checked against an independent computation, never against itself:

- task space: ``difference(integrate(p, d), p) == d``, and the vector and coordinate forms invert;
- plant: the affine force map ``F_e = a + B tau`` and the derivative prepared once equal the plant solved
  again at a perturbed torque (``sense``, ``derivative``: the known-torque path); a batch of states equals
  the states one by one;
- controller: ``parameters()`` rebuilds it (the same law at a state); a batch equals the state-by-state
  loop; on redundant arms the null-space posture term changes the torques but not the payload's motion
  nor the grasp wrenches.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from cooppin import RunOptions, prepare
from cooppin.control.registry import controller_names
from cooppin.model.task_space import TASK_SPACES
from cooppin.plant_check import consistent_states
from cooppin.plants import PLANTS
from cooppin.signals import Measurement

#: One planar and one spatial scenario; the reduced plant needs square J_ei, so no redundant one here.
SCENARIOS = ("paper", "two_ur5")
STATES = 3


@cache
def _run(scenario: str, plant: str = "pinocchio", controller: str = "npid"):
    return prepare(RunOptions(scenario=scenario, plant=plant, controller=controller, duration=1.0))


def _states(run, count: int = STATES, seed: int = 0):
    """Consistent plant states of ``run`` (payload near its path, q closing the chain), with tau_d and t."""
    sim = run.simulation
    out = []
    for t, pose, dx, q in consistent_states(run, count, seed=seed):
        out.append((t, sim.plant.initial_state(q, pose, dx), sim.disturbance(t)))
    return out


# ---------------------------------------------------------------- task spaces
@pytest.mark.parametrize("name", sorted(TASK_SPACES))
def test_task_space_integrate_and_difference_invert(name, rng):
    task = TASK_SPACES[name]
    for _ in range(20):
        p = task.from_vector(rng.uniform(-1.0, 1.0, task.dim))
        d = rng.uniform(-0.5, 0.5, task.dim)
        np.testing.assert_allclose(task.difference(task.integrate(p, d), p), d, rtol=0, atol=1e-12)
        q = task.from_vector(task.to_vector(p))
        np.testing.assert_allclose(task.difference(q, p), np.zeros(task.dim), rtol=0, atol=1e-12)
        c = task.to_coords(p)
        np.testing.assert_allclose(task.difference(task.from_coords(c), p), np.zeros(task.dim), rtol=0, atol=1e-12)
        # the difference is the velocity that reaches the target in unit time, to first order
        small = 1e-6 * d
        np.testing.assert_allclose(task.difference(task.integrate(p, small), p) / 1e-6, d, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------- plants
@pytest.mark.parametrize("plant", sorted(PLANTS))
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_plant_affine_force_map_equals_a_new_solve(scenario, plant, rng):
    run = _run(scenario, plant)
    sim = run.simulation
    for t, state, tau_d in _states(run):
        prep = sim.plant.prepare(t, state.copy(), tau_d)
        tau = rng.normal(0.0, 20.0, sim.system.N)
        dtau = rng.normal(0.0, 7.0, sim.system.N)
        for torque in (tau, tau + dtau):
            _, F_e = sim.plant.sense(t, state.copy(), torque, tau_d)
            scale = max(1.0, float(np.abs(F_e).max()))
            np.testing.assert_allclose(prep.forces(torque), F_e, rtol=0, atol=1e-8 * scale)
            deriv = sim.plant.derivative(t, state.copy(), torque, tau_d)
            np.testing.assert_allclose(prep.derivative(torque), deriv, rtol=1e-9,
                                       atol=1e-9 * max(1.0, float(np.abs(deriv).max())))
        # the map is affine: the forces at the mean torque are the mean of the forces
        mid = prep.forces(tau + 0.5 * dtau)
        np.testing.assert_allclose(mid, 0.5 * (prep.forces(tau) + prep.forces(tau + dtau)), rtol=0,
                                   atol=1e-8 * max(1.0, float(np.abs(mid).max())))


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_plant_batch_equals_states_one_by_one(plant, rng):
    run = _run("paper", plant)
    sim = run.simulation
    if not (sim.plant.supports_batch and sim.system.task.batchable):
        pytest.fail(f"plant {plant} does not batch planar states")  # every shipped plant does
    states = _states(run, 4, seed=1)
    ys = np.array([s for _, s, _ in states])
    tds = np.array([d for _, _, d in states])
    tau = rng.normal(0.0, 20.0, (len(states), sim.system.N))
    batch = sim.plant.prepare(0.0, ys.copy(), tds)
    for k, (_, y, d) in enumerate(states):
        one = sim.plant.prepare(0.0, y.copy(), d)
        np.testing.assert_allclose(batch.forces(tau)[k], one.forces(tau[k]), rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(batch.derivative(tau)[k], one.derivative(tau[k]), rtol=1e-9, atol=1e-8)


# ---------------------------------------------------------------- controllers
def _law_at(controller, meas, ref, z):
    law = controller.torque_law(meas, ref, z)
    gain = np.zeros(0) if law.force_gain is None else law.force_gain
    return law.tau_free, gain


def _measurement_and_reference(run, seed: int = 2):
    sim = run.simulation
    t, state, _ = _states(run, 1, seed=seed)[0]
    return sim.plant.measure(state), sim.reference(t)


@pytest.mark.parametrize("controller", controller_names())
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_controller_parameters_rebuild_it(scenario, controller):
    run = _run(scenario, "pinocchio", controller)
    c = run.controller
    meas, ref = _measurement_and_reference(run)
    z = c.initial_state() + 1e-3 * np.arange(c.state_dim)
    rebuilt = type(c).from_parameters(c.kin, c.parameters(), model=run.nominal)
    assert rebuilt.parameters() == c.parameters()
    for mine, theirs in zip(_law_at(c, meas, ref, z), _law_at(rebuilt, meas, ref, z), strict=True):
        np.testing.assert_array_equal(mine, theirs)


@pytest.mark.parametrize("controller", controller_names())
def test_controller_batch_equals_states_one_by_one(controller):
    run = _run("paper", "pinocchio", controller)
    c, sim = run.controller, run.simulation
    if not c.supports_batch:
        pytest.fail(f"{controller} does not batch; every built-in controller does")
    states = _states(run, 3, seed=3)
    metas = [sim.plant.measure(y) for _, y, _ in states]
    refs = [sim.reference(t) for t, _, _ in states]
    z = np.tile(c.initial_state(), (len(states), 1)) + 1e-3
    meas_b = Measurement(q=np.array([m.q for m in metas]), dq=np.array([m.dq for m in metas]),
                         pose=np.array([m.pose for m in metas]), velocity=np.array([m.velocity for m in metas]))
    ref_b = type(refs[0])(t=np.array([r.t for r in refs]), x=np.array([r.x for r in refs]),
                          dx=np.array([r.dx for r in refs]), ddx=np.array([r.ddx for r in refs]), F_Id=refs[0].F_Id)
    tau_b, gain_b = _law_at(c, meas_b, ref_b, z)
    for k in range(len(states)):
        tau, gain = _law_at(c, metas[k], refs[k], z[k])
        np.testing.assert_allclose(tau_b[k], tau, rtol=1e-10, atol=1e-9)
        if gain.size:
            np.testing.assert_allclose(gain_b[k], gain, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("controller", controller_names())
def test_null_space_term_moves_no_payload_and_no_wrench(controller):
    """On redundant arms (two Pandas), the posture term changes tau but not ddx_o nor F_e."""
    run = _run("two_panda", "pinocchio", controller)
    c, sim = run.controller, run.simulation
    t, state, tau_d = _states(run, 1, seed=4)[0]
    # add a self-motion: joint velocities in each arm's null space of J_ei keep the chain closed
    q, _, dq, _ = sim.plant.split_state(state)
    for arm, rows in zip(run.nominal.arms, run.nominal.joint_slices, strict=True):
        _, _, vt = np.linalg.svd(arm.jacobian(q[rows]))
        dq[rows] += 0.5 * vt[-1]
    meas, ref = sim.plant.measure(state), sim.reference(t)
    z = c.initial_state()
    with_term, without = c.torque_law(meas, ref, z), c.law(meas, ref, z)
    dtau = with_term.tau_free - without.tau_free
    assert np.linalg.norm(dtau) > 1e-3, "the posture term is absent on redundant arms"
    prep = sim.plant.prepare(t, state.copy(), tau_d)
    tau = without.tau_free
    base, moved = prep.output(tau), prep.output(tau + dtau)
    scale_a = max(1.0, float(np.abs(base.acceleration).max()))
    np.testing.assert_allclose(moved.acceleration, base.acceleration, rtol=0, atol=1e-8 * scale_a)
    scale_f = max(1.0, float(np.abs(base.F_e).max()))
    np.testing.assert_allclose(moved.F_e, base.F_e, rtol=0, atol=1e-8 * scale_f)
    assert not np.allclose(moved.ddq, base.ddq), "the posture term moved no joint"
