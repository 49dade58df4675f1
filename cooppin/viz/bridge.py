"""cooppin's meshcat server, a program: ``python -m cooppin.viz.bridge HOST PORT ZMQ_PORT PARENT_PID``.

meshcat 0.3.2's own server binds its web server to every interface and has
no option against it; this one runs meshcat's ZeroMQ/websocket bridge with
both sockets bound to ``HOST`` (cooppin passes 127.0.0.1 only). ``PORT`` and
``ZMQ_PORT`` of 0 take the first free port from 7000 and 6000. It prints
``zmq_url=...`` and ``web_url=...`` (the port it really listens on), or one
``error=...`` line (a port in use, say) and exits 3; then it is silent.

Besides meshcat's commands it answers ``browsers`` (the number of tabs
connected now) and keeps the page panel's commands (``cooppin_panel``: the
run's description and series, see :class:`cooppin.viz.geometry.PanelCommand`)
to hand each new tab with the scene. ``/static/`` serves cooppin's page
(:func:`cooppin.viz.page.live_page`); the rest of ``/static/`` is meshcat's
viewer. It exits by itself when the process that started it is gone.
"""

from __future__ import annotations

import errno
import os
import sys
import warnings
from types import SimpleNamespace
from typing import Any, NoReturn

#: First ports tried when none is given, and how many.
WEB_PORTS = (7000, 1000)
ZMQ_PORTS = (6000, 1000)


def _fail(message: str) -> NoReturn:
    print("error=" + message, flush=True)
    raise SystemExit(3)


