"""The public API: exports, the controller seam (registry, defaults, files, entry points, the
per-state fallback), nominal model versus plant truth, dotted overrides, and swapping parts."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import cooppin
from cooppin import (
    Controller,
    OptionError,
    RunOptions,
    ScenarioError,
    apply_overrides,
    controller_class,
    load_scenario,
    prepare,
    scenario_from_dict,
    scenario_to_dict,
    simulate,
)
from cooppin.control import registry
from cooppin.sim.runlog import Extremes
from tests.conftest import assert_one_line_error, run_cli

DURATION = 0.5  # [s]


class ObjectPID(Controller):
    """The linear PID (28) with the internal-force law (35), written as a user would, on the public seam."""

    name = "object_pid"

    def __init__(self, kinematics, kp=800.0, ki=100.0, kd=200.0, force_ki=100.0):
        super().__init__(kinematics)
        self.kp, self.ki, self.kd, self.force_ki = kp, ki, kd, force_ki

    @property
    def state_dim(self):
        return self.kin.n

    def law(self, meas, ref, z):
        e, de = self.tracking_error(meas, ref)
        u = self.kd * de + self.kp * e + self.ki * z
        return self.object_law(meas, ref, u, force_ki=self.force_ki, state_rate=e)


class Stateless(Controller):
    """The smallest controller: only law(), gravity-free PD in object space."""

    def law(self, meas, ref, z):
        e, de = self.tracking_error(meas, ref)
        return self.object_law(meas, ref, 400.0 * e + 40.0 * de)


def test_every_exported_name_exists_and_the_version_is_the_distributions():
    from importlib import metadata

    assert all(hasattr(cooppin, name) for name in cooppin.__all__)
    assert cooppin.__version__ == metadata.version("cooppin")
    for name in ("prepare", "simulate", "Controller", "ControlLaw", "Measurement", "Reference", "load_record",
                 "CoopPinError", "FullOrderPlant", "ReducedPlant", "load_scenario", "register_controller"):
        assert name in cooppin.__all__


def test_a_users_pid_on_the_seam_equals_the_built_in_pid():
    """Two formulations of (28) + (34)-(35): the built-in batched PIDController and ObjectPID, which
    does not batch and runs through the loop's per-state fallback. Same run to the integrator's noise."""
    _, ref, info_ref = simulate(RunOptions(controller="pid", duration=DURATION), progress=False)
    run, mine, info = simulate(RunOptions(controller=ObjectPID, duration=DURATION), progress=False)
    assert info["status"] == "ok" and "per state" in info["batching"]
    assert info["controller"]["name"] == "object_pid"
    assert info["controller"]["parameters"] == {"kp": [800.0], "ki": [100.0], "kd": [200.0], "force_ki": [100.0]}
    np.testing.assert_allclose(mine.data["e"], ref.data["e"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine.data["tau"], ref.data["tau"], rtol=1e-7, atol=1e-6)
    for key in ("ISE", "IAE", "ITAE"):
        assert info["metrics"][key] == pytest.approx(info_ref["metrics"][key], rel=1e-6)


def test_a_stateless_controller_needs_only_law_and_runs():
    _, result, info = simulate(RunOptions(controller=Stateless, duration=DURATION), progress=False)
    assert info["status"] == "ok" and info["controller"]["state_dim"] == 0
    assert info["controller"]["name"] == "Stateless" and info["controller"]["parameters"] == {}
    assert 0 < np.abs(result.data["e"]).max() < 0.2


def test_gain_tables_are_checked_against_the_controllers_keywords(tmp_path):
    scenario = load_scenario("paper")
    tables = dict(scenario.controllers, object_pid={"kp": 500.0})
    run = prepare(RunOptions(scenario=scenario.__class__(**{**scenario.__dict__, "controllers": tables}),
                             controller=ObjectPID))
    assert run.controller.kp == 500.0 and run.controller.parameters()["kp"] == [500.0]
    with pytest.raises(ScenarioError, match=r"\[controllers.object_pid\]: unknown key\(s\) kq; known keys: kp"):
        ObjectPID.from_parameters(run.controller.kin, {"kq": 1.0})
    with pytest.raises(OptionError, match="gain kappa_p must be a number"):
        prepare(RunOptions(controller="pid", overrides={"controllers.pid.kp": "fast"}))


CONTROLLER_FILE = textwrap.dedent('''
    from cooppin import Controller

    class Damped(Controller):
        name = "damped"

        def __init__(self, kinematics, kd=60.0):
            super().__init__(kinematics)
            self.kd = kd

        def law(self, meas, ref, z):
            e, de = self.tracking_error(meas, ref)
            return self.object_law(meas, ref, 900.0 * e + self.kd * de)

    class NotAController:
        pass
''')


def test_a_controller_from_a_file_by_python_cli_and_scenario(tmp_path):
    path = tmp_path / "mine.py"
    path.write_text(CONTROLLER_FILE)
    cls = controller_class(f"{path}:Damped")
    assert cls is controller_class(f"{path}:Damped")  # loaded once
    run = prepare(RunOptions(controller=f"{path}:Damped", duration=0.1))
    assert run.controller.label() == "damped" and run.controller.kd == 60.0
    # from a scenario file, the path relative to it, the gains from [controllers.damped]
    toml = tmp_path / "mine.toml"
    paper = (load_scenario("paper").source).read_text()
    paper = paper.replace('controller = "npid"', 'controller = "mine.py:Damped"')
    toml.write_text(paper + "\n[controllers.damped]\nkd = 80.0\n")
    run = prepare(RunOptions(scenario=toml, duration=0.1))
    assert run.controller.label() == "damped" and run.controller.kd == 80.0
    proc = run_cli("simulate", "--controller", f"{path}:Damped", "--duration", "0.2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ISE ")


@pytest.mark.parametrize("spec, needle", [
    ("nope.py:Damped", "not found"),
    ("{dir}/mine.py:Missing", "has no 'Missing'"),
    ("{dir}/mine.py:NotAController", "is not a subclass of cooppin.Controller"),
    ("{dir}/broken.py:X", "importing"),
    ("lqr", "unknown controller 'lqr'; choose one of: pid, npid, cnn"),
    ("no_such_module:X", "importing no_such_module failed: ModuleNotFoundError"),
])
def test_a_bad_controller_spec_is_one_line_exit_2(tmp_path, spec, needle):
    (tmp_path / "mine.py").write_text(CONTROLLER_FILE)
    (tmp_path / "broken.py").write_text("def (:\n")
    spec = spec.format(dir=tmp_path)
    with pytest.raises(OptionError, match=needle.replace("(", r"\(")):
        controller_class(spec)
    proc = run_cli("simulate", "--controller", spec, "--duration", "0.1")
    assert proc.returncode == 2
    assert_one_line_error(proc, needle)


def test_a_controller_from_an_installed_packages_entry_point(tmp_path, monkeypatch):
    """A distribution on sys.path that declares the entry point group cooppin.controllers."""
    (tmp_path / "mypkg").mkdir()
    (tmp_path / "mypkg" / "__init__.py").write_text(CONTROLLER_FILE)
    info = tmp_path / "mypkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mypkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{registry.ENTRY_POINT_GROUP}]\nmydamped = mypkg:Damped\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "mydamped" in cooppin.controller_names()
    assert controller_class("mydamped").__name__ == "Damped"


def test_register_controller_makes_a_name(monkeypatch):
    monkeypatch.setattr(registry, "_registered", {})
    cooppin.register_controller(ObjectPID)
    assert controller_class("object_pid") is ObjectPID and "object_pid" in cooppin.controller_names()


class NeedsModel(Controller):
    """Computed torque on the nominal model: cancels (25) with M_c, C_c, G_c of the model it is given."""

    needs_model = True

    def law(self, meas, ref, z):
        e, de = self.tracking_error(meas, ref)
        m = self.model.terms(meas.q, meas.pose, meas.velocity, check=False)
        u = m.M_c @ (ref.ddx + 40.0 * de + 400.0 * e) + m.C_c @ meas.velocity + m.G_c
        return self.object_law(meas, ref, u)


def test_the_nominal_model_and_the_plants_truth_are_kept_apart(tmp_path):
    truth = {"payload.mass": 2.0, "arms.*.link_mass_scale": 1.5}
    run = prepare(RunOptions(controller=NeedsModel, truth=truth, duration=0.3))
    assert run.controller.model is run.nominal and run.nominal.payload.mass == 0.2
    assert run.system.payload.mass == 2.0 and run.system is not run.nominal
    masses = [run.system.arms[0].model.inertias[i].mass for i in (1, 2, 3)]
    nominal = [run.nominal.arms[0].model.inertias[i].mass for i in (1, 2, 3)]
    np.testing.assert_allclose(masses, 1.5 * np.array(nominal), rtol=1e-14)
    # Without disturbance, computed torque on the true model leaves e'' + 40 e' + 400 e = 0: from rest on
    # the path, e(t) = de(0) t exp(-20 t) (closed form) with de(0) = dx_od(0). On the nominal model of a
    # different plant the model error shows.
    quiet = {"disturbance.scale": 0.0}
    _, exact, _ = simulate(RunOptions(controller=NeedsModel, overrides=quiet, duration=0.3), progress=False)
    _, wrong, info = simulate(RunOptions(controller=NeedsModel, overrides=quiet, truth=truth, duration=0.3),
                              out=tmp_path / "rec", progress=False)
    t = exact.t[:, None]
    closed_form = exact.data["dxd"][0] * t * np.exp(-20.0 * t)
    peak = np.abs(closed_form).max()
    assert np.abs(exact.data["e"] - closed_form).max() < 1e-4 * peak
    assert np.abs(wrong.data["e"] - closed_form).max() > 1e-2 * peak
    # the record states both, and the checker re-derives eq. (1) on the truth (and not on the nominal)
    assert info["scenario"]["truth"] == truth and info["system"]["payload"]["mass"] == 2.0
    assert info["system"]["differs_from_nominal"] is True
    worst = cooppin.check_record(tmp_path / "rec", every=10)
    assert worst["eq1"] < 1e-6 and worst["eq9"] < 1e-6
    import json

    summary_path = tmp_path / "rec" / "summary.json"
    summary = json.loads(summary_path.read_text())
    for arm in summary["system"]["arms"]:
        arm["link_mass_scale"] = 1.0
    summary_path.write_text(json.dumps(summary))
    assert cooppin.check_record(tmp_path / "rec", every=10)["eq1"] > 1e-3  # the check can fail


def test_truth_may_change_only_the_physical_system():
    with pytest.raises(ScenarioError, match=r"\[truth\].controllers.pid.kp"):
        prepare(RunOptions(truth={"controllers.pid.kp": 1.0}))
    with pytest.raises(ScenarioError, match="link_mass_scale must be > 0"):
        prepare(RunOptions(truth={"arms.1.link_mass_scale": -1.0}))


def test_overrides_name_the_key_and_round_trip():
    sc = load_scenario("paper", case="1")
    assert scenario_from_dict(scenario_to_dict(sc), source=sc.source) == sc
    heavier = apply_overrides(sc, {"payload.mass": 0.4, "arms.*.link_inertia_scale": 2.0, "controllers.npid.k1": 150})
    assert heavier.payload.mass == 0.4 and all(a.link_inertia_scale == 2.0 for a in heavier.arms)
    assert heavier.controllers["npid"]["k1"] == 150 and sc.payload.mass == 0.2
    for key, needle in [("payload.mas", "unknown key"), ("arms.3.elbow", "index 3 is out of range 1..2"),
                        ("payload.mass.x", "goes below a value"), ("simulation.duration", "must be > 0")]:
        with pytest.raises(ScenarioError, match=needle):
            apply_overrides(sc, {key: -1.0}, where="test")


def test_swapping_the_controller_or_plant_of_a_prepared_run_is_one_call():
    run = prepare(RunOptions(duration=0.2))
    other = run.replace(controller="pid", plant="reduced")
    assert run.controller.label() == "npid" and run.plant.name == "pinocchio"
    assert other.controller.label() == "pid" and other.plant.name == "reduced"
    result = other.run(progress=False)
    assert result.ok and other.summary(result)["controller"]["name"] == "pid"
    assert other.summary(result)["plant"]["name"] == "reduced"


def test_a_controller_that_needs_a_model_says_so_without_one():
    kin = prepare(RunOptions(duration=0.1)).controller.kin
    with pytest.raises(OptionError, match="needs a model"):
        NeedsModel(kin)


def test_a_loop_of_ones_own_evaluates_and_logs_through_the_simulation():
    """``Simulation.evaluate`` and ``Simulation.logged_rows``, the seam a loop of one's own (the sampled
    loop among them) builds on: at the start they give the record's first sample, and a torque swapped
    into the evaluation is what its log shows."""
    from cooppin import Evaluation

    run = prepare(RunOptions(duration=0.1))
    result = run.run(progress=False)
    sim = run.simulation
    y0 = np.concatenate([sim.plant.initial_state(run.initial.q0, run.initial.pose0, run.initial.velocity0),
                         sim.controller.initial_state()])
    ev = sim.evaluate(0.0, y0)
    assert isinstance(ev, Evaluation) and ev.meas is ev.prep.measurement
    worst = Extremes()
    rows, error = sim.logged_rows([0.0], ev, worst)
    assert error is None and worst.cond_Je > 1.0
    for name, values in rows.items():
        np.testing.assert_allclose(values[0], result.data[name][0], rtol=1e-12, atol=1e-12, err_msg=name)
    held = np.zeros_like(ev.tau)
    rows, _ = sim.logged_rows([0.0], ev._replace(tau=held, dz=None), worst)
    np.testing.assert_array_equal(rows["tau"][0], held)
    assert not np.allclose(rows["ddq"][0], result.data["ddq"][0])  # the plant under the swapped torque
