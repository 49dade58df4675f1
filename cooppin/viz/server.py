"""The loopback meshcat server, from the side of the program that draws into it.

:class:`MeshcatServer` starts :mod:`cooppin.viz.bridge` (``python -m
cooppin.viz.bridge``) bound to 127.0.0.1 only, reads the URLs it reports
(the port it really listens on) and hands out a meshcat ``Visualizer``
connected to it. A port out of 1-65535 is refused before anything starts; a
port in use is said so, in one line.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import selectors
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from cooppin.errors import CoopPinError, OptionError
from cooppin.viz.geometry import Visualizer, mc

#: The only address the meshcat server listens on (HTTP, websocket and ZeroMQ).
LOOPBACK = "127.0.0.1"
#: The folder that holds the cooppin package (on the bridge's PYTHONPATH, so that it imports this copy).
_PACKAGE_ROOT = Path(__file__).resolve().parent.parent.parent


def check_port(port: Any, what: str = "--port") -> int | None:
    """``port`` as an int in 1-65535 (None stays None).

    Args:
        port: The port given (an int, or a value int() takes exactly), or None.
        what: How the messages name it.

    Raises:
        OptionError: For anything else.
    """
    if port is None:
        return None
    try:
        value: int | None = int(port)
    except (TypeError, ValueError):
        value = None
    if value is None or isinstance(port, bool) or (isinstance(port, float) and port != value) \
            or not 1 <= value <= 65535:
        raise OptionError(f"{what} must be a port number 1-65535, got {port}")
    return value


def check_port_free(port: int, host: str = "127.0.0.1", what: str = "--port") -> None:
    """Refuse ``port`` when another program listens on it (before anything is simulated).

    The probe binds as the server would (``SO_REUSEADDR``, so a closed connection's TIME_WAIT is no
    obstacle) and lets go at once.

    Args:
        port: The port.
        host: The address it would listen on.
        what: How the message names it.

    Raises:
        OptionError: The port is taken (one line).
    """
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise OptionError(f"{what} {port}: port {port} on {host} is in use by another program ({exc.strerror}); "
                              "choose another --port, or leave it out for the first free one") from None


class MeshcatServer:
    """A meshcat server process that listens on 127.0.0.1 only.

    It exits by itself when the process that started it is gone. Use it as a
    context manager, or call :meth:`close`; an ``atexit`` hook closes it as a
    last resort.

    Args:
        port: Web port, 1-65535 (None: the first free one from 7000).
        zmq_port: ZeroMQ port (None: the first free one from 6000).
        startup_timeout: Seconds to wait for the server to report its URLs.

    Attributes:
        url: The page's address, with the port the server listens on.
        zmq_url: Where the server takes commands.

    Raises:
        OptionError: For a port out of range, or one another program listens on.
        MissingOptionalDependency: If meshcat is not installed.
        CoopPinError: If the server does not start (the message says why).
    """

    def __init__(self, port: int | None = None, zmq_port: int | None = None, startup_timeout: float = 30.0):
        port, zmq_port = check_port(port), check_port(zmq_port, "zmq_port")
        m = mc()
        self._vis = None
        self._closed = False
        env = dict(os.environ)
        roots = (str(_PACKAGE_ROOT),
                 str(Path(m.meshcat.__file__).resolve().parent.parent), env.get("PYTHONPATH"))
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(p for p in roots if p))
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "cooppin.viz.bridge", LOOPBACK, str(port or 0), str(zmq_port or 0),
             str(os.getpid())],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
            start_new_session=True,
        )
        atexit.register(self.close)
        try:
            reported = self._read_reports(startup_timeout)
            self.zmq_url, self.url = reported["zmq_url"], reported["web_url"]
        except BaseException:
            self.close()
            raise

    def _read_reports(self, timeout: float) -> dict[str, str]:
        deadline = time.monotonic() + timeout
        reported: dict[str, str] = {}
        buffer = b""
        stdout = self.process.stdout
        assert stdout is not None  # started with stdout=PIPE
        with selectors.DefaultSelector() as sel:
            sel.register(stdout, selectors.EVENT_READ)
            while not {"zmq_url", "web_url"} <= set(reported):
                if "error" in reported:
                    raise OptionError(f"the meshcat server did not start: {reported['error']}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise CoopPinError(f"the meshcat server did not start: no answer in {timeout:g} s")
                if sel.select(min(left, 0.5)):
                    chunk = os.read(stdout.fileno(), 4096)
                    if not chunk:
                        code = self.process.wait()
                        raise CoopPinError(f"the meshcat server did not start: it exited (code {code}) "
                                           "before reporting its address")
                    buffer += chunk
                    *done, buffer = buffer.split(b"\n")
                    for line in done:
                        key, _, value = line.decode(errors="replace").strip().partition("=")
                        if key in ("zmq_url", "web_url", "error"):
                            reported[key] = value
        return reported

    @property
    def pid(self) -> int:
        """Process id of the server process."""
        return self.process.pid

    def visualizer(self) -> Visualizer:
        """The meshcat ``Visualizer`` connected to this server (one, reused)."""
        if self._closed:
            raise CoopPinError("the meshcat server is closed")
        if self._vis is None:
            import zmq

            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
                vis = mc().meshcat.Visualizer(zmq_url=self.zmq_url)
            socket = vis.window.zmq_socket
            socket.setsockopt(zmq.LINGER, 0)
            socket.setsockopt(zmq.RCVTIMEO, 60_000)
            self._vis = vis
        return self._vis

    def browsers(self) -> int:
        """Number of browser tabs connected now."""
        socket = self.visualizer().window.zmq_socket
        socket.send(b"browsers")
        return int(socket.recv())

    def wait_for_browser(self, timeout: float | None = None, poll: float = 0.2) -> bool:
        """Wait until a browser tab is connected. True if one is.

        Args:
            timeout: The longest wait [s] (None: no time limit).
            poll: Seconds between two asks.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            if self.browsers() > 0:
                return True
            if self.process.poll() is not None:
                raise CoopPinError(f"the meshcat server exited (code {self.process.returncode})")
            if deadline is not None and time.monotonic() >= deadline:
                return False
            time.sleep(poll)

    def close(self) -> None:
        """Stop the server process (terminate, then kill after 5 s) and close the client socket."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        if self._vis is not None:
            with contextlib.suppress(Exception):
                self._vis.window.zmq_socket.close(linger=0)
            self._vis = None
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
