"""The viewer beyond the paper's scene: UR5 arms with COLLADA meshes in 3-D, three arms, the scene's nodes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from browser import BROWSER_TIMEOUT, chromium_session, colour_mask

WIDTH, HEIGHT = 1100, 700


@pytest.fixture(scope="module")
def browser():
    with chromium_session(WIDTH, HEIGHT) as chromium:
        yield chromium


def wait_for_page(browser, meshes: int = 20) -> None:
    browser.wait_for("(function () { var n = 0; viewer.scene.traverse(function (o) { if (o.isMesh) n++; });"
                     f" return n >= {meshes} && window.cooppin && cooppin.attached; }})()", timeout=BROWSER_TIMEOUT)
    browser.next_frames(3)


def _made_up_record(system, times, pose_at, seeds, force_column: int, force: float):
    """A record of the payload following ``pose_at(t)`` with the arms closing the chain by IK
    (continuous from ``seeds``) and every gripper pushing ``force`` along task axis ``force_column``."""
    from cooppin.record.record import Record, column_names

    n = system.n
    cols = {c: np.zeros(times.size) for c in column_names(n, system.dofs)}
    cols["t"] = times
    for k, t in enumerate(times):
        pose = pose_at(t)
        vector = system.task.to_vector(pose)
        seeds = system.joint_positions(pose, seeds=seeds)
        for j in range(n):
            cols[f"xo_{j + 1}"][k] = cols[f"xd_{j + 1}"][k] = vector[j]
            for i in range(system.m):
                cols[f"q{i + 1}_{j + 1}"][k] = seeds[i][j]
        for i in range(system.m):
            cols[f"Fe{i + 1}_{force_column}"][k] = force
    return Record(cols, {}, n, system.dofs)


def _spatial_ur5_run():
    """Two UR5 arms (example-robot-data meshes) carrying a box in 3-D, and a made-up record of it."""
    from cooppin.model import Arm, placement
    from cooppin.model.task_space import SPATIAL
    from cooppin.system.cooperative import CooperativeSystem
    from cooppin.system.grasp import Grasp, GraspMap
    from cooppin.system.payload import Payload

    arms = [Arm("ur5", task="spatial", base=placement((-0.6, 0.0, 0.0)), name="left"),
            Arm("ur5", task="spatial", base=placement((0.6, 0.0, 0.0), (0.0, 0.0, np.pi)), name="right")]
    payload = Payload(mass=1.0, inertia=(0.01, 0.01, 0.01), gravity=(0.0, 0.0, -9.81), size=(0.4, 0.08, 0.08),
                      task="spatial")
    grasps = GraspMap([Grasp((-0.2, 0.0, 0.0), (0.0, np.pi / 2, 0.0)), Grasp((0.2, 0.0, 0.0), (0.0, -np.pi / 2, 0.0))],
                      SPATIAL)
    system = CooperativeSystem(arms, payload, grasps)
    def pose(t):
        turn = np.sin(np.pi * t)
        return pin.SE3(pin.utils.rotate("z", 0.4 * turn), np.array([0.12 * turn, 0.1 * turn, 0.45]))

    seeds = [np.array([0.0, -1.2, 1.5, -0.3, 1.57, 0.0])] * 2
    # each gripper holds half the weight
    return _made_up_record(system, np.linspace(0.0, 1.0, 51), pose, seeds, force_column=3, force=4.9), system


def test_any_urdf_spatial_ur5(browser, tmp_path):
    """UR5 arms with COLLADA meshes, spatial poses: drawn complete, moving, self-contained, framed."""
    from cooppin.viz import PAYLOAD_RGB, export_html, remote_references

    record, system = _spatial_ur5_run()
    page = export_html(record, tmp_path / "ur5.html", system=system)
    assert remote_references(page.read_text(encoding="utf-8")) == []
    browser.goto(page.resolve().as_uri())
    wait_for_page(browser, meshes=40)
    # The COLLADA meshes were redrawn one mesh per material (meshcat's viewer drops parts of them).
    parts = browser.evaluate("Object.keys(viewer.scene_tree.find(['meshcat', 'cooppin', 'arms', 'left', 'visuals',"
                             " 'left:shoulder_link_0']).children)")
    assert "part2" in parts, f"{parts}: trimesh could not read the UR5's COLLADA meshes (is pycollada installed?)"
    browser.evaluate("cooppin.pause(), cooppin.seek(0)")
    browser.next_frames(3)
    pictures = [browser.screenshot(tmp_path / "ur5_0.png")]
    browser.evaluate("cooppin.seek(0.5)")
    browser.next_frames(3)
    pictures.append(browser.screenshot(tmp_path / "ur5_0.5.png"))
    view = [p[:, :700] for p in pictures]
    # The UR5 meshes' own colours: the blue-grey joint caps (material "blau") and dark joint bodies.
    caps = [int(colour_mask(p, (64, 89, 104), min_cosine=0.998).sum()) for p in view]
    payload = [int(colour_mask(p, PAYLOAD_RGB, min_cosine=0.98).sum()) for p in view]
    assert min(caps) >= 1500, caps
    assert min(payload) >= 500, payload
    moved = int((colour_mask(view[0], (64, 89, 104), 0.998) ^ colour_mask(view[1], (64, 89, 104), 0.998)).sum())
    assert moved >= 500, moved
    assert "position, orientation" in browser.evaluate("document.getElementById('cooppin-hud').innerText")


def _three_arm_run():
    """Three planar 3R arms around one bar, and a made-up record of it (any number of arms)."""
    from cooppin.model import Arm, placement
    from cooppin.model.task_space import PLANAR
    from cooppin.system.cooperative import CooperativeSystem
    from cooppin.system.grasp import Grasp, GraspMap
    from cooppin.system.payload import Payload

    arms = [Arm("planar_3r", base=placement((-1.0, 0.0, 0.0)), name="a"),
            Arm("planar_3r", base=placement((1.0, 0.0, 0.0)), name="b"),
            Arm("planar_3r", base=placement((0.0, 5.0, 0.0)), name="c")]
    payload = Payload(mass=0.3, inertia=0.1, size=(1.0, 0.3, 0.06))
    grasps = GraspMap([Grasp((-0.5, 0.0), 0.0), Grasp((0.5, 0.0), np.pi), Grasp((0.0, 0.15), -np.pi / 2)], PLANAR)
    system = CooperativeSystem(arms, payload, grasps)
    return _made_up_record(system, np.linspace(0.0, 0.5, 11), lambda t: np.array([0.2 * t, 2.0, 0.1 * t]), None,
                           force_column=2, force=1.0), system


def _scene_paths(vis) -> set[str]:
    """Every node path of an offline visualizer's scene tree."""
    out = set()

    def walk(node, path):
        out.add(path)
        for name, child in node.items():
            walk(child, f"{path}/{name}")

    walk(vis.window.tree, "")
    return out


