"""The meshcat scene of a run: the arms, the payload, its paths, the grasp forces,
the time and the tracking error, live in a browser tab or as one HTML file.

Three ways to look at a run record (``timeseries.csv`` + ``summary.json``):

- :func:`show_live` starts a meshcat server bound to 127.0.0.1 only, prints its
  URL and serves the scene with the run as a meshcat animation that plays at
  real time when the page opens and then stays (Open Controls -> Animations ->
  play, pause, reset, or drag ``time``), until Ctrl-C shuts the server down.
  :meth:`RunScene.play` instead streams the frames from Python at real time.
- :func:`export_html` writes one self-contained HTML file (meshcat's static
  export: the viewer's JavaScript and every mesh are embedded) that opens with
  no server and no network, paused at the start (or at ``at_time``); it refuses
  to write a page that names a remote address (:func:`remote_references`).
- :func:`build_scene` / :class:`RunScene` draw into any meshcat ``Visualizer``
  for callers that manage their own.

What is drawn (names are meshcat paths below ``/meshcat/cooppin``):

- ``arms/<arm>``: each arm from its URDF visuals through Pinocchio's
  ``MeshcatVisualizer``, one root node per arm, at the recorded joint angles;
  ``bases/<arm>``: a plate under each arm's base placement.
- ``payload``: a box of the payload's real size (``payload.size`` [m], in the
  payload frame) at the recorded x_o, in :data:`PAYLOAD_RGB`.
- Overlays, each switchable with :class:`Overlays`: ``ghost``, the desired
  pose x_od as a translucent box; ``desired_path``, the path of x_od's origin as
  a line; ``trace``, the path of x_o's origin, growing as the run plays;
  ``grasp_forces``, the force part of F_e (the wrench gripper i applies to the
  payload, eq. (11)) as an arrow at each gripper; ``internal_forces``, the force
  part of F_I (eq. (12)) in a second colour; ``labels``, the time, the error
  norm ``|e_o|`` (the norm integrated by eqs. (101)-(103)) and a legend that
  states the arrow scales. Arrows are ``scale * |F|`` long, in metres per
  newton (:attr:`Overlays.force_scale`, :attr:`Overlays.internal_force_scale`;
  automatic by default, rounded to 1, 2 or 5 times a power of ten, and shown in
  the legend), capped at half the scene size. The automatic scale draws the
  median |F| over the run 0.15 scene sizes long. Moments are not drawn.

The camera looks at the middle of the scene: planar runs from above (+y up
on screen), spatial runs from the front-right, above. COLLADA meshes are
redrawn from their triangles (see :func:`_redraw_collada_meshes`), because
meshcat's viewer loses parts of multi-material ones.

Nothing is specific to the paper's arm: any URDF Pinocchio can load, any
number of arms, planar (x, y, theta) or spatial (position + rotation vector)
poses, read through the task space's ``from_vector``.

meshcat is optional: it is imported when a function here needs it, and a
missing meshcat raises :class:`~cooppin.errors.MissingOptionalDependency`.
This module never calls meshcat's ``captureImage``/``get_image``, which block
until a browser tab answers.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import functools
import io
import math
import os
import re
import selectors
import subprocess
import sys
import time
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from pathlib import Path
from types import SimpleNamespace
from typing import TextIO

import numpy as np
import pinocchio as pin

from cooppin.errors import CoopPinError, InputError, MissingOptionalDependency, OptionError
from cooppin.record.record import Record, load_record
from cooppin.system.cooperative import CooperativeSystem

__all__ = [
    "DEFAULT_FPS",
    "LOOPBACK",
    "MeshcatServer",
    "Overlays",
    "RunScene",
    "build_scene",
    "export_html",
    "offline_visualizer",
    "remote_references",
    "show_live",
    "static_html",
    "system_from_record",
]

#: The only address the meshcat server listens on (HTTP, websocket and ZeroMQ).
LOOPBACK = "127.0.0.1"
#: Animation frames per second of scene time [Hz].
DEFAULT_FPS = 30.0
#: Root meshcat node of everything cooppin draws (below ``/meshcat``).
ROOT = "cooppin"

#: Colours (RGB in [0, 1]). The arms keep their URDF colours (the paper's URDF:
#: blue (0.15, 0.45, 0.85) and orange (0.95, 0.55, 0.10) links, grey base).
PAYLOAD_RGB = (0.20, 0.70, 0.30)
GHOST_OPACITY = 0.30
GRASP_FORCE_RGB = (0.85, 0.12, 0.12)
INTERNAL_FORCE_RGB = (0.55, 0.20, 0.85)
DESIRED_PATH_RGB = (0.20, 0.20, 0.20)
TRACE_RGB = (0.05, 0.40, 0.15)
BASE_RGB = (0.30, 0.32, 0.36)
GRID_RGB = (0.80, 0.80, 0.83)
BACKGROUND_TOP_RGB = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM_RGB = (0.90, 0.90, 0.92)

#: Sizes, as fractions of the scene size (the largest extent of the bounding box
#: of bases, joints, grippers and paths over the run).
_ARROW_RADIUS = 0.005
_ARROW_HEAD = 0.03
_ARROW_MAX = 0.5
_ARROW_TARGET = 0.15  # automatic scale: a typical |F| is drawn this long
_BASE_PLATE = {"planar": 0.08, "spatial": 0.15}
_LABEL_WIDTH = 0.45
#: Text: canvas font size (meshcat draws text on a 256 px canvas spanning the
#: label's width) and the distance between lines, as a fraction of that width.
_FONT_PX = 28
_LINE_SPACING = 0.13
#: Largest number of time / error labels (each one a small texture).
_MAX_LABELS = 100
#: Label update rate when the run is short enough [Hz].
_LABEL_RATE = 10.0
#: Largest number of trace segments (each one appears when the run reaches its end).
_MAX_TRACE_SEGMENTS = 60
#: Largest number of points of a drawn path.
_MAX_PATH_POINTS = 4000
#: How much earlier than their frame visibility switches are keyed [frames].
_SWITCH_LEAD = 1e-3
#: Vertical field of view of meshcat's default camera [deg].
_CAMERA_FOV = 75.0
_ASSUMED_ASPECT = 1.3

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


# --------------------------------------------------------------- meshcat import
@functools.cache
def _mc() -> SimpleNamespace:
    """meshcat's modules, imported on first use, and three small scene elements it lacks."""
    try:
        with warnings.catch_warnings():
            # meshcat's server module imports pyzmq's deprecated zmq.eventloop.ioloop.
            warnings.filterwarnings("ignore", message=r"zmq\.eventloop\.ioloop is deprecated",
                                    category=DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry as g
            import meshcat.transformations as tf
    except ImportError:
        raise MissingOptionalDependency(
            "the meshcat viewer needs the optional package meshcat: pip install 'cooppin[viz]'"
        ) from None

    class PlaneGeometry(g.Geometry):
        """three.js PlaneGeometry: width along x, height along y, facing +z."""

        def __init__(self, width: float, height: float):
            super().__init__()
            self.width, self.height = float(width), float(height)

        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height,
                    "widthSegments": 1, "heightSegments": 1}

    class TextTexture(g.Texture):
        """meshcat's "_text" texture: black text drawn centred on a 256 x 256 canvas."""

        def __init__(self, text: str, font_size: int = 64, font_face: str = "sans-serif"):
            super().__init__()
            self.text, self.font_size, self.font_face = str(text), int(font_size), font_face

        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "_text", "text": self.text, "font_size": self.font_size,
                    "font_face": self.font_face}

    class MeshWithNormals(g.TriangularMeshGeometry):
        """A triangle mesh that also sends its vertex normals (smooth shading)."""

        def __init__(self, vertices, normals, faces):
            super().__init__(vertices, faces)
            self.normals = np.asarray(normals, dtype=np.float32)

        def lower(self, object_data):
            data = super().lower(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(self.normals.T)
            return data

    return SimpleNamespace(meshcat=meshcat, g=g, tf=tf, animation=meshcat.animation,
                           PlaneGeometry=PlaneGeometry, TextTexture=TextTexture, MeshWithNormals=MeshWithNormals)


def _color(rgb) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


# ----------------------------------------------------------------- overlays
@dataclass(frozen=True)
class Overlays:
    """Which overlays are drawn (all by default), and the force-arrow scales.

    Attributes:
        ghost: The desired payload pose x_od as a translucent box.
        desired_path: The path of x_od's origin as a line.
        trace: The path of x_o's origin, growing as the run plays.
        grasp_forces: F_e, the force each gripper applies to the payload, as arrows.
        internal_forces: F_I, its internal part (eq. (12)), as arrows in a second colour.
        labels: Time, error norm ``|e_o|`` and the legend, as text.
        force_scale: Length of the F_e arrows [m/N]; None: automatic.
        internal_force_scale: Length of the F_I arrows [m/N]; None: automatic.
    """

    ghost: bool = True
    desired_path: bool = True
    trace: bool = True
    grasp_forces: bool = True
    internal_forces: bool = True
    labels: bool = True
    force_scale: float | None = None
    internal_force_scale: float | None = None

    def __post_init__(self):
        for name in ("force_scale", "internal_force_scale"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise OptionError(f"{name} must be > 0 m/N, got {value}")

    @staticmethod
    def names() -> tuple[str, ...]:
        """Names of the switchable overlays (for command-line choices)."""
        return tuple(f.name for f in fields(Overlays) if f.type in ("bool", bool))

    def without(self, names: Iterable[str]) -> Overlays:
        """A copy with the named overlays switched off.

        Raises:
            OptionError: For a name that is not an overlay (the message lists them).
        """
        names = [str(n).strip() for n in names if str(n).strip()]
        known = self.names()
        for name in names:
            if name not in known:
                raise OptionError(f"unknown overlay {name!r}; overlays: {', '.join(known)}")
        return replace(self, **{name: False for name in names})


# ------------------------------------------------------------- record intake
def system_from_record(record: Record) -> CooperativeSystem:
    """Rebuild the plant's arms, payload and grasps of a run from its record alone.

    Reads the resolved scenario ``summary.json`` holds (with the record's own
    URDF copies, so the record replays after the files it was made from are
    gone) and applies its ``truth``: the viewer shows what the plant did.
    A robot named by example-robot-data (meshes) is used from this machine's
    installation when its URDF is the one the run used; else the record's copy
    is drawn, and meshes that cannot be found are named in one line.

    Raises:
        InputError: If the summary lacks the resolved scenario.
    """
    import dataclasses

    from cooppin.scenario import build_system, scenario_from_dict

    sc = record.summary.get("scenario")
    if not isinstance(sc, dict) or not sc.get("arms") or "payload" not in sc or record.path is None:
        raise InputError("the run record's summary.json holds no resolved scenario (scenario.arms, scenario.payload)")
    scenario = scenario_from_dict(sc, source=record.path / "summary.json")
    scenario = scenario.plant_scenario() if scenario.truth else scenario
    system = (record.summary.get("system") or {}).get("arms") or []
    arms = []
    for spec, entry in zip(scenario.arms, system):
        if not _same_urdf(spec.robot, entry.get("urdf_sha256")) and entry.get("urdf"):
            spec = dataclasses.replace(spec, robot=str(record.file(entry["urdf"])))
        arms.append(spec)
    return build_system(dataclasses.replace(scenario, arms=tuple(arms)))


def _same_urdf(robot: str, sha256: str | None) -> bool:
    """True when ``robot`` resolves here to the URDF file with this content hash."""
    import hashlib

    from cooppin.errors import CoopPinError
    from cooppin.model.robots import resolve_robot

    try:
        path = resolve_robot(robot).urdf
        return sha256 is not None and path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == sha256
    except CoopPinError:
        return False


def _as_record(source: Record | str | Path) -> Record:
    return source if isinstance(source, Record) else load_record(source)


def _to_se3(pose, z: float = 0.0) -> pin.SE3:
    """A pose of any task space as a placement in the world (planar poses at height z)."""
    if isinstance(pose, pin.SE3):
        return pose
    x, y, theta = np.asarray(pose, dtype=float).reshape(3)
    c, s = math.cos(theta), math.sin(theta)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, z]))


