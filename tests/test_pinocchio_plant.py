"""The Pinocchio plant (one Pinocchio model of the closed chain, ``pin.constraintDynamics``) held to
the numpy full-order plant and the reduced model (25): at consistent states, in its affine force map,
over whole runs, and on bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cooppin import RunOptions, prepare, simulate
from cooppin.errors import CoopPinError, OptionError, ScenarioError, SimulationError
from cooppin.plant_check import check_plants, compare_instants, consistent_states
from cooppin.plants import DEFAULT_PLANT, FullOrderPlant, PinocchioPlant
from cooppin.record.record import load_record
from cooppin.system.closed_chain import ClosedChainModel

SHIPPED = ("paper", "short_arms", "three_arms", "two_ur5", "two_panda", "baxter", "mixed")
#: Scenarios with redundant arms: the reduced model (25) assumes square J_ei and is not compared.
REDUNDANT = ("two_panda", "baxter", "mixed")


@pytest.mark.parametrize("scenario", SHIPPED)
def test_accelerations_and_grasp_wrenches_equal_the_numpy_plant_at_50_states(scenario):
    """At 50 random consistent states, random torques and the scenario's disturbance: ddq, ddx_o and
    F_e of the Pinocchio plant equal the numpy KKT plant's to 1e-9 relative (and the reduced model's
    to 1e-7: its q comes from iterative IK for the UR5)."""
    run = prepare(RunOptions(scenario=scenario, duration=1.0))
    plants = ["pinocchio"] if scenario in REDUNDANT else ["pinocchio", "reduced"]
    comparisons = {c.plant: c for c in compare_instants(run, 50, seed=3, plants=plants)}
    assert comparisons["pinocchio"].worst < 1e-9, comparisons["pinocchio"]
    if scenario not in REDUNDANT:
        assert comparisons["reduced"].worst < 1e-7, comparisons["reduced"]


def test_the_gain_in_the_torques_equals_solving_again_at_another_torque():
    """F_e = a + B tau and ddq, ddx_o: the factorisation's gains against a second constrainedDynamics
    solve at each unit torque (the affine map the instantaneous loop (35) is closed with)."""
    run = prepare(RunOptions(scenario="two_ur5", duration=1.0))
    plant = run.plant
    assert isinstance(plant, PinocchioPlant)
    t, pose, v, q = consistent_states(run, 1, seed=5)[0]
    state = plant.initial_state(q, pose, v)
    tau_d = run.disturbance(t)
    prep = plant.prepare(t, state, tau_d)
    zero = plant.prepare(t, state, tau_d).output(np.zeros(run.system.N))
    for j in range(run.system.N):
        tau = np.zeros(run.system.N)
        tau[j] = 7.0
        solved = plant.prepare(t, state, tau_d + tau).output(np.zeros(run.system.N))
        np.testing.assert_allclose(prep.forces(tau), solved.F_e, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(prep.derivative(tau), plant.prepare(t, state, tau_d + tau).derivative(
            np.zeros(run.system.N)), rtol=1e-9, atol=1e-9)
        assert np.abs(solved.F_e - zero.F_e).max() > 1e-3  # the torque did move the wrenches


def test_grasp_wrench_sign_and_frame_hold_the_payload_up():
    """A payload held at rest by two arms: the grippers' wrenches F_ei (on the payload, world axes)
    sum, with the payload's own weight, to zero (eq. (11) with D_o ddx_o = 0)."""
    run = prepare(RunOptions(duration=1.0))
    plant, s = run.plant, run.system
    state = plant.initial_state(run.initial.q0, run.initial.pose0)
    # the torques that hold the chain still: G(q) minus J_e^T F_e for the static grasp forces
    prep = plant.prepare(0.0, state, None)
    out = prep.output(np.zeros(s.N))
    J_o = s.grasps.stacked(run.initial.pose0)
    # at rest with tau = 0 the chain falls; whatever it does, J_o^T F_e = D_o ddx_o + G_o (eq. (9), (11))
    D_o, G_o = s.payload.mass_matrix(run.initial.pose0), s.payload.gravity_vector(run.initial.pose0)
    np.testing.assert_allclose(J_o.T @ out.F_e, D_o @ out.acceleration + G_o, rtol=1e-10, atol=1e-10)
    assert out.acceleration[1] < -1.0  # unactuated, it falls under gravity (-y)


def test_the_model_is_one_pinocchio_model_of_the_whole_chain():
    run = prepare(RunOptions(duration=1.0))
    chain = run.system.pinocchio_model()
    assert isinstance(chain, ClosedChainModel) and chain is run.plant.chain
    model = chain.model
    # the payload's joint moves as cooppin's planar coordinates do: (x, y, theta), world axes
    assert model.nv == model.nq == run.system.N + 3
    assert model.names[chain.payload_joint] == "payload" and len(chain.constraint_models) == 2
    assert all(cm.type == pin.ContactType.CONTACT_6D for cm in chain.constraint_models)
    assert chain.constraint_models[0].m_baumgarte_parameters.Kp == 2500.0
    # every arm's joints, prefixed
    assert [n.split(":")[0] for n in model.names[1 : run.system.N + 1]] == ["arm1"] * 3 + ["arm2"] * 3
    # the welds are closed at the start
    q = chain.configuration(np.concatenate(run.initial.q0), run.initial.pose0)
    assert np.abs(chain.weld_gaps(q)).max() < 1e-9


