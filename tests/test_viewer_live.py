"""The live viewer: a saved run served on 127.0.0.1 only, and a run streamed while it is simulated.

Every test here starts real processes (cooppin's meshcat server, Chromium) and
must leave none behind.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from browser import (
    BROWSER_TIMEOUT,
    LineReader,
    children_of,
    chromium_session,
    listening_addresses,
    listening_pids,
    pid_alive,
)

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def browser():
    with chromium_session(1100, 700) as chromium:
        yield chromium


@pytest.fixture(scope="module")
def record_dir(tmp_path_factory) -> Path:
    from cooppin.runner import RunOptions, simulate

    out = tmp_path_factory.mktemp("live") / "run"
    simulate(RunOptions(duration=1.0), out=out, progress=False)
    return out


def cooppin(*args: str) -> subprocess.Popen:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    return subprocess.Popen([sys.executable, "-m", "cooppin", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=REPO, env=env)


def stop(proc: subprocess.Popen, printed: LineReader, servers: list[int], port: int) -> None:
    """Ctrl-C: the command says so, exits 0, and leaves no server and no open port."""
    proc.send_signal(signal.SIGINT)
    printed.wait_for("viewer stopped", timeout=BROWSER_TIMEOUT)
    assert proc.wait(timeout=BROWSER_TIMEOUT) == 0, proc.stderr.read()
    deadline = time.monotonic() + BROWSER_TIMEOUT
    while any(pid_alive(p) for p in servers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(pid_alive(p) for p in servers), "the meshcat server outlived the viewer"
    try:
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
    except ConnectionRefusedError:
        return
    # The port is listened on again: only by a server another test started since (the suite runs in
    # parallel and meshcat takes the first free port from 7000), never by this viewer's.
    owners = listening_pids(port)
    assert owners and not set(owners) & {proc.pid, *servers}, (port, owners)


def kill(proc: subprocess.Popen, servers: list[int]) -> None:
    for pid in [proc.pid, *servers]:
        if pid_alive(pid):
            os.kill(pid, signal.SIGKILL)
    if proc.poll() is None:
        proc.wait()


def url_of(line: str) -> tuple[str, int]:
    url = line.split(" at ", 1)[1].split()[0]
    return url, int(url.split(":")[2].split("/")[0])


def test_replay_is_served_on_loopback_and_plays(record_dir, browser):
    proc = cooppin("simulate", "--replay", str(record_dir))
    printed = LineReader(proc.stdout)
    servers: list[int] = []
    try:
        line = printed.wait_for("meshcat viewer at ")
        assert "meshcat viewer at http://127.0.0.1:" in line, line
        url, port = url_of(line)
        servers = children_of(proc.pid)
        assert len(servers) == 1, servers
        addresses = listening_addresses(servers[0])
        assert f"127.0.0.1:{port}" in addresses, addresses  # the printed URL names the port it listens on
        assert addresses and all(a.startswith("127.0.0.1:") for a in addresses), addresses
        printed.wait_for("plays in a loop when the page opens")
        browser.goto(url)
        browser.wait_for("window.cooppin && cooppin.attached && cooppin.playing", timeout=BROWSER_TIMEOUT)
        first = browser.evaluate("cooppin.time")
        time.sleep(0.5)
        assert browser.evaluate("cooppin.time") != first  # it plays, with nothing pressed
        assert "t =" in browser.evaluate("document.getElementById('cooppin-hud').innerText")
        assert browser.evaluate("cooppin.series.plots.t.length") > 100
        stop(proc, printed, servers, port)
    finally:
        kill(proc, servers)


def test_live_streams_while_the_run_is_simulated(browser):
    """--meshcat --live: the tab shows the run as it goes (no recording yet), then gets the recording."""
    # Shown at real time: the run's 15 s are the window in which the tab must attach and see it move,
    # wide enough for a busy machine (6 s were not, at a load average of 10: the stream's clock starts
    # before a tab connects).
    duration = 15.0
    proc = cooppin("simulate", "--meshcat", "--live", "--duration", f"{duration:g}", "--quiet")
    printed = LineReader(proc.stdout)
    servers: list[int] = []
    try:
        url, port = url_of(printed.wait_for("meshcat viewer at "))
        servers = children_of(proc.pid)
        browser.goto(url)
        browser.wait_for("window.cooppin && cooppin.meta && cooppin.meta.live && cooppin.liveTime !== null",
                         timeout=BROWSER_TIMEOUT)
        seen = []
        for _ in range(3):
            seen.append(browser.evaluate("({attached: cooppin.attached, t: cooppin.liveTime,"
                                         " hud: document.getElementById('hud-t').textContent,"
                                         " plotted: cooppin.series ? cooppin.series.plots.t.length : 0})"))
            time.sleep(0.4)
        streaming = [s for s in seen if not s["attached"]]
        assert len(streaming) >= 2, seen
        assert streaming[-1]["t"] > streaming[0]["t"], seen  # the scene moves while the run goes on
        assert streaming[-1]["hud"] != streaming[0]["hud"], seen
        assert streaming[-1]["t"] < duration or streaming[0]["t"] < duration
        # Then the recording: scrubbable, the whole run plotted.
        browser.wait_for("cooppin.attached", timeout=BROWSER_TIMEOUT)
        printed.wait_for("is recorded", timeout=BROWSER_TIMEOUT)
        assert browser.evaluate("cooppin.duration") == pytest.approx(duration)
        assert browser.evaluate("cooppin.series.plots.t[cooppin.series.plots.t.length - 1]") == pytest.approx(duration)
        browser.evaluate("cooppin.seek(1.0)")
        assert "t = 1.000 s" in browser.evaluate("document.getElementById('cooppin-hud').innerText")
        stop(proc, printed, servers, port)
    finally:
        kill(proc, servers)


def test_live_view_is_throttled_to_real_time(tmp_path):
    """A run faster than real time is shown at real time, at most DEFAULT_FPS frames a second."""
    from cooppin.runner import RunOptions, prepare, run_prepared
    from cooppin.viz import LiveView
    from cooppin.viz.scene import DEFAULT_FPS

    run = prepare(RunOptions(duration=1.0))
    live = LiveView(run, out=open(os.devnull, "w"), run_prepared=run_prepared)
    try:
        _, result, _ = live.simulate(out=tmp_path / "rec", progress=False)
        live._thread.join(timeout=BROWSER_TIMEOUT)
        assert not live._thread.is_alive() and live.error is None
        times = np.array(live.shown)
        assert times[-1, 0] == pytest.approx(1.0)  # the last sample is shown
        wall = times[-1, 1] - times[0, 1]
        assert wall >= 0.8, wall  # never faster than real time (a busy machine may only make it slower)
        assert len(times) <= DEFAULT_FPS * 1.0 + 3
        assert np.all(np.diff(times[:, 0]) > 0)
        live.finish(tmp_path / "rec", stay=False)
    finally:
        live.close()
    assert live.server.process.poll() is not None


def test_streaming_sees_every_logged_sample():
    """The stream is fed by the loop's on_logged hook: every logged row, once, equal to the record's."""
    from cooppin.runner import RunOptions, prepare, run_prepared
    from cooppin.sim.loop import LOGGED

    run = prepare(RunOptions(duration=0.5))
    got = []

    def on_logged(t, rows):
        got.append((t.copy(), {k: v.copy() for k, v in rows.items()}))

    _, result, _ = run_prepared(run, progress=False, on_logged=on_logged)
    assert len(got) > 1
    t = np.concatenate([g[0] for g in got])
    np.testing.assert_array_equal(t, result.t)
    for name, _ in LOGGED:
        np.testing.assert_array_equal(np.concatenate([g[1][name] for g in got]), result.data[name])


def test_server_listens_on_loopback_only():
    from cooppin.viz import MeshcatServer

    with MeshcatServer() as server:
        pid = server.pid
        assert server.url.startswith("http://127.0.0.1:")
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        addresses = listening_addresses(pid)
        assert len(addresses) == 2, addresses  # web + ZeroMQ
        assert all(a.startswith("127.0.0.1:") for a in addresses), addresses
        assert f"127.0.0.1:{server.url.split(':')[2].split('/')[0]}" in addresses
        assert server.browsers() == 0
        assert server.wait_for_browser(timeout=0.3) is False
    assert server.process.returncode is not None
    assert not pid_alive(pid)