def _force_part(wrench: np.ndarray, task_dim: int) -> np.ndarray:
    """The force of a task-space wrench as a 3-vector [N] (planar: (f_x, f_y, 0))."""
    w = np.asarray(wrench, dtype=float)
    return np.array([w[0], w[1], 0.0]) if task_dim == 3 else w[:3].copy()


def _nice_scale(value: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``value``."""
    if not (value > 0 and math.isfinite(value)):
        return 1.0
    exponent = math.floor(math.log10(value))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10.0**exponent <= value * (1 + 1e-12):
            return mantissa * 10.0**exponent
    return 10.0**exponent


def _decimate(count: int, limit: int) -> np.ndarray:
    """At most ``limit`` indices spread over range(count), first and last included."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, limit).round().astype(int))


def _rotation_taking_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix that maps the y axis (meshcat's cylinder axis) onto ``direction``."""
    d = direction / np.linalg.norm(direction)
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(y, d)
    s, c = np.linalg.norm(axis), float(np.dot(y, d))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return pin.exp3(axis / s * math.atan2(s, c))


def _matrix(rotation=None, translation=None, scale=None) -> np.ndarray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if scale is not None:
        T[:3, :3] = T[:3, :3] @ np.diag(np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
    if translation is not None:
        T[:3, 3] = translation
    return T


# ------------------------------------------------------------ COLLADA meshes
@functools.lru_cache(maxsize=64)
def _collada_parts(path: str) -> tuple:
    """The triangle meshes of a COLLADA file, one per material, with their colours.

    Returns:
        A tuple of (vertices N x 3, vertex normals N x 3, faces M x 3, RGBA in
        [0, 1] or None), in the file's frame; empty if the file cannot be read.
    """
    try:
        import trimesh

        scene = trimesh.load(path, force="scene")
        meshes = scene.dump()
    except Exception:  # trimesh or pycollada missing, or a file they cannot read
        return ()
    parts = []
    for mesh in meshes:
        if len(mesh.faces) == 0:
            continue
        material = getattr(mesh.visual, "material", None)
        rgba = getattr(material, "main_color", None) if material is not None else None
        parts.append((np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.vertex_normals, dtype=np.float32),
                      np.asarray(mesh.faces, dtype=np.uint32),
                      None if rgba is None else tuple(float(c) / 255.0 for c in rgba)))
    return tuple(parts)


def _redraw_collada_meshes(vis, viz) -> None:
    """Replace the COLLADA (.dae) meshes Pinocchio's MeshcatVisualizer loaded.

    meshcat 0.3.2's viewer merges a COLLADA file into one geometry and loses
    the per-material groups, so multi-material meshes (example-robot-data's
    UR arms) show only some of their parts. Each material's triangles are
    sent here as their own mesh (position, normal, index) with its colour,
    under the node Pinocchio places; a URDF colour, when given, wins.
    """
    mc = _mc()
    for obj in viz.visual_model.geometryObjects:
        if not str(obj.meshPath).lower().endswith(".dae"):
            continue
        parts = _collada_parts(str(obj.meshPath))
        if not parts:
            continue
        node = vis[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)]
        for k, (vertices, normals, faces, rgba) in enumerate(parts):
            if obj.overrideMaterial or rgba is None:
                rgba = tuple(float(c) for c in obj.meshColor)
            material = mc.g.MeshLambertMaterial(color=_color(rgba), opacity=float(rgba[3]))
            (node if k == 0 else node[f"part{k}"]).set_object(mc.MeshWithNormals(vertices, normals, faces), material)


# ------------------------------------------------------- animation recording
class _AnimationSink:
    """Stands in for a meshcat ``Visualizer`` when only nodes are placed: records
    keyframes of one animation frame instead of sending commands.

    Unlike meshcat's own ``AnimationFrameVisualizer``, a transform that carries a
    scale (arrows, scaled meshes) is split into position, quaternion and scale
    tracks, so the scale is kept and the rotation stays a rotation. Visibility
    switches may be keyed on a second frame visualizer (a little earlier, see
    :meth:`RunScene.animation`).
    """

    def __init__(self, frame_visualizer, switch_visualizer=None):
        self._frame = frame_visualizer
        self._switch = frame_visualizer if switch_visualizer is None else switch_visualizer

    @property
    def path(self):
        return self._frame.path

    def __getitem__(self, path: str) -> _AnimationSink:
        return _AnimationSink(self._frame[path], self._switch[path])

    def set_transform(self, matrix: np.ndarray, always_scale: bool = False) -> None:
        M = np.asarray(matrix, dtype=float)
        scale = np.linalg.norm(M[:3, :3], axis=0)
        rigid = M.copy()
        rigid[:3, :3] = M[:3, :3] / np.where(scale > 0, scale, 1.0)
        self._frame.set_transform(rigid)
        if always_scale or not np.allclose(scale, 1.0):
            self._frame.set_property("scale", "vector3", [float(s) for s in scale])

    def set_visible(self, visible: bool) -> None:
        self._switch.set_property("visible", "boolean", bool(visible))


def _place(node, matrix: np.ndarray, scaled: bool = False) -> None:
    """Set a node's transform on a live visualizer or on an animation frame."""
    if isinstance(node, _AnimationSink):
        node.set_transform(matrix, always_scale=scaled)
    else:
        node.set_transform(matrix)


def _set_visible(node, visible: bool) -> None:
    if isinstance(node, _AnimationSink):
        node.set_visible(visible)
    else:
        node.set_property("visible", bool(visible))


# ----------------------------------------------------------- offline window
_STATIC_PAGE = """<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>{title}</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            (function () {{
                var commands = [
{commands}
                ];
                for (var i = 0; i < commands.length; i++) {{
                    var text = atob(commands[i]);
                    var bytes = new Uint8Array(text.length);
                    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
                    viewer.handle_command_bytearray(bytes);
                }}
{extra}
            }})();
        </script>
        <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""

# Sets the animation clock to a run time: play, seek, pause. The animation's
# tracks then hold the scene at that time, the time control shows it, and
# dragging that control moves the scene at once (meshcat 0.3.2 ignores it
# until play has been pressed once).
_SEEK_SCRIPT = """                var animator = viewer.animator;
                if (animator.actions.length > 0) {{
                    animator.play(); animator.seek({time!r}); animator.pause(); animator.display_progress({time!r});
                }}"""


class _OfflineWindow:
    """A meshcat ``ViewerWindow`` with no server: keeps the scene tree in memory
    exactly as meshcat's server does, and builds its static page.

    ``get_scene`` is meshcat's static export (``zmqserver``'s ``get_scene``):
    the viewer's ``main.min.js`` inline and, for each node, its object,
    properties, transform and animation as embedded msgpack commands. One
    change: meshcat's page hands each command to the viewer when a ``fetch``
    of its ``data:`` URL resolves, in no fixed order, so two properties of one
    node (a label shown, then hidden) could land in either order; this page
    decodes and applies the commands one after the other, in tree order.
    """

    def __init__(self, title: str = "cooppin"):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.server_proc = None
        self.zmq_url = None
        self.web_url = None
        self.title = title
        #: Animation time the page opens at [s] (None: leave the animation as meshcat does).
        self.start_time: float | None = None

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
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

    def get_scene(self) -> str:
        from meshcat.servers.tree import walk

        blobs = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                blobs.append(node.animation)
        commands = ",\n".join(f'"{base64.b64encode(b).decode("ascii")}"' for b in blobs)
        # meshcat's viewer (what its server's VIEWER_ROOT points at; importing the
        # server module only for that path would drag in its ZeroMQ event loop).
        viewer_js = Path(_mc().meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
        mainminjs = viewer_js.read_text(encoding="utf-8")
        extra = "" if self.start_time is None else _SEEK_SCRIPT.format(time=float(self.start_time))
        return _STATIC_PAGE.format(title=self.title, mainminjs=mainminjs, commands=commands, extra=extra)

    def get_image(self):  # pragma: no cover - guard
        raise CoopPinError("an offline meshcat window has no browser to take an image from")


def offline_visualizer(title: str = "cooppin"):
    """A meshcat ``Visualizer`` that needs no server; its ``static_html()`` is the scene's page."""
    mc = _mc()
    return mc.meshcat.Visualizer(window=_OfflineWindow(title))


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


