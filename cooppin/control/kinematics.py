"""What a controller knows of the system without a model: the arms' kinematics and the grasps.

The paper's controllers use J_ei(q_i), J_o(x_o) and the force split of eqs.
(12)-(13) (its Assumption 3), never D, C, G or the disturbance.
:class:`Kinematics` exposes exactly that from a (nominal)
:class:`~cooppin.system.cooperative.CooperativeSystem`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cooppin.model.task_space import Pose
from cooppin.system.cooperative import CooperativeSystem


class Kinematics:
    """The kinematic knowledge a controller has: J_ei(q_i), J_o(x_o) and the force split.

    Args:
        system: The (nominal) cooperative system whose kinematics the controller knows.

    Attributes:
        grasps: The grasp layer (J_o, (J_o^T)^+, the null-space projector).
        task: The task space.
        n: Task dimension; ``m`` the number of arms; ``N`` the joints in all.
        dofs: Joints per arm; ``slices`` each arm's part of a stacked joint vector.
    """

    def __init__(self, system: CooperativeSystem) -> None:
        self._arms = system.arms
        self._stack = system.stack
        self.grasps = system.grasps
        self.task = system.task
        self.n, self.m, self.N = system.n, system.m, system.N
        self.dofs = system.dofs
        self.slices = system.joint_slices

    def arm_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """J_ei(q_i) for every arm at the stacked joint positions ``q`` (world-aligned task rows), eq. (19)."""
        return [arm.jacobian(q[sl]) for arm, sl in zip(self._arms, self.slices)]

    def joint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_e = blockdiag(J_ei(q_i)) of eq. (3), mn x N (B x mn x N for a batch of q)."""
        return self._stack.jacobian(q)

    def grasp_matrix(self, pose: Pose) -> np.ndarray:
        """J_o(x_o) at x_o = ``pose``, eq. (10)."""
        return self.grasps.stacked(pose)

    def joint_transpose(self, jacobians: Sequence[np.ndarray], wrenches: np.ndarray) -> np.ndarray:
        """J_e^T F for block-diagonal J_e, eq. (34): stacked torques (N).

        Args:
            jacobians: The J_ei, as :meth:`arm_jacobians` gives them.
            wrenches: F, stacked over the grasps (mn).
        """
        n = self.n
        return np.concatenate([J.T @ wrenches[i * n : (i + 1) * n] for i, J in enumerate(jacobians)])
