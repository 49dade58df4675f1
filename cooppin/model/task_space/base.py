"""The task-space interface: everything that differs between task spaces, in one place.

A task space selects rows of Pinocchio's 6-D frame Jacobian in the
world-aligned frame (``pin.LOCAL_WORLD_ALIGNED``: linear velocity of the frame
origin first, angular velocity last) and says how poses are written,
subtracted and advanced. It also holds the rigid-body formulas whose form
depends on it, so that no layer above asks which task space it is in:

- the grasp kinematics of eqs. (10), (20), (93): a :class:`GraspSet` made by
  :meth:`TaskSpace.grasp_set`;
- the payload's D_o, C_o, G_o of eqs. (9), (92);
- the gaps between poses that the plants report as the closure violation;
- what a scenario may say in this task space: the form of the payload's inertia
  and of a grasp rotation, and which arms can work in it;
- how figures label its coordinates.

A new task space is one subclass in this folder, registered in ``__init__``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from cooppin.model.arm import Arm

#: A payload pose x_o in some task space: planar, the 3-vector (x, y, theta) (a
#: batch: B x 3); spatial, a ``pin.SE3`` (a batch: a list of them). Pinocchio has no type
#: information, so ``pin.SE3`` is ``Any`` to a type checker and already admits such a list;
#: naming ``list[pin.SE3]`` besides would only make every array operation on a planar pose
#: a type error.
Pose: TypeAlias = "np.ndarray | pin.SE3"
#: A grasp's rotation in the form :class:`~cooppin.system.grasp.Grasp` takes (see
#: :meth:`TaskSpace.grasp_rotation`): planar, the angle about z; spatial, roll-pitch-yaw.
GraspRotation: TypeAlias = "float | Sequence[float]"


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
    def difference(self, target: Pose, current: Pose) -> np.ndarray:
        """``target - current`` as an n-vector in world-aligned axes [m, rad]."""

    @abstractmethod
    def integrate(self, pose: Pose, delta: np.ndarray) -> Pose:
        """The pose reached from ``pose`` by the world-aligned displacement ``delta``."""

    @abstractmethod
    def to_vector(self, pose: Pose) -> np.ndarray:
        """The task coordinates of ``pose`` as an n-vector, for records and JSON."""

    @abstractmethod
    def from_vector(self, vector: ArrayLike) -> Pose:
        """The pose whose task coordinates are ``vector``: the inverse of :meth:`to_vector`."""

    #: Number of coordinates used to integrate a pose (3 planar; 7 spatial:
    #: position and a unit quaternion x, y, z, w).
    coord_dim: int

    @abstractmethod
    def to_coords(self, pose: Pose) -> np.ndarray:
        """Integration coordinates of ``pose``."""

    @abstractmethod
    def from_coords(self, coords: ArrayLike) -> Pose:
        """The pose of integration coordinates ``coords`` (a quaternion is normalised)."""

    @abstractmethod
    def coords_rate(self, coords: ArrayLike, velocity: np.ndarray) -> np.ndarray:
        """Time derivative of the integration coordinates ``coords`` for a world-aligned task ``velocity``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    #: Numbers of position and of angle coordinates of a task vector (positions first).
    position_dims: int
    angle_dims: int
    #: True when the payload's D_o is constant and C_o zero (a body turning about one fixed axis).
    payload_dynamics_constant: bool
    #: True when every pose lies in the world's x-y plane: viewers draw the scene from above, figures need no
    #: path projections out of the plane nor a 3-D orientation error, and an arm's end-effector angle is linear in q.
    in_plane: bool
    #: Per task coordinate, for figures: (symbol, unit, wrench symbol with ``%s`` for the grasp, wrench unit),
    #: in matplotlib's mathtext.
    coordinate_labels: tuple[tuple[str, str, str, str], ...]
    #: How a scenario file writes the payload's rotational inertia: None for one number, else the lengths
    #: its list may have (read by :meth:`inertia_from_values`).
    inertia_sizes: tuple[int, ...] | None

    # ------------------------------------------------------------ scenario checks
    @abstractmethod
    def check_arm(self, arm: Arm) -> None:
        """Refuse an arm that cannot work in this task space.

        Raises:
            URDFError: Naming the arm's URDF and what is wrong with it.
        """

    @abstractmethod
    def grasp_rotation(self, rpy: Sequence[float]) -> GraspRotation:
        """A grasp's rotation in the form :class:`~cooppin.system.grasp.Grasp` takes, from roll-pitch-yaw ``rpy`` [rad].

        Raises:
            ValueError: If this task space cannot hold such a grasp (the message says why).
        """

    def inertia_from_values(self, values: Sequence[float]) -> float | tuple[Any, ...]:
        """The payload's inertia from the numbers ``values`` a scenario file lists (see :attr:`inertia_sizes`).

        Raises:
            ValueError: If they cannot be an inertia (the message follows the key's name).
        """
        return tuple(values)

    # ------------------------------------------------------------ payload (9), (92)
    @abstractmethod
    def payload_inertia(self, inertia: object) -> float | np.ndarray:
        """The payload's rotational inertia ``inertia`` in this task space's form, validated.

        ``inertia`` is what a scenario or a caller gives (one number, principal moments, a matrix):
        anything, since telling whether it is an inertia is this method's job.

        Raises:
            ValueError: If it is not a valid inertia (the caller names the source).
        """

    @abstractmethod
    def payload_mass_matrix(self, mass: float, inertia: Any, pose: Pose | None) -> np.ndarray:
        """D_o(x_o) of eqs. (9), (92).

        Args:
            mass: The payload's mass m_o [kg].
            inertia: Its rotational inertia, as :meth:`payload_inertia` gives it.
            pose: The payload's pose x_o (may be None when :attr:`payload_dynamics_constant`).
        """

    @abstractmethod
    def payload_coriolis(self, inertia: Any, pose: Pose, velocity: np.ndarray) -> np.ndarray:
        """C_o(x_o, dx_o) of eq. (9).

        Args:
            inertia: The payload's rotational inertia, as :meth:`payload_inertia` gives it.
            pose: Its pose x_o.
            velocity: Its task velocity dx_o (world-aligned).
        """

    @abstractmethod
    def payload_weight(self, mass: float, gravity: np.ndarray) -> np.ndarray:
        """G_o of eqs. (9), (92): the weight's generalized force, on the left side.

        Args:
            mass: The payload's mass [kg].
            gravity: The gravity vector in the world [m/s^2].
        """

    @abstractmethod
    def force_vector(self, wrench: np.ndarray) -> np.ndarray:
        """The force part of task-space wrenches ``wrench`` (... x n) as world 3-vectors [N]."""

    @abstractmethod
    def position(self, pose: Pose) -> np.ndarray:
        """The position of ``pose`` in the world (2 planar coordinates, or 3) [m]."""

    @abstractmethod
    def payload_joint(self) -> pin.JointModel:
        """The payload's joint in one Pinocchio model of the closed chain.

        Its configuration is the pose's integration coordinates (:meth:`to_coords`), its velocity
        the task velocity, but for an angular velocity in the payload's own axes where
        :meth:`body_rotation` says so.
        """

    def body_rotation(self, pose: Pose) -> np.ndarray | None:
        """The rotation that takes :meth:`payload_joint`'s angular velocity to world axes, at ``pose``.

        None when it is in world axes already: the joint's velocity is then the task velocity itself.
        """
        return None

    # --------------------------------------------------------------- grasps, closure
    @abstractmethod
    def grasp_set(self, offsets: Sequence[np.ndarray], rotations: Sequence[np.ndarray]) -> GraspSet:
        """The grasp kinematics of grippers held on the payload.

        Args:
            offsets: Where each gripper holds the payload, 3-vectors in the payload frame [m].
            rotations: Each gripper frame's orientation in the payload frame, roll-pitch-yaw 3-vectors [rad].

        Raises:
            ValueError: If a grasp cannot be expressed in this task space.
        """

    @abstractmethod
    def closure_gaps(self, current: Pose, targets: Pose) -> np.ndarray:
        """``current - target`` for each gripper, stacked (mn; B x mn for a batch).

        ``current`` are the end-effector poses, ``targets`` their grasp poses (as
        :meth:`GraspSet.kinematics` gives them).
        """

    @abstractmethod
    def pose_key(self, pose: Pose) -> tuple[Any, ...]:
        """A hashable key of ``pose`` (or of a batch of poses), for caches keyed on value."""