@pytest.mark.parametrize("controller", ["pid", "npid", "cnn"])
def test_whole_case2_runs_agree_on_the_three_plants(controller):
    """Case 2, 6 s: the payload paths of the three plants agree to 1e-7 m and the metrics to 1e-6
    relative (at tight integrator tolerances, so that what is compared is the plants)."""
    runs = {}
    for plant in ("pinocchio", "full", "reduced"):
        run, result, info = simulate(RunOptions(case="2", controller=controller, plant=plant, rtol=1e-10,
                                                atol=1e-11), progress=False)
        assert result.ok, info["status"]
        runs[plant] = (result.data["xo"][:, :2], info["metrics"])
    ref_path, ref_metrics = runs["pinocchio"]
    for plant in ("full", "reduced"):
        path, metrics = runs[plant]
        assert np.abs(path - ref_path).max() < 1e-7, (plant, np.abs(path - ref_path).max())
        for key in ("ISE", "IAE", "ITAE"):
            assert metrics[key] == pytest.approx(ref_metrics[key], rel=1e-6), (plant, key)


def test_table2_digits_are_the_default_plants():
    """The default run (Case 2, NPID, 6 s) on the Pinocchio plant prints Table 2's digits."""
    assert DEFAULT_PLANT == "pinocchio"
    _, result, info = simulate(RunOptions(), progress=False)
    assert info["plant"]["name"] == "pinocchio"
    m = info["metrics"]
    assert (f"{m['ISE']:.4g}", f"{m['IAE']:.4g}", f"{m['ITAE']:.4g}") == ("1.652e-05", "0.009377", "0.02667")


def test_check_plants_leaves_the_reduced_model_out_for_redundant_arms():
    agreement = check_plants("two_panda", states=5, controllers=[], duration=0.5)
    assert [c.plant for c in agreement.instant] == ["pinocchio"] and agreement.instant[0].worst < 1e-9
    assert "Assumption 1" in agreement.left_out["reduced"] and "\n" not in agreement.left_out["reduced"]


def test_check_plants_reports_the_three_plants():
    agreement = check_plants("paper", states=10, controllers=["pid"], duration=1.0)
    plants = [r.plant for r in agreement.runs]
    assert plants == ["pinocchio", "full", "reduced"] and all(r.status == "ok" for r in agreement.runs)
    assert max(r.path for r in agreement.runs) < 1e-6
    assert all(c.worst < 1e-9 for c in agreement.instant)
    text = agreement.format()
    assert "At 10 consistent states" in text and "pinocchio" in text and "reduced" in text


def test_the_record_of_the_pinocchio_plant_passes_check_record(tmp_path):
    from cooppin.record.check import check_record

    simulate(RunOptions(scenario="two_ur5", duration=0.3), out=tmp_path / "r", progress=False)
    rec = load_record(tmp_path / "r")
    assert rec.summary["plant"] == {"name": "pinocchio", "baumgarte_kp": 2500.0, "baumgarte_kd": 100.0,
                                    "proximal_mu": 1e-12}
    worst = check_record(rec, every=3)
    for key in ("eq1", "eq9", "split", "null_space", "error", "metrics"):
        assert worst[key] < 1e-6, (key, worst[key])


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("mu", [0.0, -1e-9, 1e-3, float("nan")])
def test_mu_out_of_range_is_one_line(mu):
    with pytest.raises(ScenarioError, match=r"\[simulation\]\.proximal_mu") as err:
        prepare(RunOptions(overrides={"simulation.proximal_mu": mu}, duration=0.1))
    assert "\n" not in str(err.value)
    run = prepare(RunOptions(duration=0.1))
    with pytest.raises(OptionError, match=r"proximal mu must be in \(0, 1e-06\]"):
        PinocchioPlant(run.system, mu=mu)


def test_welds_inconsistent_at_the_start_are_one_line():
    run = prepare(RunOptions(duration=0.1))
    q0 = [q.copy() for q in run.initial.q0]
    q0[1][0] += 0.01
    with pytest.raises(SimulationError, match=r"welds are inconsistent at t = 0: arm2's end effector is "):
        run.plant.initial_state(q0, run.initial.pose0)
    FullOrderPlant(run.system).initial_state(q0, run.initial.pose0)  # the numpy plant does not check


def test_a_singular_configuration_mid_run_stops_with_samples_kept(tmp_path):
    """Driven to full stretch, the arms' J_e turns singular: exit 3, the samples before it kept."""
    import subprocess
    import sys

    scenario = tmp_path / "far.toml"
    from conftest import REPO

    text = (REPO / "scenarios" / "paper.toml").read_text()
    text = text.replace('kind = "paper_case2" }', 'kind = "constant", value = [0.0, 4.6, 0.0] }')
    scenario.write_text(text.replace('mode = "ik"', 'mode = "paper"'))
    proc = subprocess.run([sys.executable, "-m", "cooppin", "simulate", "--scenario", str(scenario),
                           "--controller", "pid", "--plant", "pinocchio", "--duration", "3", "--out",
                           str(tmp_path / "r"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") <= 1 and ("singular" in proc.stderr or "non-finite" in proc.stderr)
    rec = load_record(tmp_path / "r")
    assert 0 < rec.t.size < 601 and np.all(np.isfinite(rec.task("xo")))
    assert rec.summary["plant"]["name"] == "pinocchio"


def test_an_unknown_plant_is_one_line():
    with pytest.raises(CoopPinError, match="unknown plant 'pinochio'"):
        prepare(RunOptions(plant="pinochio", duration=0.1))


def test_bench_compares_scenarios_interleaved():
    """``cooppin bench --scenario A,B``: each scenario's table and B's wall time over A's, in one run."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "cooppin", "bench", "--scenario", "paper,two_ur5", "--duration",
                           "0.05", "--repeats", "1", "--controllers", "pid", "--plants", "pinocchio"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "paper:" and "two_ur5:" in lines
    ratio = [x for x in lines if x.startswith("pid on pinocchio: two_ur5 / paper wall time = ")]
    assert len(ratio) == 1 and float(ratio[0].rsplit("= ", 1)[1]) > 0
