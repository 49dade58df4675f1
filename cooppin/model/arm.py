"""One serial arm on Pinocchio: D_i, C_i, G_i, J_ei, dJ_ei/dt and inverse kinematics.

An :class:`Arm` is built from a URDF (a path, a shipped URDF's name, or an
example-robot-data robot), a base placement in the world, an end-effector frame
and a task space. The URDF is checked first (:mod:`cooppin.model.urdf_intake`);
Pinocchio then builds the model, which is reduced to the joints on the path
from the root to the end-effector frame (other joints, e.g. a gripper's
fingers, are locked at their neutral value) and appended onto an empty model at
the base placement, so frames and visuals follow the base. Every joint and
frame name is prefixed with the arm's name, so two copies of one URDF coexist.

For a joint state it gives the terms of the paper's eq. (1),
``D_i(q) ddq + C_i(q, dq) dq + J_ei^T F_ei + G_i(q) = tau_i + tau_di``:

- ``D`` from ``pin.crba`` (symmetric positive definite, [kg m^2]);
- ``C`` from ``pin.computeCoriolisMatrix`` (so that dD/dt - 2C is skew);
- ``G`` from ``pin.computeGeneralizedGravity`` [N m];
- ``J`` the task rows of the end-effector frame Jacobian in world-aligned axes
  (``pin.LOCAL_WORLD_ALIGNED``), so ``dx_e = J dq`` (19); and ``dJ`` its time
  derivative, so ``ddx_e = J ddq + dJ dq``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple, overload

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cooppin.errors import OptionError, URDFError
from cooppin.model import chain_model, ik
from cooppin.model.robots import RobotSource, resolve_robot
from cooppin.model.task_space import PLANAR, Pose, TaskSpace, task_space
from cooppin.model.urdf_intake import ChainInfo, read_urdf

#: Standard gravity [m/s^2] (the paper's g).
STANDARD_GRAVITY = 9.81
#: Default gravity vector in the world [m/s^2] per task space: planar arms move in
#: the x-y plane with gravity along -y (the paper's G_o = [0, m_o g, 0]); spatial
#: arms stand on the x-y plane with gravity along -z.
DEFAULT_GRAVITY = {"planar": (0.0, -STANDARD_GRAVITY, 0.0), "spatial": (0.0, 0.0, -STANDARD_GRAVITY)}


def placement(xyz: Sequence[float] = (0.0, 0.0, 0.0), rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> pin.SE3:
    """A ``pin.SE3`` from a position and roll-pitch-yaw angles (URDF convention).

    Args:
        xyz: The position [m].
        rpy: Roll, pitch and yaw [rad].

    Raises:
        OptionError: If a value is not finite.
    """
    position = np.asarray(xyz, dtype=float).reshape(3)
    angles = np.asarray(rpy, dtype=float).reshape(3)
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(angles))):
        raise OptionError(f"base placement has non-finite values: xyz={position.tolist()}, rpy={angles.tolist()}")
    return pin.SE3(pin.rpy.rpyToMatrix(angles), position)


class ArmTerms(NamedTuple):
    """Everything eq. (1) needs for one arm at one state (fresh arrays).

    Attributes:
        D: Inertia matrix D_i(q) [n_i x n_i].
        C: Coriolis matrix C_i(q, dq) [n_i x n_i].
        G: Gravity vector G_i(q) [n_i].
        J: Task Jacobian J_ei(q) [n x n_i], world-aligned.
        dJ: Its time derivative dJ_ei/dt [n x n_i].
        pose: End-effector pose in task coordinates (see the task space).
    """

    D: np.ndarray
    C: np.ndarray
    G: np.ndarray
    J: np.ndarray
    dJ: np.ndarray
    pose: Pose


class PlanarChain(NamedTuple):
    """An in-plane arm's end-effector angle, linear in its joints: ``theta(q) = theta0 + a . q``.

    Attributes:
        theta0: The end-effector angle at q = 0 [rad].
        a: Each joint's rate of turn of the end effector about the world z axis (+1 or -1 for a
            revolute joint about +z or -z, 0 for a prismatic one), the constant angular row of J_ei.
    """

    theta0: float
    a: np.ndarray


class Arm:
    """A serial arm whose end effector works in a task space (n_i >= n joints: J_ei is n x n_i).

    Args:
        robot: A URDF path, the name of a shipped URDF (``"planar_3r"``) or of an
            example-robot-data robot (``"ur5"``).
        ee_frame: End-effector frame (a link or fixed joint of the URDF); when
            omitted, the known robot's default, else the URDF's only tip link.
        task: ``"planar"`` (x, y, rotation about z) or ``"spatial"`` (6-D), or a
            :class:`~cooppin.model.task_space.TaskSpace`.
        base: Placement of the URDF's root link in the world.
        name: Prefix of every joint, frame and geometry name (``"arm1"``).
        gravity: Gravity vector in the world [m/s^2]; :data:`DEFAULT_GRAVITY`
            of the task space when omitted.
        robots_dir: Override of example-robot-data's ``robots`` folder.
        mass_scale, inertia_scale, com_scale: Factors on every link's mass, its
            rotational inertia about the centre of mass, and the centre of
            mass's position in the link frame (to model a plant that differs
            from the nominal URDF; 1 keeps the URDF's values).
        root: The link the chain starts at (None: the URDF's root). Every joint
            off the chain from ``root`` to ``ee_frame`` (a torso, a head, the
            other arm of a dual-arm robot, a gripper's fingers) is locked
            (``pin.buildReducedModel``); ``base`` still places the URDF's root.
        locked: URDF joint name -> position [rad or m] of locked joints (the
            others stay at their neutral value).

    Attributes:
        planar_chain: For an arm in an in-plane task space, its :class:`PlanarChain` (the
            end-effector angle as a linear function of q); None otherwise.
        planar_3r: For a planar 3R chain, its geometry for the closed-form IK
            (:class:`~cooppin.model.ik.Planar3R`); None otherwise.

    Raises:
        URDFError: If the URDF is missing, malformed, unsafe, or does not
            describe an arm with enough joints for the task space.
    """

    def __init__(
        self,
        robot: str | Path,
        ee_frame: str | None = None,
        task: str | TaskSpace = PLANAR,
        base: pin.SE3 | None = None,
        name: str = "arm",
        gravity: Sequence[float] | None = None,
        robots_dir: str | Path | None = None,
        mass_scale: float = 1.0,
        inertia_scale: float = 1.0,
        com_scale: float = 1.0,
        root: str | None = None,
        locked: Mapping[str, float] | None = None,
    ) -> None:
        self.task: TaskSpace = task_space(task)
        self.source: RobotSource = resolve_robot(robot, robots_dir)
        frame = ee_frame if ee_frame is not None else self.source.default_ee_frame
        self.info: ChainInfo = read_urdf(self.source.urdf, frame, self.task.dim, root=root)
        self.root = root
        self.locked = {str(k): float(v) for k, v in (locked or {}).items()}
        frame = self.info.ee_frame
        self.name = str(name)
        self.prefix = f"{self.name}:"
        self.base = pin.SE3.Identity() if base is None else pin.SE3(base)
        self._full_model, self._locked = chain_model.build_full(self.source, self.info, self.locked, self.name)
        self.model = chain_model.place(chain_model.reduce(self._full_model, self._locked, self.locked), self.prefix,
                                       self.base)
        chain_model.scale_inertias(self.model, mass_scale, inertia_scale, com_scale)
        g = DEFAULT_GRAVITY[self.task.name] if gravity is None else gravity
        self.gravity_vector = np.asarray(g, dtype=float).reshape(3)
        if not np.all(np.isfinite(self.gravity_vector)):
            raise OptionError(f"gravity {self.gravity_vector.tolist()} is not finite")
        self.model.gravity = pin.Motion(self.gravity_vector, np.zeros(3))
        self.data = self.model.createData()
        self.ee_frame = frame
        self.ee_frame_id = self.model.getFrameId(self.prefix + frame)
        self.dof = self.model.nv
        if self.model.nq != self.model.nv or self.dof != self.info.dof:
            raise URDFError(
                self.source.urdf,
                f"Pinocchio built nq={self.model.nq}, nv={self.model.nv} for the chain; "
                f"expected {self.info.dof} one-DOF joints",
            )
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        self._rows = np.array(self.task.rows)
        self._jac_key: bytes | None = None
        self._jac = np.zeros((self.task.dim, self.dof))
        self.planar_chain: PlanarChain | None = None
        self.planar_3r: ik.Planar3R | None = None
        self.task.check_arm(self)
        if self.task.in_plane:
            self._planar_kinematics()
        self._check_mass_matrix()

    # ------------------------------------------------------------------ build
    def locked_configuration(self, full: pin.Model) -> np.ndarray:
        """The configuration of ``full`` (the whole robot's model) the locked joints are held at.

        Neutral, then :attr:`locked`.
        """
        return chain_model.locked_configuration(full, self.locked)

    def visual_model(self, static: bool = True, hide_joints: Sequence[str] = ()) -> pin.GeometryModel:
        """The URDF's visual geometry, reduced and placed like :attr:`model`.

        Built on demand (meshes load slowly); geometry names carry the prefix.

        Args:
            static: Keep the bodies this arm's joints do not move (its base, and
                the rest of the robot it is locked to), drawn where they are locked.
            hide_joints: URDF joint names whose bodies are left out (those of another
                arm of the same robot, which draws them itself).
        """
        return chain_model.visual_model(self.source, self.info, self._locked, self.locked, self.prefix, self.base,
                                        static, hide_joints)

    def _planar_kinematics(self) -> None:
        """The in-plane shortcuts: the end-effector angle theta(q) = theta0 + a q, and a 3R chain's closed-form IK."""
        q0 = np.zeros(self.dof)
        pin.forwardKinematics(self.model, self.data, q0)
        pin.updateFramePlacements(self.model, self.data)
        rot = self.data.oMf[self.ee_frame_id].rotation
        pin.computeJointJacobians(self.model, self.data, q0)
        J6 = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        # For a planar chain the angular z row is constant: theta(q) = theta0 + a q.
        a = np.array(J6[5], dtype=float)
        theta0 = float(np.arctan2(rot[1, 0], rot[0, 0]))
        self.planar_chain = PlanarChain(theta0=theta0, a=a)
        types = [j.type for j in self.info.actuated_joints]
        if self.dof == 3 and types == ["revolute"] * 3:
            o = [self.data.oMi[k].translation[:2].copy() for k in range(1, 4)]
            o.append(self.data.oMf[self.ee_frame_id].translation[:2].copy())
            vec = [o[k + 1] - o[k] for k in range(3)]
            lengths = np.array([np.hypot(*v) for v in vec])
            if np.all(lengths > 1e-9):
                self.planar_3r = ik.Planar3R(
                    origin=o[0],
                    lengths=lengths,
                    phi=np.array([np.arctan2(v[1], v[0]) for v in vec]),
                    signs=np.sign(a),
                    theta0=theta0,
                )

    def _check_mass_matrix(self) -> None:
        q = 0.5 * (np.clip(self.lower, -np.pi, np.pi) + np.clip(self.upper, -np.pi, np.pi))
        D = pin.crba(self.model, self.data, q)
        eig = np.linalg.eigvalsh(0.5 * (D + D.T))
        if not np.all(np.isfinite(eig)) or eig[0] <= 1e-12 * max(1.0, eig[-1]):
            raise URDFError(
                self.source.urdf,
                f"the chain's mass matrix is not positive definite (smallest eigenvalue {eig[0]:.3g}): "
                "some moving link has no mass or inertia",
            )

    # -------------------------------------------------------------- dynamics
    @overload
    def check_state(self, q: ArrayLike) -> tuple[np.ndarray, None]: ...
    @overload
    def check_state(self, q: ArrayLike, dq: ArrayLike) -> tuple[np.ndarray, np.ndarray]: ...
    @overload
    def check_state(self, q: ArrayLike, dq: ArrayLike | None) -> tuple[np.ndarray, np.ndarray | None]: ...

    def check_state(self, q: ArrayLike, dq: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """A joint state as float64 arrays of this arm's size (arrays that already are pass through).

        Args:
            q: Joint positions, ``dof`` values [rad or m].
            dq: Joint velocities, ``dof`` values [rad/s or m/s], or None.

        Returns:
            (q, dq), dq None when not given.

        Raises:
            OptionError: Naming the arm, if either has the wrong shape.
        """
        if type(q) is not np.ndarray or q.dtype != np.float64:
            q = np.asarray(q, dtype=float)
        if q.shape != (self.dof,):
            raise OptionError(f"{self.name}: q has shape {q.shape}, expected ({self.dof},)")
        if dq is not None:
            if type(dq) is not np.ndarray or dq.dtype != np.float64:
                dq = np.asarray(dq, dtype=float)
            if dq.shape != (self.dof,):
                raise OptionError(f"{self.name}: dq has shape {dq.shape}, expected ({self.dof},)")
        return q, dq

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """D_i(q) of eq. (1) [kg m^2, kg], from ``pin.crba`` (full symmetric), at joint positions ``q``."""
        qa, _ = self.check_state(q)
        D: np.ndarray = pin.crba(self.model, self.data, qa).copy()
        return D

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """C_i(q, dq) of eq. (1), Pinocchio's Coriolis matrix (dD/dt - 2C skew), at the state ``q``, ``dq``."""
        qa, dqa = self.check_state(q, dq)
        C: np.ndarray = pin.computeCoriolisMatrix(self.model, self.data, qa, dqa).copy()
        return C

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """G_i(q) of eq. (1) [N m, N], the gradient of the potential energy, at joint positions ``q``."""
        qa, _ = self.check_state(q)
        G: np.ndarray = pin.computeGeneralizedGravity(self.model, self.data, qa).copy()
        return G

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """J_ei(q) of eq. (19) at joint positions ``q``: task rows of the world-aligned frame Jacobian.

        The Jacobian of the latest :meth:`terms` or :meth:`jacobian` call is
        reused when q is the same.
        """
        qa, _ = self.check_state(q)
        key = qa.tobytes()
        if key == self._jac_key:
            return self._jac.copy()
        pin.computeJointJacobians(self.model, self.data, qa)
        pin.updateFramePlacements(self.model, self.data)
        J6 = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        J: np.ndarray = J6.take(self._rows, axis=0)
        self._jac_key, self._jac = key, J
        return J.copy()

    def jacobian_dot(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """dJ_ei/dt at the state ``q``, ``dq``, so that ddx_e = J ddq + dJ dq."""
        return self.terms(q, dq).dJ

    def pose(self, q: ArrayLike) -> Pose:
        """End-effector pose in task coordinates at joint positions ``q``.

        Planar: ``[x, y, theta]`` [m, m, rad] with theta continuous in q.
        Spatial: a ``pin.SE3`` (world placement of the end-effector frame).
        """
        qa, _ = self.check_state(q)
        pin.framesForwardKinematics(self.model, self.data, qa)
        return self._pose_from_data(qa)

    def _pose_from_data(self, q: np.ndarray) -> Pose:
        oMf = self.data.oMf[self.ee_frame_id]
        chain = self.planar_chain
        if chain is not None:
            p = oMf.translation
            return np.array([p[0], p[1], chain.theta0 + chain.a @ q])
        return pin.SE3(oMf)

    def joint_origins(self, q: ArrayLike) -> np.ndarray:
        """World positions of the joints' origins at joint positions ``q``, root first (dof x 3) [m]."""
        qa, _ = self.check_state(q)
        pin.forwardKinematics(self.model, self.data, qa)
        return np.array([self.data.oMi[k].translation for k in range(1, self.model.njoints)])

    def placement_of_ee(self, q: ArrayLike) -> pin.SE3:
        """World placement of the end-effector frame at joint positions ``q``."""
        qa, _ = self.check_state(q)
        pin.framesForwardKinematics(self.model, self.data, qa)
        return pin.SE3(self.data.oMf[self.ee_frame_id])

    def terms(self, q: ArrayLike, dq: ArrayLike) -> ArmTerms:
        """D, C, G, J, dJ/dt and the pose at the state ``q``, ``dq``, in one pass."""
        qa, dqa = self.check_state(q, dq)
        return self._terms(qa, dqa)

    def _terms(self, q: np.ndarray, dq: np.ndarray) -> ArmTerms:
        """:meth:`terms` without argument checks (float64 arrays of the right size)."""
        model, data = self.model, self.data
        D = pin.crba(model, data, q).copy()
        C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        fid, ref = self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(model, data, fid, ref).take(self._rows, axis=0)
        dJ = pin.getFrameJacobianTimeVariation(model, data, fid, ref).take(self._rows, axis=0)
        self._jac_key, self._jac = q.tobytes(), J
        return ArmTerms(D=D, C=C, G=G, J=J.copy(), dJ=dJ, pose=self._pose_from_data(q))

    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        """Kinetic energy 1/2 dq^T D dq [J] at the state ``q``, ``dq``."""
        qa, dqa = self.check_state(q, dq)
        return float(pin.computeKineticEnergy(self.model, self.data, qa, dqa))

    def potential_energy(self, q: ArrayLike) -> float:
        """Gravitational potential energy [J] (zero at the world origin's height) at joint positions ``q``."""
        qa, _ = self.check_state(q)
        return float(pin.computePotentialEnergy(self.model, self.data, qa))

    # ------------------------------------------------------------------- IK
    @property
    def has_closed_form_ik(self) -> bool:
        """True for a planar 3R chain (solved in closed form)."""
        return self.planar_3r is not None

    def elbow_branch(self, q: ArrayLike) -> int:
        """Elbow branch of a planar 3R state ``q``: +1 if link 2 turns counter-clockwise from link 1, else -1."""
        p3r = self.planar_3r
        if p3r is None:
            raise OptionError(f"{self.name}: elbow branches exist only for planar 3R arms")
        qa, _ = self.check_state(q)
        beta = p3r.signs[1] * qa[1] + p3r.phi[1] - p3r.phi[0]
        return 1 if np.sin(beta) >= 0.0 else -1

    def ik(self, pose: Pose, seed: ArrayLike | None = None, branch: int | str | None = None, tol: float = 1e-10,
           max_iter: int = 200, rest: ArrayLike | None = None) -> np.ndarray:
        """Joint angles that put the end effector at ``pose``: :func:`cooppin.model.ik.solve`.

        ``seed``, ``branch``, ``tol`` and ``max_iter`` are that function's; ``rest``: the posture a
        redundant arm's IK settles toward (default: ``seed``, else the joint-limit centres).

        Raises:
            KinematicsError: If the pose is out of reach or the iteration does not converge.
        """
        return ik.solve(self, pose, seed, branch, tol, max_iter, rest)

    def closed_form_ik(self, pose: np.ndarray, seed: np.ndarray | None = None,
                       branch: int | str | None = None) -> np.ndarray:
        """The closed-form planar 3R solution for one pose (3) or a batch (B x 3).

        Without the residual check: :func:`cooppin.model.ik.closed_form`, whose ``seed`` and
        ``branch`` these are.
        """
        return ik.closed_form(self, pose, seed, branch)

    def closed_form_ik_floats(self, pose: Sequence[float], seed: Sequence[float] | None,
                              sign: int | None) -> tuple[float, float, float]:
        """:meth:`closed_form_ik` for one pose, in Python floats.

        See :func:`cooppin.model.ik.closed_form_floats`, whose ``seed`` and ``sign`` these are.
        """
        return ik.closed_form_floats(self, pose, seed, sign)

    def __repr__(self) -> str:
        return (
            f"Arm(name={self.name!r}, urdf={str(self.source.urdf)!r}, ee_frame={self.ee_frame!r}, "
            f"task={self.task.name!r}, dof={self.dof})"
        )
