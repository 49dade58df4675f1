"""The pieces both run drivers share: one RK4 step, the run log and its extremes, the sample time of an error."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cooppin.errors import CoopPinError, SimulationError, SingularityError, Terminated
from cooppin.sim.integrators import rk4_step
from cooppin.sim.runlog import Extremes, RunLog


def test_rk4_step_is_the_classical_fourth_order_step():
    h = 0.1
    y = rk4_step(lambda t, y: y, 0.0, np.array([1.0]), h)
    np.testing.assert_allclose(y, [1 + h + h**2 / 2 + h**3 / 6 + h**4 / 24], rtol=0, atol=1e-15)
    # time enters at t, t + h/2 and t + h: dy/dt = t^3 is integrated exactly
    y = rk4_step(lambda t, y: np.array([t**3]), 1.0, np.array([0.0]), 0.5)
    np.testing.assert_allclose(y, [(1.5**4 - 1.0) / 4], rtol=1e-14)


def _log(on_logged=None) -> RunLog:
    system = SimpleNamespace(n=3, N=6, m=2)
    return RunLog(system, 0.05, 100.0, (("q", "N"), ("Fe", "mn"), ("qm", "N")), on_logged)


def test_the_log_appends_rows_hands_them_on_and_builds_the_result():
    seen = []
    log = _log(lambda t, rows: seen.append((t.copy(), {k: v.copy() for k, v in rows.items()})))
    assert log.times.tolist() == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    assert log.append({"q": np.ones((2, 6)), "Fe": np.zeros((2, 6))}, {"qm": np.full(6, 7.0)}) == 2
    assert log.append({"q": np.empty((0, 0)), "Fe": np.empty((0, 0))}) == 0  # nothing good: nothing handed on
    assert len(seen) == 1 and seen[0][0].tolist() == pytest.approx([0.0, 0.01])
    assert set(seen[0][1]) == {"q", "Fe", "qm"} and np.all(seen[0][1]["qm"] == 7.0)
    log.extremes.add(np.array([[2.0, 3.0, 10.0]]), np.array([1e-7]), np.array([2e-6]))
    result = log.result(None, 0.05, 12, 3, 0.5, {"batching": "x"})
    assert result.ok and result.t.size == 2 and result.data["q"].shape == (2, 6)
    assert (result.max_cond_Je, result.max_cond_JoJ) == (3.0, 10.0)
    assert (result.max_closure_position, result.max_closure_velocity) == (1e-7, 2e-6)
    assert result.extra == {"batching": "x"} and (result.nfev, result.nsteps, result.wall_time_s) == (12, 3, 0.5)


@pytest.mark.parametrize(("failure", "status", "code"), [
    (KeyboardInterrupt(), "interrupted", 130), (Terminated(), "interrupted", 143),
    (SimulationError("non-finite q"), "stopped", None)])
def test_a_stopped_run_says_why_when_and_with_which_exit_code(failure, status, code):
    result = _log().result(failure, 0.02, 0, 0, 0.0, {})
    assert result.status == status and "t = 0.02 s" in result.message
    assert result.extra.get("exit_code") == code


def test_extremes_keep_the_largest_values():
    e = Extremes()
    e.add(np.array([[5.0, 1.0, 2.0], [1.0, 9.0, 1.0]]), np.array([1.0, 3.0]), np.array([0.5, 0.1]))
    e.add(np.array([[1.0, 1.0, 7.0]]), np.array([2.0]), np.array([0.2]))
    assert (e.cond_Je, e.cond_JoJ, e.closure_position, e.closure_velocity) == (9.0, 7.0, 3.0, 0.5)


def test_the_sample_time_is_a_declared_field_of_every_cooppin_error():
    assert SimulationError("x").sample_time is None and SingularityError("y").sample_time is None
    error = SimulationError("x")
    error.sample_time = 0.25
    assert error.sample_time == 0.25 and CoopPinError.sample_time is None


def test_a_loop_of_ones_own_logs_through_the_closed_loop_with_extremes():
    from cooppin.runner import RunOptions, prepare

    run = prepare(RunOptions(duration=0.05))
    sim = run.simulation
    y0 = np.concatenate([sim.plant.initial_state(run.initial.q0, run.initial.pose0, run.initial.velocity0),
                         sim.controller.initial_state()])
    extremes = Extremes()
    rows, error = sim.logged_rows([0.0], sim.evaluate(0.0, y0), extremes)
    assert error is None and extremes.cond_Je > 1.0 and rows["q"].shape == (1, sim.system.N)
