"""The meshcat viewer's page, checked in headless Chromium: it plays, its panel shows the run, nothing remote.

A 2.5 s run of the default scenario is simulated once; its scene is exported
to self-contained HTML files (playing on open, and paused at 2 s), opened in
Chromium (driven over the DevTools protocol, see tests/browser.py) and
photographed. No test may leave a browser process behind.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from browser import BROWSER_TIMEOUT, Chromium, chromium_session, colour_mask

REPO = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 1100, 700
DURATION = 2.5  # [s] simulated
AT = 2.0  # [s] the paused page opens here

# Colours the pictures must show: the paper URDF's links and the payload.
BLUE = (0.15, 0.45, 0.85)
ORANGE = (0.95, 0.55, 0.10)


def arm_mask(image: np.ndarray) -> np.ndarray:
    return colour_mask(image, BLUE) | colour_mask(image, ORANGE)


def view_part(image: np.ndarray) -> np.ndarray:
    """The 3-D view of a screenshot between the head-up display and the toggles, left of the plot pane."""
    return image[200:470, 0:700]


def wait_for_page(browser: Chromium, meshes: int = 20) -> None:
    """Wait until the page has its panel, its scene and its animation, then let it render."""
    browser.wait_for("(function () { var n = 0; viewer.scene.traverse(function (o) { if (o.isMesh) n++; });"
                     f" return n >= {meshes} && window.cooppin && cooppin.meta && cooppin.attached; }})()",
                     timeout=BROWSER_TIMEOUT)
    browser.next_frames(3)


def state(browser: Chromium) -> dict:
    return browser.evaluate(
        "({time: cooppin.time, playing: cooppin.playing, last: cooppin.last,"
        " hud: document.getElementById('cooppin-hud').innerText,"
        " cursor: parseFloat(document.getElementById('cooppin-cursor').style.left),"
        " cursor_t: parseFloat(document.getElementById('cooppin-cursor').dataset.t)})")


# ----------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def record_dir(tmp_path_factory) -> Path:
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
    with chromium_session(WIDTH, HEIGHT) as chromium:
        yield chromium


@pytest.fixture(scope="module")
def pages(record_dir, tmp_path_factory) -> dict:
    from cooppin.viz import export_html

    folder = tmp_path_factory.mktemp("pages")
    return {"play": export_html(record_dir, folder / "play.html"),
            "at": export_html(record_dir, folder / "at.html", at_time=AT)}


@pytest.fixture(scope="module")
def opened(pages, browser, tmp_path_factory) -> dict:
    """The playing page, photographed twice a second apart with no input, and what it asked the network for."""
    folder = tmp_path_factory.mktemp("shots")
    start = len(browser.events)
    browser.goto(pages["play"].resolve().as_uri())
    wait_for_page(browser)
    first, s1 = browser.screenshot(folder / "play_1.png"), state(browser)
    time.sleep(1.0)
    browser.next_frames(2)
    second, s2 = browser.screenshot(folder / "play_2.png"), state(browser)
    urls = [e["params"]["request"]["url"] for e in browser.events[start:]
            if e.get("method") == "Network.requestWillBeSent"]
    return {"first": first, "second": second, "s1": s1, "s2": s2, "urls": urls}


# -------------------------------------------------------------- exported page
def test_the_page_plays_on_open_at_real_time(opened):
    """Two screenshots a second apart, no input in between: the arms moved, the clock ran at real time."""
    changed = int((arm_mask(view_part(opened["first"])) ^ arm_mask(view_part(opened["second"]))).sum())
    assert changed >= 500, f"only {changed} arm pixels changed in a second"
    assert opened["s1"]["playing"] and opened["s2"]["playing"]
    # The page's clock against the browser's own frame times (performance.now() of the frames that
    # moved it), not the test's wall clock: a busy machine delays frames, it does not change this.
    ran = (opened["s2"]["time"] - opened["s1"]["time"]) % DURATION
    frames = (opened["s2"]["last"] - opened["s1"]["last"]) / 1000.0
    # Each frame adds its gap (at most 0.25 s): equal to the frames' span when they come regularly.
    assert frames >= 0.2 and 0.0 < ran <= frames + 1e-6, (ran, frames)


def test_the_page_loads_nothing_but_itself(opened, pages):
    from cooppin.viz import remote_references

    text = pages["play"].read_text(encoding="utf-8")
    assert remote_references(text) == [] and "<script src" not in text and "<link" not in text
    assert "MeshCat.Viewer" in text  # the viewer itself is embedded
    urls = opened["urls"]
    assert urls and urls[0].startswith("file://")
    # dat.GUI's stylesheet carries one inline data: image; nothing leaves the file.
    assert all(u.startswith(("file://", "data:")) for u in urls), urls
    assert not [u for u in urls if u.startswith(("http:", "https:", "ws:", "wss:"))]


def test_head_up_display_is_html(opened, browser):
    """Time, error norm and the largest |F_I - F_Id| are page text, with the arrow scales in N per m."""
    hud = opened["s2"]["hud"]
    for needle in ("t =", "|e", "F", "N per m", "cut at", "paper"):
        assert needle in hud, (needle, hud)
    assert browser.evaluate("viewer.scene_tree.find(['meshcat', 'cooppin']).children.labels === undefined")
    # Its font does not scale with the 3-D zoom: fixed CSS pixels.
    assert browser.evaluate("getComputedStyle(document.getElementById('cooppin-hud')).fontSize") == "13px"


def test_controls_are_visible_and_work(opened, browser):
    visible = browser.evaluate(
        "['cooppin-play', 'cooppin-scrub', 'cooppin-clock', 'cooppin-speed', 'cooppin-loop'].map(function (id) {"
        " var r = document.getElementById(id).getBoundingClientRect();"
        " return r.width > 0 && r.height > 0 && r.bottom <= innerHeight && r.right <= innerWidth; })")
    assert all(visible), visible
    browser.evaluate("document.getElementById('cooppin-play').click()")
    paused = browser.evaluate("cooppin.time")
    time.sleep(0.3)
    assert browser.evaluate("cooppin.playing") is False and browser.evaluate("cooppin.time") == paused
    browser.evaluate("(function () { var s = document.getElementById('cooppin-scrub'); s.value = 1.0;"
                     " s.dispatchEvent(new Event('input')); return true; })()")
    assert browser.evaluate("cooppin.time") == pytest.approx(1.0)
    browser.evaluate("document.getElementById('cooppin-play').click()")
    assert browser.evaluate("cooppin.playing") is True


def test_plot_cursor_follows_the_clock(opened, browser):
    s1, s2 = opened["s1"], opened["s2"]
    assert s1["cursor_t"] == pytest.approx(s1["time"], abs=1e-3)
    assert s2["cursor_t"] == pytest.approx(s2["time"], abs=1e-3)
    if s2["time"] > s1["time"]:
        assert s2["cursor"] > s1["cursor"] + 20
    # The cursor's x maps run time onto the plots' time axis.
    browser.evaluate("cooppin.pause(), cooppin.seek(0.5)")
    a = state(browser)["cursor"]
    browser.evaluate("cooppin.seek(2.0)")
    b = state(browser)["cursor"]
    assert b - a == pytest.approx(3 * (a - browser.evaluate("cooppin.seek(0), parseFloat("
                                                            "document.getElementById('cooppin-cursor').style.left)")),
                                  rel=0.02)
    assert browser.evaluate("document.querySelectorAll('#cooppin-plots canvas').length") == 1 + 2 + 2
    browser.evaluate("cooppin.play()")


def test_the_page_loops(opened, browser):
    browser.evaluate(f"cooppin.seek({DURATION - 0.2}), cooppin.play()")
    time.sleep(0.8)
    browser.next_frames(2)
    now = browser.evaluate("cooppin.time")
    assert browser.evaluate("cooppin.playing") and now < 1.0, now


def test_at_opens_paused_at_that_time(pages, browser, tmp_path):
    """--at 2.0: paused, the clock, the display and the scene at 2 s (the scene as the playing page scrubbed there)."""
    browser.goto(pages["at"].resolve().as_uri())
    wait_for_page(browser)
    s = state(browser)
    assert s["playing"] is False and s["time"] == pytest.approx(AT)
    assert "t = 2.000 s" in s["hud"]
    at = browser.screenshot(tmp_path / "at.png")
    time.sleep(0.5)
    assert browser.evaluate("cooppin.time") == pytest.approx(AT)  # stays paused
    browser.goto(pages["play"].resolve().as_uri())
    wait_for_page(browser)
    browser.evaluate("cooppin.pause(), cooppin.seek(0)")
    browser.next_frames(3)
    start = browser.screenshot(tmp_path / "start.png")
    browser.evaluate(f"cooppin.seek({AT})")
    browser.next_frames(3)
    scrubbed = browser.screenshot(tmp_path / "scrubbed.png")
    assert state(browser)["hud"] == s["hud"]
    moved = int((arm_mask(view_part(at)) ^ arm_mask(view_part(start))).sum())
    differ = int((arm_mask(view_part(at)) ^ arm_mask(view_part(scrubbed))).sum())
    assert moved >= 1000 and differ <= 0.05 * moved, (moved, differ)


def test_toggles_switch_overlays_and_arms(pages, browser, tmp_path):
    from cooppin.viz.scene import GRASP_FORCE_RGB

    browser.goto(pages["at"].resolve().as_uri())
    wait_for_page(browser)
    keys = browser.evaluate("Array.from(document.querySelectorAll('#cooppin-toggles input')).map(i => i.dataset.key)")
    assert keys == ["desired_path", "trace", "ghost", "grasp_forces", "internal_forces", "arm:arm1", "arm:arm2"]
    before = browser.screenshot(tmp_path / "before.png")
    for key in ("grasp_forces", "arm:arm1"):
        browser.evaluate(f"document.querySelector('#cooppin-toggles input[data-key=\"{key}\"]').click()")
    browser.next_frames(3)
    after = browser.screenshot(tmp_path / "after.png")
    hidden = browser.evaluate("[['forces', 'Fe'], ['arms', 'arm1'], ['arms', 'arm2']].map(function (p) {"
                              " return viewer.scene_tree.find(['meshcat', 'cooppin'].concat(p)).object.visible; })")
    assert hidden == [False, False, True]
    red = [int(colour_mask(view_part(p), GRASP_FORCE_RGB, 0.99).sum()) for p in (before, after)]
    assert red[0] > 50 and red[1] < 0.2 * red[0], red
    assert int(arm_mask(view_part(after)).sum()) < 0.8 * int(arm_mask(view_part(before)).sum())


def test_camera_frames_the_scene_and_the_payload_lets_the_path_show(pages, browser):
    """Every corner of the scene's box projects inside the view; the payload is see-through."""
    browser.goto(pages["play"].resolve().as_uri())
    wait_for_page(browser)
    inside = browser.evaluate(
        "(function () { var c = cooppin.meta.camera, h = c.half, THREE = MeshCat.THREE, out = [];"
        " viewer.camera.updateMatrixWorld(); var root = viewer.scene_tree.find(['meshcat', 'cooppin']).object;"
        " root.updateMatrixWorld();"
        " [-1, 1].forEach(function (a) { [-1, 1].forEach(function (b) { [-1, 1].forEach(function (d) {"
        "   var p = new THREE.Vector3(a * h[0], b * h[1], d * h[2]);"
        "   p.applyMatrix4(viewer.scene_tree.find(['meshcat']).object.matrixWorld);"
        "   p.project(viewer.camera); out.push(Math.max(Math.abs(p.x), Math.abs(p.y))); }); }); });"
        " return out; })()")
    assert max(inside) <= 1.0, inside
    opacity = browser.evaluate("viewer.scene_tree.find(['meshcat', 'cooppin', 'payload']).object.children[0]"
                               ".material.opacity")
    assert opacity <= 0.6


