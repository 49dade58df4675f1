"""The meshcat viewer (cooppin.viz.scene), checked in headless Chromium.

A 0.3 s run of the default scenario is simulated once; its scene is exported
to self-contained HTML files and served live, then opened in Chromium (driven
over the DevTools protocol, see tests/browser.py) and photographed. The
pictures must show the arms in their URDF colours and the payload in its own,
and must change where the arms are when the animation clock moves. No test may
leave a meshcat server or a browser process behind.
"""

from __future__ import annotations

import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from browser import Chromium, pid_alive, processes_using

REPO = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 900, 700
DURATION = 0.3  # [s] simulated

# Colours the pictures must show: the paper URDF's links and the payload.
BLUE = (0.15, 0.45, 0.85)
ORANGE = (0.95, 0.55, 0.10)


# ------------------------------------------------------------------ helpers
def colour_mask(image: np.ndarray, rgb, min_cosine: float = 0.995, min_level: float = 40.0) -> np.ndarray:
    """Pixels whose colour points the way ``rgb`` does (shading scales a colour, it does not turn it)."""
    pixels = image.reshape(-1, 3).astype(float)
    ref = np.asarray(rgb, dtype=float)
    ref /= np.linalg.norm(ref)
    level = np.linalg.norm(pixels, axis=1)
    cosine = pixels @ ref / np.maximum(level, 1e-9)
    return ((cosine > min_cosine) & (level > min_level)).reshape(image.shape[:2])


def arm_mask(image: np.ndarray) -> np.ndarray:
    return colour_mask(image, BLUE) | colour_mask(image, ORANGE)


def assert_scene_drawn(image: np.ndarray, payload_rgb) -> None:
    """Not blank; the arms' blue and orange links and the payload are in the picture."""
    assert image.shape == (HEIGHT, WIDTH, 3)
    assert float(image.reshape(-1, 3).std(axis=0).max()) > 10.0, "the picture is blank"
    for name, rgb, least in (("blue link", BLUE, 800), ("orange link", ORANGE, 800), ("payload", payload_rgb, 150)):
        count = int(colour_mask(image, rgb).sum())
        assert count >= least, f"only {count} {name} pixels in the picture"


def assert_arms_moved(before: np.ndarray, after: np.ndarray) -> None:
    changed = int((arm_mask(before) ^ arm_mask(after)).sum())
    assert changed >= 1000, f"only {changed} arm pixels differ between the two animation times"


def children_of(pid: int) -> list[int]:
    """Pids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def listening_addresses(pid: int) -> list[str]:
    """The ``address:port`` of every TCP socket process ``pid`` listens on (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, family in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 6)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            local, state, inode = parts[1], parts[3], parts[9]
            if state != "0A" or inode not in inodes:  # 0A: LISTEN
                continue
            address, port = local.split(":")
            if family == 4:
                host = ".".join(str(b) for b in reversed(bytes.fromhex(address)))
            else:
                words = [bytes.fromhex(address[i:i + 8])[::-1].hex() for i in range(0, 32, 8)]
                host = "[" + ":".join("".join(words)[i:i + 4] for i in range(0, 32, 4)) + "]"
            out.append(f"{host}:{int(port, 16)}")
    return out


class LineReader:
    """The lines a process prints, read by a thread, so a test can wait for one with a timeout."""

    def __init__(self, stream):
        self._lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream) -> None:
        for line in stream:
            self._lines.put(line)
        self._lines.put(None)

    def wait_for(self, needle: str, timeout: float = 60.0) -> str:
        """The first line (from now on) that contains ``needle``."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no line with {needle!r} in {timeout} s; printed: {self.seen}") from None
            if line is None:
                raise AssertionError(f"the process ended without printing {needle!r}; printed: {self.seen}")
            self.seen.append(line)
            if needle in line:
                return line


def wait_for_scene(browser: Chromium, meshes: int = 20) -> None:
    """Wait until the page's scene holds meshes and the animation is loaded, then let it render."""
    browser.wait_for("(function () { var n = 0; viewer.scene.traverse(function (o) { if (o.isMesh) n++; });"
                     f" return n >= {meshes} && viewer.animator.actions.length > 0; }})()", timeout=60)
    browser.next_frames(3)


def shown_labels(browser: Chromium) -> list[str]:
    """Names of the time labels the page shows now (exactly one should be)."""
    return browser.evaluate(
        "(function () { var node = viewer.scene_tree.find(['meshcat', 'cooppin', 'labels', 'time']);"
        " return Object.keys(node.children).filter(function (k) { return node.children[k].object.visible; }); })()")