# --------------------------------------------------------------- the scene
@dataclass(frozen=True)
class _Frames:
    """Everything that moves, sampled at the animation frames."""

    index: np.ndarray  # record sample of each frame
    time: np.ndarray  # record time of each frame [s]
    q: list  # per frame, per arm joint angles
    payload: list  # per frame, payload placement (pin.SE3)
    desired: list  # per frame, desired placement (pin.SE3)
    grippers: np.ndarray  # frames x arms x 3, gripper positions [m]
    Fe: np.ndarray  # frames x arms x 3 [N]
    FI: np.ndarray  # frames x arms x 3 [N]
    error: np.ndarray  # frames, |e_o|


class RunScene:
    """The meshcat scene of one run record.

    Build it, :meth:`draw` it into a visualizer (static objects at the first
    frame), then :meth:`apply` frames to a live visualizer, or record them all
    with :meth:`animation`.

    Args:
        record: The run record.
        system: The cooperative system of the run (rebuilt from the record's
            summary when omitted, see :func:`system_from_record`).
        overlays: Which overlays to draw.
        fps: Animation frames per second of run time [Hz] (at most the log rate).

    Raises:
        InputError: If the record is empty or does not match the system.
    """

    def __init__(self, record: Record, system: CooperativeSystem | None = None,
                 overlays: Overlays = Overlays(), fps: float = DEFAULT_FPS):
        if not (math.isfinite(fps) and fps > 0):
            raise OptionError(f"fps must be > 0 Hz, got {fps}")
        self.record = record
        self.system = system_from_record(record) if system is None else system
        self.overlays = overlays
        self.fps = float(fps)
        s = self.system
        if record.t.size == 0:
            raise InputError("the run record has no samples to show")
        if record.n != s.n or tuple(record.dofs) != tuple(s.dofs):
            raise InputError(
                f"the record has task dimension {record.n} and arms with {list(record.dofs)} joints; "
                f"the system has {s.n} and {list(s.dofs)}"
            )
        self._visualizers = []
        self._z_plane = 0.0
        self.frames = self._sample_frames()
        self._bbox = self._bounding_box()
        self.size = float(max(np.max(self._bbox[1] - self._bbox[0]), 0.5))
        self.centre = 0.5 * (self._bbox[0] + self._bbox[1])
        self.force_scale = overlays.force_scale or self._auto_scale(self.frames.Fe)
        self.internal_force_scale = overlays.internal_force_scale or self._auto_scale(self.frames.FI)
        self._labels = self._label_times()
        self._trace = self._trace_segments()

    # ------------------------------------------------------------ sampling
    @property
    def n_frames(self) -> int:
        return int(self.frames.index.size)

    @property
    def duration(self) -> float:
        """Run time covered by the animation [s]."""
        return float(self.frames.time[-1] - self.frames.time[0])

    def frame_at(self, t: float) -> int:
        """The frame nearest run time ``t`` [s]."""
        return int(np.argmin(np.abs(self.frames.time - float(t))))

    def _pose(self, vector) -> pin.SE3:
        return _to_se3(self.system.task.from_vector(vector), self._z_plane)

    def _sample_frames(self) -> _Frames:
        r, s = self.record, self.system
        t = r.t
        # The sample nearest each frame time (frames never fall between samples).
        wanted = np.arange(t[0], t[-1] + 0.5 / self.fps, 1.0 / self.fps)
        nearest = np.rint(np.interp(wanted, t, np.arange(t.size))).astype(int)
        index = np.unique(np.append(np.clip(nearest, 0, t.size - 1), t.size - 1))
        q_all = [r.joints("q", arm=i + 1) for i in range(s.m)]
        qs = [[q_all[i][k].copy() for i in range(s.m)] for k in index]
        grippers = np.array([[arm.placement_of_ee(q[i]).translation for i, arm in enumerate(s.arms)] for q in qs])
        if s.task.dim == 3:
            self._z_plane = float(np.mean(grippers[0, :, 2]))
        xo, xd, e = r.task("xo"), r.task("xd"), r.task("e")
        Fe = [r.grasp("Fe", arm=i + 1) for i in range(s.m)]
        FI = [r.grasp("FI", arm=i + 1) for i in range(s.m)]
        return _Frames(
            index=index,
            time=t[index].copy(),
            q=qs,
            payload=[self._pose(xo[k]) for k in index],
            desired=[self._pose(xd[k]) for k in index],
            grippers=grippers,
            Fe=np.array([[_force_part(Fe[i][k], s.n) for i in range(s.m)] for k in index]),
            FI=np.array([[_force_part(FI[i][k], s.n) for i in range(s.m)] for k in index]),
            error=np.linalg.norm(e[index], axis=1),
        )

    def _path_points(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Positions [m] of a pose column along the record (decimated), and the samples kept."""
        x = self.record.task(name)
        keep = _decimate(x.shape[0], _MAX_PATH_POINTS)
        return np.array([self._pose(x[k]).translation for k in keep]), keep

    def _bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.system
        points = [arm.base.translation for arm in s.arms]
        for q in self.frames.q:
            for arm, qi in zip(s.arms, q):
                points.extend(arm.joint_origins(qi))
        points.extend(self.frames.grippers.reshape(-1, 3))
        half = 0.5 * float(np.linalg.norm(s.payload.size))
        for pose in self.frames.payload + self.frames.desired:
            points.extend([pose.translation - half, pose.translation + half])
        pts = np.array(points)
        return pts.min(axis=0), pts.max(axis=0)

    def _auto_scale(self, forces: np.ndarray) -> float:
        mags = np.linalg.norm(forces.reshape(-1, 3), axis=1)
        mags = mags[np.isfinite(mags) & (mags > 0)]
        if mags.size == 0:
            return 1.0
        typical = float(np.median(mags))
        return _nice_scale(_ARROW_TARGET * self.size / typical)

    def _label_times(self) -> np.ndarray:
        t0, t1 = self.frames.time[0], self.frames.time[-1]
        rate = _LABEL_RATE if (t1 - t0) * _LABEL_RATE < _MAX_LABELS else (_MAX_LABELS - 1) / (t1 - t0)
        times = t0 + np.arange(0.0, t1 - t0 + 1e-12, 1.0 / rate)
        # Each label shows the frame nearest its time, so the label times are frame times.
        return np.unique(self.frames.time[[self.frame_at(x) for x in times]])

    def _trace_segments(self) -> list[tuple[float, np.ndarray]]:
        points, keep = self._path_points("xo")
        times = self.record.t[keep]
        count = max(1, min(_MAX_TRACE_SEGMENTS, self.n_frames - 1, points.shape[0] - 1))
        cuts = np.unique(np.linspace(0, points.shape[0] - 1, count + 1).round().astype(int))
        return [(float(times[b]), points[a:b + 1]) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]

    # ------------------------------------------------------------- drawing
    def draw(self, vis) -> None:
        """Draw the scene into a meshcat ``Visualizer`` (objects, camera, first frame)."""
        mc = _mc()
        from pinocchio.visualize import MeshcatVisualizer

        g = mc.g
        root = vis[ROOT]
        root.delete()
        root.set_transform(mc.tf.translation_matrix(-self.centre))
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", list(BACKGROUND_TOP_RGB))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM_RGB))
        self._draw_grid(root)
        self._visualizers = []
        for arm in self.system.arms:
            viz = MeshcatVisualizer(arm.model, None, arm.visual_model())
            viz.initViewer(viewer=vis, open=False, loadModel=False)
            viz.loadViewerModel(rootNodeName=f"{ROOT}/arms/{arm.name}")
            _redraw_collada_meshes(vis, viz)
            self._visualizers.append(viz)
            self._draw_base(root["bases"][arm.name], arm.base)
        size = [float(v) for v in self.system.payload.size]
        root["payload"].set_object(g.Box(size), g.MeshLambertMaterial(color=_color(PAYLOAD_RGB)))
        ov = self.overlays
        if ov.ghost:
            root["desired"].set_object(
                g.Box(size), g.MeshLambertMaterial(color=_color(PAYLOAD_RGB), opacity=GHOST_OPACITY,
                                                   transparent=True, depthWrite=False))
        if ov.desired_path:
            points, _ = self._path_points("xd")
            root["desired_path"].set_object(g.Line(g.PointsGeometry(points.T.astype(np.float32)),
                                                   g.LineBasicMaterial(color=_color(DESIRED_PATH_RGB))))
        if ov.trace:
            for j, (_, pts) in enumerate(self._trace):
                root["trace"][f"{j:03d}"].set_object(g.Line(g.PointsGeometry(pts.T.astype(np.float32)),
                                                            g.LineBasicMaterial(color=_color(TRACE_RGB))))
        for kind, on, rgb, thin in (("Fe", ov.grasp_forces, GRASP_FORCE_RGB, 1.0),
                                    ("FI", ov.internal_forces, INTERNAL_FORCE_RGB, 0.7)):
            if not on:
                continue
            material = g.MeshLambertMaterial(color=_color(rgb))
            r = _ARROW_RADIUS * self.size * thin
            head = _ARROW_HEAD * self.size
            for arm in self.system.arms:
                arrow = root["forces"][kind][arm.name]
                arrow["shaft"].set_object(g.Cylinder(1.0, r), material)
                arrow["head"].set_object(g.Cylinder(head, radiusTop=0.0, radiusBottom=2.5 * r), material)
        if ov.labels:
            self._draw_labels(root)
        self._set_camera(vis)
        self.apply(vis, 0)

    def _floor(self) -> float:
        """Height of the grid [m]: just under a planar run's plane, or at the lowest base."""
        if self.system.task.dim == 3:
            return self._z_plane - 0.03 * self.size
        return min(float(a.base.translation[2]) for a in self.system.arms)

    def _draw_base(self, node, base: pin.SE3) -> None:
        """A plate whose top face lies just under the base placement (in the base's frame)."""
        g = _mc().g
        side = _BASE_PLATE[self.system.task.name] * self.size
        thick = 0.01 * self.size
        drop = 0.02 * self.size if self.system.task.dim == 3 else 0.001 * self.size
        node.set_object(g.Box([side, side, thick]), g.MeshLambertMaterial(color=_color(BASE_RGB)))
        node.set_transform(_matrix(base.rotation, base.act(np.array([0.0, 0.0, -drop - 0.5 * thick]))))

    def _draw_grid(self, root) -> None:
        g = _mc().g
        lo, hi = self._bbox
        step = _nice_scale(self.size / 8.0)
        pad = 2 * step
        x0, x1 = math.floor((lo[0] - pad) / step) * step, math.ceil((hi[0] + pad) / step) * step
        y0, y1 = math.floor((lo[1] - pad) / step) * step, math.ceil((hi[1] + pad) / step) * step
        z = self._floor()
        segments = []
        for x in np.arange(x0, x1 + 0.5 * step, step):
            segments += [[x, y0, z], [x, y1, z]]
        for y in np.arange(y0, y1 + 0.5 * step, step):
            segments += [[x0, y, z], [x1, y, z]]
        root["grid"].set_object(g.LineSegments(g.PointsGeometry(np.array(segments, dtype=np.float32).T),
                                               g.LineBasicMaterial(color=_color(GRID_RGB))))

    def _label_column(self, lines: int) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Rotation, centre of the top line, width and line spacing of the text column.

        The column stands above the scene's bounding box, at its left edge: in
        the x-y plane for planar runs (seen from +z), in the x-z plane facing
        -y for spatial ones (seen from the front).
        """
        lo, hi = self._bbox
        width = _LABEL_WIDTH * self.size
        spacing = _LINE_SPACING * width
        lift = 0.04 * self.size + (lines - 0.5) * spacing
        if self.system.task.dim == 3:
            top = np.array([lo[0] + 0.5 * width, hi[1] + lift, self._z_plane + 0.05 * self.size])
            return np.eye(3), top, width, spacing
        top = np.array([lo[0] + 0.5 * width, lo[1] - 0.05 * self.size, hi[2] + lift])
        return pin.utils.rotate("x", math.pi / 2), top, width, spacing

    def _label_node(self, node, text: str, position: np.ndarray, R: np.ndarray, width: float) -> None:
        mc = _mc()
        g = mc.g
        material = g.MeshBasicMaterial(map=mc.TextTexture(text, font_size=_FONT_PX), transparent=True,
                                       alphaTest=0.05, depthWrite=False)
        node.set_object(g.Mesh(mc.PlaneGeometry(width, width), material))
        node.set_transform(_matrix(R, position))

    def _draw_labels(self, root) -> None:
        g = _mc().g
        hud = root["labels"]
        summary = self.record.summary if isinstance(self.record.summary, dict) else {}
        sc = (summary.get("scenario") or {}).get("scenario") or {}
        controller = (summary.get("controller") or {}).get("name")
        title = " ".join(str(p) for p in (sc.get("name"), f"case {sc['case']}" if sc.get("case") else None,
                                          controller) if p)
        legend = []
        if self.overlays.grasp_forces:
            legend.append(("Fe", f"F_e: {self.force_scale:g} m/N", GRASP_FORCE_RGB))
        if self.overlays.internal_forces:
            legend.append(("FI", f"F_I: {self.internal_force_scale:g} m/N", INTERNAL_FORCE_RGB))
        lines = int(bool(title)) + 2 + len(legend)
        R, top, width, spacing = self._label_column(lines)
        down = R @ np.array([0.0, -spacing, 0.0])
        line = 0
        if title:
            self._label_node(hud["title"], title, top, R, width)
            line += 1
        for j, t in enumerate(self._labels):
            self._label_node(hud["time"][f"{j:03d}"], f"t = {t:.2f} s", top + line * down, R, width)
            error = self.frames.error[self.frame_at(t)]
            self._label_node(hud["error"][f"{j:03d}"], f"|e| = {error:.2e}", top + (line + 1) * down, R, width)
        line += 2
        for name, text, rgb in legend:
            position = top + line * down
            self._label_node(hud["legend"][name], text, position, R, width)
            swatch = hud["legend"][f"{name}_swatch"]
            side = 0.05 * width
            swatch.set_object(g.Box([2 * side, 0.5 * side, 0.2 * side]), g.MeshBasicMaterial(color=_color(rgb)))
            swatch.set_transform(_matrix(R, position - R @ np.array([0.42 * width, 0.0, 0.0])))
            line += 1

    def _set_camera(self, vis) -> None:
        lo, hi = self._bbox
        half = 0.5 * (hi - lo)
        tan = math.tan(math.radians(_CAMERA_FOV / 2))
        if self.system.task.dim == 3:
            extent_up = half[1] + 0.6 * _LABEL_WIDTH * self.size  # room for the text above
            distance = 1.1 * max(extent_up, half[0] / _ASSUMED_ASPECT) / tan + half[2]
            offset = np.array([0.0, -0.01 * distance, distance])  # from above, +y up on screen
        else:
            radius = float(np.linalg.norm(half)) + 0.2 * _LABEL_WIDTH * self.size
            direction = np.array([0.55, -1.6, 0.9])
            offset = 1.05 * radius / tan * direction / np.linalg.norm(direction)
        # meshcat's camera node is rotated so that z is up: position (x, y, z) is (x, z, -y) there.
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    # --------------------------------------------------------------- frames
    def _visible_labels(self, k: int) -> int:
        return int(np.searchsorted(self._labels, self.frames.time[k] + 1e-12, side="right") - 1)

    def _visible_trace(self, k: int) -> int:
        """Number of trace segments complete at frame k."""
        t = self.frames.time[k] + 1e-12
        return sum(1 for end, _ in self._trace if end <= t)

    def apply(self, vis, k: int, since: int | None = None) -> None:
        """Put the scene in the state of frame k.

        Args:
            vis: A meshcat ``Visualizer`` (live or offline) or an animation
                frame (see :meth:`animation`).
            k: The frame.
            since: The frame the target shows now; visibility switches that
                did not change since then are not sent again (None: send all).
        """
        f = self.frames
        root = vis[ROOT]
        for viz, q in zip(self._visualizers, f.q[k]):
            previous = viz.viewer
            viz.viewer = vis
            try:
                viz.display(q)
            finally:
                viz.viewer = previous
        root["payload"].set_transform(f.payload[k].homogeneous)
        ov = self.overlays
        if ov.ghost:
            root["desired"].set_transform(f.desired[k].homogeneous)
        for kind, on, forces, scale in (("Fe", ov.grasp_forces, f.Fe, self.force_scale),
                                        ("FI", ov.internal_forces, f.FI, self.internal_force_scale)):
            if on:
                for i, arm in enumerate(self.system.arms):
                    self._place_arrow(root["forces"][kind][arm.name], f.grippers[k, i], forces[k, i] * scale)
        if ov.trace:
            now, before = self._visible_trace(k), None if since is None else self._visible_trace(since)
            for j in range(len(self._trace)):
                if before is None or (j < now) != (j < before):
                    _set_visible(root["trace"][f"{j:03d}"], j < now)
        if ov.labels:
            now, before = self._visible_labels(k), None if since is None else self._visible_labels(since)
            for j in range(len(self._labels)):
                if before is None or (j == now) != (j == before):
                    _set_visible(root["labels"]["time"][f"{j:03d}"], j == now)
                    _set_visible(root["labels"]["error"][f"{j:03d}"], j == now)

    def _place_arrow(self, node, start: np.ndarray, vector: np.ndarray) -> None:
        """An arrow from ``start`` along ``vector`` [m], its length capped at half the scene size."""
        length = float(np.linalg.norm(vector))
        head = _ARROW_HEAD * self.size
        tiny = 1e-6 * self.size
        if not math.isfinite(length) or length < tiny:
            R, length = np.eye(3), tiny
        else:
            R = _rotation_taking_y_to(vector)
            length = min(length, _ARROW_MAX * self.size)
        shaft = max(length - head, tiny)
        head_scale = min(1.0, length / head)
        _place(node, _matrix(R, start))
        _place(node["shaft"], _matrix(None, [0.0, 0.5 * shaft, 0.0], [1.0, shaft, 1.0]), scaled=True)
        _place(node["head"], _matrix(None, [0.0, shaft + 0.5 * head * head_scale, 0.0], head_scale), scaled=True)

    def animation(self, vis):
        """The whole run as a meshcat ``Animation`` (one key per frame, at run time).

        meshcat keys are frame numbers; fractional ones keep the run's own
        sample times. Visibility switches (labels, trace) are keyed
        :data:`_SWITCH_LEAD` frames early: three.js stores key times in float32,
        so a clock set to exactly a frame's time (the time control, ``at_time``)
        may fall a hair before that frame's key and would show the previous label.
        """
        mc = _mc()
        anim = mc.animation.Animation(default_framerate=self.fps)
        t0 = self.frames.time[0]
        previous = None
        for k in range(self.n_frames):
            frame = float((self.frames.time[k] - t0) * self.fps)
            switch = anim.at_frame(vis, max(0.0, frame - _SWITCH_LEAD)) if k > 0 else None
            self.apply(_AnimationSink(anim.at_frame(vis, frame), switch), k, since=previous)
            previous = k
        return anim

    def play(self, vis, realtime: bool = True, speed: float = 1.0) -> None:
        """Send every frame to a live visualizer, at ``speed`` times real time (frames are skipped when late)."""
        start = time.perf_counter()
        t0 = self.frames.time[0]
        shown = None
        for k in range(self.n_frames):
            due = start + (self.frames.time[k] - t0) / speed
            if realtime:
                late = time.perf_counter() - due
                if late > 1.0 / self.fps and k != self.n_frames - 1:
                    continue
                if late < 0:
                    time.sleep(-late)
            self.apply(vis, k, since=shown)
            shown = k


def build_scene(vis, source: Record | str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = Overlays(), fps: float = DEFAULT_FPS, animate: bool = True,
                play: bool = False) -> RunScene:
    """Draw a run into a meshcat ``Visualizer`` and (with ``animate``) attach its animation.

    Args:
        vis: A meshcat ``Visualizer`` (see :class:`MeshcatServer` or :func:`offline_visualizer`).
        source: A run record or its folder.
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays to draw.
        fps: Animation frames per second [Hz].
        animate: Attach the run as a meshcat animation (else only the first frame is shown).
        play: Start the animation when a page receives it (it plays once, then stays at the end).
    """
    scene = RunScene(_as_record(source), system, overlays, fps)
    scene.draw(vis)
    if animate:
        vis.set_animation(scene.animation(vis), play=play, repetitions=1)
        scene.apply(vis, 0)
    return scene


# ---------------------------------------------------------------- export
def static_html(source: Record | str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = Overlays(), fps: float = DEFAULT_FPS, at_time: float | None = None) -> str:
    """The animated scene of a run as one self-contained HTML page (no server involved).

    Args:
        source: A run record or its folder.
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays to draw.
        fps: Animation frames per second [Hz].
        at_time: Open with the animation paused at this run time [s] (None: at the start).

    Raises:
        CoopPinError: If the page would reference a remote address (it never should).
    """
    record = _as_record(source)
    vis = offline_visualizer()
    scene = build_scene(vis, record, system, overlays, fps)
    k = 0 if at_time is None else scene.frame_at(at_time)
    scene.apply(vis, k, since=0)
    vis.window.start_time = float(scene.frames.time[k] - scene.frames.time[0])
    page = vis.static_html()
    remote = remote_references(page)
    if remote:
        raise CoopPinError(f"the exported page would load from other hosts: {', '.join(remote[:5])}")
    return page


def export_html(source: Record | str | Path, path: str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = Overlays(), fps: float = DEFAULT_FPS, at_time: float | None = None) -> Path:
    """Write the animated scene of a run to one self-contained HTML file.

    The file is meshcat's static export: the viewer's JavaScript, every mesh
    and the whole animation are embedded, so it opens from disk with no server
    and no network; Open Controls -> Animations plays, pauses and scrubs it.
    Arguments as for :func:`static_html`.

    Returns:
        The path written.
    """
    out = Path(path)
    page = static_html(source, system, overlays, fps, at_time)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(page, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror}") from None
    return out


# ------------------------------------------------------------ live server
# The server process: meshcat's ZMQ/websocket bridge with its web server bound
# to the loopback address (meshcat 0.3.2 binds it to every interface and has no
# option against it), an extra "browsers" request that answers at once with the
# number of connected tabs, and a watch that exits when its parent is gone.
_SERVER_SOURCE = r"""
import os, sys
import tornado.ioloop
from meshcat.servers import zmqserver

host, port, zmq_port, parent = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])