# ------------------------------------------------------------ without a browser
def test_remote_references_are_caught(monkeypatch, record):
    import base64

    from cooppin.errors import CoopPinError
    from cooppin.viz import export, page

    embedded = base64.b64encode(b"x" * 60 + b'{"url": "https://cdn.example.org/three.min.js"}').decode()
    text = ('<html><script src="https://cdn.jsdelivr.net/npm/three"></script><img src="//tracker.example.com/p.gif">'
            f'<script>var c = ["{embedded}"]; var ws = "ws://${{location.host}}";</script>'
            '<svg xmlns="http://www.w3.org/2000/svg"></svg> http://127.0.0.1:7000/static/ wss://localhost:1/</html>')
    assert export.remote_references(text) == [
        "//tracker.example.com/p.gif", "https://cdn.example.org/three.min.js", "https://cdn.jsdelivr.net/npm/three"]
    assert export.remote_references("<html>http://www.w3.org/1999/xhtml ws://${location.host}</html>") == []
    monkeypatch.setattr(page, "PANEL_HTML", page.PANEL_HTML + '<script src="https://cdn.example.org/x.js"></script>')
    with pytest.raises(CoopPinError, match="cdn.example.org"):
        export.static_html(record)


def test_arrows_scale_by_a_percentile_and_cut_the_spike():
    from cooppin.viz import ArrowScale

    forces = np.zeros((200, 2, 3))
    forces[:, :, 0] = 2.0  # a steady 2 N ...
    forces[:5, :, 0] = 500.0  # ... after a start-up spike
    scale = ArrowScale.of(forces, scene_size=5.0)
    assert scale.percentile_force == pytest.approx(2.0)
    # 2 N drawn at most 0.12 scene sizes (0.6 m) long; the scale is a 1-2-5 number of N per m.
    assert 2.0 * scale.metres_per_newton <= 0.6 + 1e-12 and scale.newtons_per_metre == 5.0
    assert scale.length(forces[100, 0]) == (pytest.approx(0.4), False)
    assert scale.length(forces[0, 0]) == (pytest.approx(scale.clip_length), True)
    assert scale.legend() == "5 N per m; cut at 5.5 N"
    assert ArrowScale.of(forces, 5.0, given=0.1).newtons_per_metre == pytest.approx(10.0)


