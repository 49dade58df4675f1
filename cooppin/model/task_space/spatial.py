"""The spatial task space: the full 6-D pose, a ``pin.SE3``.

Velocities are (v, w) in world-aligned axes; the orientation difference is the SO(3) log
of ``R_a R_b^T`` (a rotation vector in world axes).

The grasp Jacobian is ``J_oi = [[I, -S(p_i)], [0, I]]`` with ``p_i = R(x_o) r_i``,
and the payload's rotational dynamics come from Euler's equation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from cooppin.linalg import array_key
from cooppin.model.task_space.base import GraspSet, TaskSpace

if TYPE_CHECKING:
    from cooppin.model.arm import Arm


def skew(v: np.ndarray) -> np.ndarray:
    """S(v), the matrix with S(v) x = v x x."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class SpatialTaskSpace(TaskSpace):
    """Full 6-D pose: position and orientation, velocities (v, w) world-aligned."""

    name = "spatial"
    dim = 6
    batchable = False
    rows = (0, 1, 2, 3, 4, 5)

    def difference(self, target: pin.SE3, current: pin.SE3) -> np.ndarray:
        """(p_t - p_c [m], log3(R_t R_c^T) [rad]): the rotation vector in world axes that turns current into target."""
        out = np.empty(6)
        out[:3] = target.translation - current.translation
        out[3:] = pin.log3(target.rotation @ current.rotation.T)
        return out

    def integrate(self, pose: pin.SE3, delta: np.ndarray) -> pin.SE3:
        """Translate by ``delta[:3]`` [m] and rotate by ``exp3(delta[3:])`` on the left, in world axes [rad]."""
        delta = np.asarray(delta, dtype=float)
        return pin.SE3(pin.exp3(delta[3:]) @ pose.rotation, pose.translation + delta[:3])

    def to_vector(self, pose: pin.SE3) -> np.ndarray:
        """(position [m], rotation vector log3(R) [rad]), 6 numbers in world axes."""
        return np.concatenate([pose.translation, pin.log3(pose.rotation)])

    def from_vector(self, vector) -> pin.SE3:
        """The ``pin.SE3`` of a (position [m], rotation vector [rad]) 6-vector, through exp3."""
        v = np.asarray(vector, dtype=float).reshape(6)
        return pin.SE3(pin.exp3(v[3:]), v[:3].copy())

    coord_dim = 7

    def to_coords(self, pose: pin.SE3) -> np.ndarray:
        """(position [m], unit quaternion x, y, z, w): the 7 integration coordinates."""
        quat = pin.Quaternion(pose.rotation).coeffs()  # x, y, z, w
        return np.concatenate([pose.translation, quat])

    def from_coords(self, coords) -> pin.SE3:
        """The ``pin.SE3`` of (position [m], quaternion x, y, z, w), the quaternion normalised first."""
        c = np.asarray(coords, dtype=float)
        quat = pin.Quaternion(c[6], c[3], c[4], c[5])  # constructor takes w first
        quat.normalize()
        return pin.SE3(quat.matrix(), c[:3].copy())

    def coords_rate(self, coords, velocity: np.ndarray) -> np.ndarray:
        """(v, dq/dt) with ``dq/dt = 1/2 [w; 0] (x) q`` for the world-axes angular velocity w [rad/s]."""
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

    position_dims = 3
    angle_dims = 3
    payload_dynamics_constant = False
    in_plane = False
    coordinate_labels = (tuple((a, "m", f"F_{{%s,{a}}}", "N") for a in "xyz")
                         + tuple((rf"\phi_{a}", "rad", f"M_{{%s,{a}}}", "N m") for a in "xyz"))
    inertia_sizes = (3, 9)  # principal moments, or the 3 x 3 matrix row by row

    def check_arm(self, arm: Arm) -> None:
        """Accept every arm: its URDF intake has already checked that it has six joints to the end effector."""

    def grasp_rotation(self, rpy: Sequence[float]) -> Sequence[float]:
        """The roll-pitch-yaw angles themselves [rad]: every grasp rotation exists in 3-D."""
        return rpy

    def inertia_from_values(self, values: Sequence[float]) -> tuple:
        """Three principal moments (each > 0, else ValueError) as given, or nine values as a 3 x 3 matrix [kg m^2]."""
        if len(values) == 3 and min(values) <= 0:
            raise ValueError(f"must hold principal moments > 0, got {list(values)}")
        if len(values) == 9:
            return tuple(tuple(values[3 * r : 3 * r + 3]) for r in range(3))
        return tuple(values)

    def payload_inertia(self, inertia) -> np.ndarray:
        """The 3 x 3 body-frame inertia [kg m^2] (3 values: its diagonal); ValueError unless it is SPD."""
        arr = np.asarray(inertia, dtype=float)
        if arr.shape == (3,):
            arr = np.diag(arr)
        if arr.shape != (3, 3) or not np.allclose(arr, arr.T) or np.linalg.eigvalsh(arr)[0] <= 0.0:
            raise ValueError(f"payload inertia must be a 3x3 SPD matrix or 3 positive values, got {inertia}")
        return arr

    def payload_mass_matrix(self, mass: float, inertia, pose) -> np.ndarray:
        """D_o(x_o) = blockdiag(m I_3, R I R^T) of eq. (9), the inertia turned into world axes [kg, kg m^2]."""
        R = pose.rotation
        D = np.zeros((6, 6))
        D[:3, :3] = mass * np.eye(3)
        D[3:, 3:] = R @ inertia @ R.T
        return D

    def payload_coriolis(self, inertia, pose, velocity: np.ndarray) -> np.ndarray:
        """C_o(x_o, dx_o) of eq. (9), from Euler's equation.

        ``C_o = blockdiag(0, (S(w) I_w - I_w S(w) - S(I_w w)) / 2)`` with ``I_w = R I R^T``, so that
        ``C_o dx_o = (0, w x I_w w)`` and ``dD_o/dt - 2 C_o`` is skew-symmetric.
        """
        R = pose.rotation
        Iw = R @ inertia @ R.T
        w = np.asarray(velocity, dtype=float)[3:]
        C = np.zeros((6, 6))
        C[3:, 3:] = 0.5 * (skew(w) @ Iw - Iw @ skew(w) - skew(Iw @ w))
        return C

    def payload_weight(self, mass: float, gravity: np.ndarray) -> np.ndarray:
        """G_o = (-m g, 0) [N, N m]: the weight acts at the centre of mass, with no moment."""
        return np.concatenate([-mass * gravity, np.zeros(3)])

    def force_vector(self, wrench: np.ndarray) -> np.ndarray:
        """The first three components of the wrench (f_x, f_y, f_z) [N]."""
        return np.asarray(wrench, dtype=float)[..., :3].copy()

    def position(self, pose) -> np.ndarray:
        """The pose's translation, 3 world coordinates [m]."""
        return pose.translation

    def grasp_set(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> SpatialGrasps:
        """The :class:`SpatialGrasps` of the offsets and roll-pitch-yaw rotations."""
        return SpatialGrasps(offsets, rotations)

    def closure_gaps(self, current, targets) -> np.ndarray:
        """``current - target`` per gripper by :meth:`difference` (position, rotation vector): 6m values, no batch."""
        return np.concatenate([self.difference(p, t) for p, t in zip(current, targets)])

    def pose_key(self, pose) -> tuple:
        """The shape and bytes of the pose's 4 x 4 homogeneous matrix."""
        return array_key(pose.homogeneous)


class SpatialGrasps(GraspSet):
    """Spatial grasps: an offset r_i and a rotation R_gi of the gripper frame in the payload frame."""

    def __init__(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]):
        self.m = len(offsets)
        self._r = [np.asarray(r, dtype=float) for r in offsets]
        self._rot = [pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float)) for rpy in rotations]

    def lever_arms(self, pose) -> list[np.ndarray]:
        """p_i = R(x_o) r_i, 3-vectors in world axes [m]."""
        R = pose.rotation
        return [R @ r for r in self._r]

    def gripper_poses(self, pose) -> list:
        """``SE3(R R_gi, p_o + R r_i)`` for each grasp."""
        return [pin.SE3(pose.rotation @ Rg, pose.translation + pose.rotation @ r) for r, Rg in zip(self._r, self._rot)]

    def payload_pose_from_gripper(self, i: int, gripper_pose):
        """R_o = R_ei R_gi^T and p_o = p_ei - R_o r_i."""
        R = gripper_pose.rotation @ self._rot[i].T
        return pin.SE3(R, gripper_pose.translation - R @ self._r[i])

    def jacobians(self, pose) -> list[np.ndarray]:
        """J_oi = [[I, -S(p_i)], [0, I]] of eq. (20), 6 x 6, for each grasp."""
        out = []
        for p in self.lever_arms(pose):
            J = np.eye(6)
            J[:3, 3:] = -skew(p)
            out.append(J)
        return out

    def jacobian_derivatives(self, pose, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt = [[0, -S(w x p_i)], [0, 0]] for each grasp, since dp_i/dt = w x p_i."""
        v = np.asarray(velocity, dtype=float)
        out = []
        for p in self.lever_arms(pose):
            dJ = np.zeros((6, 6))
            dJ[:3, 3:] = -skew(np.cross(v[3:], p))
            out.append(dJ)
        return out

    def kinematics(self, pose, velocity: np.ndarray):
        """See :meth:`GraspSet.kinematics`; the gripper poses as a list of ``pin.SE3``."""
        return np.vstack(self.jacobians(pose)), np.vstack(self.jacobian_derivatives(pose, velocity)), \
            self.gripper_poses(pose)
