"""Arms people own: package:// meshes without ROS_PACKAGE_PATH, frame links without mass, two arms of
one robot's URDF (root link and tip frame, the rest locked and drawn once), and the shipped
scenarios of redundant arms re-derived by check-record."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from conftest import PAPER_URDF

from cooppin.errors import DOFMismatch, InputError
from cooppin.model import Arm, read_urdf
from cooppin.model.robots import erd_robots_dir, erd_share_dir
from cooppin.record.check import check_record
from cooppin.runner import RunOptions, simulate
from cooppin.viz.meshes import check_meshes, shared_robot, visual_model


@pytest.fixture(autouse=True)
def no_ros_path(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)


def test_a_copied_example_robot_data_urdf_finds_its_meshes(tmp_path):
    """A UR3 URDF copied anywhere resolves package://example-robot-data/... against the installed share folder."""
    copy = tmp_path / "elsewhere" / "ur3.urdf"
    copy.parent.mkdir()
    shutil.copy(erd_robots_dir() / "ur_description/urdf/ur3_robot.urdf", copy)
    arm = Arm(copy, ee_frame="tool0", task="spatial", name="ur3")
    files = check_meshes(SimpleNamespace(arms=(arm,)))
    share = erd_share_dir().resolve()
    assert files and all(f.is_relative_to(share / "example-robot-data") for f in files)
    assert any(f.name == "base.dae" for f in files)


def _package_urdf(root: Path, package: str, mesh_package: str) -> Path:
    """The paper's 3R inside ``root/package/urdf``, link 1 drawn by ``package://mesh_package/meshes/box.stl``."""
    import trimesh

    (root / mesh_package / "meshes").mkdir(parents=True, exist_ok=True)
    trimesh.creation.box((0.1, 0.1, 0.1)).export(root / mesh_package / "meshes" / "box.stl")
    urdf = root / package / "urdf" / "arm.urdf"
    urdf.parent.mkdir(parents=True, exist_ok=True)
    text = PAPER_URDF.read_text().replace('<geometry><box size="2.05 0.08 0.05"/></geometry>',
                                          f'<geometry><mesh filename="package://{mesh_package}/meshes/box.stl"/>'
                                          "</geometry>", 1)
    urdf.write_text(text)
    return urdf


def test_package_uris_resolve_against_the_urdfs_own_package(tmp_path):
    """A URDF inside its ROS package (mypkg/urdf/arm.urdf) finds package://mypkg/meshes/... by its ancestors."""
    arm = Arm(_package_urdf(tmp_path, "mypkg", "mypkg"), ee_frame="ee", name="a")
    files = check_meshes(SimpleNamespace(arms=(arm,)))
    assert files == [(tmp_path / "mypkg" / "meshes" / "box.stl").resolve()]


def test_a_package_outside_the_urdfs_own_needs_allow_mesh_dir(tmp_path):
    """package://other/... found beside the URDF's package is not embedded unless --allow-mesh-dir names it."""
    arm = Arm(_package_urdf(tmp_path, "mypkg", "other"), ee_frame="ee", name="a")
    system = SimpleNamespace(arms=(arm,))
    with pytest.raises(InputError, match=r"lies outside the URDF's folder .* --allow-mesh-dir"):
        check_meshes(system)
    assert check_meshes(system, [tmp_path / "other"]) == [(tmp_path / "other" / "meshes" / "box.stl").resolve()]


def test_so101_frame_link_is_accepted_and_the_true_reason_is_given():
    """gripper_frame_link (1e-9 kg, zero inertia, fixed joint) is a frame; the refusal is the joint count."""
    urdf = erd_robots_dir() / "so_arm_description/urdf/so101.urdf"
    info = read_urdf(urdf, "gripper_frame_link")
    assert info.dof == 5
    with pytest.raises(DOFMismatch, match="too few joints.*has 5 joints.*needs at least 6"):
        Arm("so101", task="spatial")


def test_a_massless_moving_link_is_still_refused(tmp_path):
    text = PAPER_URDF.read_text().replace('<mass value="1.0"/>', '<mass value="0.0"/>', 1)
    (tmp_path / "a.urdf").write_text(text)
    with pytest.raises(InputError, match="link 'link1' has mass 0.0 kg; a moving body's mass must be > 0"):
        read_urdf(tmp_path / "a.urdf", "ee")


@pytest.fixture(scope="module")
def baxter_arms():
    arms = [Arm("baxter", ee_frame=f"{side}_gripper", task="spatial", name=side, root="torso",
                locked={"head_pan": 0.3}) for side in ("left", "right")]
    return arms


def test_two_arms_of_one_urdf_are_each_their_own_seven_joint_chain(baxter_arms):
    left, right = baxter_arms
    assert left.dof == right.dof == 7
    assert [j.split(":")[1] for j in left.joint_names] == ["left_s0", "left_s1", "left_e0", "left_e1",
                                                            "left_w0", "left_w1", "left_w2"]
    # Against the whole robot built by Pinocchio: the same gripper placement at the same joints.
    full = pin.buildModelFromUrdf(str(erd_robots_dir() / "baxter_description/urdf/baxter.urdf"))
    data = full.createData()
    q = pin.neutral(full)
    q_arm = np.array([0.3, -0.5, -0.9, 1.2, 0.1, 1.1, 1.7])
    for k in range(7):
        q[full.joints[full.getJointId(f"left_{['s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2'][k]}")].idx_q] = q_arm[k]
    pin.framesForwardKinematics(full, data, q)
    expected = data.oMf[full.getFrameId("left_gripper")]
    got = left.placement_of_ee(q_arm)
    np.testing.assert_allclose(got.homogeneous, expected.homogeneous, atol=1e-12)


def test_the_locked_rest_of_one_robot_is_drawn_once(baxter_arms):
    left, right = baxter_arms
    system = SimpleNamespace(arms=(left, right))
    assert shared_robot(left, system)[0] and not shared_robot(right, system)[0]
    names = {arm.name: {o.name.split(":", 1)[1] for o in visual_model(arm, system).geometryObjects}
             for arm in (left, right)}
    assert not names["left"] & names["right"]  # nothing drawn twice
    assert any(n.startswith("torso") for n in names["left"]) and any(n.startswith("head") for n in names["left"])
    assert any(n.startswith("right_upper_shoulder") for n in names["right"])
    assert not any(n.startswith("right_upper_shoulder") for n in names["left"])


@pytest.mark.parametrize("scenario", ["two_panda", "baxter", "mixed"])
def test_shipped_scenarios_of_redundant_arms_pass_check_record(scenario, tmp_path):
    out = tmp_path / scenario
    run, result, summary = simulate(RunOptions(scenario=scenario, duration=0.3), out=out, progress=False)
    assert summary["status"] == "ok"
    dofs = summary["layout"]["dofs"]
    assert dofs == ([7, 7] if scenario != "mixed" else [6, 7])
    worst = check_record(out)
    assert worst["eq1"] < 1e-9 and worst["eq9"] < 1e-9 and worst["closure"] < 1e-6, worst
    written = json.loads((out / "summary.json").read_text())
    assert all(m["sha256"] for arm in written["system"]["arms"] for m in arm["meshes"])  # meshes hashed
    if scenario == "baxter":
        assert written["system"]["arms"][0]["locked"] == {"head_pan": 0.0}