def scrub(browser: Chromium, t: float) -> None:
    """Drag the page's animation time control (Open Controls -> Animations -> time) to ``t`` seconds."""
    browser.evaluate(f"(function () {{ viewer.animator.time_scrubber.setValue({t!r}); return true; }})()")
    browser.next_frames(3)


# ----------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def record_dir(tmp_path_factory) -> Path:
    """A 0.3 s run of the default scenario, written as a run record."""
    from cooppin.runner import RunOptions, simulate

    out = tmp_path_factory.mktemp("viewer") / "run"
    simulate(RunOptions(duration=DURATION), out=out, progress=False)
    return out


@pytest.fixture(scope="module")
def record(record_dir):
    from cooppin.record.record import load_record

    return load_record(record_dir)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module; none of its processes may outlive it."""
    chromium = Chromium(WIDTH, HEIGHT, timeout=60.0)
    profile = chromium.profile
    try:
        yield chromium
    finally:
        chromium.close()
    left = processes_using(profile)
    assert not left, f"browser processes left running: {left}"


@pytest.fixture(scope="module")
def shots(record_dir, browser, tmp_path_factory) -> dict:
    """Screenshots of the exported page at the start and at the end of the run."""
    from cooppin.viz.scene import export_html

    folder = tmp_path_factory.mktemp("shots")
    out = {}
    for name, at in (("start", None), ("end", DURATION)):
        page = export_html(record_dir, folder / f"run_{name}.html", at_time=at)
        start = len(browser.events)
        browser.goto(page.resolve().as_uri())
        wait_for_scene(browser)
        out[name] = browser.screenshot(folder / f"run_{name}.png")
        out[f"{name}_time"] = browser.evaluate("viewer.animator.time")
        out[f"{name}_labels"] = shown_labels(browser)
        out[f"{name}_urls"] = [e["params"]["request"]["url"] for e in browser.events[start:]
                               if e.get("method") == "Network.requestWillBeSent"]
        out[f"{name}_page"] = page
    return out


# -------------------------------------------------------------- exported page
def test_exported_page_is_self_contained(shots):
    """The file names no remote address, and opening it fetches nothing but itself and data: URLs."""
    from cooppin.viz.scene import remote_references

    for name in ("start", "end"):
        text = shots[f"{name}_page"].read_text(encoding="utf-8")
        assert remote_references(text) == []
        assert "<script src" not in text and "<link" not in text
        assert "MeshCat.Viewer" in text  # the viewer itself is embedded
        urls = shots[f"{name}_urls"]
        assert urls and urls[0].startswith("file://")
        assert all(u.startswith(("file://", "data:")) for u in urls), urls


def test_exported_page_draws_arms_and_payload(shots):
    from cooppin.viz.scene import PAYLOAD_RGB

    assert_scene_drawn(shots["start"], PAYLOAD_RGB)
    assert_scene_drawn(shots["end"], PAYLOAD_RGB)


def test_exported_animation_moves_the_arms(shots):
    """The two files open the animation at 0 s and 0.3 s; the arms are elsewhere in the pictures."""
    assert shots["start_time"] == pytest.approx(0.0, abs=1e-6)
    assert shots["end_time"] == pytest.approx(DURATION, abs=1e-3)
    assert_arms_moved(shots["start"], shots["end"])
    # Labels every 0.1 s: the first at 0 s, the fourth at 0.3 s.
    assert (shots["start_labels"], shots["end_labels"]) == (["000"], ["003"])


def test_exported_page_can_be_scrubbed(shots, browser, tmp_path):
    """Dragging the time control of the page opened at 0 s shows what the page opened at 0.3 s shows."""
    browser.goto(shots["start_page"].resolve().as_uri())
    wait_for_scene(browser)
    scrub(browser, DURATION)
    scrubbed = browser.screenshot(tmp_path / "scrubbed.png")
    assert shown_labels(browser) == ["003"]
    assert_arms_moved(shots["start"], scrubbed)
    differ = int((np.abs(scrubbed.astype(int) - shots["end"]).sum(axis=2) > 30).sum())
    assert differ <= 200, f"{differ} pixels differ from the page opened at {DURATION} s"  # labels included


def test_remote_references_are_caught(monkeypatch, record):
    """The detector flags remote addresses in the page and inside embedded commands, and export refuses them."""
    import base64

    from cooppin.errors import CoopPinError
    from cooppin.viz import scene

    embedded = base64.b64encode(b"x" * 60 + b'{"url": "https://cdn.example.org/three.min.js"}').decode()
    page = ('<html><script src="https://cdn.jsdelivr.net/npm/three"></script><img src="//tracker.example.com/p.gif">'
            f'<script>var c = ["{embedded}"]; var ws = "ws://${{location.host}}";</script>'
            '<svg xmlns="http://www.w3.org/2000/svg"></svg> http://127.0.0.1:7000/static/ wss://localhost:1/</html>')
    assert scene.remote_references(page) == [
        "//tracker.example.com/p.gif", "https://cdn.example.org/three.min.js", "https://cdn.jsdelivr.net/npm/three"]
    assert scene.remote_references("<html>http://www.w3.org/1999/xhtml ws://${location.host}</html>") == []

    monkeypatch.setattr(scene, "_STATIC_PAGE", scene._STATIC_PAGE.replace(
        "<head>", '<head><script src="https://cdn.example.org/meshcat.js"></script>'))
    with pytest.raises(CoopPinError, match="cdn.example.org"):
        scene.static_html(record, overlays=scene.Overlays(labels=False))


# ----------------------------------------------------------------- live page
def test_live_viewer(record_dir, browser, shots, tmp_path):
    """show_live serves on 127.0.0.1 only, plays, leaves an animation, and Ctrl-C leaves no process."""
    from cooppin.viz.scene import PAYLOAD_RGB

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    code = "import sys; from cooppin.viz.scene import show_live; show_live(sys.argv[1])"
    proc = subprocess.Popen([sys.executable, "-c", code, str(record_dir)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, cwd=REPO, env=env)
    printed = LineReader(proc.stdout)
    servers: list[int] = []
    try:
        line = printed.wait_for("meshcat viewer at ")
        assert "meshcat viewer at http://127.0.0.1:" in line, line
        url = line.split(" at ", 1)[1].split()[0]
        servers = children_of(proc.pid)
        assert len(servers) == 1, servers
        addresses = listening_addresses(servers[0])
        port = url.split(":")[2].split("/")[0]
        assert f"127.0.0.1:{port}" in addresses, addresses
        assert addresses and all(a.startswith("127.0.0.1:") for a in addresses), addresses

        printed.wait_for("plays when the page opens")
        browser.goto(url)
        wait_for_scene(browser)
        # The run plays once at real time, then stays at its last frame.
        browser.wait_for(f"!viewer.animator.playing && viewer.animator.time > {DURATION - 0.01}", timeout=30)
        browser.next_frames(3)
        end = browser.screenshot(tmp_path / "live_end.png")
        scrub(browser, 0.0)
        start = browser.screenshot(tmp_path / "live_start.png")
        assert_scene_drawn(start, PAYLOAD_RGB)
        assert_scene_drawn(end, PAYLOAD_RGB)
        assert_arms_moved(start, end)
        # The live page and the exported file show one scene.
        for live, exported in ((start, shots["start"]), (end, shots["end"])):
            differ = int((arm_mask(live) ^ arm_mask(exported)).sum())
            assert differ <= 0.05 * arm_mask(exported).sum(), differ

        proc.send_signal(signal.SIGINT)  # Ctrl-C
        printed.wait_for("viewer stopped", timeout=20)
        assert proc.wait(timeout=20) == 0
        deadline = time.monotonic() + 10
        while any(pid_alive(p) for p in servers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(pid_alive(p) for p in servers), "the meshcat server outlived the viewer"
        with pytest.raises(ConnectionRefusedError):
            socket.create_connection(("127.0.0.1", int(port)), timeout=2).close()
    finally:
        for pid in [proc.pid, *servers]:
            if pid_alive(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.wait()


def test_server_listens_on_loopback_only():
    from cooppin.viz.scene import MeshcatServer

    with MeshcatServer() as server:
        pid = server.pid
        assert server.url.startswith("http://127.0.0.1:")
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        addresses = listening_addresses(pid)
        assert len(addresses) == 2, addresses  # web + ZeroMQ
        assert all(a.startswith("127.0.0.1:") for a in addresses), addresses
        assert server.browsers() == 0
        assert server.wait_for_browser(timeout=0.3) is False
    assert server.process.returncode is not None
    assert not pid_alive(pid)


# ------------------------------------------------------ other arms, overlays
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
    """UR5 arms with COLLADA meshes, spatial poses: drawn complete, moving, and still self-contained."""
    from cooppin.viz.scene import PAYLOAD_RGB, export_html, remote_references

    record, system = _spatial_ur5_run()
    page = export_html(record, tmp_path / "ur5.html", system=system)
    assert remote_references(page.read_text(encoding="utf-8")) == []
    browser.goto(page.resolve().as_uri())
    wait_for_scene(browser, meshes=40)
    # The COLLADA meshes were redrawn one mesh per material (meshcat's viewer drops parts of them).
    parts = browser.evaluate("Object.keys(viewer.scene_tree.find(['meshcat', 'cooppin', 'arms', 'left', 'visuals',"
                             " 'left:shoulder_link_0']).children)")
    assert "part2" in parts, f"{parts}: trimesh could not read the UR5's COLLADA meshes (is pycollada installed?)"
    pictures = [browser.screenshot(tmp_path / "ur5_0.png")]
    scrub(browser, 0.5)
    pictures.append(browser.screenshot(tmp_path / "ur5_0.5.png"))
    # The UR5 meshes' own colours: the blue-grey joint caps (material "blau") and dark joint bodies.
    caps = [int(colour_mask(p, (64, 89, 104), min_cosine=0.998).sum()) for p in pictures]
    payload = [int(colour_mask(p, PAYLOAD_RGB).sum()) for p in pictures]
    assert min(caps) >= 1500, caps
    assert min(payload) >= 500, payload
    moved = int((colour_mask(pictures[0], (64, 89, 104), 0.998) ^ colour_mask(pictures[1], (64, 89, 104), 0.998)).sum())
    assert moved >= 500, moved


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
    from cooppin.viz.scene import Overlays, build_scene, offline_visualizer

    record, system = _three_arm_run()
    vis = offline_visualizer()
    scene = build_scene(vis, record, system=system)
    paths = _scene_paths(vis)
    for arm in ("a", "b", "c"):
        assert f"/meshcat/cooppin/arms/{arm}/visuals" in paths
        assert f"/meshcat/cooppin/forces/Fe/{arm}/shaft" in paths
        assert f"/meshcat/cooppin/forces/FI/{arm}/head" in paths
        assert f"/meshcat/cooppin/bases/{arm}" in paths
    for node in ("payload", "desired", "desired_path", "trace/000", "labels/time/000", "labels/error/000"):
        assert f"/meshcat/cooppin/{node}" in paths, node
    assert scene.n_frames == len(scene.frames.time) and scene.duration == pytest.approx(0.5)
    # A force of 1 N, 1 m/N given: the F_e arrow is 1 m long.
    vis = offline_visualizer()
    scene = build_scene(vis, record, system=system, overlays=Overlays(force_scale=1.0))
    assert scene.force_scale == 1.0

    hidden = Overlays().without(Overlays.names())
    vis = offline_visualizer()
    build_scene(vis, record, system=system, overlays=hidden)
    paths = _scene_paths(vis)
    assert "/meshcat/cooppin/payload" in paths and "/meshcat/cooppin/arms/c/visuals" in paths
    for node in ("desired", "desired_path", "trace", "forces", "labels"):
        assert f"/meshcat/cooppin/{node}" not in paths, node


def test_overlay_names_are_checked():
    from cooppin.errors import OptionError
    from cooppin.viz.scene import Overlays

    assert set(Overlays.names()) == {"ghost", "desired_path", "trace", "grasp_forces", "internal_forces", "labels"}
    assert Overlays().without(["trace", " labels "]) == Overlays(trace=False, labels=False)
    with pytest.raises(OptionError, match="unknown overlay 'forces'.*grasp_forces"):
        Overlays().without(["forces"])
    with pytest.raises(OptionError, match="force_scale"):
        Overlays(force_scale=-1.0)


def test_system_rebuilt_from_the_record(record):
    """The summary alone rebuilds the run's arms, bases and grasps."""
    from cooppin.runner import RunOptions, prepare
    from cooppin.viz.scene import system_from_record

    rebuilt = system_from_record(record)
    original = prepare(RunOptions(duration=DURATION)).system
    assert [a.name for a in rebuilt.arms] == [a.name for a in original.arms]
    assert rebuilt.dofs == original.dofs and rebuilt.task is original.task
    x0 = record.task("xo")[0]
    for a, b in zip(rebuilt.grasps.gripper_poses(x0), original.grasps.gripper_poses(x0)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    q0 = record.joints("q", arm=1)[0]
    np.testing.assert_allclose(rebuilt.arms[0].placement_of_ee(q0).homogeneous,
                               original.arms[0].placement_of_ee(q0).homogeneous, atol=1e-12)
    np.testing.assert_allclose(rebuilt.payload.size, original.payload.size, atol=0)


def test_meshcat_is_optional_and_lazy():
    """Importing the viewer does not import meshcat; a missing meshcat is one clear error."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    code = (
        "import sys\n"
        "import cooppin.viz.scene as scene\n"
        "assert 'meshcat' not in sys.modules, 'meshcat imported eagerly'\n"
        "sys.modules['meshcat'] = None\n"
        "from cooppin.errors import MissingOptionalDependency\n"
        "try:\n"
        "    scene.offline_visualizer()\n"
        "except MissingOptionalDependency as exc:\n"
        "    print(exc)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, env=env,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    message = proc.stdout.strip()
    assert len(message.splitlines()) == 1 and "meshcat" in message and "pip install" in message, message
