"""The planar task space: a body moving in the world's x-y plane.

Its pose is x, y [m] and the rotation angle about z [rad], continuous (never wrapped
to (-pi, pi]); its velocities are (vx, vy, wz).

Poses are arrays, so a batch of poses is one array with a leading axis and every
formula here broadcasts over it. The grasp Jacobian is eq. (93):
``J_oi = [[1, 0, -p_iy], [0, 1, p_ix], [0, 0, 1]]`` with ``p_i = R(theta) r_i``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cooppin.errors import URDFError
from cooppin.linalg import array_key, fresh
from cooppin.model.task_space.base import GraspSet, Pose, TaskSpace

if TYPE_CHECKING:
    from cooppin.model.arm import Arm

#: Tolerance on "this axis is the world z axis" for planar arms [-].
AXIS_TOL = 1e-9


class PlanarTaskSpace(TaskSpace):
    """x, y and rotation about z of a body moving in the world's x-y plane."""

    name = "planar"
    dim = 3
    batchable = True
    rows = (0, 1, 5)

    def difference(self, target: Pose, current: Pose) -> np.ndarray:
        """``target - current``, componentwise [m, m, rad] (the angle is not wrapped); broadcasts over batches."""
        out: np.ndarray = np.asarray(target, dtype=float) - np.asarray(current, dtype=float)
        return out

    def integrate(self, pose: Pose, delta: np.ndarray) -> np.ndarray:
        """``pose + delta``, componentwise [m, m, rad]: in the plane a displacement simply adds."""
        out: np.ndarray = np.asarray(pose, dtype=float) + np.asarray(delta, dtype=float)
        return out

    def to_vector(self, pose: Pose) -> np.ndarray:
        """The pose as a new float 3-vector (x, y, theta) [m, m, rad]; a batch (B x 3) stays one array."""
        v = np.array(pose, dtype=float)
        return v.reshape(3) if v.ndim < 2 else v  # a batch of poses (B x 3) stays one

    def from_vector(self, vector: ArrayLike) -> np.ndarray:
        """The same as :meth:`to_vector`: a planar pose is its own task vector."""
        return self.to_vector(vector)

    coord_dim = 3

    def to_coords(self, pose: Pose) -> np.ndarray:
        """The pose vector itself: the planar integration coordinates are the task coordinates (x, y, theta)."""
        return self.to_vector(pose)

    def from_coords(self, coords: ArrayLike) -> np.ndarray:
        """The coordinates ``coords`` as a float array, unchanged (nothing to normalise in the plane)."""
        return np.asarray(coords, dtype=float)

    def coords_rate(self, coords: ArrayLike, velocity: np.ndarray) -> np.ndarray:
        """The task velocity (vx, vy, wz) itself [m/s, m/s, rad/s]: d(x, y, theta)/dt."""
        return np.asarray(velocity, dtype=float)

    position_dims = 2
    angle_dims = 1
    payload_dynamics_constant = True
    in_plane = True
    coordinate_labels = (("x", "m", "F_{%s,x}", "N"), ("y", "m", "F_{%s,y}", "N"),
                         (r"\theta", "rad", "M_{%s,z}", "N m"))
    inertia_sizes = None  # one number, I_z

    def check_arm(self, arm: Arm) -> None:
        """Refuse an arm that does not move in the world's x-y plane.

        At q = 0 every revolute joint must turn about the world's z axis, every prismatic
        joint slide in the plane, and the end-effector frame's z axis be the world's.

        Raises:
            URDFError: Naming the arm's URDF and the joint or frame out of the plane.
        """
        q0 = np.zeros(arm.dof)
        pin.forwardKinematics(arm.model, arm.data, q0)
        pin.updateFramePlacements(arm.model, arm.data)
        for k in range(1, arm.model.njoints):
            joint = arm.info.actuated_joints[k - 1]
            axis_world = arm.data.oMi[k].rotation @ np.asarray(joint.axis)
            if joint.type == "revolute" and abs(abs(axis_world[2]) - 1.0) > AXIS_TOL:
                raise URDFError(
                    arm.source.urdf,
                    f"joint {joint.name!r} turns about {np.round(axis_world, 6).tolist()} in the "
                    f"world, not about z: the arm is not planar in the x-y plane (a {arm.dof}-joint spatial arm? "
                    "use --task spatial, or task = \"spatial\" in a scenario)",
                )
            if joint.type == "prismatic" and abs(axis_world[2]) > AXIS_TOL:
                raise URDFError(
                    arm.source.urdf,
                    f"prismatic joint {joint.name!r} slides out of the x-y plane",
                )
        rot = arm.data.oMf[arm.ee_frame_id].rotation
        if abs(abs(rot[2, 2]) - 1.0) > AXIS_TOL:
            raise URDFError(
                arm.source.urdf,
                f"end-effector frame {arm.ee_frame!r} is tilted out of the x-y plane",
            )

    def grasp_rotation(self, rpy: Sequence[float]) -> float:
        """The yaw ``rpy[2]`` [rad]; ValueError unless roll and pitch are 0 (a planar grasp turns about z only)."""
        if not np.allclose(rpy[:2], 0.0):
            raise ValueError("a planar grasp turns about z only")
        return rpy[2]

    def payload_inertia(self, inertia: object) -> float:
        """The moment of inertia about z as a float [kg m^2]; ValueError unless finite and > 0."""
        value = float(np.asarray(inertia, dtype=float).reshape(()))
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"planar payload inertia must be > 0 kg m^2, got {inertia}")
        return value

    def payload_mass_matrix(self, mass: float, inertia: Any, pose: Pose | None) -> np.ndarray:
        """D_o = diag(m, m, I_z) of eq. (92) [kg, kg, kg m^2], constant (``pose`` is not used)."""
        return np.diag([mass, mass, inertia])

    def payload_coriolis(self, inertia: Any, pose: Pose, velocity: np.ndarray) -> np.ndarray:
        """C_o = 0 (3 x 3): a body turning about an axis of fixed direction (z) has no velocity-product terms."""
        return np.zeros((3, 3))

    def payload_weight(self, mass: float, gravity: np.ndarray) -> np.ndarray:
        """G_o = -m (g_x, g_y, 0) of eq. (92) [N, N, N m]: the weight acts at the centre, with no moment."""
        return np.array([-mass * gravity[0], -mass * gravity[1], 0.0])

    def force_vector(self, wrench: np.ndarray) -> np.ndarray:
        """(f_x, f_y, 0) [N]: the planar wrench's force, in the world's x-y plane."""
        w = np.asarray(wrench, dtype=float)
        return np.concatenate([w[..., :2], np.zeros(w.shape[:-1] + (1,))], axis=-1)

    def position(self, pose: Pose) -> np.ndarray:
        """(x, y) of a pose, or of each pose of a batch [m]."""
        xy: np.ndarray = np.asarray(pose, dtype=float)[..., :2]
        return xy

    def payload_joint(self) -> pin.JointModel:
        """Slides along the world's x and y, then turns about z.

        Configuration (x, y, theta) and velocity (vx, vy, wz), in world axes: its acceleration is ddx_o.
        """
        joint = pin.JointModelComposite(pin.JointModelPX())
        joint.addJoint(pin.JointModelPY())
        joint.addJoint(pin.JointModelRZ())
        return joint

    def grasp_set(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> PlanarGrasps:
        """The :class:`PlanarGrasps` of the grasps (each rotation may turn about z only)."""
        return PlanarGrasps(offsets, rotations)

    def closure_gaps(self, current: Pose, targets: Pose) -> np.ndarray:
        """``current - targets`` componentwise (angles not wrapped), flattened to mn (B x mn for a batch)."""
        gaps: np.ndarray = (current - targets).reshape(np.shape(targets)[:-2] + (-1,))
        return gaps

    def pose_key(self, pose: Pose) -> tuple[Any, ...]:
        """The pose array's shape and bytes (:func:`cooppin.linalg.array_key`)."""
        return array_key(pose)


class PlanarGrasps(GraspSet):
    """Planar grasps: an offset r_i in the payload's x-y plane and an angle phi_i about z.

    Args:
        offsets: Where each gripper holds the payload, 3-vectors in the payload frame [m] (z is not used).
        rotations: Each gripper's roll-pitch-yaw in the payload frame [rad]; roll and pitch must be 0.

    Raises:
        ValueError: If a rotation turns about another axis than z.
    """

    def __init__(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> None:
        self.m = len(offsets)
        self._r: list[np.ndarray] = []
        self._rot: list[float] = []
        for r, rot in zip(offsets, rotations):
            if not np.allclose(rot[:2], 0.0):
                raise ValueError(f"a planar grasp turns about z only; got roll-pitch-yaw {rot.tolist()}")
            self._r.append(np.asarray(r, dtype=float)[:2])
            self._rot.append(float(rot[2]))
        # the grasps as arrays (batches) and as floats (one pose), for kinematics()
        self._rx = np.array([r[0] for r in self._r])
        self._ry = np.array([r[1] for r in self._r])
        self._phi = np.array(self._rot)
        self._eyes = np.tile(np.eye(3), (self.m, 1))
        self._floats = [(float(r[0]), float(r[1]), float(phi)) for r, phi in zip(self._r, self._rot)]

    def lever_arms(self, pose: Pose) -> list[np.ndarray]:
        """p_i = R(theta) r_i as 2-vectors (x, y) in world axes [m], for one pose."""
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return [np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]]) for r in self._r]

    def gripper_poses(self, pose: Pose) -> list[Pose]:
        """(x + p_ix, y + p_iy, theta + phi_i) for each grasp [m, m, rad], for one pose."""
        return [np.array([pose[0] + p[0], pose[1] + p[1], pose[2] + phi])
                for p, phi in zip(self.lever_arms(pose), self._rot)]

    def payload_pose_from_gripper(self, i: int, gripper_pose: Pose) -> np.ndarray:
        """The angle theta_ei - phi_i and the gripper position minus the lever arm R(theta) r_i [m, m, rad]."""
        theta = gripper_pose[2] - self._rot[i]
        c, s = np.cos(theta), np.sin(theta)
        r = self._r[i]
        return np.array([gripper_pose[0] - (c * r[0] - s * r[1]), gripper_pose[1] - (s * r[0] + c * r[1]), theta])

    def jacobians(self, pose: Pose) -> list[np.ndarray]:
        """J_oi = [[1, 0, -p_iy], [0, 1, p_ix], [0, 0, 1]] of eq. (93) for each grasp, for one pose."""
        out = []
        for p in self.lever_arms(pose):
            J = np.eye(3)
            J[0, 2] = -p[1]
            J[1, 2] = p[0]
            out.append(J)
        return out

    def jacobian_derivatives(self, pose: Pose, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt: zero but the last column (-wz p_ix, -wz p_iy, 0), from dp_i/dt = wz x p_i."""
        v = np.asarray(velocity, dtype=float)
        out = []
        for p in self.lever_arms(pose):
            dJ = np.zeros((3, 3))
            dJ[0, 2] = -v[2] * p[0]  # dp/dt = w x p = w (-p_y, p_x)
            dJ[1, 2] = -v[2] * p[1]
            out.append(dJ)
        return out

    def stacked_jacobian(self, pose: Pose) -> np.ndarray:
        """J_o of eq. (10), 3m x 3, of one pose (in floats) or of each of a batch (B x 3m x 3)."""
        if np.ndim(pose) > 1:
            J_o: np.ndarray = self.kinematics(pose, np.zeros_like(pose))[0]
            return J_o
        theta = float(pose[2])
        c, s = math.cos(theta), math.sin(theta)
        J: list[float] = []
        for rx, ry, _ in self._floats:
            J += (1.0, 0.0, -(s * rx + c * ry), 0.0, 1.0, c * rx - s * ry, 0.0, 0.0, 1.0)
        return np.array(J).reshape(3 * self.m, 3)

    def kinematics(self, pose: Pose, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`GraspSet.kinematics`; the gripper poses as an m x 3 array.

        Poses and velocities may be batches (B x 3): every result then has a leading batch axis.
        """
        if pose.ndim == 1:
            return self._kinematics_one(pose, velocity)
        theta = pose[..., 2:3]
        c, s, w = np.cos(theta), np.sin(theta), velocity[..., 2:3]
        px = c * self._rx - s * self._ry  # lever arms p_i = R(theta) r_i, (B, m)
        py = s * self._rx + c * self._ry
        J_o = fresh(self._eyes, pose.shape[:-1])
        J_o[..., 0::3, 2] = -py
        J_o[..., 1::3, 2] = px
        dJ_o = np.zeros_like(J_o)
        dJ_o[..., 0::3, 2] = -w * px  # dp/dt = w x p = w (-p_y, p_x)
        dJ_o[..., 1::3, 2] = -w * py
        targets = np.empty(pose.shape[:-1] + (self.m, 3))
        targets[..., 0] = pose[..., 0:1] + px
        targets[..., 1] = pose[..., 1:2] + py
        targets[..., 2] = theta + self._phi
        return J_o, dJ_o, targets

    def _kinematics_one(self, pose: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # One pose: the same as the batch above in scalar arithmetic, all three results written
        # into one array (numpy's per-call cost, not the arithmetic, is what counts here).
        x, y, theta = pose.tolist()
        c, s, w = math.cos(theta), math.sin(theta), float(velocity[2])
        J: list[float] = []
        dJ: list[float] = []
        targets: list[float] = []
        for rx, ry, phi in self._floats:
            px, py = c * rx - s * ry, s * rx + c * ry
            J += (1.0, 0.0, -py, 0.0, 1.0, px, 0.0, 0.0, 1.0)
            dJ += (0.0, 0.0, -w * px, 0.0, 0.0, -w * py, 0.0, 0.0, 0.0)
            targets += (x + px, y + py, theta + phi)
        m = self.m
        out = np.array(J + dJ + targets)
        return out[: 9 * m].reshape(3 * m, 3), out[9 * m : 18 * m].reshape(3 * m, 3), out[18 * m :].reshape(m, 3)