class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda p, **kwargs: listen(p, address=host, **kwargs)
        return app

    def handle_zmq(self, frames):
        if frames and frames[0] == b"browsers":
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        else:
            super().handle_zmq(frames)


bridge = LoopbackBridge(zmq_url=None if zmq_port == 0 else "tcp://%s:%d" % (host, zmq_port), host=host,
                        port=None if port == 0 else port)
print("zmq_url=" + bridge.zmq_url)
print("web_url=" + bridge.web_url)
sys.stdout.flush()
sys.stdout = sys.stderr = open(os.devnull, "w")


def watch_parent():
    if os.getppid() != parent:
        bridge.ioloop.stop()


tornado.ioloop.PeriodicCallback(watch_parent, 500).start()
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class MeshcatServer:
    """A meshcat server process that listens on 127.0.0.1 only.

    meshcat 0.3.2's own server (``meshcat.Visualizer()``) serves its web page
    on every interface; this one runs the same bridge with the web server bound
    to :data:`LOOPBACK`, its ZeroMQ socket too, and exits by itself when the
    process that started it is gone. Use it as a context manager, or call
    :meth:`close`; an ``atexit`` hook closes it as a last resort.

    Args:
        port: Web port (None: the first free one from 7000).
        zmq_port: ZeroMQ port (None: the first free one from 6000).
        startup_timeout: Seconds to wait for the server to report its URLs.

    Raises:
        MissingOptionalDependency: If meshcat is not installed.
        CoopPinError: If the server does not start.
    """

    def __init__(self, port: int | None = None, zmq_port: int | None = None, startup_timeout: float = 30.0):
        mc = _mc()
        self._vis = None
        self._closed = False
        env = dict(os.environ)
        meshcat_parent = str(Path(mc.meshcat.__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_parent, env.get("PYTHONPATH")) if p)
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_SOURCE, LOOPBACK, str(port or 0), str(zmq_port or 0),
             str(os.getpid())],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
            start_new_session=True,
        )
        atexit.register(self.close)
        try:
            reported = dict(line.split("=", 1) for line in self._read_lines(2, startup_timeout) if "=" in line)
            if not {"zmq_url", "web_url"} <= set(reported):
                raise CoopPinError(f"the meshcat server reported {reported}, not its two URLs")
            self.zmq_url, self.url = reported["zmq_url"], reported["web_url"]
        except BaseException:
            self.close()
            raise

    def _read_lines(self, count: int, timeout: float) -> list[str]:
        deadline = time.monotonic() + timeout
        out, buffer = [], b""
        with selectors.DefaultSelector() as sel:
            sel.register(self.process.stdout, selectors.EVENT_READ)
            while len(out) < count:
                left = deadline - time.monotonic()
                if left <= 0 or self.process.poll() is not None:
                    raise CoopPinError(
                        "the meshcat server did not start"
                        + ("" if self.process.poll() is None else f" (exit code {self.process.returncode})")
                    )
                if sel.select(min(left, 0.5)):
                    chunk = os.read(self.process.stdout.fileno(), 4096)
                    buffer += chunk
                    *done, buffer = buffer.split(b"\n")
                    out.extend(line.decode().strip() for line in done)
        return out[:count]

    @property
    def pid(self) -> int:
        return self.process.pid

    def visualizer(self):
        """The meshcat ``Visualizer`` connected to this server (one, reused)."""
        if self._closed:
            raise CoopPinError("the meshcat server is closed")
        if self._vis is None:
            import zmq

            mc = _mc()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
                vis = mc.meshcat.Visualizer(zmq_url=self.zmq_url)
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
        """Wait until a browser tab is connected (None: no time limit). True if one is."""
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

    def __exit__(self, *exc) -> None:
        self.close()


