"""The vectorised paths against the one-state paths they replace in the hot loop.

The simulation loop evaluates many states at once (finite-difference Jacobians,
logged samples) and uses a stacked Pinocchio model of all arms. Each test here
holds one of those to an independent, one-state formulation: the per-arm
terms, the per-grasp kinematics, Arm.ik, one prepare per state, central
differences of the one-state closed loop, and a run with batching switched off.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import block_diag

from cooppin.runner import RunOptions, prepare, simulate
from cooppin.sim.runlog import Extremes


@pytest.mark.parametrize("scenario", ["paper", "three_arms", "two_ur5"])
def test_arm_stack_is_the_block_diagonal_of_the_arms(scenario, rng):
    """D, h, J_e, dJ_e dq and the poses of the stacked model (eq. (3)), against each arm's own
    terms: h = C dq + G from Pinocchio's Coriolis matrix and gravity, dJ_e dq from the
    Jacobian's time variation (the stack uses other algorithms: non-linear effects, classical
    acceleration)."""
    system = prepare(RunOptions(scenario=scenario, duration=0.1)).system
    for _ in range(5):
        q, dq = rng.uniform(-2, 2, system.N), rng.normal(0, 1, system.N)
        parts = [arm.terms(q[sl], dq[sl]) for arm, sl in zip(system.arms, system.joint_slices)]
        st = system.stack.terms(q, dq)
        np.testing.assert_allclose(st.D, block_diag(*[p.D for p in parts]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(st.h, np.concatenate([p.C @ dqi + p.G for p, dqi in
                                                         zip(parts, system.split_joints(dq))]), rtol=0, atol=1e-11)
        np.testing.assert_allclose(st.J, block_diag(*[p.J for p in parts]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(st.dJdq, np.concatenate([p.dJ @ dqi for p, dqi in
                                                            zip(parts, system.split_joints(dq))]), rtol=0, atol=1e-11)
        np.testing.assert_allclose(system.stack.jacobian(q + 0.0), st.J, rtol=0, atol=0)
        if system.n == 3:
            np.testing.assert_allclose(st.poses, np.array([p.pose for p in parts]), rtol=0, atol=1e-12)
        else:
            for pose, part in zip(st.poses, parts):
                np.testing.assert_allclose(pose.homogeneous, part.pose.homogeneous, rtol=0, atol=1e-12)


def test_arm_stack_batch_equals_its_rows(rng):
    system = prepare(RunOptions(scenario="three_arms", duration=0.1)).system
    Q, DQ = rng.uniform(-2, 2, (7, system.N)), rng.normal(0, 1, (7, system.N))
    Q[3], DQ[3] = Q[0], DQ[0]  # repeated rows are computed once (as in a Jacobian's batch) ...
    Q[5] = Q[1]  # ... and a repeated q with another dq shares only the velocity-free terms
    batch = system.stack.terms(Q, DQ)
    for k in range(7):
        one = system.stack.terms(Q[k].copy(), DQ[k].copy())
        for name in ("D", "h", "J", "dJdq", "poses"):
            np.testing.assert_allclose(getattr(batch, name)[k], getattr(one, name), rtol=0, atol=1e-13, err_msg=name)
    np.testing.assert_allclose(system.stack.jacobian(Q.copy()), batch.J, rtol=0, atol=1e-13)


@pytest.mark.parametrize("scenario", ["paper", "three_arms", "two_ur5"])
def test_stacked_grasp_kinematics_match_each_grasp(scenario, rng):
    """J_o, dJ_o/dt and the gripper poses, stacked (and batched), against the per-grasp formulas."""
    run = prepare(RunOptions(scenario=scenario, duration=0.1))
    grasps, task = run.system.grasps, run.system.task
    poses = [task.integrate(run.initial.pose0, rng.normal(0, 0.3, task.dim)) for _ in range(4)]
    velocities = rng.normal(0, 1, (4, task.dim))
    for pose, v in zip(poses, velocities):
        J_o, dJ_o, targets = grasps.stacked_kinematics(pose, v)
        np.testing.assert_allclose(J_o, np.vstack(grasps.jacobians(pose)), rtol=0, atol=1e-14)
        np.testing.assert_allclose(dJ_o, np.vstack(grasps.jacobian_derivatives(pose, v)), rtol=0, atol=1e-14)
        for got, want in zip(targets, grasps.gripper_poses(pose)):
            np.testing.assert_allclose(task.difference(want, got), 0.0, atol=1e-14)
    if task.dim == 3:
        J_o, dJ_o, targets = grasps.stacked_kinematics(np.array(poses), velocities)
        for k, (pose, v) in enumerate(zip(poses, velocities)):
            one = grasps.stacked_kinematics(pose, v)
            for got, want in zip((J_o[k], dJ_o[k], targets[k]), one):
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


def test_closed_form_ik_paths_agree(paper_arms, rng):
    """One pose on a branch, a batch of them, the solution nearest a seed (no branch), and
    Arm.ik (which checks FK): the same angles, the true ones where the branches are apart."""
    arm = paper_arms[0]
    qs = rng.uniform(-3, 3, (200, 3))
    poses = np.array([arm.pose(q) for q in qs])
    seeds = qs + rng.normal(0, 0.05, qs.shape)
    nearest = arm.closed_form_ik(poses, seeds)  # no branch: nearest the seed, here the true q
    apart = np.linalg.norm(arm.closed_form_ik(poses, seeds, 1) - arm.closed_form_ik(poses, seeds, -1), axis=1) > 0.5
    assert apart.sum() > 150  # the rest have the elbow within a few degrees of straight: either branch is "nearest"
    np.testing.assert_allclose(nearest[apart], qs[apart], rtol=0, atol=1e-9)
    for branch in (1, -1):
        batch = arm.closed_form_ik(poses, seeds, branch)
        on_branch = np.array([arm.elbow_branch(q) == branch for q in qs]) & apart
        np.testing.assert_allclose(batch[on_branch], nearest[on_branch], rtol=0, atol=1e-9)
        for pose, seed, q_batch in zip(poses, seeds, batch):
            one = arm.closed_form_ik(pose, seed, branch)
            np.testing.assert_allclose(one, q_batch, rtol=0, atol=1e-12)
            np.testing.assert_allclose(arm.ik(pose, seed=seed, branch=branch), one, rtol=0, atol=1e-12)
            np.testing.assert_allclose(arm.pose(one), pose, rtol=0, atol=1e-9)
            assert arm.elbow_branch(one) == branch
    from cooppin.errors import KinematicsError

    far = np.array([10.0, 0.0, 0.0])  # the wrist 9.5 m from the shoulder; the reach is 4.1 m
    with pytest.raises(KinematicsError, match="out of reach"):
        arm.closed_form_ik(far, seeds[0], 1)
    with pytest.raises(KinematicsError, match=r"pose \[10\.\s+0\.\s+0\.\] is out of reach"):
        arm.closed_form_ik(np.array([poses[0], far]), seeds[0], -1)


def _perturbed_states(sim, run, rng, count):
    y0 = np.concatenate([sim.plant.initial_state(run.initial.q0, run.initial.pose0, run.initial.velocity0),
                         sim.controller.state])
    ys = y0 + rng.normal(0, 1e-3, (count, y0.size))
    return ys


@pytest.mark.parametrize("plant", ["pinocchio", "full", "reduced"])
def test_batched_prepare_equals_one_state_prepare(plant, rng):
    """Every quantity of a batched Prepared equals that of the same state prepared alone."""
    run = prepare(RunOptions(plant=plant, duration=0.1))
    sim = run.simulation
    assert sim.plant.supports_batch
    n_p = sim.plant.state_dim
    states = _perturbed_states(sim, run, rng, 6)[:, :n_p]
    tau_d = np.array([sim.disturbance(0.1 * k) for k in range(6)])
    tau = rng.normal(0, 50, (6, sim.system.N))
    batch = sim.plant.prepare(0.0, states, tau_d)
    out_b = batch.output(tau)
    for k in range(6):
        if plant == "reduced":  # its IK seeds follow single states: start each from the initial seeds
            sim.plant.initial_state(run.initial.q0, run.initial.pose0)
        one = sim.plant.prepare(0.0, states[k].copy(), tau_d[k])
        np.testing.assert_allclose(batch.force_offset[k], one.force_offset, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(batch.force_gain[k], one.force_gain, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(batch.derivative(tau)[k], one.derivative(tau[k]), rtol=1e-10, atol=1e-9)
        out = one.output(tau[k])
        for name in ("q", "dq", "ddq", "pose", "velocity", "acceleration", "F_e", "F_I"):
            np.testing.assert_allclose(getattr(out_b, name)[k], getattr(out, name), rtol=1e-10, atol=1e-9,
                                       err_msg=name)
        assert out_b.closure_position[k] == pytest.approx(out.closure_position, rel=1e-6, abs=1e-15)


@pytest.mark.parametrize("controller,plant", [("pid", "pinocchio"), ("npid", "pinocchio"), ("pid", "full"),
                                              ("npid", "full"), ("npid", "reduced")])
def test_closed_loop_batch_equals_rows(controller, plant, rng):
    run = prepare(RunOptions(controller=controller, plant=plant, duration=0.1))
    sim = run.simulation
    assert sim.batched
    ys = _perturbed_states(sim, run, rng, 5)
    batch = sim.closed_loop_batch(0.2, ys)
    for k in range(5):
        np.testing.assert_allclose(batch[k], sim.closed_loop(0.2, ys[k].copy()), rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("plant", ["pinocchio", "full", "reduced"])
def test_a_batch_of_one_after_the_same_state_alone(plant, rng):
    """The caches keyed on a state's value (J_e, J_o and the force split) tell one state from a
    batch holding only it: same bytes, not the same shape."""
    run = prepare(RunOptions(controller="npid", plant=plant, duration=0.1))
    sim = run.simulation
    y = _perturbed_states(sim, run, rng, 1)[0]
    one = sim.closed_loop(0.1, y)
    np.testing.assert_allclose(sim.closed_loop_batch(0.1, y[None, :])[0], one, rtol=1e-12, atol=1e-9)
    rows, error, _ = sim.sample_rows([0.1], y[None, :], Extremes())
    assert error is None and rows["q"].shape == (1, sim.system.N)
    np.testing.assert_allclose(sim.closed_loop(0.1, y), one, rtol=0, atol=0)


@pytest.mark.parametrize("plant", ["pinocchio", "full", "reduced"])
def test_jacobian_matches_central_differences(plant, rng):
    """Simulation.jacobian (forward differences, one batch) against central differences of the one-state loop."""
    run = prepare(RunOptions(controller="npid", plant=plant, duration=0.1))
    sim = run.simulation
    y = _perturbed_states(sim, run, rng, 1)[0]
    J = sim.jacobian(0.2, y)
    n = y.size
    central = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(y[j]))
        up, down = y.copy(), y.copy()
        up[j] += h
        down[j] -= h
        central[:, j] = (sim.closed_loop(0.2, up) - sim.closed_loop(0.2, down)) / (2 * h)
    scale = np.abs(central).max(axis=0)  # per column: entries reach ~1e5 (the stiff gains)
    assert np.all(np.abs(J - central) <= 1e-5 * scale + 1e-6), np.max(np.abs(J - central) / (scale + 1))
    # the kinematic rows are exact: d(q)/dt = dq and, planar, d(x_o)/dt = dx_o
    n_q = 0 if plant == "reduced" else sim.system.N
    n_x = 3
    if n_q:
        np.testing.assert_allclose(J[:n_q, n_q + n_x : 2 * n_q + n_x], np.eye(n_q), atol=1e-7)
    np.testing.assert_allclose(J[n_q : n_q + n_x, 2 * n_q + n_x : 2 * n_q + 2 * n_x], np.eye(3), atol=1e-7)


def _unbatched(run, plant: bool = True):
    """No batches at all (plant too), or (plant=False) only the controller evaluated per state."""
    run.simulation.controller.supports_batch = False
    if plant:
        run.simulation.plant.supports_batch = False
    assert run.simulation.batched is not plant
    assert ("per state" in run.simulation.batching) is not plant
    return run


@pytest.mark.parametrize("whole", [True, False], ids=["unbatched", "controller-per-state"])
@pytest.mark.parametrize("plant", ["pinocchio", "full", "reduced"])
def test_batched_samples_equal_one_by_one(plant, whole, rng):
    """The logged rows of a batch of samples equal those logged one at a time, and those of a
    batch whose controller is called once per state (the fallback for controllers without batches)."""
    run = prepare(RunOptions(controller="npid", plant=plant, duration=0.1))
    sim = run.simulation
    ys = _perturbed_states(sim, run, rng, 7)
    ts = [0.005 * k for k in range(7)]
    rows_b, err_b, _ = sim.sample_rows(ts, ys, Extremes())
    _unbatched(run, plant=whole)
    rows_1, err_1, _ = sim.sample_rows(ts, ys, Extremes())
    assert err_b is None and err_1 is None
    for name in rows_1:
        np.testing.assert_allclose(rows_b[name], rows_1[name], rtol=1e-10, atol=1e-8, err_msg=name)


@pytest.mark.parametrize("scenario,plant", [("paper", "full"), ("three_arms", "full"), ("three_arms", "reduced")])
def test_batched_run_equals_unbatched_run(scenario, plant):
    """A short run with batching on and off: the same record to the integrator's tolerance
    (two arms, and three arms whose J_o is 9 x 3)."""
    options = RunOptions(scenario=scenario, controller="npid", plant=plant, duration=0.3)
    batched = prepare(options)
    result_b = batched.simulation.run(batched.initial, 0.3, batched.integrator, batched.log_rate, progress=False)
    plain = _unbatched(prepare(options))
    result_1 = plain.simulation.run(plain.initial, 0.3, plain.integrator, plain.log_rate, progress=False)
    assert result_b.ok and result_1.ok and result_b.t.size == result_1.t.size == 61
    assert result_b.extra["njev"] > 0 and result_1.extra["njev"] == 0  # LSODA's own differences when unbatched
    e_b, e_1 = result_b.data["e"], result_1.data["e"]
    assert np.max(np.abs(e_b - e_1)) < 1e-6 and np.max(np.abs(e_1)) > 1e-4
    np.testing.assert_allclose(result_b.data["tau"], result_1.data["tau"], rtol=1e-4, atol=1e-2)
    np.testing.assert_allclose(result_b.data["FI"], result_1.data["FI"], rtol=1e-4, atol=1e-3)


def test_a_bad_sample_in_a_batch_stops_at_its_own_time(tmp_path):
    """The singular run of test_loop, batched and not: it stops at the same sample with the same samples kept."""
    from conftest import REPO

    text = (REPO / "scenarios" / "paper.toml").read_text()
    text = text.replace('kind = "paper_case2" }', 'kind = "constant", value = [0.0, 4.6, 0.0] }')
    text = text.replace('mode = "ik"', 'mode = "paper"')
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    options = RunOptions(scenario=scenario, controller="pid", duration=3.0)
    runs = []
    for switch in (False, True):
        run = prepare(options)
        if switch:
            _unbatched(run)
        runs.append(run.simulation.run(run.initial, 3.0, run.integrator, run.log_rate, progress=False))
    batched, plain = runs
    assert not batched.ok and not plain.ok
    assert batched.t.size == plain.t.size > 0
    assert batched.message == plain.message
    np.testing.assert_allclose(batched.data["xo"], plain.data["xo"], rtol=0, atol=1e-5)


def test_batching_is_off_where_it_does_not_apply():
    """A controller without supports_batch (a user's, by default) is called once per state of the
    plant's batches, and the run says so; the CNN batches; the spatial scenarios evaluate one state
    at a time."""
    cnn = prepare(RunOptions(controller="cnn", duration=0.1)).simulation
    assert cnn.batched and cnn.batching == "vectorised: plant and controller"
    run = prepare(RunOptions(controller="pid", duration=0.1))
    run.controller.supports_batch = False  # as a controller that does not set it
    assert run.simulation.batched and "controller 'pid' evaluated per state" in run.simulation.batching
    assert not prepare(RunOptions(scenario="two_ur5", controller="npid", duration=0.1)).simulation.batched
    _, result, info = simulate(RunOptions(scenario="two_ur5", controller="npid", duration=0.05), progress=False)
    assert info["status"] == "ok" and result.extra["njev"] == 0


@pytest.mark.parametrize("error", ["singular", "kinematics"])
def test_samples_pending_at_a_failure_are_kept(error):
    """A failure inside the integrator (a singular KKT matrix, an unreachable pose) stops the run;
    the samples taken before it, still waiting for their batch, are logged: the same ones as
    when every sample is logged at once."""
    import numpy.linalg

    from cooppin.errors import KinematicsError

    results = []
    for batched in (True, False):
        run = prepare(RunOptions(controller="npid", duration=1.0))
        if not batched:
            _unbatched(run)
        sim = run.simulation
        healthy = sim.closed_loop

        def failing(t, y, healthy=healthy):
            if t > 0.13:
                raise (numpy.linalg.LinAlgError("singular matrix") if error == "singular"
                       else KinematicsError("out of reach"))
            return healthy(t, y)

        sim.closed_loop = failing
        results.append(sim.run(run.initial, 1.0, run.integrator, run.log_rate, progress=False))
    batched, plain = results
    assert not batched.ok and batched.t.size >= 26  # every 5 ms up to the last step completed before 0.13 s
    np.testing.assert_array_equal(batched.t, plain.t)
    assert ("singular linear system" if error == "singular" else "KinematicsError") in batched.message
    assert 0.125 <= batched.t_stop <= 0.135 and np.all(np.isfinite(batched.data["tau"]))


def test_a_sample_that_cannot_be_evaluated_keeps_the_samples_before_it():
    """One state at a time, logged samples are still evaluated in chunks: a sample whose evaluation
    fails (here a singular linear system at exactly t = 0.1 s, which only the logging asks for)
    stops the run at its own time, with the 20 samples before it (0 to 0.095 s) kept."""
    import numpy.linalg

    run = prepare(RunOptions(controller="npid", duration=1.0))
    _unbatched(run)
    sim = run.simulation
    healthy = sim.evaluate

    def failing(t, y, *args, healthy=healthy):
        if t == 0.1:
            raise numpy.linalg.LinAlgError("singular matrix")
        return healthy(t, y, *args)

    sim.evaluate = failing
    result = sim.run(run.initial, 1.0, run.integrator, run.log_rate, progress=False)
    assert not result.ok and "singular linear system at t = 0.1 s" in result.message
    np.testing.assert_allclose(result.t, np.arange(20) / 200.0)
    assert result.t_stop == 0.1 and np.all(np.isfinite(result.data["tau"]))
