"""URDF intake refuses bad files with one clear error naming the file and the cause."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import DATA, PAPER_URDF, assert_one_line_error, run_cli

from cooppin.errors import CoopPinError, DOFMismatch, FrameNotFound, RobotNotFound, URDFError
from cooppin.model import Arm, read_urdf

BAD = [
    ("missing.urdf", "file not found"),
    ("empty.urdf", "file is empty"),
    ("malformed.urdf", "malformed XML"),
    ("doctype.urdf", "DOCTYPE"),
    ("not_robot.urdf", "not <robot>"),
    ("continuous_joint.urdf", "'continuous'"),
    ("floating_joint.urdf", "'floating'"),
    ("two_link.urdf", "has 2 joints"),
    ("zero_mass.urdf", "mass 0.0 kg"),
    ("negative_mass.urdf", "mass -1.0 kg"),
    ("bad_inertia.urdf", "not positive definite"),
    ("not_planar.urdf", "not planar"),
]


@pytest.mark.parametrize("name,cause", BAD, ids=[b[0] for b in BAD])
def test_bad_urdf_raises(name, cause):
    with pytest.raises(URDFError) as info:
        Arm(DATA / name, ee_frame="ee")
    assert cause in str(info.value)
    assert name in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name,cause", BAD, ids=[b[0] for b in BAD])
def test_bad_urdf_cli_one_line(name, cause):
    proc = run_cli("describe", str(DATA / name), "--frame", "ee")
    assert_one_line_error(proc, cause, name)
    assert proc.returncode == 2


def test_good_control_file_loads():
    arm = Arm(DATA / "good_3r.urdf", ee_frame="ee")
    assert arm.dof == 3 and arm.has_closed_form_ik


def test_missing_frame_lists_existing_frames():
    with pytest.raises(FrameNotFound) as info:
        read_urdf(PAPER_URDF, "gripper")
    assert info.value.available == ["base_link", "link1", "link2", "link3", "ee"]
    proc = run_cli("describe", str(PAPER_URDF), "--frame", "gripper")
    assert_one_line_error(proc, "gripper", "link3, ee")


def test_redundant_arm_accepted_and_square_assumption_refused():
    """A 7-joint Panda is an arm (J_e 6 x 7); only what assumes square J_ei refuses it, naming Assumption 1."""
    from cooppin.model.urdf_intake import require_square

    arm = Arm("panda", task="spatial")
    assert arm.dof == 7 and arm.jacobian(np.zeros(7)).shape == (6, 7)
    with pytest.raises(DOFMismatch, match=r"arm has 7 joints for a 6-D task \(redundant\).*Assumption 1.*--plant full"):
        require_square([arm], "eq. (25)")


def test_too_few_joints_told_apart():
    """Too few joints for the task is its own message, not a redundancy one."""
    with pytest.raises(DOFMismatch, match="too few joints.*has 2 joints.*needs at least 3"):
        Arm(DATA / "two_link.urdf", ee_frame="ee")


def test_unknown_robot_name():
    with pytest.raises(RobotNotFound, match="known robots"):
        Arm("no_such_robot")


def test_doctype_is_not_expanded(tmp_path):
    # An entity that would pull in a local file: must be refused before parsing.
    evil = tmp_path / "evil.urdf"
    evil.write_text(
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<robot name="r"><link name="a">&x;</link></robot>'
    )
    with pytest.raises(URDFError, match="refused"):
        read_urdf(evil, "a")


def test_paper_urdf_loads_without_warnings(caplog):
    import pinocchio as pin
    import yourdfpy

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        info = read_urdf(PAPER_URDF, "ee", task_dim=3)
        pin.buildModelFromUrdf(str(PAPER_URDF))
        yourdfpy.URDF.load(str(PAPER_URDF), build_scene_graph=True, load_meshes=False)
    assert not [r for r in caplog.records if r.levelname in ("WARNING", "ERROR")]
    assert [j.name for j in info.actuated_joints] == ["joint1", "joint2", "joint3"]
    masses = {k.name: k.mass for k in info.links if k.mass is not None}
    assert masses == {"link1": 1.0, "link2": 1.0, "link3": 0.3}


def test_errors_share_one_base_class():
    for cls in (URDFError, FrameNotFound, DOFMismatch, RobotNotFound):
        assert issubclass(cls, CoopPinError)


def test_cli_bad_options_exit_2():
    proc = run_cli("describe", str(PAPER_URDF), "--q", "1", "2")
    assert_one_line_error(proc, "--q has 2 values")
    assert proc.returncode == 2
    proc = run_cli("describe", str(PAPER_URDF), "--q", "1", "nan", "0")
    assert_one_line_error(proc, "not a finite number")
    proc = run_cli("describe", str(PAPER_URDF), "--task", "cylindrical")
    assert proc.returncode == 2 and "invalid choice" in proc.stderr and "Traceback" not in proc.stderr
