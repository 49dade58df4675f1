"""The meshcat scene of a run: the arms, the payload, its paths and the grasp forces.

What is drawn (names are meshcat paths below ``/meshcat/cooppin``):

- ``arms/<arm>``: each arm from its URDF visuals through Pinocchio's
  ``MeshcatVisualizer``, one root node per arm, at the recorded joint angles;
  ``bases/<arm>``: a plate under each arm's base placement.
- ``payload``: a box of the payload's real size (``payload.size`` [m], in the
  payload frame) at the recorded x_o, translucent (:data:`PAYLOAD_OPACITY`)
  so that the paths inside it show.
- ``desired``: the desired pose x_od as a fainter box; ``desired_path``: the
  path of x_od's origin as a line; ``trace/NNN``: the path of x_o's origin,
  growing as the run plays.
- ``forces/Fe/<arm>``: the force part of F_e (the wrench gripper i applies to
  the payload, eq. (11)) as an arrow at each gripper; ``forces/FI/<arm>``: the
  force part of F_I (eq. (12)) in a second colour. Arrow lengths follow
  :class:`~cooppin.viz.overlays.ArrowScale` (a percentile of the run, arrows
  past the clip length cut and marked by a dark band ``cut``). Moments are
  not drawn.

Time, error and the legend are the page's head-up display (HTML, see
:mod:`cooppin.viz.page`), not 3-D text. The page frames the camera on the
bounding box of the arms and the paths (:meth:`RunScene.camera`, for the
pane's real shape): planar runs from above (+y up on screen), spatial runs
from across their wider horizontal extent, above.

Nothing is specific to the paper's arm: any URDF Pinocchio can load, any
number of arms, planar (x, y, theta) or spatial (position + rotation vector)
poses, read through the task space's ``from_vector``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from cooppin.errors import InputError, OptionError
from cooppin.record.record import Record
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.frames import Frames, bounding_box, camera_direction, frames_of_record
from cooppin.viz.geometry import (
    ROOT,
    AnimationSink,
    Visualizer,
    color,
    decimate,
    matrix,
    mc,
    nice_scale,
    place,
    rotation_taking_y_to,
    set_visible,
    to_se3,
)
from cooppin.viz.meshes import check_meshes, redraw_collada_meshes, visual_model
from cooppin.viz.overlays import ALL_OVERLAYS, ArrowScale, Overlays
from cooppin.viz.record_system import as_record, system_from_record

#: Animation frames per second of scene time [Hz].
DEFAULT_FPS = 30.0

#: Colours (RGB in [0, 1]). The arms keep their URDF colours (the paper's URDF:
#: blue (0.15, 0.45, 0.85) and orange (0.95, 0.55, 0.10) links, grey base).
PAYLOAD_RGB = (0.20, 0.70, 0.30)
PAYLOAD_OPACITY = 0.45
GHOST_OPACITY = 0.18
GRASP_FORCE_RGB = (0.85, 0.12, 0.12)
INTERNAL_FORCE_RGB = (0.55, 0.20, 0.85)
CUT_RGB = (0.08, 0.08, 0.08)
DESIRED_PATH_RGB = (0.15, 0.15, 0.15)
TRACE_RGB = (0.05, 0.40, 0.15)
BASE_RGB = (0.30, 0.32, 0.36)
GRID_RGB = (0.80, 0.80, 0.83)
BACKGROUND_TOP_RGB = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM_RGB = (0.90, 0.90, 0.92)

#: Sizes, as fractions of the scene size (the largest extent of the bounding box
#: of bases, joints, grippers and paths over the run).
_ARROW_RADIUS = 0.005
_ARROW_HEAD = 0.03
_BASE_PLATE = {"planar": 0.08, "spatial": 0.15}
#: Largest number of trace segments (each one appears when the run reaches its end).
_MAX_TRACE_SEGMENTS = 60
#: Largest number of points of a drawn path.
_MAX_PATH_POINTS = 4000
#: How much earlier than their frame visibility switches are keyed [frames].
_SWITCH_LEAD = 1e-3
#: Vertical field of view of meshcat's default camera [deg], and the aspect assumed
#: before the page frames the camera on its real pane.
_CAMERA_FOV = 75.0
_ASSUMED_ASPECT = 1.3

#: The kinds of force arrows: (node name, overlay flag, colour, thickness).
ARROWS = (("Fe", "grasp_forces", GRASP_FORCE_RGB, 1.0), ("FI", "internal_forces", INTERNAL_FORCE_RGB, 0.7))


class RunScene:
    """The meshcat scene of one run record.

    Build it, :meth:`draw` it into a visualizer (static objects at the first
    frame), then :meth:`apply` frames to a live visualizer, or record them all
    with :meth:`animation`.

    Args:
        record: The run record.
        system: The cooperative system of the run (rebuilt from the record's
            summary when omitted, see :func:`~cooppin.viz.record_system.system_from_record`).
        overlays: Which overlays show at first, and the arrow scales.
        fps: Animation frames per second of run time [Hz] (at most the log rate).
        mesh_dirs: Folders besides each URDF's own and its packages that meshes may come from.

    Raises:
        InputError: If the record is empty or does not match the system, or a
            mesh is outside the allowed folders or cannot be read.
    """

    #: The run record (None for a :class:`~cooppin.viz.live.LiveScene`, whose run is still to come).
    record: Record | None
    #: The payload's path, in segments: (run time [s] at the segment's end, its points N x 3 [m]).
    trace: list[tuple[float, np.ndarray]]

    def __init__(self, record: Record, system: CooperativeSystem | None = None,
                 overlays: Overlays = ALL_OVERLAYS, fps: float = DEFAULT_FPS, mesh_dirs: Sequence[str | Path] = ()):
        if not (math.isfinite(fps) and fps > 0):
            raise OptionError(f"fps must be > 0 Hz, got {fps}")
        self.record = record
        system = system_from_record(record) if system is None else system
        if record.t.size == 0:
            raise InputError("the run record has no samples to show")
        if record.n != system.n or tuple(record.dofs) != tuple(system.dofs):
            raise InputError(
                f"the record has task dimension {record.n} and arms with {list(record.dofs)} joints; "
                f"the system has {system.n} and {list(system.dofs)}"
            )
        frames = frames_of_record(record, system, fps)
        xd = record.task("xd")
        keep = decimate(xd.shape[0], _MAX_PATH_POINTS)
        desired = np.array([to_se3(system.task.from_vector(xd[k]), frames.z_plane).translation for k in keep])
        self._setup(system, overlays, fps, frames, desired, mesh_dirs)
        self.trace = self._trace_segments()

    def _setup(self, system: CooperativeSystem, overlays: Overlays, fps: float, frames: Frames,
               desired_points: np.ndarray, mesh_dirs: Sequence[str | Path] = ()) -> None:
        """Everything but the trace: bounding box, size, arrow scales (shared with the live scene)."""
        self.system, self.overlays, self.fps, self.frames = system, overlays, float(fps), frames
        self.mesh_files = check_meshes(system, mesh_dirs)
        self.desired_points = desired_points
        self._visualizers: list[Any] = []  # Pinocchio's MeshcatVisualizer, one per arm
        self._bbox = bounding_box(system, frames, desired_points)
        self.size = float(max(np.max(self._bbox[1] - self._bbox[0]), 0.5))
        self.centre = 0.5 * (self._bbox[0] + self._bbox[1])
        self.scales = {
            "Fe": ArrowScale.of(frames.Fe, self.size, overlays.force_scale),
            "FI": ArrowScale.of(frames.FI, self.size, overlays.internal_force_scale),
        }
        self.trace = []

    # ------------------------------------------------------------ sampling
    @property
    def force_scale(self) -> float:
        """Length of the F_e arrows [m/N]."""
        return self.scales["Fe"].metres_per_newton

    @property
    def internal_force_scale(self) -> float:
        """Length of the F_I arrows [m/N]."""
        return self.scales["FI"].metres_per_newton

    @property
    def n_frames(self) -> int:
        """Number of animation frames."""
        return int(self.frames.time.size)

    @property
    def duration(self) -> float:
        """Run time covered by the animation [s]."""
        return float(self.frames.time[-1] - self.frames.time[0])

    def frame_at(self, t: float) -> int:
        """The frame nearest run time ``t`` [s]."""
        return int(np.argmin(np.abs(self.frames.time - float(t))))

    def _trace_segments(self) -> list[tuple[float, np.ndarray]]:
        assert self.record is not None  # a recorded scene (a LiveScene has no record and no trace)
        x = self.record.task("xo")
        keep = decimate(x.shape[0], _MAX_PATH_POINTS)
        points = np.array([to_se3(self.system.task.from_vector(x[k]), self.frames.z_plane).translation for k in keep])
        times = self.record.t[keep]
        count = max(1, min(_MAX_TRACE_SEGMENTS, self.n_frames - 1, points.shape[0] - 1))
        cuts = np.unique(np.linspace(0, points.shape[0] - 1, count + 1).round().astype(int))
        return [(float(times[b]), points[a:b + 1]) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]

    def camera(self, aspect: float = _ASSUMED_ASPECT) -> dict[str, Any]:
        """Where the camera looks from.

        Args:
            aspect: Width / height of the view the distance frames the box in.

        Returns:
            The bounding box's half extents (``half`` [m]), the unit direction from its centre to
            the camera (``direction``, world frame), a distance that frames the box at ``aspect``
            (``distance`` [m]) and the vertical field of view (``fov`` [deg]).
        """
        lo, hi = self._bbox
        half = 0.5 * (hi - lo)
        direction = camera_direction(self.system, self._bbox)
        tan_v = math.tan(math.radians(_CAMERA_FOV / 2))
        forward = -direction
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        distance = 0.0
        for corner in np.array(np.meshgrid(*[[-h, h] for h in half])).reshape(3, -1).T:
            needed = max(abs(corner @ right) / (tan_v * aspect), abs(corner @ up) / tan_v)
            distance = max(distance, corner @ direction + needed)
        return {"half": [float(h) for h in half], "direction": [float(d) for d in direction],
                "distance": float(1.06 * distance), "fov": _CAMERA_FOV}

    # ------------------------------------------------------------- drawing
    def draw(self, vis: Visualizer) -> None:
        """Draw the scene into a meshcat ``Visualizer`` (objects, camera, first frame).

        Args:
            vis: The visualizer.
        """
        m = mc()
        from pinocchio.visualize import MeshcatVisualizer

        g = m.g
        root = vis[ROOT]
        root.delete()
        root.set_transform(m.tf.translation_matrix(-self.centre))
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", list(BACKGROUND_TOP_RGB))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM_RGB))
        self._draw_grid(root)
        self._visualizers = []
        for arm in self.system.arms:
            viz = MeshcatVisualizer(arm.model, None, visual_model(arm, self.system))
            viz.initViewer(viewer=vis, open=False, loadModel=False)
            viz.loadViewerModel(rootNodeName=f"{ROOT}/arms/{arm.name}")
            redraw_collada_meshes(vis, viz)
            self._visualizers.append(viz)
            self._draw_base(root["bases"][arm.name], arm.base)
        size = [float(v) for v in self.system.payload.size]
        root["payload"].set_object(g.Box(size), g.MeshLambertMaterial(
            color=color(PAYLOAD_RGB), opacity=PAYLOAD_OPACITY, transparent=True, depthWrite=False))
        root["desired"].set_object(g.Box(size), g.MeshLambertMaterial(
            color=color(PAYLOAD_RGB), opacity=GHOST_OPACITY, transparent=True, depthWrite=False))
        root["desired_path"].set_object(g.Line(g.PointsGeometry(self.desired_points.T.astype(np.float32)),
                                               g.LineBasicMaterial(color=color(DESIRED_PATH_RGB), linewidth=2)))
        for j, (_, pts) in enumerate(self.trace):
            self.draw_trace_segment(root, j, pts)
        for kind, _, rgb, thin in ARROWS:
            material = g.MeshLambertMaterial(color=color(rgb))
            r = _ARROW_RADIUS * self.size * thin
            head = _ARROW_HEAD * self.size
            for arm in self.system.arms:
                arrow = root["forces"][kind][arm.name]
                arrow["shaft"].set_object(g.Cylinder(1.0, r), material)
                arrow["head"].set_object(g.Cylinder(head, radiusTop=0.0, radiusBottom=2.5 * r), material)
                arrow["cut"].set_object(g.Cylinder(0.35 * head, 3.2 * r), g.MeshLambertMaterial(color=color(CUT_RGB)))
        ov = self.overlays
        for name, on in (("desired", ov.ghost), ("desired_path", ov.desired_path), ("trace", ov.trace),
                         ("forces/Fe", ov.grasp_forces), ("forces/FI", ov.internal_forces)):
            if not on:
                root[name].set_property("visible", False)
        self.apply(vis, 0)

    def draw_trace_segment(self, root: Visualizer, j: int, points: np.ndarray) -> None:
        """One piece of the payload's trace (a line through ``points`` [m]).

        Args:
            root: The scene's root node.
            j: The piece's number.
            points: Its points, k x 3 [m].
        """
        g = mc().g
        root["trace"][f"{j:03d}"].set_object(g.Line(g.PointsGeometry(np.asarray(points, dtype=np.float32).T),
                                                    g.LineBasicMaterial(color=color(TRACE_RGB), linewidth=2)))

    def _floor(self) -> float:
        """Height of the grid [m]: just under a planar run's plane, or at the lowest base."""
        if self.system.task.in_plane:
            return self.frames.z_plane - 0.03 * self.size
        return min(float(a.base.translation[2]) for a in self.system.arms)

    def _draw_base(self, node: Visualizer, base: pin.SE3) -> None:
        """A plate whose top face lies just under the base placement (in the base's frame)."""
        g = mc().g
        side = _BASE_PLATE[self.system.task.name] * self.size
        thick = 0.01 * self.size
        drop = 0.02 * self.size if self.system.task.in_plane else 0.001 * self.size
        node.set_object(g.Box([side, side, thick]), g.MeshLambertMaterial(color=color(BASE_RGB)))
        node.set_transform(matrix(base.rotation, base.act(np.array([0.0, 0.0, -drop - 0.5 * thick]))))

    def _draw_grid(self, root: Visualizer) -> None:
        g = mc().g
        lo, hi = self._bbox
        step = nice_scale(self.size / 8.0)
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
                                               g.LineBasicMaterial(color=color(GRID_RGB))))

    # --------------------------------------------------------------- frames
    def _visible_trace(self, t: float) -> int:
        """Number of trace segments complete at run time t."""
        return sum(1 for end, _ in self.trace if end <= t + 1e-12)

    def apply(self, vis: Visualizer, k: int, since: int | None = None) -> None:
        """Put the scene in the state of frame k.

        Args:
            vis: A meshcat ``Visualizer`` (live or offline) or an animation
                frame (see :meth:`animation`).
            k: The frame.
            since: The frame the target shows now; visibility switches that
                did not change since then are not sent again (None: send all).
        """
        f = self.frames
        self.apply_state(vis, f.q[k], f.payload[k], f.desired[k], f.grippers[k], {"Fe": f.Fe[k], "FI": f.FI[k]},
                         None if since is None else {"Fe": f.Fe[since], "FI": f.FI[since]})
        root = vis[ROOT]
        now = self._visible_trace(f.time[k])
        before = None if since is None else self._visible_trace(f.time[since])
        for j in range(len(self.trace)):
            if before is None or (j < now) != (j < before):
                set_visible(root["trace"][f"{j:03d}"], j < now)

    def apply_state(self, vis: Visualizer, q: Sequence[np.ndarray], payload: pin.SE3, desired: pin.SE3,
                    grippers: np.ndarray, forces: dict[str, np.ndarray],
                    previous: dict[str, np.ndarray] | None = None) -> None:
        """Place the arms, the payload and desired boxes, and the force arrows.

        Args:
            vis: The meshcat ``Visualizer`` (or an animation frame's :class:`~cooppin.viz.geometry.AnimationSink`).
            q: Joint angles, one array per arm [rad].
            payload: Placement (SE3) of the payload box.
            desired: Placement (SE3) of the desired box.
            grippers: Where the arrows start, m x 3 [m].
            forces: Arrow kind (``"Fe"``, ``"FI"``) -> forces, m x 3 [N].
            previous: The ``forces`` of the state shown before (an arrow's cut mark is switched
                only when it changes), or None.
        """
        root = vis[ROOT]
        for viz, qi in zip(self._visualizers, q):
            kept = viz.viewer
            viz.viewer = vis
            try:
                viz.display(qi)
            finally:
                viz.viewer = kept
        root["payload"].set_transform(payload.homogeneous)
        root["desired"].set_transform(desired.homogeneous)
        for kind, _, _, _ in ARROWS:
            scale = self.scales[kind]
            for i, arm in enumerate(self.system.arms):
                node = root["forces"][kind][arm.name]
                cut = self._place_arrow(node, grippers[i], forces[kind][i], scale)
                was = None if previous is None else scale.length(previous[kind][i])[1]
                if was is None or was != cut:
                    set_visible(node["cut"], cut)

    def _place_arrow(self, node: Visualizer, start: np.ndarray, force: np.ndarray, scale: ArrowScale) -> bool:
        """An arrow from ``start`` along ``force``, as long as the scale says; True if it is cut."""
        length, cut = scale.length(force)
        head = _ARROW_HEAD * self.size
        tiny = 1e-6 * self.size
        if length < tiny:
            R, length = np.eye(3), tiny
        else:
            R = rotation_taking_y_to(np.asarray(force, dtype=float))
        shaft = max(length - head, tiny)
        head_scale = min(1.0, length / head)
        place(node, matrix(R, start))
        place(node["shaft"], matrix(None, [0.0, 0.5 * shaft, 0.0], [1.0, shaft, 1.0]), scaled=True)
        place(node["head"], matrix(None, [0.0, shaft + 0.5 * head * head_scale, 0.0], head_scale), scaled=True)
        place(node["cut"], matrix(None, [0.0, max(shaft - 0.5 * head, 0.0), 0.0]))
        return cut

    def animation(self, vis: Visualizer) -> Any:
        """The whole run as a meshcat ``Animation`` (one key per frame, at run time).

        meshcat keys are frame numbers; fractional ones keep the run's own
        sample times. Visibility switches are keyed :data:`_SWITCH_LEAD`
        frames early: three.js stores key times in float32, so a clock set to
        exactly a frame's time may fall a hair before that frame's key and
        would show the previous state. Every track also gets a key one frame
        past the end that holds the last frame, so every clip has the same
        length, and the page's clock (which never passes the run's end) reads
        the last frame's own keys there.

        Args:
            vis: The visualizer the animation is for.
        """
        m = mc()
        anim = m.animation.Animation(default_framerate=self.fps)
        t0 = self.frames.time[0]
        previous = None
        for k in range(self.n_frames):
            frame = float((self.frames.time[k] - t0) * self.fps)
            switch = anim.at_frame(vis, max(0.0, frame - _SWITCH_LEAD)) if k > 0 else None
            self.apply(AnimationSink(anim.at_frame(vis, frame), switch), k, since=previous)
            previous = k
        hold = float((self.frames.time[-1] - t0) * self.fps) + 1.0
        self.apply(AnimationSink(anim.at_frame(vis, hold)), self.n_frames - 1)
        return anim


def build_scene(vis: Visualizer, source: Record | str | Path, system: CooperativeSystem | None = None,
                overlays: Overlays = ALL_OVERLAYS, fps: float = DEFAULT_FPS, animate: bool = True,
                mesh_dirs: Sequence[str | Path] = ()) -> RunScene:
    """Draw a run into a meshcat ``Visualizer`` and (with ``animate``) attach its animation.

    The animation is attached paused: the page's own clock plays it (at real
    time, looped) and its controls pause and scrub it (see :mod:`cooppin.viz.page`).

    Args:
        vis: A meshcat ``Visualizer`` (see :class:`~cooppin.viz.server.MeshcatServer` or
            :func:`~cooppin.viz.export.offline_visualizer`).
        source: A run record or its folder.
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays show at first.
        fps: Animation frames per second [Hz].
        animate: Attach the run as a meshcat animation (else only the first frame is shown).
        mesh_dirs: More folders meshes may come from.
    """
    scene = RunScene(as_record(source), system, overlays, fps, mesh_dirs)
    scene.draw(vis)
    if animate:
        vis.set_animation(scene.animation(vis), play=False, repetitions=1)
    return scene
