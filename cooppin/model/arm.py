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

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError, URDFError
from cooppin.model import ik
from cooppin.model.robots import RobotSource, resolve_robot
from cooppin.model.task_space import PLANAR, TaskSpace, task_space
from cooppin.model.urdf_intake import ChainInfo, read_urdf

#: Standard gravity [m/s^2] (the paper's g).
STANDARD_GRAVITY = 9.81
#: Default gravity vector in the world [m/s^2] per task space: planar arms move in
#: the x-y plane with gravity along -y (the paper's G_o = [0, m_o g, 0]); spatial
#: arms stand on the x-y plane with gravity along -z.
DEFAULT_GRAVITY = {"planar": (0.0, -STANDARD_GRAVITY, 0.0), "spatial": (0.0, 0.0, -STANDARD_GRAVITY)}


def placement(xyz: Sequence[float] = (0.0, 0.0, 0.0), rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> pin.SE3:
    """A ``pin.SE3`` from a position [m] and roll-pitch-yaw angles [rad] (URDF convention)."""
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
    pose: object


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
    ):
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
        self._full_model, self._locked = self._build_full()
        self.model = self._place(self._reduce(self._full_model))
        self._scale_inertias(mass_scale, inertia_scale, com_scale)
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
        self._planar_a: np.ndarray | None = None
        self._planar_theta0 = 0.0
        self._p3r: ik.Planar3R | None = None
        self._p3r_floats: tuple[float, ...] | None = None  # the same, as Python floats, for one-pose IK
        self.task.check_arm(self)
        if self.task.in_plane:
            self._planar_kinematics()
        self._check_mass_matrix()

    # ------------------------------------------------------------------ build
    def _build_full(self) -> tuple[pin.Model, list[int]]:
        try:
            full = pin.buildModelFromUrdf(str(self.source.urdf))
        except Exception as exc:  # Pinocchio raises RuntimeError/ValueError variants
            raise URDFError(self.source.urdf, f"Pinocchio could not build the model: {exc}") from None
        chain = {j.name for j in self.info.actuated_joints}
        locked = [i for i in range(1, full.njoints) if full.names[i] not in chain]
        names = list(full.names)
        for name in self.locked:
            if name in chain:
                raise OptionError(f"{self.name}: joint {name!r} is on the arm's chain and cannot be locked")
            if name not in names:
                others = ", ".join(full.names[i] for i in locked) or "none"
                raise OptionError(f"{self.name}: no joint {name!r} to lock in {self.source.urdf}; "
                                  f"locked joints: {others}")
            if full.joints[names.index(name)].nq != 1:
                raise OptionError(f"{self.name}: joint {name!r} is not a one-DOF joint; it cannot be set")
        return full, locked

    def locked_configuration(self, full: pin.Model) -> np.ndarray:
        """The full model's configuration the locked joints are held at: neutral, then :attr:`locked`."""
        q = pin.neutral(full)
        names = list(full.names)
        for name, value in self.locked.items():
            q[full.joints[names.index(name)].idx_q] = value
        return q

    def _reduce(self, full: pin.Model) -> pin.Model:
        if not self._locked:
            return full
        return pin.buildReducedModel(full, self._locked, self.locked_configuration(full))

    def _scale_inertias(self, mass: float, inertia: float, com: float) -> None:
        for name, value in (("mass", mass), ("inertia", inertia), ("centre-of-mass", com)):
            if not (math.isfinite(value) and value > 0):
                raise OptionError(f"link {name} scale must be a finite number > 0, got {value!r}")
        if mass == inertia == com == 1.0:
            return
        for i in range(1, self.model.njoints):
            I = self.model.inertias[i]  # noqa: E741 - the paper's symbol
            self.model.inertias[i] = pin.Inertia(I.mass * mass, I.lever * com, I.inertia * inertia)

    def _prefix_names(self, model: pin.Model) -> None:
        """Prefix every joint and frame name (in place) so copies of one URDF coexist."""
        for i in range(1, model.njoints):
            model.names[i] = self.prefix + model.names[i]
        for i in range(len(model.frames)):
            frame = model.frames[i]
            if frame.name != "universe":
                frame.name = self.prefix + frame.name
                model.frames[i] = frame

    def _place(self, model: pin.Model) -> pin.Model:
        self._prefix_names(model)
        return pin.appendModel(pin.Model(), model, 0, self.base)

    def visual_model(self, static: bool = True, hide_joints: Sequence[str] = ()) -> pin.GeometryModel:
        """The URDF's visual geometry, reduced and placed like :attr:`model`.

        Built on demand (meshes load slowly); geometry names carry the prefix.

        Args:
            static: Keep the bodies this arm's joints do not move (its base, and
                the rest of the robot it is locked to), drawn where they are locked.
            hide_joints: URDF joint names whose bodies are left out (those of another
                arm of the same robot, which draws them itself).
        """
        dirs = [str(p) for p in self.source.package_dirs]
        full = pin.buildModelFromUrdf(str(self.source.urdf))
        geom = pin.buildGeomFromUrdf(full, str(self.source.urdf), pin.VISUAL, package_dirs=dirs)
        if not static or hide_joints:
            chain = {full.getJointId(j.name) for j in self.info.actuated_joints}
            hidden = {full.getJointId(name) for name in hide_joints if full.existJointName(name)}
            kept = pin.GeometryModel()
            for obj in geom.geometryObjects:
                support = set(full.supports[obj.parentJoint])
                if (support & hidden) or (not static and not support & chain):
                    continue
                kept.addGeometryObject(obj)
            geom = kept
        if self._locked:
            full, geom = pin.buildReducedModel(full, geom, self._locked, self.locked_configuration(full))
        self._prefix_names(full)
        for obj in geom.geometryObjects:
            obj.name = self.prefix + obj.name
        _, placed = pin.appendModel(pin.Model(), full, pin.GeometryModel(), geom, 0, self.base)
        return placed

    def _planar_kinematics(self) -> None:
        """The in-plane shortcuts: the end-effector angle theta(q) = theta0 + a q, and a 3R chain's closed-form IK."""
        q0 = np.zeros(self.dof)
        pin.forwardKinematics(self.model, self.data, q0)
        pin.updateFramePlacements(self.model, self.data)
        rot = self.data.oMf[self.ee_frame_id].rotation
        pin.computeJointJacobians(self.model, self.data, q0)
        J6 = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        # For a planar chain the angular z row is constant: theta(q) = theta0 + a q.
        self._planar_a = np.array(J6[5], dtype=float)
        self._planar_theta0 = float(np.arctan2(rot[1, 0], rot[0, 0]))
        types = [j.type for j in self.info.actuated_joints]
        if self.dof == 3 and types == ["revolute"] * 3:
            o = [self.data.oMi[k].translation[:2].copy() for k in range(1, 4)]
            o.append(self.data.oMf[self.ee_frame_id].translation[:2].copy())
            vec = [o[k + 1] - o[k] for k in range(3)]
            lengths = np.array([np.hypot(*v) for v in vec])
            if np.all(lengths > 1e-9):
                self._p3r = ik.Planar3R(
                    origin=o[0],
                    lengths=lengths,
                    phi=np.array([np.arctan2(v[1], v[0]) for v in vec]),
                    signs=np.sign(self._planar_a),
                )
                self._p3r_floats = self._p3r.floats()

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
    def _check_state(self, q, dq=None) -> tuple[np.ndarray, np.ndarray | None]:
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

    def mass_matrix(self, q) -> np.ndarray:
        """D_i(q) of eq. (1) [kg m^2, kg], from ``pin.crba`` (full symmetric)."""
        q, _ = self._check_state(q)
        return pin.crba(self.model, self.data, q).copy()

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C_i(q, dq) of eq. (1), Pinocchio's Coriolis matrix (dD/dt - 2C skew)."""
        q, dq = self._check_state(q, dq)
        return pin.computeCoriolisMatrix(self.model, self.data, q, dq).copy()

    def gravity(self, q) -> np.ndarray:
        """G_i(q) of eq. (1) [N m, N], the gradient of the potential energy."""
        q, _ = self._check_state(q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def jacobian(self, q) -> np.ndarray:
        """J_ei(q) of eq. (19): task rows of the world-aligned frame Jacobian.

        The Jacobian of the latest :meth:`terms` or :meth:`jacobian` call is
        reused when q is the same.
        """
        q, _ = self._check_state(q)
        key = q.tobytes()
        if key == self._jac_key:
            return self._jac.copy()
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J6 = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        J = J6.take(self._rows, axis=0)
        self._jac_key, self._jac = key, J
        return J.copy()

    def jacobian_dot(self, q, dq) -> np.ndarray:
        """dJ_ei/dt at (q, dq), so that ddx_e = J ddq + dJ dq."""
        return self.terms(q, dq).dJ

    def pose(self, q):
        """End-effector pose in task coordinates.

        Planar: ``[x, y, theta]`` [m, m, rad] with theta continuous in q.
        Spatial: a ``pin.SE3`` (world placement of the end-effector frame).
        """
        q, _ = self._check_state(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self._pose_from_data(q)

    def _pose_from_data(self, q: np.ndarray):
        oMf = self.data.oMf[self.ee_frame_id]
        if self._planar_a is not None:
            p = oMf.translation
            return np.array([p[0], p[1], self._planar_theta0 + self._planar_a @ q])
        return pin.SE3(oMf)

    def joint_origins(self, q) -> np.ndarray:
        """World positions of the joints' origins, root first (dof x 3) [m]."""
        q, _ = self._check_state(q)
        pin.forwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMi[k].translation for k in range(1, self.model.njoints)])

    def placement_of_ee(self, q) -> pin.SE3:
        """World placement of the end-effector frame."""
        q, _ = self._check_state(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.ee_frame_id])

    def terms(self, q, dq) -> ArmTerms:
        """D, C, G, J, dJ/dt and the pose at one state, in one pass."""
        q, dq = self._check_state(q, dq)
        return self._terms(q, dq)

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

    def kinetic_energy(self, q, dq) -> float:
        """Kinetic energy 1/2 dq^T D dq [J]."""
        q, dq = self._check_state(q, dq)
        return float(pin.computeKineticEnergy(self.model, self.data, q, dq))

    def potential_energy(self, q) -> float:
        """Gravitational potential energy [J] (zero at the world origin's height)."""
        q, _ = self._check_state(q)
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    # ------------------------------------------------------------------- IK
    @property
    def has_closed_form_ik(self) -> bool:
        """True for a planar 3R chain (solved in closed form)."""
        return self._p3r is not None

    def elbow_branch(self, q) -> int:
        """Elbow branch of a planar 3R state: +1 if link 2 turns counter-clockwise from link 1."""
        if self._p3r is None:
            raise OptionError(f"{self.name}: elbow branches exist only for planar 3R arms")
        q, _ = self._check_state(q)
        beta = self._p3r.signs[1] * q[1] + self._p3r.phi[1] - self._p3r.phi[0]
        return 1 if np.sin(beta) >= 0.0 else -1

    def ik(self, pose, seed=None, branch: int | str | None = None, tol: float = 1e-10,
           max_iter: int = 200, rest=None) -> np.ndarray:
        """Joint angles that put the end effector at ``pose`` (see :func:`cooppin.model.ik.solve`).

        ``rest``: the posture a redundant arm's IK settles toward (default: ``seed``, else the
        joint-limit centres).

        Raises:
            KinematicsError: If the pose is out of reach or the iteration does not converge.
        """
        return ik.solve(self, pose, seed, branch, tol, max_iter, rest)

    def closed_form_ik(self, pose: np.ndarray, seed: np.ndarray | None = None, branch: int | str | None = None):
        """The closed-form planar 3R solution for one pose (3) or a batch (B x 3).

        Without the residual check (see :func:`cooppin.model.ik.closed_form`).
        """
        return ik.closed_form(self, pose, seed, branch)

    def closed_form_ik_floats(self, pose: Sequence[float], seed: Sequence[float] | None,
                              sign: int | None) -> tuple[float, float, float]:
        """:meth:`closed_form_ik` for one pose, in Python floats (see :func:`cooppin.model.ik.closed_form_floats`)."""
        return ik.closed_form_floats(self, pose, seed, sign)

    def _fmt(self, pose) -> str:
        return np.array2string(self.task.to_vector(pose), precision=4)

    def __repr__(self) -> str:
        return (
            f"Arm(name={self.name!r}, urdf={str(self.source.urdf)!r}, ee_frame={self.ee_frame!r}, "
            f"task={self.task.name!r}, dof={self.dof})"
        )