class GraspSet(ABC):
    """The m grasps of one payload, in one task space: eqs. (10), (20), (93).

    With ``p_i = R(x_o) r_i`` the lever arm in world axes, ``dx_ei = J_oi(x_o) dx_o``.
    """

    m: int

    @abstractmethod
    def lever_arms(self, pose: Pose) -> list[np.ndarray]:
        """p_i = R(x_o) r_i at the payload ``pose``, each grasp point relative to the payload centre, world axes [m]."""

    @abstractmethod
    def gripper_poses(self, pose: Pose) -> list[Pose]:
        """Pose of every gripper's end-effector frame when the payload is at ``pose``."""

    @abstractmethod
    def payload_pose_from_gripper(self, i: int, gripper_pose: Pose) -> Pose:
        """The payload pose implied by gripper ``i``'s pose ``gripper_pose`` (inverse of :meth:`gripper_poses`)."""

    @abstractmethod
    def jacobians(self, pose: Pose) -> list[np.ndarray]:
        """J_oi(x_o) of eqs. (20), (93) at the payload ``pose``, one n x n matrix per grasp."""

    @abstractmethod
    def jacobian_derivatives(self, pose: Pose, velocity: np.ndarray) -> list[np.ndarray]:
        """dJ_oi/dt at the payload ``pose`` x_o and ``velocity`` dx_o."""

    def stacked_jacobian(self, pose: Pose) -> np.ndarray:
        """J_o of eq. (10) at the payload ``pose``, mn x n: the :meth:`jacobians` stacked."""
        return np.concatenate(self.jacobians(pose))

    @abstractmethod
    def kinematics(self, pose: Pose, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, Pose | list[Pose]]:
        """(J_o, dJ_o/dt, gripper poses) at the payload ``pose`` and ``velocity``, in one pass (the hot path).

        J_o of eq. (10) and its time derivative, mn x n each, and the gripper poses (for
        :meth:`TaskSpace.closure_gaps`).
        """
