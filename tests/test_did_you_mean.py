"""Typos answered: every unknown name gets the closest known one ("did you mean"), and the right culprit."""

import subprocess
import sys

import pytest

from cooppin import RunOptions, ScenarioError, prepare
from cooppin.errors import CoopPinError, OptionError
from cooppin.resources import shipped_toml
from cooppin.suggest import closest, did_you_mean

PAPER = shipped_toml("paper", "scenarios")[0].read_text()


def _scenario(tmp_path, old: str, new: str):
    assert old in PAPER
    path = tmp_path / "typo.toml"
    path.write_text(PAPER.replace(old, new, 1))
    return path


def _message(**options) -> str:
    with pytest.raises(CoopPinError) as info:
        prepare(RunOptions(**options))
    return str(info.value)


def test_closest_is_difflibs_and_refuses_far_or_exact_words():
    assert closest("mas", ["mass", "inertia", "size"]) == "mass"
    assert closest("NPID", ["pid", "npid", "cnn"]) == "npid"
    assert closest("zzz", ["mass", "inertia"]) is None
    assert did_you_mean("mass", ["mass"]) == ""


def test_a_misspelt_key_near_a_missing_one_is_named(tmp_path):
    path = _scenario(tmp_path, "mass = 0.2 ", "mas = 0.2 ")
    message = _message(scenario=path)
    assert message == f"{path}: [payload]: missing key 'mass'; 'mas' is not a key: did you mean 'mass'?"


@pytest.mark.parametrize("old, new, words", [
    ("base_rpy = [0.0, 0.0, 0.0]    # [rad]", "base_rpi = [0.0, 0.0, 0.0]",
     "[[arms]] #1: unknown key(s) base_rpi (did you mean 'base_rpy'?)"),
    ('plant = "pinocchio" ', 'plant = "pinochio" ', "; did you mean 'pinocchio'?"),
    ('trajectory = { kind = "paper_case2" }', 'trajectory = { kind = "paper_cas2" }', "did you mean 'paper_case2'?"),
    ('robot = "planar_3r"           #', 'robot = "planar3r"           #', "did you mean 'planar_3r'?"),
])
def test_every_unknown_name_in_a_scenario_gets_a_suggestion(tmp_path, old, new, words):
    path = _scenario(tmp_path, old, new)
    message = _message(scenario=path)
    assert message.startswith(f"{path}: ") and words in message


def test_a_misspelt_controller_in_a_scenario_names_the_file(tmp_path):
    path = _scenario(tmp_path, 'controller = "npid"', 'controller = "nipd"')
    with pytest.raises(OptionError) as info:
        prepare(RunOptions(scenario=path))
    assert str(info.value).startswith(f"{path}: [simulation].controller: unknown controller 'nipd'")
    assert str(info.value).endswith("did you mean 'npid'?")


@pytest.mark.parametrize("options, words", [
    ({"controller": "nipd"}, "did you mean 'npid'?"),
    ({"scenario": "papr"}, "did you mean 'paper'?"),
    ({"integrator": "cvod"}, "did you mean 'cvode'?"),
    ({"plant": "reduce"}, "did you mean 'reduced'?"),
    ({"overrides": {"controllers.npid.kpp": 1.0}}, "unknown key(s) kpp (did you mean 'kp'?)"),
    ({"overrides": {"control.rate_hzz": 100.0}}, "did you mean 'rate_hz'?"),
    ({"overrides": {"payload.mas": 1.0}}, "[payload]: unknown key(s) mas (did you mean 'mass'?)"),
    ({"overrides": {"paylod.mass": 1.0}}, "top level: unknown key(s) paylod (did you mean 'payload'?)"),
])
def test_python_options_get_suggestions(options, words):
    assert words in _message(**options)


@pytest.mark.parametrize("overrides", [{"payload.mas": 1.0}, {"arms.1.grasp_xzy": [0.0, 0.0, 0.0]},
                                       {"controllers.npid.kp": -1.0}])
def test_a_typo_in_an_override_blames_the_override_not_the_shipped_file(overrides):
    message = _message(overrides=overrides)
    assert message.startswith("override")
    assert "paper.toml" not in message


def test_the_command_line_answers_a_misspelt_choice_and_command():
    for argv, words in ((["simulate", "--integrator", "cvod"], "did you mean 'cvode'?"),
                        (["simulat"], "did you mean 'simulate'?")):
        proc = subprocess.run([sys.executable, "-m", "cooppin", *argv], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2 and proc.stderr.strip().endswith(words), proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1


def test_a_study_spec_key_gets_a_suggestion_too():
    from cooppin.scenario.table import TableReader

    with pytest.raises(ScenarioError, match=r"unknown key\(s\) pointz \(did you mean 'points'\?\)"):
        TableReader("[study]", {"pointz": 3}, known=("name", "points", "seed"))
