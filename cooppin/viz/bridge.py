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

#: First ports tried when none is given, and how many.
WEB_PORTS = (7000, 1000)
ZMQ_PORTS = (6000, 1000)


def _fail(message: str) -> None:
    print("error=" + message, flush=True)
    raise SystemExit(3)


def main(argv: list[str]) -> None:
    """Run the bridge: print its addresses (or one ``error=`` line), then serve until the parent is gone.

    Args:
        argv: ``HOST PORT ZMQ_PORT PARENT_PID``; a port of 0 takes the first free one from 7000
            (web) or 6000 (ZeroMQ).
    """
    host, port, zmq_port, parent = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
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

    from cooppin.viz.page import live_page

    page = live_page().encode("utf-8")

    class PageHandler(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(page)

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def __init__(self):  # meshcat's __init__ would listen on every interface
            self.host = host
            self.websocket_pool = set()
            self.tree = SceneTree()
            self.panel_meta, self.panel_series, self.panel_appends = None, None, []
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.zmq_socket, self.zmq_stream, self.zmq_url = self._bind_zmq()
            sockets = self._bind_web()
            tornado.httpserver.HTTPServer(self.app).add_sockets(sockets)
            self.fileserver_port = sockets[0].getsockname()[1]
            self.web_url = f"http://{host}:{self.fileserver_port}/static/"

        def _bind_zmq(self):
            first, count = (zmq_port, 1) if zmq_port else ZMQ_PORTS
            for p in range(first, first + count):
                socket = self.context.socket(zmq.REP)
                try:
                    socket.bind(f"tcp://{host}:{p}")
                except zmq.error.ZMQError as exc:
                    socket.close(linger=0)
                    if zmq_port:
                        _fail(f"ZeroMQ port {p} on {host}: {exc}")
                    continue
                stream = ZMQStream(socket)
                stream.on_recv(self.handle_zmq)
                return socket, stream, f"tcp://{host}:{p}"
            _fail(f"no free ZeroMQ port on {host} in {first}-{first + count - 1}")

        def _bind_web(self):
            first, count = (port, 1) if port else WEB_PORTS
            for p in range(first, first + count):
                try:
                    return tornado.netutil.bind_sockets(p, address=host)
                except OSError as exc:
                    if not port:
                        continue
                    if exc.errno == errno.EADDRINUSE:
                        _fail(f"port {p} on {host} is in use by another program; choose another --port, "
                              "or leave --port out for the first free one")
                    _fail(f"cannot listen on {host}:{p}: {exc.strerror or exc}")
            _fail(f"no free web port on {host} in {first}-{first + count - 1}")

        def make_app(self):
            return tornado.web.Application([
                (r"/static/(?:index\.html)?", PageHandler),
                (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache,
                 {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}),
                (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
            ])

        def handle_zmq(self, frames):
            if frames and frames[0] == b"browsers":
                self.zmq_socket.send(str(len(self.websocket_pool)).encode())
            elif frames and frames[0] == b"cooppin_panel" and len(frames) == 3:
                op = umsgpack.unpackb(frames[2]).get("op")
                if op == "meta":
                    self.panel_meta = frames[2]
                elif op == "series":
                    self.panel_series, self.panel_appends = frames[2], []
                elif op == "append":
                    self.panel_appends.append(frames[2])
                self.forward_to_websockets(frames)
                self.zmq_socket.send(b"ok")
            else:
                super().handle_zmq(frames)

        def send_scene(self, websocket):
            for blob in (self.panel_meta, self.panel_series, *self.panel_appends):
                if blob is not None:
                    websocket.write_message(blob, binary=True)
            super().send_scene(websocket)

    bridge = LoopbackBridge()
    print("zmq_url=" + bridge.zmq_url)
    print("web_url=" + bridge.web_url, flush=True)
    sys.stdout = sys.stderr = open(os.devnull, "w")

    def watch_parent():
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(watch_parent, 500).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main(sys.argv[1:])
