"""Task spaces: which end-effector coordinates the arms control.

A task space selects rows of Pinocchio's 6-D frame Jacobian in the
world-aligned frame (``pin.LOCAL_WORLD_ALIGNED``: linear velocity of the frame
origin first, angular velocity last) and says how poses are written,
subtracted and advanced:

- :class:`PlanarTaskSpace` (n = 3): x, y [m] and the rotation angle about z
  [rad], continuous (never wrapped to (-pi, pi]); velocities (vx, vy, wz).
- :class:`SpatialTaskSpace` (n = 6): the pose is a ``pin.SE3``; velocities are
  (v, w) in world-aligned axes; the orientation difference is the SO(3) log of
  ``R_a R_b^T`` (a rotation vector in world axes).

Both are stateless; one instance of each is enough (:data:`PLANAR`,
:data:`SPATIAL`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError


class TaskSpace(ABC):
    """Interface of a task space."""

    #: Short name used in files and on the command line.
    name: str
    #: Task dimension n.
    dim: int
    #: True when a batch of poses is one array with a leading axis, so that the
    #: plants and controllers can evaluate many states in one vectorised pass
    #: (planar poses are 3-vectors; spatial poses are ``pin.SE3`` objects, one per state).
    batchable: bool
    #: Rows of the 6-D world-aligned spatial velocity that make the task velocity.
    rows: tuple[int, ...]

    @abstractmethod
    def difference(self, target, current) -> np.ndarray:
        """``target - current`` as an n-vector in world-aligned axes [m, rad]."""

    @abstractmethod
    def integrate(self, pose, delta: np.ndarray):
        """The pose reached from ``pose`` by the world-aligned displacement ``delta``."""

    @abstractmethod
    def to_vector(self, pose) -> np.ndarray:
        """Task coordinates as an n-vector, for records and JSON."""

    @abstractmethod
    def from_vector(self, vector) -> object:
        """Inverse of :meth:`to_vector`."""

    #: Number of coordinates used to integrate a pose (3 planar; 7 spatial:
    #: position and a unit quaternion x, y, z, w).
    coord_dim: int

    @abstractmethod
    def to_coords(self, pose) -> np.ndarray:
        """Integration coordinates of a pose."""

    @abstractmethod
    def from_coords(self, coords) -> object:
        """The pose of integration coordinates (a quaternion is normalised)."""

    @abstractmethod
    def coords_rate(self, coords, velocity: np.ndarray) -> np.ndarray:
        """Time derivative of the coordinates for a world-aligned task velocity."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class PlanarTaskSpace(TaskSpace):
    """x, y and rotation about z of a body moving in the world's x-y plane."""

    name = "planar"
    dim = 3
    batchable = True
    rows = (0, 1, 5)

    def difference(self, target, current) -> np.ndarray:
        return np.asarray(target, dtype=float) - np.asarray(current, dtype=float)

    def integrate(self, pose, delta: np.ndarray) -> np.ndarray:
        return np.asarray(pose, dtype=float) + np.asarray(delta, dtype=float)

    def to_vector(self, pose) -> np.ndarray:
        v = np.array(pose, dtype=float)
        return v.reshape(3) if v.ndim < 2 else v  # a batch of poses (B x 3) stays one

    def from_vector(self, vector) -> np.ndarray:
        return self.to_vector(vector)

    coord_dim = 3

    def to_coords(self, pose) -> np.ndarray:
        return self.to_vector(pose)

    def from_coords(self, coords) -> np.ndarray:
        return np.asarray(coords, dtype=float)

    def coords_rate(self, coords, velocity: np.ndarray) -> np.ndarray:
        return np.asarray(velocity, dtype=float)


class SpatialTaskSpace(TaskSpace):
    """Full 6-D pose: position and orientation, velocities (v, w) world-aligned."""

    name = "spatial"
    dim = 6
    batchable = False
    rows = (0, 1, 2, 3, 4, 5)

    def difference(self, target: pin.SE3, current: pin.SE3) -> np.ndarray:
        out = np.empty(6)
        out[:3] = target.translation - current.translation
        out[3:] = pin.log3(target.rotation @ current.rotation.T)
        return out

    def integrate(self, pose: pin.SE3, delta: np.ndarray) -> pin.SE3:
        delta = np.asarray(delta, dtype=float)
        return pin.SE3(pin.exp3(delta[3:]) @ pose.rotation, pose.translation + delta[:3])

    def to_vector(self, pose: pin.SE3) -> np.ndarray:
        return np.concatenate([pose.translation, pin.log3(pose.rotation)])

    def from_vector(self, vector) -> pin.SE3:
        v = np.asarray(vector, dtype=float).reshape(6)
        return pin.SE3(pin.exp3(v[3:]), v[:3].copy())

    coord_dim = 7

    def to_coords(self, pose: pin.SE3) -> np.ndarray:
        quat = pin.Quaternion(pose.rotation).coeffs()  # x, y, z, w
        return np.concatenate([pose.translation, quat])

    def from_coords(self, coords) -> pin.SE3:
        c = np.asarray(coords, dtype=float)
        quat = pin.Quaternion(c[6], c[3], c[4], c[5])  # constructor takes w first
        quat.normalize()
        return pin.SE3(quat.matrix(), c[:3].copy())

    def coords_rate(self, coords, velocity: np.ndarray) -> np.ndarray:
        c = np.asarray(coords, dtype=float)
        v = np.asarray(velocity, dtype=float)
        x, y, z, w = c[3:7]
        wx, wy, wz = v[3:6]
        # dq/dt = 1/2 [w_world; 0] (x) q, for a world-frame angular velocity.
        dquat = 0.5 * np.array(
            [
                wx * w + wy * z - wz * y,
                -wx * z + wy * w + wz * x,
                wx * y - wy * x + wz * w,
                -wx * x - wy * y - wz * z,
            ]
        )
        return np.concatenate([v[:3], dquat])


PLANAR = PlanarTaskSpace()
SPATIAL = SpatialTaskSpace()
_BY_NAME = {PLANAR.name: PLANAR, SPATIAL.name: SPATIAL}


def task_space(spec: str | TaskSpace) -> TaskSpace:
    """The task space named ``spec`` (``"planar"`` or ``"spatial"``), or ``spec`` itself."""
    if isinstance(spec, TaskSpace):
        return spec
    try:
        return _BY_NAME[str(spec)]
    except KeyError:
        raise OptionError(
            f"unknown task space {spec!r}; choose one of: {', '.join(_BY_NAME)}"
        ) from None
