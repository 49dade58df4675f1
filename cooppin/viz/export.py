"""One self-contained HTML file of a run, and the scan that keeps it from loading anything remote.

:func:`export_html` writes meshcat's static export, in cooppin's page
(:mod:`cooppin.viz.page`): the viewer's JavaScript, every mesh, the whole
animation and the panel's series are embedded, so the file opens from disk
with no server and no network. It plays on open, at real time, looped, or
opens paused at ``at_time``. It refuses to write a page that names a remote
address (:func:`remote_references`).
"""

from __future__ import annotations

import base64
import contextlib
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from cooppin.errors import CoopPinError, InputError
from cooppin.record.record import Record
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.geometry import Visualizer, mc
from cooppin.viz.overlays import ALL_OVERLAYS, Overlays
from cooppin.viz.page import static_page

#: URLs that appear in meshcat's viewer or in COLLADA meshes as XML namespace
#: names; they identify a vocabulary and are never fetched.
XML_NAMESPACES = frozenset({
    "http://www.w3.org/1999/xhtml",
    "http://www.w3.org/2000/svg",
    "http://www.w3.org/1998/Math/MathML",
    "http://www.w3.org/1999/xlink",
    "http://www.w3.org/2000/xmlns/",
    "http://www.w3.org/XML/1998/namespace",
    "http://www.w3.org/2001/XMLSchema-instance",
    "http://www.collada.org/2005/11/COLLADASchema",
})
#: Characters that end a URL in HTML or JavaScript text.
_URL_END = re.compile(r"""[\s"'<>()\\`]""")
#: Schemes a page could fetch from.
_FETCH_SCHEMES = ("http", "https", "ws", "wss", "ftp")
#: An HTML attribute that loads what follows it (seen just before a "//").
_LOADING_ATTRIBUTE = re.compile(r"""(?i)(?:src|href|action)\s*=\s*["']?$""")
#: A run of base64 long enough to hold an embedded meshcat command (in this
#: module's pages, and in meshcat's own ``data:`` URLs).
_BASE64 = re.compile(r"[A-Za-z0-9+/]{64,}={0,2}")
_LOCAL_HOSTS = ("localhost", "127.0.0.1", "[::1]")
#: meshcat's viewer builds its websocket address from the page's own host
#: (``ws://${location.host}``, used only by a page a server delivered).
_SAME_ORIGIN_HOSTS = ("${location.host}",)


