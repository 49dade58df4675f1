"""The CNN controller's batched path (94)-(97) against its one-state path.

The simulation loop hands a batch of states to a controller that sets
``supports_batch`` (planar tasks): the logged samples, each with its own
reference, and a Jacobian's columns, all at one reference. Each row of the
batch must be what the same state gives alone, and a run must not depend on
whether the controller was batched.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cooppin.control.cnn import CNNController
from cooppin.control.kinematics import Kinematics
from cooppin.record.metrics import performance_indices
from cooppin.runner import RunOptions, prepare
from cooppin.signals import Measurement, Reference

#: Rows in the test batches.
B = 7


def close_rows(batch: np.ndarray, one: np.ndarray, what: str) -> None:
    """One row of a batch against the one-state result, to 1e-10 of the result's scale."""
    assert_allclose(batch, one, rtol=1e-10, atol=1e-10 * np.abs(one).max(), err_msg=what)


def random_batch(paper_setup, kin: Kinematics, seed: int):
    """B measurements near the Case 2 start, B references along the path, B states z and wrenches F_e."""
    rng = np.random.default_rng(seed)
    _, system, traj, ic = paper_setup["2"]
    times = np.linspace(0.1, 0.7, B)
    x, dx, ddx = (np.array([traj.sample(t)[k] for t in times]) for k in range(3))
    meas = Measurement(q=ic.q0_stacked + rng.normal(0, 0.05, (B, kin.N)), dq=rng.normal(0, 0.5, (B, kin.N)),
                       pose=x + rng.normal(0, 0.01, (B, kin.n)), velocity=dx + rng.normal(0, 0.1, (B, kin.n)))
    ref = Reference(t=times, x=x, dx=dx, ddx=ddx, F_Id=rng.normal(0, 1.0, kin.m * kin.n))
    ctrl = CNNController(kin)
    z = rng.normal(0, 0.05, (B, ctrl.state_dim))
    F_e = rng.normal(0, 5.0, (B, kin.m * kin.n))
    return meas, ref, z, F_e


def row(meas: Measurement, ref: Reference, k: int) -> tuple[Measurement, Reference]:
    """State k of a batch (a reference per row), as fresh one-state objects."""
    return (Measurement(*(np.array(f[k]) for f in meas)),
            Reference(t=float(ref.t[k]), x=ref.x[k].copy(), dx=ref.dx[k].copy(), ddx=ref.ddx[k].copy(), F_Id=ref.F_Id))


@pytest.mark.parametrize("shared", [False, True], ids=["reference-per-row", "one-reference"])
@pytest.mark.parametrize("defaults", [True, False], ids=["defaults", "nondefault"])
def test_batched_law_and_rate_equal_each_row(kin, paper_setup, nondefault, shared, defaults):
    """law (94) and state_derivative (97) of a batch: row by row what each state gives alone,
    both for the logged samples' batches (a reference per row) and for a Jacobian's (one for all)."""
    meas, ref, z, F_e = random_batch(paper_setup, kin, seed=21)
    if shared:
        ref = Reference(t=float(ref.t[0]), x=ref.x[0], dx=ref.dx[0], ddx=ref.ddx[0], F_Id=ref.F_Id)
    ctrl = CNNController(kin, None if defaults else nondefault)
    assert ctrl.supports_batch
    law = ctrl.law(meas, ref, z)
    rate = ctrl.state_derivative(meas, ref, z, F_e)
    sig = ctrl.signals(meas, ref)
    assert law.force_gain is None and law.tau_free.shape == (B, kin.N) and rate.shape == z.shape
    batch_ref = ref if not shared else Reference(np.full(B, ref.t), np.tile(ref.x, (B, 1)), np.tile(ref.dx, (B, 1)),
                                                 np.tile(ref.ddx, (B, 1)), ref.F_Id)
    for k in range(B):
        one_meas, one_ref = row(meas, batch_ref, k)
        one = CNNController(kin, ctrl.params)
        close_rows(law.tau_free[k], one.law(one_meas, one_ref, z[k].copy()).tau_free, f"tau, row {k}")
        one_rate = one.state_derivative(one_meas, one_ref, z[k].copy(), F_e[k].copy())
        close_rows(rate[k, : ctrl.layout.force.start], one_rate[: ctrl.layout.force.start], f"dW, row {k}")
        close_rows(rate[k, ctrl.layout.force], one_rate[ctrl.layout.force], f"force integral rate, row {k}")
        one_sig = one.signals(one_meas, one_ref)
        for name, values in sig.regressors.items():
            close_rows(values[k], one_sig.regressors[name], f"regressor {name}, row {k}")
        for name in ("s", "v", "dv"):
            close_rows(getattr(sig, name)[k], getattr(one_sig, name), f"{name}, row {k}")
        close_rows(sig.Lambda_phi[k], one_sig.Lambda_phi, f"Lambda_phi, row {k}")


