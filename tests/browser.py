"""Headless Chromium for the viewer's tests, driven over the DevTools protocol.

The browser talks to the test through ``--remote-debugging-pipe`` (its file
descriptors 3 and 4), so it opens no debugging port. Every browser gets a fresh
``--user-data-dir`` in a temporary folder, which also names its processes, so
:func:`processes_using` can tell whether any of them outlived :meth:`close`.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

#: Debian's chromium.
CHROMIUM = "/usr/bin/chromium"
#: Seconds any browser test waits for the browser, a page or a viewer process: generous, so that a
#: busy machine (other builds, two test workers) slows a test down but never fails it.
BROWSER_TIMEOUT = 180.0
#: Flags of every run: headless, no sandbox (containers), no GPU, and nothing
#: that talks to the network on its own.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--hide-scrollbars",
    "--mute-audio",
)


def chromium_binary() -> str:
    """The chromium executable (``/usr/bin/chromium``, else ``chromium`` on PATH)."""
    if os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    found = shutil.which("chromium")
    if found is None:
        raise RuntimeError("chromium is not installed (scripts/test.sh installs Debian's chromium)")
    return found


def processes_using(needle: str) -> list[int]:
    """Pids of live processes whose command line contains ``needle`` (read from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if needle in cmdline and state != "Z":
            out.append(int(entry.name))
    return out


def pid_alive(pid: int) -> bool:
    """True if process ``pid`` exists and is not a zombie (from /proc)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class DevToolsError(RuntimeError):
    """The browser answered a DevTools command with an error, or not in time."""


class Chromium:
    """One headless Chromium with one page.

    Args:
        width, height: Viewport size [px].
        timeout: Default seconds to wait for an answer.
    """

    def __init__(self, width: int = 900, height: int = 700, timeout: float = BROWSER_TIMEOUT):
        self.width, self.height, self.timeout = width, height, timeout
        self.profile = tempfile.mkdtemp(prefix="cooppin-chromium-")
        args = [chromium_binary(), *FLAGS, f"--user-data-dir={self.profile}", "--remote-debugging-pipe",
                f"--window-size={width},{height}", "about:blank"]
        # The shell moves the pipes to the descriptors Chromium expects (3: commands
        # in, 4: answers out), then becomes Chromium (exec: same pid).
        self.process = subprocess.Popen(
            ["/bin/sh", "-c", 'exec "$@" 3<&0 4>&1 0</dev/null 1>/dev/null', "sh", *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True,
        )
        self._next_id = 0
        self._answers: dict[int, queue.Queue] = {}
        self._lock = threading.Lock()
        self.events: list[dict] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.session = None
        try:
            targets = self.call("Target.getTargets")["targetInfos"]
            page = next(t for t in targets if t["type"] == "page")
            self.session = self.call("Target.attachToTarget", targetId=page["targetId"], flatten=True)["sessionId"]
            self.page("Page.enable")
            self.page("Runtime.enable")
            self.page("Network.enable")
            self.page("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                      mobile=False)
        except BaseException:
            self.close()
            raise

    # --------------------------------------------------------------- protocol
    def _read(self) -> None:
        buffer = b""
        stream = self.process.stdout
        while True:
            chunk = stream.read1(1 << 16) if hasattr(stream, "read1") else stream.read(1 << 16)
            if not chunk:
                break
            buffer += chunk
            while b"\0" in buffer:
                raw, buffer = buffer.split(b"\0", 1)
                message = json.loads(raw)
                if "id" in message:
                    with self._lock:
                        box = self._answers.get(message["id"])
                    if box is not None:
                        box.put(message)
                else:
                    self.events.append(message)

    def call(self, method: str, session: str | None = None, timeout: float | None = None, **params) -> dict:
        """Send one DevTools command and wait for its answer."""
        with self._lock:
            self._next_id += 1
            ident = self._next_id
            box = self._answers[ident] = queue.Queue()
        message = {"id": ident, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        self.process.stdin.write(json.dumps(message).encode() + b"\0")
        self.process.stdin.flush()
        try:
            answer = box.get(timeout=self.timeout if timeout is None else timeout)
        except queue.Empty:
            raise DevToolsError(f"no answer to {method} in time") from None
        finally:
            with self._lock:
                self._answers.pop(ident, None)
        if "error" in answer:
            raise DevToolsError(f"{method}: {answer['error']}")
        return answer.get("result", {})

    def page(self, method: str, timeout: float | None = None, **params) -> dict:
        """A DevTools command to the page."""
        return self.call(method, session=self.session, timeout=timeout, **params)

    # ---------------------------------------------------------------- helpers
    def goto(self, url: str) -> None:
        """Open ``url`` and wait for its load event."""
        start = len(self.events)
        self.page("Page.navigate", url=url)
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if any(e.get("method") == "Page.loadEventFired" for e in self.events[start:]):
                return
            time.sleep(0.05)
        raise DevToolsError(f"{url} did not load in time")

    def evaluate(self, expression: str, timeout: float | None = None):
        """The value of a JavaScript expression in the page (promises are awaited)."""
        result = self.page("Runtime.evaluate", timeout=timeout, expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise DevToolsError(f"{expression!r} raised: {result['exceptionDetails'].get('text')}"
                                f" {result['exceptionDetails'].get('exception', {}).get('description', '')}")
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float | None = None, poll: float = 0.1):
        """Wait until a JavaScript expression is truthy; return its value."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        value = None
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(poll)
        raise DevToolsError(f"{expression!r} stayed {value!r}")

    def next_frames(self, count: int = 3) -> None:
        """Let the page render ``count`` animation frames."""
        self.evaluate(f"new Promise(function (done) {{ var n = {count:d}; (function tick() {{"
                      " if (n-- <= 0) { done(true); } else { requestAnimationFrame(tick); } })(); })")

    def screenshot(self, path: str | Path | None = None) -> np.ndarray:
        """The page as an RGB array (height x width x 3, uint8); also saved as PNG at ``path``."""
        from PIL import Image

        data = base64.b64decode(self.page("Page.captureScreenshot", format="png")["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def requested_urls(self) -> list[str]:
        """Every URL the page asked the network stack for, in order."""
        return [e["params"]["request"]["url"] for e in self.events if e.get("method") == "Network.requestWillBeSent"]

    # ------------------------------------------------------------------ close
    def close(self) -> None:
        """Close the browser, kill what is left of its process group, delete its profile."""
        if self.process.poll() is None:
            try:
                self.call("Browser.close", timeout=5.0)
            except (DevToolsError, OSError, ValueError):
                pass
            try:
                self.process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.process.pid, sig)
            except (ProcessLookupError, PermissionError):
                break
            time.sleep(0.2)
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        for stream in (self.process.stdin, self.process.stdout):
            try:
                stream.close()
            except OSError:
                pass
        # Renderer and helper processes leave with the browser; wait for them.
        deadline = time.monotonic() + 10.0
        while processes_using(self.profile) and time.monotonic() < deadline:
            time.sleep(0.1)
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------- process and socket helpers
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


def listening_pids(port: int) -> list[int]:
    """Pids of the processes that listen on TCP ``port`` (any address), from /proc."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if any(a.endswith(f":{port}") for a in listening_addresses(int(entry.name))):
                    out.append(int(entry.name))
            except OSError:  # gone, or not ours to read
                continue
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

    def wait_for(self, needle: str, timeout: float = BROWSER_TIMEOUT) -> str:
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


def colour_mask(image: np.ndarray, rgb, min_cosine: float = 0.995, min_level: float = 40.0) -> np.ndarray:
    """Pixels whose colour points the way ``rgb`` does (shading scales a colour, it does not turn it)."""
    pixels = image.reshape(-1, 3).astype(float)
    ref = np.asarray(rgb, dtype=float)
    ref /= np.linalg.norm(ref)
    level = np.linalg.norm(pixels, axis=1)
    cosine = pixels @ ref / np.maximum(level, 1e-9)
    return ((cosine > min_cosine) & (level > min_level)).reshape(image.shape[:2])


@contextlib.contextmanager
def chromium_session(width: int, height: int, timeout: float = BROWSER_TIMEOUT):
    """One headless Chromium for a test module; none of its processes may outlive it."""
    chromium = Chromium(width, height, timeout=timeout)
    profile = chromium.profile
    try:
        yield chromium
    finally:
        chromium.close()
    left = processes_using(profile)
    assert not left, f"browser processes left running: {left}"