class OfflineWindow:
    """A meshcat ``ViewerWindow`` with no server, which builds the static page.

    It keeps the scene tree in memory exactly as meshcat's server does.

    The page holds, as embedded msgpack commands, the panel's commands (the
    last ``meta`` and ``series``) and then, for each node in tree order, its
    object, properties, transform and animation. Unlike meshcat's own export,
    which hands each command to the viewer when a ``fetch`` of its ``data:``
    URL resolves (in no fixed order), the page decodes and applies them one
    after the other.

    Args:
        title: The page's title.
    """

    def __init__(self, title: str = "cooppin") -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.panel: dict[str, bytes] = {}
        self.server_proc = None
        self.zmq_url = None
        self.web_url = None
        self.title = title

    def send(self, command: Any) -> None:
        """Apply a meshcat command to the scene tree in memory, as meshcat's server does.

        Of cooppin's panel commands, the last ``meta`` and ``series`` are kept.

        Raises:
            CoopPinError: For a command kind the offline window cannot handle.
        """
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        if kind == "cooppin_panel":
            if data["op"] in ("meta", "series"):
                self.panel[data["op"]] = packed
            return
        path = [p for p in data.get("path", "").split("/") if p]
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise CoopPinError(f"the offline meshcat window cannot handle a {kind!r} command")

    def commands(self) -> list[bytes]:
        """Every command of the page, in the order it applies them."""
        from meshcat.servers.tree import walk

        blobs = [self.panel[op] for op in ("meta", "series") if op in self.panel]
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                blobs.append(node.animation)
        return blobs

    def get_scene(self) -> str:
        """The static page: meshcat's viewer script inline, every command (:meth:`commands`) embedded."""
        # meshcat's viewer (what its server's VIEWER_ROOT points at; importing the
        # server module only for that path would drag in its ZeroMQ event loop).
        viewer_js = Path(mc().meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
        commands = [base64.b64encode(b).decode("ascii") for b in self.commands()]
        return static_page(self.title, viewer_js.read_text(encoding="utf-8"), commands)

    def get_image(self) -> NoReturn:  # pragma: no cover - guard
        """Raise :class:`~cooppin.errors.CoopPinError`: an offline window has no browser to take an image from."""
        raise CoopPinError("an offline meshcat window has no browser to take an image from")


def offline_visualizer(title: str = "cooppin") -> Visualizer:
    """A meshcat ``Visualizer`` that needs no server; its ``static_html()`` is the scene's page.

    Args:
        title: The page's title.
    """
    return mc().meshcat.Visualizer(window=OfflineWindow(title))


def static_html(source: Record | str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = ALL_OVERLAYS, fps: float | None = None, at_time: float | None = None,
                mesh_dirs: Sequence[str | Path] = ()) -> str:
    """The animated scene of a run as one self-contained HTML page (no server involved).

    Args:
        source: A run record or its folder.
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays show at first.
        fps: Animation frames per second [Hz] (default :data:`~cooppin.viz.scene.DEFAULT_FPS`).
        at_time: Open paused at this run time [s] (None: play from the start, at real time, looped).
        mesh_dirs: More folders meshes may come from (``--allow-mesh-dir``).

    Raises:
        InputError: For a mesh outside the allowed folders or one that cannot be read.
        CoopPinError: If the page would reference a remote address (it never should).
    """
    from cooppin.viz.panel import send_scene_panel, title_of
    from cooppin.viz.record_system import as_record
    from cooppin.viz.scene import DEFAULT_FPS, build_scene

    record = as_record(source)
    title = title_of(record.summary)
    vis = offline_visualizer(title)
    scene = build_scene(vis, record, system, overlays, fps or DEFAULT_FPS, mesh_dirs=mesh_dirs)
    if at_time is not None:
        scene.apply(vis, scene.frame_at(at_time), since=0)
    send_scene_panel(vis, scene, title, at_time)
    page: str = vis.static_html()
    remote = remote_references(page)
    if remote:
        raise CoopPinError(f"the exported page would load from other hosts: {', '.join(remote[:5])}")
    return page


def export_html(source: Record | str | Path, path: str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = ALL_OVERLAYS, fps: float | None = None, at_time: float | None = None,
                mesh_dirs: Sequence[str | Path] = ()) -> Path:
    """Write the animated scene of a run to one self-contained HTML file.

    The file opens from disk with no server and no network and plays the run
    at real time, looped; its controls pause and scrub it.

    Args:
        source: A run record or its folder.
        path: The HTML file to write.
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays show at first.
        fps: Animation frames per second [Hz] (default :data:`~cooppin.viz.scene.DEFAULT_FPS`).
        at_time: Open paused at this run time [s] (None: play from the start, at real time, looped).
        mesh_dirs: More folders meshes may come from (``--allow-mesh-dir``).

    Returns:
        The path written.
    """
    out = Path(path)
    page = static_html(source, system, overlays, fps, at_time, mesh_dirs)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(page, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror}") from None
    return out


def notebook_html(source: Record | str | Path, height: int = 480, system: CooperativeSystem | None = None,
                  overlays: Overlays = ALL_OVERLAYS, at_time: float | None = None) -> str:
    """The animated scene of a run for a notebook cell: :func:`static_html` in an ``<iframe srcdoc>``.

    ``IPython.display.HTML(notebook_html(record))`` shows the meshcat viewer inline in Jupyter,
    with no server: the page carries the scene and meshcat's viewer.

    Args:
        source: A run record or its folder.
        height: Height of the frame [px].
        system: The run's cooperative system (as for :func:`static_html`).
        overlays: Which overlays show at first (as for :func:`static_html`).
        at_time: Open paused at this run time [s] (as for :func:`static_html`).
    """
    import html

    page = static_html(source, system, overlays, at_time=at_time)
    return (f'<iframe srcdoc="{html.escape(page, quote=True)}" style="width: 100%; height: {int(height)}px; '
            'border: 0" sandbox="allow-scripts"></iframe>')


def _urls(text: str) -> list[str]:
    """Every ``scheme://...`` address in a text whose scheme is one of :data:`_FETCH_SCHEMES`."""
    found = []
    at = text.find("://")
    while at != -1:
        start = at
        while start > 0 and text[start - 1].isascii() and text[start - 1].isalpha():
            start -= 1
        if text[start:at].lower() in _FETCH_SCHEMES:
            end = _URL_END.search(text, at + 3)
            found.append(text[start:len(text) if end is None else end.start()])
        at = text.find("://", at + 3)
    return found


def _protocol_relative(text: str) -> list[str]:
    """Every ``src="//host/..."``-like link (a host named without a scheme)."""
    found = []
    at = text.find("//")
    while at != -1:
        if (at == 0 or text[at - 1] != ":") and _LOADING_ATTRIBUTE.search(text, max(0, at - 40), at):
            end = _URL_END.search(text, at + 2)
            found.append(text[at:len(text) if end is None else end.start()])
        at = text.find("//", at + 2)
    return found


def remote_references(page: str) -> list[str]:
    """Addresses in an HTML page that a browser could fetch from another host.

    Looks at the page's text and inside every embedded meshcat command (base64
    msgpack, which holds the meshes). ``http(s)://``, ``ws(s)://`` and
    ``ftp://`` URLs count unless their host is the local machine or they are
    one of the XML namespace names of :data:`XML_NAMESPACES` (identifiers
    that are never fetched); so do protocol-relative ``src="//..."`` links.

    Returns:
        The offending addresses, sorted (empty when the page is self-contained).
    """
    texts = [page]
    for blob in _BASE64.findall(page):
        with contextlib.suppress(ValueError, TypeError):
            texts.append(base64.b64decode(blob + "=" * (-len(blob) % 4)).decode("latin-1"))
    found = set()
    for text in texts:
        for url in _urls(text):
            url = url.rstrip(".,;:")
            if url in XML_NAMESPACES or url.rstrip("/") in XML_NAMESPACES:
                continue
            host = url.split("://", 1)[1].split("/", 1)[0].rsplit("@", 1)[-1]
            hostname = host if host.startswith("[") else host.split(":", 1)[0]
            if host in _SAME_ORIGIN_HOSTS or hostname.lower() in _LOCAL_HOSTS or host.lower().startswith("[::1]"):
                continue
            found.add(url)
        found.update(_protocol_relative(text))
    return sorted(found)
