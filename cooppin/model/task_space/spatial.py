"""The spatial task space: the full 6-D pose, a ``pin.SE3``.

Velocities are (v, w) in world-aligned axes; the orientation difference is the SO(3) log
of ``R_a R_b^T`` (a rotation vector in world axes).

The grasp Jacobian is ``J_oi = [[I, -S(p_i)], [0, I]]`` with ``p_i = R(x_o) r_i``,
and the payload's rotational dynamics come from Euler's equation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cooppin.linalg import array_key
from cooppin.model.task_space.base import GraspSet, Pose, TaskSpace

if TYPE_CHECKING:
    from cooppin.model.arm import Arm


def skew(v: ArrayLike) -> np.ndarray:
    """S(v), the matrix with S(v) x = v x x, of a 3-vector ``v``."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# The hot paths below work on 3-vectors as Python floats: numpy's per-call overhead (np.cross goes
# through moveaxis, about 30 us) dwarfs the arithmetic. Each formula is numpy's own, term by term
# (IEEE products and differences, no fused multiply-add), so the results are bit-identical to it.


def _cross(a: list[float], b: list[float]) -> list[float]:
    """The cross product a x b of two 3-vectors, its products and differences in ``np.cross``'s order."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _neg_skew_entries(v: list[float]) -> list[float]:
    """The 9 entries of -S(v), row by row, as ``-skew(v)`` gives them (a diagonal of -0.0)."""
    x, y, z = v
    return [-0.0, z, -y, -z, -0.0, x, y, -x, -0.0]


class SpatialTaskSpace(TaskSpace):
    """Full 6-D pose: position and orientation, velocities (v, w) world-aligned."""

    name = "spatial"
    dim = 6
    batchable = False
    rows = (0, 1, 2, 3, 4, 5)

    def difference(self, target: pin.SE3, current: pin.SE3) -> np.ndarray:
        """(p_t - p_c [m], log3(R_t R_c^T) [rad]): the rotation vector in world axes that turns current into target."""
        return _difference_into(np.empty(6), target, current)

    def integrate(self, pose: pin.SE3, delta: np.ndarray) -> pin.SE3:
        """Translate by ``delta[:3]`` [m] and rotate by ``exp3(delta[3:])`` on the left, in world axes [rad]."""
        delta = np.asarray(delta, dtype=float)
        return pin.SE3(pin.exp3(delta[3:]) @ pose.rotation, pose.translation + delta[:3])

    def to_vector(self, pose: pin.SE3) -> np.ndarray:
        """(position [m], rotation vector log3(R) [rad]), 6 numbers in world axes."""
        return np.concatenate([pose.translation, pin.log3(pose.rotation)])

    def from_vector(self, vector: ArrayLike) -> pin.SE3:
        """The ``pin.SE3`` of a (position [m], rotation vector [rad]) 6-vector, through exp3."""
        v = np.asarray(vector, dtype=float).reshape(6)
        return pin.SE3(pin.exp3(v[3:]), v[:3].copy())

    coord_dim = 7

    def to_coords(self, pose: pin.SE3) -> np.ndarray:
        """(position [m], unit quaternion x, y, z, w): the 7 integration coordinates."""
        quat = pin.Quaternion(pose.rotation).coeffs()  # x, y, z, w
        return np.concatenate([pose.translation, quat])

    def from_coords(self, coords: ArrayLike) -> pin.SE3:
        """The ``pin.SE3`` of (position [m], quaternion x, y, z, w), the quaternion normalised first."""
        c = np.asarray(coords, dtype=float)
        quat = pin.Quaternion(c[3:7])  # a 4-vector is read x, y, z, w
        quat.normalize()
        return pin.SE3(quat, c[:3])  # copies the translation

    def coords_rate(self, coords: ArrayLike, velocity: np.ndarray) -> np.ndarray:
        """(v, dq/dt) with ``dq/dt = 1/2 [w; 0] (x) q`` for the world-axes angular velocity w [rad/s]."""
        c = np.asarray(coords, dtype=float)
        v = np.asarray(velocity, dtype=float)
        x, y, z, w = c[3:7].tolist()
        wx, wy, wz = v[3:6].tolist()
        out = np.empty(7)
        out[:3] = v[:3]
        # dq/dt = 1/2 [w_world; 0] (x) q, for a world-frame angular velocity.
        out[3:] = [
            0.5 * (wx * w + wy * z - wz * y),
            0.5 * (-wx * z + wy * w + wz * x),
            0.5 * (wx * y - wy * x + wz * w),
            0.5 * (-wx * x - wy * y - wz * z),
        ]
        return out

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

    def inertia_from_values(self, values: Sequence[float]) -> tuple[Any, ...]:
        """Three principal moments (each > 0, else ValueError) as given, or nine values as a 3 x 3 matrix [kg m^2]."""
        if len(values) == 3 and min(values) <= 0:
            raise ValueError(f"must hold principal moments > 0, got {list(values)}")
        if len(values) == 9:
            return tuple(tuple(values[3 * r : 3 * r + 3]) for r in range(3))
        return tuple(values)

    def payload_inertia(self, inertia: object) -> np.ndarray:
        """The 3 x 3 body-frame inertia [kg m^2] (3 values: its diagonal); ValueError unless it is SPD."""
        arr = np.asarray(inertia, dtype=float)
        if arr.shape == (3,):
            arr = np.diag(arr)
        if arr.shape != (3, 3) or not np.allclose(arr, arr.T) or np.linalg.eigvalsh(arr)[0] <= 0.0:
            raise ValueError(f"payload inertia must be a 3x3 SPD matrix or 3 positive values, got {inertia}")
        return arr

    def payload_mass_matrix(self, mass: float, inertia: Any, pose: pin.SE3) -> np.ndarray:
        """D_o(x_o) = blockdiag(m I_3, R I R^T) of eq. (9), the inertia turned into world axes [kg, kg m^2]."""
        R = pose.rotation
        D = np.zeros((6, 6))
        D[0, 0] = D[1, 1] = D[2, 2] = mass
        D[3:, 3:] = R @ inertia @ R.T
        return D

    def payload_coriolis(self, inertia: Any, pose: pin.SE3, velocity: np.ndarray) -> np.ndarray:
        """C_o(x_o, dx_o) of eq. (9), from Euler's equation.

        ``C_o = blockdiag(0, (S(w) I_w - I_w S(w) - S(I_w w)) / 2)`` with ``I_w = R I R^T``, so that
        ``C_o dx_o = (0, w x I_w w)`` and ``dD_o/dt - 2 C_o`` is skew-symmetric.
        """
        R = pose.rotation
        Iw = R @ inertia @ R.T
        w = np.asarray(velocity, dtype=float)[3:]
        Sw = skew(w)
        C = np.zeros((6, 6))
        C[3:, 3:] = 0.5 * (Sw @ Iw - Iw @ Sw - skew(Iw @ w))
        return C

    def payload_weight(self, mass: float, gravity: np.ndarray) -> np.ndarray:
        """G_o = (-m g, 0) [N, N m]: the weight acts at the centre of mass, with no moment."""
        return np.concatenate([-mass * gravity, np.zeros(3)])

    def force_vector(self, wrench: np.ndarray) -> np.ndarray:
        """The first three components of the wrench (f_x, f_y, f_z) [N]."""
        return np.asarray(wrench, dtype=float)[..., :3].copy()

    def position(self, pose: pin.SE3) -> np.ndarray:
        """The pose's translation, 3 world coordinates [m]."""
        translation: np.ndarray = pose.translation
        return translation

    def payload_joint(self) -> pin.JointModel:
        """Translates along the world's axes, then turns about its centre.

        Configuration (p, quaternion x, y, z, w), velocity (v, angular velocity in the payload's axes).
        """
        joint = pin.JointModelComposite(pin.JointModelTranslation())
        joint.addJoint(pin.JointModelSpherical())
        return joint

    def body_rotation(self, pose: pin.SE3) -> np.ndarray | None:
        """The payload's rotation: :meth:`payload_joint`'s angular velocity is in its own axes."""
        rotation: np.ndarray = pose.rotation
        return rotation

    def grasp_set(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> SpatialGrasps:
        """The :class:`SpatialGrasps` of the offsets and roll-pitch-yaw rotations."""
        return SpatialGrasps(offsets, rotations)

    def closure_gaps(self, current: Pose, targets: Pose) -> np.ndarray:
        """``current - target`` per gripper by :meth:`difference` (position, rotation vector): 6m values, no batch."""
        out = np.empty(6 * len(current))
        for i, (p, t) in enumerate(zip(current, targets)):
            _difference_into(out[6 * i : 6 * i + 6], p, t)
        return out

    def pose_key(self, pose: pin.SE3) -> tuple[Any, ...]:
        """The shape and bytes of the pose's 4 x 4 homogeneous matrix."""
        return array_key(pose.homogeneous)


class SpatialGrasps(GraspSet):
    """Spatial grasps: an offset r_i and a rotation R_gi of the gripper frame in the payload frame.

    Args:
        offsets: Where each gripper holds the payload, 3-vectors r_i in the payload frame [m].
        rotations: Each gripper frame's roll-pitch-yaw in the payload frame [rad].
    """

    def __init__(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> None:
        self.m = len(offsets)
        self._r = [np.asarray(r, dtype=float) for r in offsets]
        self._rot = [pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float)) for rpy in rotations]
        # J_o's constant part (an identity per grasp, stacked) and where each grasp's -S(.) block goes:
        # flat indices of rows 6i..6i+2, columns 3..5 of the 6m x 6 matrix, row by row.
        self._identities = np.tile(np.eye(6), (self.m, 1))
        self._upper_right = np.array([(6 * i + a) * 6 + 3 + b
                                      for i in range(self.m) for a in range(3) for b in range(3)])

    def lever_arms(self, pose: pin.SE3) -> list[np.ndarray]:
        """p_i = R(x_o) r_i, 3-vectors in world axes [m]."""
        R = pose.rotation
        return [R @ r for r in self._r]

    def gripper_poses(self, pose: pin.SE3) -> list[Pose]:
        """``SE3(R R_gi, p_o + R r_i)`` for each grasp."""
        return self._gripper_poses(pose, self.lever_arms(pose))

    def payload_pose_from_gripper(self, i: int, gripper_pose: pin.SE3) -> pin.SE3:
        """R_o = R_ei R_gi^T and p_o = p_ei - R_o r_i."""
        R = gripper_pose.rotation @ self._rot[i].T
        return pin.SE3(R, gripper_pose.translation - R @ self._r[i])

    def jacobians(self, pose: pin.SE3) -> list[np.ndarray]:
        """J_oi = [[I, -S(p_i)], [0, I]] of eq. (20), 6 x 6, for each grasp (views of one stacked J_o)."""
        return list(self._stacked_jacobian(self.lever_arms(pose)).reshape(self.m, 6, 6))

    def stacked_jacobian(self, pose: pin.SE3) -> np.ndarray:
        """J_o of eq. (10), 6m x 6."""
        return self._stacked_jacobian(self.lever_arms(pose))

    def jacobian_derivatives(self, pose: pin.SE3, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt = [[0, -S(w x p_i)], [0, 0]] for each grasp, since dp_i/dt = w x p_i (views of one stack)."""
        return list(self._stacked_derivative(self.lever_arms(pose), velocity).reshape(self.m, 6, 6))

    def kinematics(self, pose: pin.SE3, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[Pose]]:
        """See :meth:`GraspSet.kinematics`; the gripper poses as a list of ``pin.SE3``.

        The lever arms are computed once for J_o, dJ_o/dt and the gripper poses.
        """
        arms = self.lever_arms(pose)
        return self._stacked_jacobian(arms), self._stacked_derivative(arms, velocity), \
            self._gripper_poses(pose, arms)

    def _gripper_poses(self, pose: pin.SE3, arms: list[np.ndarray]) -> list[Pose]:
        """``SE3(R R_gi, p_o + p_i)`` for each grasp, from the lever arms p_i of :meth:`lever_arms`."""
        R, p_o = pose.rotation, pose.translation
        return [pin.SE3(R @ Rg, p_o + p) for p, Rg in zip(arms, self._rot)]

    def _stacked_jacobian(self, arms: list[np.ndarray]) -> np.ndarray:
        """J_o of eq. (10), 6m x 6: the stacked identities with -S(p_i) in each grasp's upper-right block."""
        J = self._identities.copy()
        J.reshape(-1)[self._upper_right] = [e for p in arms for e in _neg_skew_entries(p.tolist())]
        return J

    def _stacked_derivative(self, arms: list[np.ndarray], velocity: np.ndarray) -> np.ndarray:
        """dJ_o/dt, 6m x 6: -S(w x p_i) in each grasp's upper-right block, zeros elsewhere."""
        w = np.asarray(velocity, dtype=float)[3:6].tolist()
        dJ = np.zeros((6 * self.m, 6))
        dJ.reshape(-1)[self._upper_right] = [e for p in arms for e in _neg_skew_entries(_cross(w, p.tolist()))]
        return dJ


def _difference_into(out: np.ndarray, target: pin.SE3, current: pin.SE3) -> np.ndarray:
    """Write :meth:`SpatialTaskSpace.difference` of two poses into the 6-vector ``out`` and return it."""
    out[:3] = target.translation - current.translation
    out[3:] = pin.log3(target.rotation @ current.rotation.T)
    return out
