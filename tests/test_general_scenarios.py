"""Beyond the paper's example: three planar arms, and two UR5s in the 6-D task space.

The same code paths as the paper's scenario: the two plants agree, the record
satisfies eqs. (1), (9), the closure and the force split, energy is conserved
without torques, and every controller tracks.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO
from scipy.integrate import solve_ivp

from cooppin.plants import FullOrderPlant, PinocchioPlant
from cooppin.record import load_record
from cooppin.record.check import check_record
from cooppin.runner import RunOptions, simulate
from cooppin.scenario import build_system, build_trajectory, initial_condition, load_scenario

SCENARIOS = {"three_arms": REPO / "scenarios" / "three_arms.toml", "two_ur5": REPO / "scenarios" / "two_ur5.toml"}


@pytest.mark.parametrize("controller", ["pid", "npid", "cnn"])
def test_short_arms_scenario_tracks(controller):
    """The second planar 3R (urdf/planar_3r_short.urdf) under every controller (bounds as for the paper's)."""
    _, result, info = simulate(RunOptions(scenario=REPO / "scenarios" / "short_arms.toml", controller=controller,
                                          duration=0.3), progress=False)
    assert info["status"] == "ok"
    assert 0 < np.abs(result.data["e"][:, :2]).max() < {"pid": 0.10, "npid": 0.01, "cnn": 0.01}[controller]
DURATION = 0.3  # [s]


@pytest.fixture(scope="module", params=list(SCENARIOS))
def name(request):
    return request.param


@pytest.fixture(scope="module")
def both_plants(name, tmp_path_factory):
    """NPID runs on the three plants at tight tolerances, and their records."""
    out = {}
    for plant in ("pinocchio", "full", "reduced"):
        folder = tmp_path_factory.mktemp(f"{name}-{plant}")
        simulate(RunOptions(scenario=SCENARIOS[name], plant=plant, controller="npid", duration=DURATION,
                            rtol=1e-9, atol=1e-9), out=folder, progress=False)
        out[plant] = load_record(folder)
    out["folder"] = folder
    return out


def test_layout(name):
    sc = load_scenario(SCENARIOS[name])
    system = build_system(sc)
    if name == "three_arms":
        assert (system.m, system.n) == (3, 3)
        assert system.grasps.stacked(np.zeros(3)).shape == (9, 3)
    else:
        assert (system.m, system.n, system.N) == (2, 6, 12)
    J_o = system.grasps.stacked(initial_condition(sc, system, build_trajectory(sc)).pose0)
    assert np.linalg.matrix_rank(system.grasps.null_projector(J_o)) == (system.m - 1) * system.n


@pytest.mark.parametrize("other", ["pinocchio", "reduced"])
def test_the_plants_agree_with_the_full_order_plant(both_plants, other):
    full, rec = both_plants["full"], both_plants[other]
    assert full.summary["status"] == rec.summary["status"] == "ok"
    assert np.abs(full.task("xo") - rec.task("xo")).max() < 1e-6
    assert np.abs(full.joints("q") - rec.joints("q")).max() < 1e-6
    scale = np.abs(full.grasp("Fe")).max()
    assert np.abs(full.grasp("FI") - rec.grasp("FI")).max() < 1e-5 * scale


def test_record_satisfies_the_equations(both_plants):
    for plant in ("pinocchio", "full", "reduced"):
        rec = both_plants[plant]
        worst = check_record(rec, every=4)
        for key in ("eq1", "eq9", "split", "null_space", "error", "metrics"):
            assert worst[key] < 1e-6, (plant, key, worst[key])
        assert worst["closure"] < 1e-7


@pytest.mark.parametrize("plant_cls", [FullOrderPlant, PinocchioPlant])
def test_energy_conserved_without_torques(name, plant_cls):
    sc = load_scenario(SCENARIOS[name])
    system = build_system(sc)
    ic = initial_condition(sc, system, build_trajectory(sc))
    plant = plant_cls(system)
    x0 = plant.initial_state(ic.q0, ic.pose0)
    zero = np.zeros(system.N)
    sol = solve_ivp(lambda t, x: plant.derivative(t, x, zero), (0, 0.5), x0, method="DOP853", rtol=1e-10, atol=1e-10)

    def energy(x):
        q, xc, dq, v = plant.split_state(x)
        pose = system.task.from_coords(xc)
        kin = system.kinetic_energy(q, dq, pose, v)
        return kin + system.potential_energy(q, pose), kin

    E = np.array([energy(x) for x in sol.y.T])
    assert E[:, 1].max() > 0.5  # it really falls
    assert np.max(np.abs(E[:, 0] - E[0, 0])) < 1e-6 * max(abs(E[0, 0]), E[:, 1].max())


# Bounds on max |e| over the short run, starting at rest on the path: the payload lags the
# reference's initial velocity |dx_od(0)| (three arms: 0.2 m/s; UR5s: about 0.12 m/s) for the
# time the damping needs, M_c / kappa_d (a few kg over 200 N s/m for the PID, tens of times less
# for the NPID), plus the static sag of an uncompensated load over kappa_p: for the linear PID
# that dominates (three 3R arms' weight seen at the plate, G_c about 20 N, over 800 N/m: 2.5 cm).
# The UR5 scenario's PID gains are 25x the paper's (its own [controllers.pid]) against arms of
# about 20 kg: a sag near 1 cm.
BOUNDS = {("three_arms", "pid"): 0.05, ("three_arms", "npid"): 0.005, ("three_arms", "cnn"): 0.005,
          ("two_ur5", "pid"): 0.02, ("two_ur5", "npid"): 0.01, ("two_ur5", "cnn"): 0.01}


@pytest.mark.parametrize("controller", ["pid", "npid", "cnn"])
def test_every_controller_tracks(name, controller):
    _, result, info = simulate(RunOptions(scenario=SCENARIOS[name], controller=controller, duration=DURATION),
                               progress=False)
    assert info["status"] == "ok"
    err = np.abs(result.data["e"]).max()
    assert 0 < err < BOUNDS[(name, controller)], err


def test_refusals():
    """An under-actuated arm is refused for the task (a redundant one is an arm: tests/test_redundant.py)."""
    from cooppin.errors import DOFMismatch
    from cooppin.model import Arm

    with pytest.raises(DOFMismatch, match="too few joints.*has 2 joints"):
        Arm(REPO / "tests" / "data" / "two_link.urdf", ee_frame="ee")