def test_overlay_names_are_checked():
    from cooppin.errors import OptionError
    from cooppin.viz import Overlays

    assert set(Overlays.names()) == {"ghost", "desired_path", "trace", "grasp_forces", "internal_forces", "hud",
                                     "plots"}
    assert Overlays().without(["trace", " hud "]) == Overlays(trace=False, hud=False)
    with pytest.raises(OptionError, match="unknown overlay 'forces'.*grasp_forces"):
        Overlays().without(["forces"])
    with pytest.raises(OptionError, match="force_scale"):
        Overlays(force_scale=-1.0)


def test_system_rebuilt_from_the_record(record):
    """The summary alone rebuilds the run's arms, bases and grasps."""
    from cooppin.runner import RunOptions, prepare
    from cooppin.viz import system_from_record

    rebuilt = system_from_record(record)
    original = prepare(RunOptions(duration=DURATION)).system
    assert [a.name for a in rebuilt.arms] == [a.name for a in original.arms]
    assert rebuilt.dofs == original.dofs and rebuilt.task is original.task
    x0 = record.task("xo")[0]
    for a, b in zip(rebuilt.grasps.gripper_poses(x0), original.grasps.gripper_poses(x0)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(rebuilt.payload.size, original.payload.size, atol=0)


def test_meshcat_is_optional_and_lazy():
    """Importing the viewer does not import meshcat; a missing meshcat is one clear error."""
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    code = (
        "import sys\n"
        "import cooppin.viz, cooppin.viz.scene, cooppin.viz.export, cooppin.viz.live\n"
        "assert 'meshcat' not in sys.modules, 'meshcat imported eagerly'\n"
        "sys.modules['meshcat'] = None\n"
        "from cooppin.errors import MissingOptionalDependency\n"
        "try:\n"
        "    cooppin.viz.offline_visualizer()\n"
        "except MissingOptionalDependency as exc:\n"
        "    print(exc)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, env=env,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    message = proc.stdout.strip()
    assert len(message.splitlines()) == 1 and "meshcat" in message and "pip install" in message, message
