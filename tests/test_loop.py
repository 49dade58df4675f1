"""Short closed-loop runs per controller and plant, the run record, and convergence."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from cooppin.record import column_names, load_record, performance_indices
from cooppin.record.check import check_record
from cooppin.runner import RunOptions, simulate
from cooppin.scenario import scenario_from_dict

DURATION = 0.4  # [s]

# Bounds on max |e| over a short Case 2 run that starts at rest on the path (e(0) = 0,
# de(0) = -dx_od(0), |dx_od(0)| = 0.125 * 13 * |(1, cos 1.6)| ~ 1.63 m/s). With
# kappa_d = 200 N s/m against an object-space inertia of a few kg, the velocity error
# decays in about M_c / kappa_d ~ 0.02-0.05 s: the position error peaks near
# 1.63 m/s * 0.05 s ~ 8 cm for the PID. The nonlinear PID's damping is (k_0 + ...) = 20 to
# 220 times larger: a few millimetres at most.
BOUND = {"pid": 0.10, "npid": 0.01}


@pytest.fixture(scope="module", params=[(c, p) for c in ("pid", "npid") for p in ("pinocchio", "full", "reduced")],
                ids=lambda p: "-".join(p))
def short_run(request, tmp_path_factory):
    controller, plant = request.param
    out = tmp_path_factory.mktemp(f"{controller}-{plant}")
    run, result, info = simulate(RunOptions(controller=controller, plant=plant, duration=DURATION), out=out,
                                 progress=False)
    return controller, plant, run, result, info, out


def test_tracks_within_bound(short_run):
    controller, _, _, result, info, _ = short_run
    assert info["status"] == "ok"
    err = np.abs(result.data["e"][:, :2]).max()
    assert 0 < err < BOUND[controller]


def test_record_round_trip(short_run):
    _, _, run, result, info, out = short_run
    rec = load_record(out)
    assert list(rec.columns) == column_names(3, (3, 3))
    np.testing.assert_allclose(rec.t, result.t, rtol=0, atol=0)
    np.testing.assert_allclose(rec.task("e"), result.data["e"], rtol=0, atol=0)
    np.testing.assert_allclose(rec.joints("tau"), result.data["tau"], rtol=0, atol=0)
    np.testing.assert_allclose(rec.grasp("FI"), result.data["FI"], rtol=0, atol=0)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("status", "metrics", "controller", "plant", "integrator", "duration_s", "wall_time_s",
                "max_constraint_violation", "versions", "scenario"):
        assert key in summary
    assert summary["rhs_evaluations"] == result.nfev and summary["jacobians"] == result.extra["njev"]
    sc = summary["scenario"]
    assert [a["base_xyz"] for a in sc["arms"]] == [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    assert sc["trajectory"] == {"kind": "paper_case2"} and sc["initial"]["mode"] == "ik"
    assert sc["scenario"]["case"] == "2" and summary["initial"]["mode"] == "ik"
    # the record holds its URDFs, named relative to it, with their content hashes
    for arm in summary["system"]["arms"]:
        copy = out / arm["urdf"]
        assert not Path(arm["urdf"]).is_absolute() and copy.name.endswith("planar_3r.urdf")
        assert hashlib.sha256(copy.read_bytes()).hexdigest() == arm["urdf_sha256"]
    # the resolved scenario is read back by the scenario reader into the same scenario
    assert scenario_from_dict(sc, source=out / "summary.json") == dataclasses.replace(run.scenario,
                                                                                       source=out / "summary.json")
    assert summary["metrics"] == pytest.approx(performance_indices(rec.t, rec.task("e")), rel=1e-12)


def test_record_satisfies_the_equations(short_run):
    """Eqs. (1), (9), closure, split and metrics, re-derived from the URDF (record/check.py)."""
    _, plant, _, _, _, out = short_run
    worst = check_record(out, every=5)
    for key in ("eq1", "eq9", "split", "null_space", "error", "metrics"):
        assert worst[key] < 1e-6, (key, worst[key])
    assert worst["closure"] < (1e-10 if plant == "reduced" else 1e-7)


def test_default_tolerance_keeps_the_grasps_closed(short_run):
    """At the default tolerance the full-order plant's grasps stay closed to 1e-7 m and 1e-6 m/s
    (1e-6 / 1e-6 left 1.2e-5 m/s within 0.25 s); the reduced plant closes them by construction."""
    _, plant, _, result, info, out = short_run
    gaps = json.loads((out / "summary.json").read_text())["max_constraint_violation"]
    assert gaps == {"position": result.max_closure_position, "velocity": result.max_closure_velocity}
    limits = (1e-12, 1e-12) if plant == "reduced" else (1e-7, 1e-6)
    assert 0 <= gaps["position"] < limits[0] and 0 <= gaps["velocity"] < limits[1], gaps


def test_stops_cleanly_and_keeps_samples(tmp_path):
    """A start far from the path under a huge gain drives the arms singular: the run stops with a reason."""
    scenario = (tmp_path / "s.toml")
    from conftest import REPO

    text = (REPO / "scenarios" / "paper.toml").read_text()
    text = text.replace('kind = "paper_case2" }', 'kind = "constant", value = [0.0, 4.6, 0.0] }')
    text = text.replace('mode = "ik"', 'mode = "paper"')
    scenario.write_text(text)
    run, result, info = simulate(RunOptions(scenario=scenario, controller="pid", duration=3.0), out=tmp_path / "r",
                                 progress=False)
    assert not result.ok and info["status"].startswith("stopped:")
    assert "singular" in info["status"] or "non-finite" in info["status"]
    assert 0 < result.t.size < 3001
    rec = load_record(tmp_path / "r")
    assert rec.t.size == result.t.size and np.all(np.isfinite(rec.task("xo")))


def test_metrics_converge_with_tolerance_and_step():
    """Tightening the tolerances 10x, or halving an RK4 step, moves each metric by < 0.5 %."""
    def metrics(**kw):
        return simulate(RunOptions(controller="npid", duration=0.3, **kw), progress=False)[2]["metrics"]

    base = metrics()
    tight = metrics(rtol=1e-8, atol=1e-10)
    rk4 = metrics(integrator="rk4", step=2e-4)
    rk4_half = metrics(integrator="rk4", step=1e-4)
    for k in base:
        assert abs(tight[k] - base[k]) < 5e-3 * abs(tight[k]), k
        assert abs(rk4_half[k] - rk4[k]) < 5e-3 * abs(rk4_half[k]), k
        assert abs(rk4_half[k] - tight[k]) < 5e-3 * abs(tight[k]), k


@pytest.mark.parametrize("controller", ["npid", "pid"])
def test_default_integrator_agrees_with_converged_radau_and_lsoda(controller):
    """CVODE at the default tolerance against two other integrators run tight (Radau 1e-10, LSODA
    1e-9 / 1e-11) over 1 s: metrics within 1e-5 relative, payload path within 1e-7 m."""
    def run(**kw):
        return simulate(RunOptions(controller=controller, duration=1.0, **kw), progress=False)

    _, default, info = run()
    assert info["integrator"]["method"] == "cvode" and info["jacobians"] > 0
    for kw in ({"integrator": "radau", "rtol": 1e-10, "atol": 1e-10},
               {"integrator": "lsoda", "rtol": 1e-9, "atol": 1e-11}):
        _, ref, ref_info = run(**kw)
        for k, v in ref_info["metrics"].items():
            assert info["metrics"][k] == pytest.approx(v, rel=1e-5), (kw, k)
        np.testing.assert_allclose(default.data["xo"], ref.data["xo"], rtol=0, atol=1e-7)


def test_loader_refuses_damaged_records(short_run, tmp_path):
    """A truncated row, a non-number, or a summary whose layout disagrees: one InputError each."""
    import shutil

    from cooppin.errors import InputError

    _, _, _, _, _, out = short_run
    for damage, needle in (
        (lambda text: text + "1.0,2.0\n", "values, the header"),
        (lambda text: text.replace("\n", "\nfoo" + ",0" * (len(text.splitlines()[0].split(",")) - 1) + "\n", 1),
         "could not convert"),
    ):
        bad = tmp_path / f"bad{len(needle)}"
        shutil.copytree(out, bad)
        csv_file = bad / "timeseries.csv"
        csv_file.write_text(damage(csv_file.read_text()))
        with pytest.raises(InputError, match=needle):
            load_record(bad)
    bad = tmp_path / "layout"
    shutil.copytree(out, bad)
    summary = json.loads((bad / "summary.json").read_text())
    summary["layout"]["dofs"] = [3, 3, 3]
    (bad / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(InputError, match="columns do not match"):
        load_record(bad)


def test_runaway_guard_stops_cleanly(monkeypatch, tmp_path):
    """An integration that needs absurdly many evaluations stops with a reason and keeps its samples."""
    from cooppin.sim import integrators

    monkeypatch.setattr(integrators, "MAX_EVALUATIONS_PER_SECOND", 200)
    _, result, info = simulate(RunOptions(controller="npid", duration=0.5), out=tmp_path / "r", progress=False)
    assert not result.ok and "evaluations" in info["status"]
    assert 0 < result.t.size < 101
    assert load_record(tmp_path / "r").t.size == result.t.size


def test_an_interrupted_run_keeps_its_samples(tmp_path, monkeypatch):
    """Ctrl-C in the middle of a run: the samples before it are kept, the status says interrupted."""
    from cooppin.runner import prepare, run_prepared

    run = prepare(RunOptions(controller="pid", duration=1.0))
    sim = run.simulation
    original = sim.closed_loop
    calls = {"n": 0}

    def interrupt_later(t, y):
        calls["n"] += 1
        if t > 0.5:
            raise KeyboardInterrupt
        return original(t, y)

    monkeypatch.setattr(sim, "closed_loop", interrupt_later)
    _, result, info = run_prepared(run, out=tmp_path / "r", progress=False)
    assert result.status == "interrupted" and info["status"] == "interrupted"
    assert result.extra["exit_code"] == 130 and info["stop_reason"].startswith("interrupted at t = ")
    rec = load_record(tmp_path / "r")
    assert 0.45 <= rec.t[-1] <= 0.5 + 1e-12 and rec.t.size == int(round(rec.t[-1] * 200)) + 1
    assert np.all(np.isfinite(rec.task("e")))


def test_on_logged_sees_every_sample_once_in_order():
    """The hook a live viewer uses: every logged row, once, in time order, equal to the record's."""
    from cooppin.runner import prepare

    run = prepare(RunOptions(controller="pid", duration=0.5))
    seen_t, seen_e = [], []
    result = run.simulation.run(run.initial, run.duration, run.integrator, run.log_rate, progress=False,
                                on_logged=lambda t, rows: (seen_t.append(t.copy()), seen_e.append(rows["e"].copy())))
    assert len(seen_t) > 1  # logged in several batches
    np.testing.assert_array_equal(np.concatenate(seen_t), result.t)
    np.testing.assert_array_equal(np.concatenate(seen_e), result.data["e"])
