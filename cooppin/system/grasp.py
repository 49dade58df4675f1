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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from cooppin.errors import ScenarioError
from cooppin.linalg import solve
from cooppin.model.task_space import Pose, TaskSpace
from cooppin.system.conditioning import JOJ_COND_MAX, condition_numbers, singular


class ForceMatrices(NamedTuple):
    """The grasp layer's force matrices at one pose (each with a leading batch axis for a batch).

    Attributes:
        J_o: The stacked grasp Jacobian of eq. (10), mn x n.
        pinv_T: (J_o^T)^+ = J_o (J_o^T J_o)^-1 of eq. (12), mn x n.
        N: The projector onto the null space of J_o^T, eq. (13), mn x mn.
    """

    J_o: np.ndarray
    pinv_T: np.ndarray
    N: np.ndarray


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

    def __post_init__(self) -> None:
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

    def __init__(self, grasps: Sequence[Grasp], task: TaskSpace) -> None:
        if len(grasps) < 1:
            raise ScenarioError("a payload needs at least one grasp")
        self.task = task
        self.m = len(grasps)
        self.n = task.dim
        self.grasps = tuple(grasps)
        self._force_key: tuple[Any, ...] | None = None
        self._kin_key: tuple[Any, ...] | None = None  # pose of the latest stacked_kinematics, and its J_o
        self._kin_J_o: np.ndarray | None = None
        self._eye_mn = np.eye(self.m * self.n)
        self._force: ForceMatrices | None = None
        offsets, rotations = [], []
        for g in grasps:
            r = np.zeros(3)
            off = np.asarray(g.offset, dtype=float).reshape(-1)
            r[: off.size] = off
            rot = np.asarray(g.rotation, dtype=float).reshape(-1)
            offsets.append(r)
            rotations.append(rot if rot.size == 3 else np.array([0.0, 0.0, rot[0]]))
        self._placements = tuple((r.copy(), rot.copy()) for r, rot in zip(offsets, rotations))
        try:
            #: The task space's grasp kinematics (eqs. (20), (93)); GraspMap adds J_o's force split.
            self.kinematics = task.grasp_set(offsets, rotations)
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None

    # --------------------------------------------------------- kinematics
    def placements(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each gripper frame in the payload frame: (offset r_i [m], roll-pitch-yaw [rad]), 3-vectors (copies)."""
        return [(r.copy(), rot.copy()) for r, rot in self._placements]

    def lever_arms(self, pose: Pose) -> list[np.ndarray]:
        """p_i = R(x_o) r_i, each grasp point relative to the payload centre at ``pose``, world axes [m]."""
        return self.kinematics.lever_arms(pose)

    def gripper_poses(self, pose: Pose) -> Any:
        """Pose of every gripper's end-effector frame when the payload is at ``pose``."""
        return self.kinematics.gripper_poses(pose)

    def payload_pose_from_gripper(self, i: int, gripper_pose: Pose) -> Pose:
        """The payload pose implied by gripper i's pose ``gripper_pose`` (inverse of :meth:`gripper_poses`)."""
        return self.kinematics.payload_pose_from_gripper(i, gripper_pose)

    def jacobians(self, pose: Pose) -> list[np.ndarray]:
        """J_oi(x_o) of eqs. (20), (93) at ``pose`` x_o, one n x n matrix per grasp."""
        return self.kinematics.jacobians(pose)

    def jacobian_derivatives(self, pose: Pose, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt at (x_o, dx_o) = (``pose``, ``velocity``)."""
        return self.kinematics.jacobian_derivatives(pose, velocity)

    def stacked_kinematics(self, pose: Pose, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
        """(J_o, dJ_o/dt, gripper poses) at (x_o, dx_o) = (``pose``, ``velocity``) in one pass (the hot path).

        J_o of eq. (10) and its time derivative, mn x n each; the gripper poses as an m x 3 array
        (planar) or a list of ``pin.SE3``.

        Planar poses and velocities may be batches (B x 3): every result then has a leading batch axis.
        """
        J_o, dJ_o, targets = self.kinematics.kinematics(pose, velocity)
        self._kin_key, self._kin_J_o = self.task.pose_key(pose), J_o
        return J_o, dJ_o, targets

    def force_matrices(self, pose: Pose) -> ForceMatrices:
        """:class:`ForceMatrices` (J_o, (J_o^T)^+, N) at ``pose``: eqs. (10), (12), (13), unchecked.

        A batch of planar poses (B x 3) gives each with a leading batch axis.
        The last result is reused when the pose is the same (the controller and
        the plant's outputs ask for it at the same instant). Do not modify them.
        """
        key = self.task.pose_key(pose)
        if key == self._force_key and self._force is not None:
            return self._force
        J_o = self._kin_J_o if key == self._kin_key and self._kin_J_o is not None else self.stacked(pose)
        JoT = J_o.mT
        P = solve(JoT @ J_o, JoT).mT  # J_o (J_o^T J_o)^-1: (J_o^T J_o) is symmetric
        N = self._eye_mn - P @ JoT
        self._force_key, self._force = key, ForceMatrices(J_o, P, N)
        return self._force

    def stacked(self, pose: Pose) -> np.ndarray:
        """J_o(x_o) of eq. (10) at ``pose``, mn x n (B x mn x n for a batch of planar poses)."""
        if self.task.batchable:
            pose = np.asarray(pose, dtype=float)
        J_o: np.ndarray = self.kinematics.stacked_jacobian(pose)
        return J_o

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
        projector: np.ndarray = np.eye(J_o.shape[0]) - self.pinv_transpose(J_o) @ J_o.T
        return projector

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
