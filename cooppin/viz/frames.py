"""What moves in a run, sampled at the animation frames, and where it all lies.

:func:`frames_from_arrays` turns logged arrays (a record's columns, or the
rows a running simulation logs) into :class:`Frames`: per frame the joint
angles of each arm, the payload and desired placements, the gripper
positions, the force parts of F_e, F_I and F_Id, and the error norms the
head-up display shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cooppin.record.record import Record
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.geometry import to_se3


@dataclass(frozen=True)
class Frames:
    """Everything that moves, sampled at the animation frames (F of them, m arms)."""

    time: np.ndarray  # F, run time [s]
    q: list[list[np.ndarray]]  # per frame, per arm joint angles
    payload: list[pin.SE3]  # per frame, payload placement
    desired: list[pin.SE3]  # per frame, desired placement
    grippers: np.ndarray  # F x m x 3, gripper positions [m]
    Fe: np.ndarray  # F x m x 3 [N]
    FI: np.ndarray  # F x m x 3 [N]
    FId: np.ndarray  # F x m x 3 [N]
    error: np.ndarray  # F, |e_o| (position and angle parts together)
    error_position: np.ndarray  # F, |e_o|'s position part [m]
    error_angle: np.ndarray  # F, |e_o|'s orientation part [rad]
    z_plane: float = 0.0  # height of a planar run's plane [m]

    @property
    def internal_deviation(self) -> np.ndarray:
        """F: the largest |f_I - f_Id| over the arms [N] (force parts)."""
        deviation: np.ndarray = np.max(np.linalg.norm(self.FI - self.FId, axis=2), axis=1)
        return deviation


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """The samples nearest each frame time 1/fps apart (frames never fall between samples), last included.

    Args:
        t: The sample times [s], increasing.
        fps: Frames per second [Hz].
    """
    wanted = np.arange(t[0], t[-1] + 0.5 / fps, 1.0 / fps)
    nearest = np.rint(np.interp(wanted, t, np.arange(t.size))).astype(int)
    return np.unique(np.append(np.clip(nearest, 0, t.size - 1), t.size - 1))


def frames_of_record(record: Record, system: CooperativeSystem, fps: float) -> Frames:
    """The frames of a whole run record.

    Args:
        record: The run's record.
        system: The run's cooperative system.
        fps: Frames per second [Hz].
    """
    index = frame_indices(record.t, fps)
    return frames_from_arrays(system, record.t[index], record.task("xo")[index], record.task("xd")[index],
                              record.task("e")[index], record.joints("q")[index], record.grasp("Fe")[index],
                              record.grasp("FI")[index], record.grasp("FId")[index])


def frames_from_arrays(system: CooperativeSystem, t: ArrayLike, xo: ArrayLike, xd: ArrayLike, e: ArrayLike,
                       q: ArrayLike, Fe: ArrayLike, FI: ArrayLike, FId: ArrayLike,
                       z_plane: float | None = None) -> Frames:
    """Frames from logged arrays of the run of ``system``: t (F), xo, xd, e (F x n), q (F x N), Fe, FI, FId (F x mn).

    ``z_plane`` (planar runs): the plane's height; None takes the grippers' mean height at the first frame.
    """
    s = system
    q_rows = np.atleast_2d(np.asarray(q, dtype=float))
    splits = np.cumsum(s.dofs)[:-1]
    qs = [[part.copy() for part in np.split(row, splits)] for row in q_rows]
    grippers = np.array([[arm.placement_of_ee(qi[i]).translation for i, arm in enumerate(s.arms)] for qi in qs])
    if z_plane is None:
        z_plane = float(np.mean(grippers[0, :, 2])) if s.task.in_plane else 0.0

    def pose(vector: np.ndarray) -> pin.SE3:
        return to_se3(s.task.from_vector(vector), z_plane)

    def forces(w: ArrayLike) -> np.ndarray:
        result: np.ndarray = s.task.force_vector(np.asarray(w, dtype=float).reshape(len(qs), s.m, s.n))
        return result

    errors = np.atleast_2d(np.asarray(e, dtype=float))
    linear = s.task.position_dims
    return Frames(
        time=np.asarray(t, dtype=float).copy(),
        q=qs,
        payload=[pose(x) for x in np.atleast_2d(xo)],
        desired=[pose(x) for x in np.atleast_2d(xd)],
        grippers=grippers,
        Fe=forces(Fe),
        FI=forces(FI),
        FId=forces(FId),
        error=np.linalg.norm(errors, axis=1),
        error_position=np.linalg.norm(errors[:, :linear], axis=1),
        error_angle=np.linalg.norm(errors[:, linear:], axis=1),
        z_plane=float(z_plane),
    )


def bounding_box(system: CooperativeSystem, frames: Frames,
                 path_points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner [m] of the bases, joints, grippers, payload and paths over the frames.

    Args:
        system: The run's cooperative system.
        frames: The run's frames.
        path_points: More points to hold (the desired path), k x 3 [m].
    """
    points = [arm.base.translation for arm in system.arms]
    for q in frames.q:
        for arm, qi in zip(system.arms, q):
            points.extend(arm.joint_origins(qi))
    points.extend(frames.grippers.reshape(-1, 3))
    half = 0.5 * float(np.linalg.norm(system.payload.size))
    centres = [pose.translation for pose in frames.payload + frames.desired]
    if path_points is not None and len(path_points):
        centres.extend(np.asarray(path_points, dtype=float))
    for c in centres:
        points.extend([c - half, c + half])
    pts = np.array(points)
    return pts.min(axis=0), pts.max(axis=0)


def camera_direction(system: CooperativeSystem, bbox: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Unit vector from the scene's centre to the camera (world frame, z up).

    Planar runs: straight down on their plane (+y up on screen; a hair of tilt
    keeps the orbit controls' up direction defined). Spatial runs: from across
    their wider horizontal extent, on the side where the payload works (the
    grippers' side of the bases), turned 15 degrees and 32 degrees above.

    Args:
        system: The run's cooperative system.
        bbox: The scene's lowest and highest corner (:func:`bounding_box`).
    """
    if system.task.in_plane:
        d = np.array([0.0, -0.01, 1.0])
        unit: np.ndarray = d / np.linalg.norm(d)
        return unit
    lo, hi = bbox
    extent = hi - lo
    axis = 0 if extent[0] < extent[1] else 1
    other = 1 - axis
    bases = np.mean([arm.base.translation for arm in system.arms], axis=0)
    work = 0.5 * (lo + hi)
    side = np.sign(work[axis] - bases[axis])
    if abs(work[axis] - bases[axis]) < 1e-3 * max(extent[axis], 1e-9):
        side = -1.0
    a = np.zeros(3)
    a[axis] = side
    b = np.zeros(3)
    b[other] = -side if axis == 0 else side
    yaw, elevation = np.radians(15.0), np.radians(32.0)
    d = np.cos(elevation) * (np.cos(yaw) * a + np.sin(yaw) * b) + np.sin(elevation) * np.array([0.0, 0.0, 1.0])
    direction: np.ndarray = d / np.linalg.norm(d)
    return direction
