"""The grasp layer: where each gripper holds the payload, eqs. (10)-(14), (20), (93).

Grasp i is a fixed placement of gripper i's end-effector frame in the payload
frame: a position offset ``r_i`` [m] and an orientation offset (planar: an
angle ``phi_i`` about z; spatial: a rotation ``R_gi``). The paper's bar is held
at ``r_1 = (-0.5, 0)``, ``r_2 = (+0.5, 0)``, and arm 2 holds it rotated by pi.

With ``p_i = R(x_o) r_i`` the lever arm in world axes, eq. (20) reads
``dx_ei = J_oi(x_o) dx_o`` with

- planar, eq. (93): ``J_oi = [[1, 0, -p_iy], [0, 1, p_ix], [0, 0, 1]]``
  (for ``r_i = (-l_il, 0)`` this is the paper's ``[[1, 0, l sin], [0, 1, -l cos], [0, 0, 1]]``);
- spatial: ``J_oi = [[I, -S(p_i)], [0, I]]``.

:class:`GraspMap` stacks them into J_o (10), and gives ``(J_o^T)^+ =
J_o (J_o^T J_o)^-1`` (12), the projector onto the null space of J_o^T (13), and
the split of grasp forces ``F_e = F_I + (J_o^T)^+ F_o`` (12), with
``F_o = J_o^T F_e`` (11).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cooppin.errors import ScenarioError
from cooppin.linalg import array_key, fresh, solve, transpose
from cooppin.model.task_space import TaskSpace
from cooppin.system.conditioning import JOJ_COND_MAX, condition_numbers, singular
from cooppin.system.payload import skew


@dataclass(frozen=True)
class Grasp:
    """Placement of a gripper's end-effector frame in the payload frame.

    Args:
        offset: r_i, position of the grasp point in the payload frame [m]
            (2 or 3 values; z is ignored for planar payloads).
        rotation: Orientation of the gripper frame in the payload frame:
            an angle about z [rad] (planar) or roll-pitch-yaw [rad] (spatial).
    """

    offset: tuple[float, ...]
    rotation: object = 0.0

    def __post_init__(self):
        r = np.asarray(self.offset, dtype=float).reshape(-1)
        if r.size not in (2, 3) or not np.all(np.isfinite(r)):
            raise ScenarioError(f"grasp offset must be 2 or 3 finite values [m], got {self.offset}")
        rot = np.asarray(self.rotation, dtype=float).reshape(-1)
        if rot.size not in (1, 3) or not np.all(np.isfinite(rot)):
            raise ScenarioError(f"grasp rotation must be an angle or roll-pitch-yaw [rad], got {self.rotation}")


class GraspMap:
    """m grasps of one payload in one task space.

    Args:
        grasps: One :class:`Grasp` per arm, in arm order.
        task: The task space (of the payload and of every gripper).
    """

    def __init__(self, grasps: Sequence[Grasp], task: TaskSpace):
        if len(grasps) < 1:
            raise ScenarioError("a payload needs at least one grasp")
        self.task = task
        self.m = len(grasps)
        self.n = task.dim
        self.grasps = tuple(grasps)
        self._force_key: tuple | None = None
        self._kin_key: tuple | None = None  # pose of the latest stacked_kinematics, and its J_o
        self._kin_J_o: np.ndarray | None = None
        self._eye_mn = np.eye(self.m * self.n)
        self._force: tuple = ()
        self._r = []
        self._rot = []
        for g in grasps:
            r = np.zeros(3)
            off = np.asarray(g.offset, dtype=float).reshape(-1)
            r[: off.size] = off
            rot = np.asarray(g.rotation, dtype=float).reshape(-1)
            if self.n == 3:
                if rot.size != 1 and not np.allclose(rot[:2], 0.0):
                    raise ScenarioError(f"a planar grasp turns about z only; got roll-pitch-yaw {rot.tolist()}")
                self._r.append(r[:2])
                self._rot.append(float(rot[-1]))
            else:
                self._r.append(r)
                rpy = rot if rot.size == 3 else np.array([0.0, 0.0, rot[0]])
                self._rot.append(pin.rpy.rpyToMatrix(rpy))
        if self.n == 3:  # the planar grasps as arrays, for stacked_kinematics
            self._rx = np.array([r[0] for r in self._r])
            self._ry = np.array([r[1] for r in self._r])
            self._phi = np.array(self._rot)
            self._eyes = np.tile(np.eye(3), (self.m, 1))
            self._planar_grasps = [(float(r[0]), float(r[1]), float(phi)) for r, phi in zip(self._r, self._rot)]

    # --------------------------------------------------------- kinematics
    def lever_arms(self, pose) -> list[np.ndarray]:
        """p_i = R(x_o) r_i, each grasp point relative to the payload centre, world axes [m]."""
        if self.n == 3:
            c, s = np.cos(pose[2]), np.sin(pose[2])
            return [np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]]) for r in self._r]
        R = pose.rotation
        return [R @ r for r in self._r]

    def gripper_poses(self, pose) -> list:
        """Pose of every gripper's end-effector frame when the payload is at ``pose``."""
        out = []
        if self.n == 3:
            for p, phi in zip(self.lever_arms(pose), self._rot):
                out.append(np.array([pose[0] + p[0], pose[1] + p[1], pose[2] + phi]))
            return out
        for r, Rg in zip(self._r, self._rot):
            out.append(pin.SE3(pose.rotation @ Rg, pose.translation + pose.rotation @ r))
        return out

    def payload_pose_from_gripper(self, i: int, gripper_pose):
        """The payload pose implied by gripper i's pose (inverse of :meth:`gripper_poses`)."""
        if self.n == 3:
            theta = gripper_pose[2] - self._rot[i]
            c, s = np.cos(theta), np.sin(theta)
            r = self._r[i]
            return np.array([gripper_pose[0] - (c * r[0] - s * r[1]), gripper_pose[1] - (s * r[0] + c * r[1]), theta])
        R = gripper_pose.rotation @ self._rot[i].T
        return pin.SE3(R, gripper_pose.translation - R @ self._r[i])

    def jacobians(self, pose) -> list[np.ndarray]:
        """J_oi(x_o) of eqs. (20), (93), one n x n matrix per grasp."""
        out = []
        for p in self.lever_arms(pose):
            J = np.eye(self.n)
            if self.n == 3:
                J[0, 2] = -p[1]
                J[1, 2] = p[0]
            else:
                J[:3, 3:] = -skew(p)
            out.append(J)
        return out

    def jacobian_derivatives(self, pose, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt at (x_o, dx_o)."""
        v = np.asarray(velocity, dtype=float)
        out = []
        for p in self.lever_arms(pose):
            dJ = np.zeros((self.n, self.n))
            if self.n == 3:
                # dp/dt = w x p = w (-p_y, p_x)
                dJ[0, 2] = -v[2] * p[0]
                dJ[1, 2] = -v[2] * p[1]
            else:
                dJ[:3, 3:] = -skew(np.cross(v[3:], p))
            out.append(dJ)
        return out

    def stacked_kinematics(self, pose, velocity: np.ndarray):
        """(J_o, dJ_o/dt, gripper poses) in one pass (the hot path): J_o of eq. (10) and its time
        derivative, mn x n each; the gripper poses as an m x 3 array (planar) or a list of ``pin.SE3``.

        Planar poses and velocities may be batches (B x 3): every result then has a leading batch axis.
        """
        if self.n != 3:
            return (np.vstack(self.jacobians(pose)), np.vstack(self.jacobian_derivatives(pose, velocity)),
                    self.gripper_poses(pose))
        if pose.ndim == 1:
            return self._stacked_kinematics_one(pose, velocity)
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
        self._kin_key, self._kin_J_o = array_key(pose), J_o
        return J_o, dJ_o, targets

    def _stacked_kinematics_one(self, pose: np.ndarray, velocity: np.ndarray):
        # One planar pose: the same as the batch above in scalar arithmetic, all three results
        # written into one array (numpy's per-call cost, not the arithmetic, is what counts here).
        x, y, theta = pose.tolist()
        c, s, w = math.cos(theta), math.sin(theta), float(velocity[2])
        J, dJ, targets = [], [], []
        for rx, ry, phi in self._planar_grasps:
            px, py = c * rx - s * ry, s * rx + c * ry
            J += (1.0, 0.0, -py, 0.0, 1.0, px, 0.0, 0.0, 1.0)
            dJ += (0.0, 0.0, -w * px, 0.0, 0.0, -w * py, 0.0, 0.0, 0.0)
            targets += (x + px, y + py, theta + phi)
        m = self.m
        out = np.array(J + dJ + targets)
        J_o, dJ_o = out[: 9 * m].reshape(3 * m, 3), out[9 * m : 18 * m].reshape(3 * m, 3)
        self._kin_key, self._kin_J_o = array_key(pose), J_o
        return J_o, dJ_o, out[18 * m :].reshape(m, 3)

    def force_matrices(self, pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J_o, (J_o^T)^+, N) at ``pose``: eqs. (10), (12), (13), without the conditioning check.

        A batch of planar poses (B x 3) gives each with a leading batch axis.
        The last result is reused when the pose is the same (the controller and
        the plant's outputs ask for it at the same instant). Do not modify them.
        """
        key = array_key(pose) if isinstance(pose, np.ndarray) else array_key(pose.homogeneous)
        if key == self._force_key:
            return self._force
        J_o = self._kin_J_o if key == self._kin_key else self.stacked(pose)
        JoT = transpose(J_o)
        P = transpose(solve(JoT @ J_o, JoT))
        N = self._eye_mn - P @ JoT
        self._force_key, self._force = key, (J_o, P, N)
        return self._force

    def stacked(self, pose) -> np.ndarray:
        """J_o(x_o) of eq. (10), mn x n (B x mn x n for a batch of planar poses)."""
        if self.n != 3:
            return np.vstack(self.jacobians(pose))
        pose = np.asarray(pose, dtype=float)
        return self.stacked_kinematics(pose, np.zeros_like(pose))[0]

    # ------------------------------------------------------------- forces
    def pinv_transpose(self, J_o: np.ndarray, check: bool = True) -> np.ndarray:
        """(J_o^T)^+ = J_o (J_o^T J_o)^-1 of eq. (12), mn x n.

        Raises:
            SingularityError: If ``check`` and cond(J_o^T J_o) exceeds :data:`JOJ_COND_MAX`.
        """
        JtJ = J_o.T @ J_o
        if check:
            self.check_conditioning(J_o)
        return solve(JtJ, J_o.T).T

    def check_conditioning(self, J_o: np.ndarray) -> float:
        """cond(J_o^T J_o); raises SingularityError past :data:`JOJ_COND_MAX`."""
        cond = float(condition_numbers(J_o.T @ J_o))
        if not cond < JOJ_COND_MAX:
            raise singular("J_o^T J_o", cond, JOJ_COND_MAX)
        return cond

    def null_projector(self, J_o: np.ndarray) -> np.ndarray:
        """I - (J_o^T)^+ J_o^T: projects onto the null space of J_o^T, eq. (13)."""
        return np.eye(J_o.shape[0]) - self.pinv_transpose(J_o) @ J_o.T

    def split(self, J_o: np.ndarray, F_e: np.ndarray, check: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split grasp forces as in eqs. (11)-(13) (``check``: J_o^T J_o's conditioning, see pinv_transpose).

        Returns:
            (F_o, F_I, F_motion): ``F_o = J_o^T F_e`` (11); ``F_I`` in the null
            space of J_o^T (13); ``F_motion = (J_o^T)^+ F_o``, so that
            ``F_e = F_I + F_motion`` (12).
        """
        F_o = J_o.T @ F_e
        F_motion = self.pinv_transpose(J_o, check=check) @ F_o
        return F_o, F_e - F_motion, F_motion