def show_live(source: Record | str | Path, system: CooperativeSystem | None = None,
              overlays: Overlays = Overlays(), fps: float = DEFAULT_FPS, open_browser: bool = False,
              port: int | None = None, stay: bool = True, out: TextIO | None = None) -> None:
    """Show a run in a browser tab: it plays at real time, then stays to be scrubbed, until Ctrl-C.

    Starts a :class:`MeshcatServer` (127.0.0.1 only) and prints its URL, draws
    the scene and hands it the run as a meshcat animation that plays once, at
    real time (the browser's clock), in every tab that opens the URL, and then
    stays at its last frame: Open Controls -> Animations -> default has play,
    pause, reset, ``time`` (drag to scrub) and ``timeScale``. Serves until
    Ctrl-C, then shuts the server down.

    Args:
        source: A run record or its folder (``--replay DIR``).
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays to draw.
        fps: Frames per second of the animation [Hz].
        open_browser: Also ask the desktop's browser to open the URL.
        port: Web port (None: the first free one from 7000).
        stay: Keep serving until Ctrl-C (False: return once the scene is served).
        out: Where to print the URL and messages (default: stdout).
    """
    out = sys.stdout if out is None else out
    record = _as_record(source)
    scene = RunScene(record, system, overlays, fps)
    try:
        with MeshcatServer(port=port) as server:
            print(f"cooppin: meshcat viewer at {server.url} (Ctrl-C to quit)", file=out, flush=True)
            vis = server.visualizer()
            scene.draw(vis)
            vis.set_animation(scene.animation(vis), play=True, repetitions=1)
            print(f"cooppin: the run ({scene.duration:g} s) plays when the page opens; replay or scrub it from "
                  "Open Controls -> Animations", file=out, flush=True)
            if open_browser:
                import webbrowser

                webbrowser.open(server.url, new=2)
            while stay:
                if server.process.poll() is not None:
                    raise CoopPinError(f"the meshcat server exited (code {server.process.returncode})")
                time.sleep(0.25)
    except KeyboardInterrupt:
        print("cooppin: meshcat viewer stopped", file=out, flush=True)