def test_batched_weights_are_views_of_z(kin):
    """The weights of a batch, one by one and stacked, are views of z (the rate (97) is written
    into the stacked view in place), each row those of its own state."""
    ctrl = CNNController(kin)
    z = np.arange(3 * ctrl.state_dim, dtype=float).reshape(3, -1)
    stacked = ctrl.layout.stacked_weights(z)
    assert stacked.shape == (3, 444, kin.N) and np.shares_memory(stacked, z)
    for name, view in ctrl.layout.weights(z).items():
        assert view.shape == (3, ctrl.layout.rows[name], kin.N) and np.shares_memory(view, z)
        assert_allclose(view[1], ctrl.layout.weights(z[1])[name], rtol=0, atol=0, err_msg=name)
        assert_allclose(view, stacked[:, ctrl.layout.row_slices[name]], rtol=0, atol=0, err_msg=name)


@pytest.mark.parametrize("plant", ["full", "reduced"])
def test_closed_loop_batch_equals_one_state_loop(plant, rng):
    """The loop's batch evaluation (a Jacobian's columns) with the batched CNN, row by row."""
    run = prepare(RunOptions(controller="cnn", plant=plant, duration=0.1))
    sim = run.simulation
    assert sim.batching == "vectorised: plant and controller"
    y0 = np.concatenate([sim.plant.initial_state(run.initial.q0, run.initial.pose0, run.initial.velocity0),
                         sim.controller.state])
    ys = y0 + rng.normal(0, 1e-3, (5, y0.size))
    ys[:, sim.plant.state_dim :] += rng.normal(0, 0.05, (5, sim.controller.state_dim))  # weights away from zero
    batch = sim.closed_loop_batch(0.2, ys)
    for k in range(5):
        if plant == "reduced":  # its IK seeds follow single states: start each from the initial seeds
            sim.plant.initial_state(run.initial.q0, run.initial.pose0)
        one = sim.closed_loop(0.2, ys[k].copy())
        close_rows(batch[k, : sim.plant.state_dim], one[: sim.plant.state_dim], f"plant rate, row {k}")
        close_rows(batch[k, sim.plant.state_dim :], one[sim.plant.state_dim :], f"controller rate, row {k}")


@pytest.mark.parametrize("case", ["1", "2"])
@pytest.mark.parametrize("plant", ["full", "reduced"])
def test_batched_run_equals_run_with_the_controller_per_state(plant, case):
    """A run (1 s, the preferred integrator) with the batched CNN and with it evaluated per state:
    the same metrics and logged torques to 1e-9."""
    results = []
    for batched in (True, False):
        run = prepare(RunOptions(controller="cnn", case=case, plant=plant, duration=1.0))
        if not batched:
            run.simulation.controller.supports_batch = False
            assert "per state" in run.simulation.batching
        else:
            assert run.simulation.batching == "vectorised: plant and controller"
        results.append(run.simulation.run(run.initial, 1.0, run.integrator, run.log_rate, progress=False))
    batched, plain = results
    assert batched.ok and plain.ok and batched.t.size == plain.t.size == 201
    m_b, m_1 = performance_indices(batched.t, batched.data["e"]), performance_indices(plain.t, plain.data["e"])
    for name in ("ISE", "IAE", "ITAE"):
        assert m_b[name] == pytest.approx(m_1[name], rel=1e-9), name
    for name in ("tau", "FI", "Fe"):
        close_rows(batched.data[name], plain.data[name], name)


@pytest.mark.parametrize("scenario", ["paper", "short_arms", "three_arms", "two_ur5"])
def test_shipped_scenarios_run_the_cnn(scenario):
    """Every shipped scenario runs the CNN (0.05 s): batched on the planar ones, one state at a time
    on the spatial one (whose poses are not arrays)."""
    run = prepare(RunOptions(scenario=scenario, controller="cnn", duration=0.05))
    result = run.simulation.run(run.initial, 0.05, run.integrator, run.log_rate, progress=False)
    assert result.ok, result.message
    assert np.all(np.isfinite(result.data["tau"])) and np.all(np.isfinite(result.data["e"]))
    planar = run.system.task.batchable
    assert run.controller.supports_batch is planar
    assert (result.extra["batching"] == "vectorised: plant and controller") is planar
