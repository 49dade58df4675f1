"""Scenario files: the paper's scenario, and clear errors for bad ones."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO

from cooppin.errors import ScenarioError
from cooppin.scenario import build_system, build_trajectory, initial_condition, load_scenario

PAPER = (REPO / "scenarios" / "paper.toml").read_text()
CASE2_Q = [2.5607, -1.9798, -0.5809, 0.5809, 1.9798, 0.5809]


def start(text, tmp_path, **kw):
    path = tmp_path / "s.toml"
    path.write_text(text)
    sc = load_scenario(path, **kw)
    system = build_system(sc)
    return sc, system, initial_condition(sc, system, build_trajectory(sc))


def test_paper_scenario_values():
    sc = load_scenario("paper")
    assert sc.case == "2" and sc.task == "planar" and sc.gravity == (0.0, -9.81, 0.0)
    assert [a.base_xyz for a in sc.arms] == [(-1.0, 0.0, 0.0), (1.0, 0.0, 0.0)]
    assert sc.payload.mass == 0.2 and sc.payload.inertia == 0.1
    assert sc.paper_q0 == tuple(CASE2_Q)


def test_ik_start_reproduces_paper_case2_vector(paper_setup):
    _, system, traj, ic = paper_setup["2"]
    np.testing.assert_allclose(ic.q0_stacked, CASE2_Q, atol=1e-4)
    np.testing.assert_allclose(system.closure_errors(ic.q0, ic.pose0), 0.0, atol=1e-12)
    np.testing.assert_allclose(ic.pose0, traj.sample(0.0)[0], atol=1e-12)


def test_case1_ik_start_is_on_the_path_and_outward(paper_setup):
    _, system, traj, ic = paper_setup["1"]
    np.testing.assert_allclose(ic.pose0, traj.sample(0.0)[0], atol=1e-12)
    assert ic.branches == (-1, 1)  # elbows outward, as in Case 2


def test_paper_case1_vector_option_starts_at_mirror(tmp_path):
    sc, system, ic = start(PAPER, tmp_path, case=1, initial="paper")
    np.testing.assert_allclose(ic.pose0[:2], [0.32683, -1.65], atol=1e-4)  # -x_od(0)
    assert np.max(np.abs(ic.q0_stacked - np.array(sc.paper_q0))) < 1e-3  # projected by ~1e-4


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda t: t.replace('mass = 0.2 ', 'mass = -0.2 '), "[payload].mass must be > 0"),
        (lambda t: t.replace('mass = 0.2 ', 'mass = "heavy" '), "must be a finite number"),
        (lambda t: t.replace('[payload]', '[payload]\ncolour = "red"'), "unknown key(s) colour"),
        (lambda t: t.replace('base_xyz = [-1.0, 0.0, 0.0]', 'base_xyz = [-1.0, 0.0]'), "base_xyz must be a list of 3"),
        (lambda t: t.replace('elbow = "outward"', 'elbow = "up"', 1), "choose one of: outward"),
        (lambda t: t.replace('task = "planar"', 'task = "cylindrical"'), "choose one of: planar, spatial"),
        (lambda t: t.replace('default_case = 2', 'default_case = 7'), "no case '7'"),
        (lambda t: t.replace('{ kind = "paper_case2" }', '{ kind = "spiral" }'), "unknown trajectory kind"),
        (lambda t: t + "\n[extra]\nx = 1\n", "unknown key(s) extra"),
        (lambda t: t.replace('robot = "planar_3r"', 'robot = "nowhere.urdf"', 1), "file not found"),
    ],
)
def test_bad_scenarios(edit, message, tmp_path):
    with pytest.raises(Exception) as info:
        start(edit(PAPER), tmp_path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)
    from cooppin.errors import CoopPinError

    assert isinstance(info.value, CoopPinError)


def test_unreachable_start_refused(tmp_path):
    text = PAPER.replace('base_xyz = [1.0, 0.0, 0.0]', 'base_xyz = [9.0, 0.0, 0.0]')
    with pytest.raises(ScenarioError, match="unreachable start"):
        start(text, tmp_path)


def test_grasps_that_do_not_close_the_chain_refused(tmp_path):
    text = PAPER.replace('grasp_xyz = [0.5, 0.0, 0.0]', 'grasp_xyz = [0.7, 0.0, 0.0]')
    with pytest.raises(ScenarioError, match="does not close the chain"):
        start(text, tmp_path, initial="paper")


def test_invalid_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[scenario\nname = 1")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(path)