def _servers() -> SimpleNamespace:
    """tornado, ZeroMQ and meshcat's server modules (imported here: only the bridge's own process needs them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import tornado.httpserver
        import tornado.ioloop
        import tornado.netutil
        import tornado.web
        import umsgpack
        import zmq
        from meshcat.servers import zmqserver
        from meshcat.servers.tree import SceneTree
        from zmq.eventloop.zmqstream import ZMQStream
    return SimpleNamespace(tornado=tornado, umsgpack=umsgpack, zmq=zmq, zmqserver=zmqserver, SceneTree=SceneTree,
                           ZMQStream=ZMQStream)


def _page_initialize(self: Any, page: bytes) -> None:
    self.page = page


def _page_get(self: Any) -> None:
    self.set_header("Content-Type", "text/html; charset=utf-8")
    self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
    self.write(self.page)


def _bridge_init(self: Any, host: str, port: int, zmq_port: int, page: bytes) -> None:
    """The bridge's state, both sockets bound to ``host`` (meshcat's __init__ would listen on every interface)."""
    m = self.modules
    self.host, self.port, self.zmq_port, self.page = host, port, zmq_port, page
    self.websocket_pool = set()
    self.tree = m.SceneTree()
    self.panel_meta, self.panel_series, self.panel_appends = None, None, []
    self.app = self.make_app()
    self.ioloop = m.tornado.ioloop.IOLoop.current()
    self.zmq_socket, self.zmq_stream, self.zmq_url = self._bind_zmq()
    sockets = self._bind_web()
    m.tornado.httpserver.HTTPServer(self.app).add_sockets(sockets)
    self.fileserver_port = sockets[0].getsockname()[1]
    self.web_url = f"http://{host}:{self.fileserver_port}/static/"


def _bind_zmq(self: Any) -> tuple[Any, Any, str]:
    """The ZeroMQ socket on the given port, or on the first free one from 6000."""
    m, host, zmq_port = self.modules, self.host, self.zmq_port
    first, count = (zmq_port, 1) if zmq_port else ZMQ_PORTS
    for p in range(first, first + count):
        socket = self.context.socket(m.zmq.REP)
        try:
            socket.bind(f"tcp://{host}:{p}")
        except m.zmq.error.ZMQError as exc:
            socket.close(linger=0)
            if zmq_port:
                _fail(f"ZeroMQ port {p} on {host}: {exc}")
            continue
        stream = m.ZMQStream(socket)
        stream.on_recv(self.handle_zmq)
        return socket, stream, f"tcp://{host}:{p}"
    _fail(f"no free ZeroMQ port on {host} in {first}-{first + count - 1}")
    raise AssertionError("unreachable")


def _bind_web(self: Any) -> list[Any]:
    """The web sockets on the given port, or on the first free one from 7000."""
    host, port = self.host, self.port
    first, count = (port, 1) if port else WEB_PORTS
    for p in range(first, first + count):
        try:
            sockets: list[Any] = self.modules.tornado.netutil.bind_sockets(p, address=host)
            return sockets
        except OSError as exc:
            if not port:
                continue
            if exc.errno == errno.EADDRINUSE:
                _fail(f"port {p} on {host} is in use by another program; choose another --port, "
                      "or leave --port out for the first free one")
            _fail(f"cannot listen on {host}:{p}: {exc.strerror or exc}")
    _fail(f"no free web port on {host} in {first}-{first + count - 1}")
    raise AssertionError("unreachable")


def _make_app(self: Any) -> Any:
    """The routes: cooppin's page at ``/static/``, meshcat's viewer files under it, the websocket at ``/``."""
    m = self.modules
    return m.tornado.web.Application([
        (r"/static/(?:index\.html)?", self.page_handler, {"page": self.page}),
        (r"/static/(.*)", m.zmqserver.StaticFileHandlerNoCache,
         {"path": m.zmqserver.VIEWER_ROOT, "default_filename": m.zmqserver.VIEWER_HTML}),
        (r"/", m.zmqserver.WebSocketHandler, {"bridge": self}),
    ])


def _handle_zmq(self: Any, frames: list[bytes]) -> None:
    """``browsers`` and the panel's commands answered here; meshcat's own commands by meshcat."""
    if frames and frames[0] == b"browsers":
        self.zmq_socket.send(str(len(self.websocket_pool)).encode())
    elif frames and frames[0] == b"cooppin_panel" and len(frames) == 3:
        op = self.modules.umsgpack.unpackb(frames[2]).get("op")
        if op == "meta":
            self.panel_meta = frames[2]
        elif op == "series":
            self.panel_series, self.panel_appends = frames[2], []
        elif op == "append":
            self.panel_appends.append(frames[2])
        self.forward_to_websockets(frames)
        self.zmq_socket.send(b"ok")
    else:
        self.modules.zmqserver.ZMQWebSocketBridge.handle_zmq(self, frames)


def _send_scene(self: Any, websocket: Any) -> None:
    """A new tab gets the panel's commands kept so far, then meshcat's scene."""
    for blob in (self.panel_meta, self.panel_series, *self.panel_appends):
        if blob is not None:
            websocket.write_message(blob, binary=True)
    self.modules.zmqserver.ZMQWebSocketBridge.send_scene(self, websocket)


def _bridge_class(m: SimpleNamespace) -> Any:
    """The class of meshcat's ZeroMQ/websocket bridge bound to one host, with cooppin's page and panel."""
    page_handler = type("PageHandler", (m.tornado.web.RequestHandler,),
                        {"initialize": _page_initialize, "get": _page_get})
    return type("LoopbackBridge", (m.zmqserver.ZMQWebSocketBridge,), {
        "modules": m, "page_handler": page_handler, "__init__": _bridge_init, "_bind_zmq": _bind_zmq,
        "_bind_web": _bind_web, "make_app": _make_app, "handle_zmq": _handle_zmq, "send_scene": _send_scene,
    })


def main(argv: list[str]) -> None:
    """Run the bridge: print its addresses (or one ``error=`` line), then serve until the parent is gone.

    Args:
        argv: ``HOST PORT ZMQ_PORT PARENT_PID``; a port of 0 takes the first free one from 7000
            (web) or 6000 (ZeroMQ).
    """
    host, port, zmq_port, parent = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
    m = _servers()
    from cooppin.viz.page import live_page

    bridge = _bridge_class(m)(host, port, zmq_port, live_page().encode("utf-8"))
    print("zmq_url=" + bridge.zmq_url)
    print("web_url=" + bridge.web_url, flush=True)
    sys.stdout = sys.stderr = open(os.devnull, "w")

    def watch_parent() -> None:
        if os.getppid() != parent:
            bridge.ioloop.stop()

    m.tornado.ioloop.PeriodicCallback(watch_parent, 500).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main(sys.argv[1:])
