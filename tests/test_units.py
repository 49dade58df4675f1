"""Suspicious units: an angle beyond a full turn (degrees for radians) and an absurd mass ratio are refused."""

import math

import pytest

from cooppin import RunOptions, ScenarioError, prepare
from cooppin.resources import shipped_toml

PAPER = shipped_toml("paper", "scenarios")[0].read_text()


def _refused(tmp_path, old: str, new: str) -> str:
    assert old in PAPER
    path = tmp_path / "units.toml"
    path.write_text(PAPER.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        prepare(RunOptions(scenario=path, duration=0.1))
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message


def test_degrees_in_grasp_rpy_are_refused_with_radians_expected(tmp_path):
    message = _refused(tmp_path, "grasp_rpy = [0.0, 0.0, 3.141592653589793]", "grasp_rpy = [0.0, 0.0, 180.0]")
    assert "[[arms]] #2.grasp_rpy holds 180, more than a full turn (2 pi): radians expected" in message
    assert f"180 degrees is {math.pi:.6g} rad" in message


def test_degrees_in_base_rpy_are_refused(tmp_path):
    message = _refused(tmp_path, "base_rpy = [0.0, 0.0, 0.0]    # [rad]", "base_rpy = [0.0, 0.0, -90.0]")
    assert "[[arms]] #1.base_rpy holds -90" in message and "radians expected" in message


def test_a_full_turn_is_still_an_angle(tmp_path):
    path = tmp_path / "turn.toml"
    path.write_text(PAPER.replace("grasp_rpy = [0.0, 0.0, 3.141592653589793]",
                                  "grasp_rpy = [0.0, 0.0, -3.141592653589793]", 1))
    assert prepare(RunOptions(scenario=path, duration=0.1)).system.m == 2


@pytest.mark.parametrize("old, new, heavier", [
    ("mass = 0.2 ", "mass = 200000.0 ", "the payload"),  # grams typed as kilograms
    ("mass = 0.2 ", "mass = 0.0002 ", "the arms"),
])
def test_an_absurd_mass_ratio_is_refused(tmp_path, old, new, heavier):
    message = _refused(tmp_path, old, new)
    # the arms of the paper: 2 x (1 + 1 + 0.3) kg
    assert "kg against 4.6 kg of arm links" in message and f"{heavier} " in message
    assert "beyond 10000; kilograms expected" in message


def test_a_link_scale_that_makes_the_ratio_absurd_is_refused_from_python_too():
    match = r"0.2 kg against 1\.38e\+05 kg of arm links.*the arms 6\.9e\+05 times heavier"
    with pytest.raises(ScenarioError, match=match):
        prepare(RunOptions(duration=0.1, overrides={"arms.*.link_mass_scale": 3e4}))


def test_the_robustness_studys_heaviest_payload_is_not_absurd():
    prepare(RunOptions(duration=0.1, truth={"payload.mass": 0.2 * 250.0}))  # sweeps/robustness.toml's high end
