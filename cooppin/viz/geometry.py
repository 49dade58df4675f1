"""What every part of the viewer shares: meshcat, imported on first use, and small geometry helpers.

meshcat is optional: :func:`mc` imports it when a function needs it, and a
missing meshcat raises :class:`~cooppin.errors.MissingOptionalDependency`.
Nothing here ever calls meshcat's ``captureImage``/``get_image``, which block
until a browser tab answers.

Also here: the stand-in visualizer that records animation keyframes
(:class:`AnimationSink`) and the two calls that work on it and on a live
visualizer alike (:func:`place`, :func:`set_visible`).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cooppin.errors import MissingOptionalDependency

#: Root meshcat node of everything cooppin draws (below ``/meshcat``).
ROOT = "cooppin"


@functools.cache
def mc() -> SimpleNamespace:
    """The meshcat modules, imported on first use, and the mesh element meshcat lacks (vertex normals)."""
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
            "meshcat (a dependency of cooppin) is missing: reinstall it with pip install cooppin"
        ) from None

    class MeshWithNormals(g.TriangularMeshGeometry):  # type: ignore[misc]  # meshcat has no types
        """A triangle mesh that also sends its vertex normals (smooth shading)."""

        def __init__(self, vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> None:
            super().__init__(vertices, faces)
            self.normals = np.asarray(normals, dtype=np.float32)

        def lower(self, object_data: Any) -> dict[str, Any]:
            data: dict[str, Any] = super().lower(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(self.normals.T)
            return data

    return SimpleNamespace(meshcat=meshcat, g=g, tf=tf, animation=meshcat.animation, MeshWithNormals=MeshWithNormals)


#: A meshcat ``Visualizer``, one of its nodes, an offline page's or an :class:`AnimationSink`
#: (meshcat has no type information).
Visualizer = Any


class PanelCommand:
    """A command for the page's panel (head-up display, plots, controls), sent like a meshcat command.

    meshcat's viewer ignores a command type it does not know; the page's
    script (:mod:`cooppin.viz.page`) picks these up. ``op`` is ``"meta"``
    (what the run is: names, scales, camera, duration), ``"series"`` (every
    sample to plot, replacing what the page had), ``"append"`` (samples to
    add, while a run streams) or ``"now"`` (the time a streamed scene shows).

    Args:
        op: The command.
        data: What it carries (JSON-ready).
    """

    __slots__ = ("op", "data")

    def __init__(self, op: str, data: dict[str, Any]) -> None:
        self.op, self.data = op, data

    def lower(self) -> dict[str, Any]:
        """The command as meshcat sends it (a ``cooppin_panel`` message carrying ``op`` and ``data``)."""
        return {"type": "cooppin_panel", "path": "", "op": self.op, "data": self.data}


def send_panel(vis: Visualizer, op: str, data: dict[str, Any]) -> None:
    """Send a :class:`PanelCommand` to a visualizer's window (live server or offline page).

    Args:
        vis: The visualizer.
        op: The command (see :class:`PanelCommand`).
        data: What it carries.
    """
    vis.window.send(PanelCommand(op, data))


def color(rgb: Sequence[float] | np.ndarray) -> int:
    """An RGB triple in [0, 1] as the integer meshcat takes.

    Args:
        rgb: Red, green, blue in [0, 1] (more entries are ignored).
    """
    r, g, b = (int(round(255 * float(c))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def css(rgb: Sequence[float] | np.ndarray) -> str:
    """An RGB triple in [0, 1] as a CSS colour.

    Args:
        rgb: Red, green, blue in [0, 1].
    """
    return f"#{color(rgb):06x}"


def to_se3(pose: Any, z: float = 0.0) -> pin.SE3:
    """A pose of any task space as a placement in the world (planar poses at height z)."""
    if isinstance(pose, pin.SE3):
        return pose
    x, y, theta = np.asarray(pose, dtype=float).reshape(3)
    c, s = math.cos(theta), math.sin(theta)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, z]))


def nice_scale(value: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``value``."""
    if not (value > 0 and math.isfinite(value)):
        return 1.0
    exponent = math.floor(math.log10(value))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10.0**exponent <= value * (1 + 1e-12):
            return mantissa * 10.0**exponent
    return 10.0**exponent