def test_three_arms_and_overlay_switches():
    """Any number of arms; every overlay is drawn, --hide only starts it hidden (the page shows it again)."""
    import umsgpack

    from cooppin.viz import Overlays, build_scene, offline_visualizer

    record, system = _three_arm_run()
    vis = offline_visualizer()
    scene = build_scene(vis, record, system=system)
    paths = _scene_paths(vis)
    for arm in ("a", "b", "c"):
        assert f"/meshcat/cooppin/arms/{arm}/visuals" in paths
        for kind in ("Fe", "FI"):
            for part in ("shaft", "head", "cut"):
                assert f"/meshcat/cooppin/forces/{kind}/{arm}/{part}" in paths
        assert f"/meshcat/cooppin/bases/{arm}" in paths
    for node in ("payload", "desired", "desired_path", "trace/000"):
        assert f"/meshcat/cooppin/{node}" in paths, node
    assert not any("labels" in p for p in paths)  # no 3-D text: the head-up display is HTML
    assert scene.n_frames == len(scene.frames.time) and scene.duration == pytest.approx(0.5)
    # A force of 1 N, 1 m/N given: the F_e arrow is 1 m long (below the cut).
    vis = offline_visualizer()
    scene = build_scene(vis, record, system=system, overlays=Overlays(force_scale=1.0))
    assert scene.force_scale == 1.0 and scene.scales["Fe"].length(np.array([0.0, 1.0, 0.0])) == (1.0, False)

    hidden = Overlays().without(Overlays.names())
    vis = offline_visualizer()
    build_scene(vis, record, system=system, overlays=hidden)
    tree = vis.window.tree
    for node in (["desired"], ["desired_path"], ["trace"], ["forces", "Fe"], ["forces", "FI"]):
        n = tree["meshcat"]["cooppin"]
        for part in node:
            n = n[part]
        shown = [umsgpack.unpackb(p)["value"] for p in n.properties if umsgpack.unpackb(p)["property"] == "visible"]
        assert shown == [False], (node, shown)
    # Every animated node's clip runs to one frame past the end, so the page's clock reads the last frame.
    anim = umsgpack.unpackb(tree.animation)["animations"]
    ends = {max(max(track["keys"], key=lambda k: k["time"])["time"] for track in a["clip"]["tracks"]) for a in anim}
    assert len(ends) == 1, ends