def nice_ceil(value: float) -> float:
    """The smallest 1, 2 or 5 times a power of ten not below ``value``."""
    if not (value > 0 and math.isfinite(value)):
        return 1.0
    exponent = math.floor(math.log10(value))
    for mantissa in (1.0, 2.0, 5.0, 10.0):
        if mantissa * 10.0**exponent >= value * (1 - 1e-12):
            return mantissa * 10.0**exponent
    return 10.0 ** (exponent + 1)


def decimate(count: int, limit: int) -> np.ndarray:
    """At most ``limit`` indices spread over range(count), first and last included."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, limit).round().astype(int))


def rotation_taking_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix that maps the y axis (meshcat's cylinder axis) onto ``direction``."""
    d = direction / np.linalg.norm(direction)
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(y, d)
    s, c = np.linalg.norm(axis), float(np.dot(y, d))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    rotation: np.ndarray = pin.exp3(axis / s * math.atan2(s, c))
    return rotation


def matrix(rotation: ArrayLike | None = None, translation: ArrayLike | None = None,
           scale: ArrayLike | None = None) -> np.ndarray:
    """A 4 x 4 transform from a rotation, a translation and a (per-axis) scale."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if scale is not None:
        T[:3, :3] = T[:3, :3] @ np.diag(np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
    if translation is not None:
        T[:3, 3] = translation
    return T


class AnimationSink:
    """Stands in for a meshcat ``Visualizer`` when only nodes are placed.

    It records keyframes of one animation frame instead of sending commands.

    Args:
        frame_visualizer: The animation frame's visualizer (meshcat's ``AnimationFrameVisualizer``).
        switch_visualizer: Where visibility switches are keyed (default: ``frame_visualizer``).

    Unlike meshcat's own ``AnimationFrameVisualizer``, a transform that carries a
    scale (arrows, scaled meshes) is split into position, quaternion and scale
    tracks, so the scale is kept and the rotation stays a rotation. Visibility
    switches may be keyed on a second frame visualizer (a little earlier, see
    :meth:`cooppin.viz.scene.RunScene.animation`).
    """

    def __init__(self, frame_visualizer: Visualizer, switch_visualizer: Visualizer | None = None) -> None:
        self._frame = frame_visualizer
        self._switch = frame_visualizer if switch_visualizer is None else switch_visualizer

    @property
    def path(self) -> Any:
        """The meshcat path of the node (that of the frame visualizer)."""
        return self._frame.path

    def __getitem__(self, path: str) -> AnimationSink:
        return AnimationSink(self._frame[path], self._switch[path])

    def set_transform(self, matrix: np.ndarray, always_scale: bool = False) -> None:
        """Key the node's transform: position and quaternion, and a scale track if it scales.

        Args:
            matrix: The 4 x 4 homogeneous transform, possibly with a scale in its columns.
            always_scale: Key the scale even when it is 1.
        """
        M = np.asarray(matrix, dtype=float)
        scale = np.linalg.norm(M[:3, :3], axis=0)
        rigid = M.copy()
        rigid[:3, :3] = M[:3, :3] / np.where(scale > 0, scale, 1.0)
        self._frame.set_transform(rigid)
        if always_scale or not np.allclose(scale, 1.0):
            self._frame.set_property("scale", "vector3", [float(s) for s in scale])

    def set_visible(self, visible: bool) -> None:
        """Key the node's visibility (on the switch visualizer).

        Args:
            visible: Shown or not.
        """
        self._switch.set_property("visible", "boolean", bool(visible))


def place(node: Visualizer, transform: np.ndarray, scaled: bool = False) -> None:
    """Set a node's transform on a live visualizer or on an animation frame.

    Args:
        node: The node (a visualizer or an :class:`AnimationSink`).
        transform: Its 4 x 4 transform.
        scaled: On an animation frame, key the scale even when it is 1.
    """
    if isinstance(node, AnimationSink):
        node.set_transform(transform, always_scale=scaled)
    else:
        node.set_transform(transform)


def set_visible(node: Visualizer, visible: bool) -> None:
    """Show or hide a node on a live visualizer or on an animation frame.

    Args:
        node: The node (a visualizer or an :class:`AnimationSink`).
        visible: Shown or not.
    """
    if isinstance(node, AnimationSink):
        node.set_visible(visible)
    else:
        node.set_property("visible", bool(visible))
