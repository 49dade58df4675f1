"""The whole closed chain as one Pinocchio model, for Pinocchio's own constrained dynamics.

:class:`ClosedChainModel` builds, from a :class:`~cooppin.system.cooperative.CooperativeSystem`:

- every arm, appended at its base with its joint and frame names prefixed (the
  system's :class:`~cooppin.model.arm_stack.ArmStack` model, eq. (3));
- the payload as one body (its frame at the centre of mass, the body's inertia
  about it) on one joint ``"payload"`` after the arms, whose configuration is
  the task space's integration coordinates and whose velocity is cooppin's task
  velocity (:meth:`~cooppin.model.task_space.TaskSpace.payload_joint`): planar,
  slides along x and y and a turn about z, so that ``[q, x, y, theta]`` and
  ``[dq, vx, vy, wz]`` are the model's configuration and velocity as they stand
  in the state and its acceleration is ``[ddq, ddx_o]``; spatial, a translation
  in world axes and a spherical joint (a free-flyer whose linear velocity is
  the world one), whose angular velocity is in the payload's own axes;
- each grasp as a 6-D ``pin.RigidConstraintModel`` (``CONTACT_6D``, in
  ``LOCAL_WORLD_ALIGNED`` axes) welding the end-effector frame (joint 1) to the
  gripper's frame on the payload (joint 2), with Baumgarte drift correction.

A planar payload cannot leave the plane: the out-of-plane rows of its welds
are empty (6 of 12 rows for two arms), which Pinocchio's proximal solver
handles with a damping ``mu > 0`` (:data:`PROXIMAL_MU`; mu = 0 gives NaN). A
planar arm's end-effector frame may sit above the plane or be turned over;
each weld's payload-side placement carries that constant offset, so that the
in-plane grasp is the scenario's.

With ``pin.constraintDynamics`` every acceleration and every constraint force
at a state is affine in the joint torques; the factorisation it leaves behind
(``data.constraint_chol``, the Cholesky factors of the damped KKT matrix
``[[-mu I, J_c], [J_c^T, M]]``) gives the gains, :meth:`ClosedChainModel.solve`.

Sign and frame: Pinocchio's force of a weld (``data.lambda_c``, each weld's
``contact_force``) is the wrench the constraint applies to joint 1's side (the
arm), at the end-effector point; with ``LOCAL_WORLD_ALIGNED`` welds it is in world
axes. The wrench the gripper applies to the payload, cooppin's F_ei, is its
negative (moment about the end-effector point).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError
from cooppin.model.arm_stack import ArmStack
from cooppin.model.task_space import Pose, TaskSpace
from cooppin.system.grasp import GraspMap
from cooppin.system.payload import Payload

#: Default Baumgarte gains: critically damped at 50 rad/s (K_p [1/s^2], K_d [1/s]). Measured on
#: 2 s of the default run at the default tolerances: the largest closure gap is 3.4e-7 m
#: (8.6e-7 m with 100 and 20), at no extra evaluations; the gap is set by the
#: integrator's tolerance, not by these gains.
BAUMGARTE_KP = 2500.0
BAUMGARTE_KD = 100.0
#: Proximal damping of the constraint solver [-]: a planar payload's two welds make 3 of
#: their 12 rows redundant, where mu = 0 gives NaN. At 1e-12 the accelerations and grasp
#: wrenches agree with the undamped KKT solution of the numpy plant to 1e-9 relative.
PROXIMAL_MU = 1e-12
#: The largest damping accepted: beyond it the damped gains would differ from the exact ones
#: by more than the integrator's tolerance.
PROXIMAL_MU_MAX = 1e-6
#: Largest weld gap accepted in a state that starts a run [m, rad].
WELD_TOLERANCE = 1e-6


def check_baumgarte(baumgarte: Sequence[float]) -> tuple[float, float]:
    """The ``baumgarte`` gains (K_p, K_d) as floats, each finite and >= 0.

    Raises:
        OptionError: Naming the bad gains.
    """
    kp, kd = (float(v) for v in baumgarte)
    if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
        raise OptionError(f"Baumgarte gains must be finite and >= 0, got {tuple(baumgarte)}")
    return kp, kd


def check_mu(mu: float) -> float:
    """The proximal damping ``mu`` as a float in (0, :data:`PROXIMAL_MU_MAX`].

    Raises:
        OptionError: Naming the value and the range.
    """
    value = float(mu)
    if not (np.isfinite(value) and 0.0 < value <= PROXIMAL_MU_MAX):
        raise OptionError(f"the constraint solver's proximal mu must be in (0, {PROXIMAL_MU_MAX:g}], got {mu}")
    return value


class ChainSolution(NamedTuple):
    """Pinocchio's constrained dynamics at one state, as an affine map of the arms' torques tau (N).

    Attributes:
        unknowns: At tau = 0, ``[lambda (6m); a (nv)]``: each weld's force on its arm (world
            axes, about the end-effector point, ``[f_1, m_1, f_2, ...]``) and the model's
            acceleration ``[ddq (N), the payload joint's acceleration]``.
        gain: ``[Y; Z]`` ((6m + nv) x N), the arms' columns of the damped KKT inverse: the
            welds' forces change by ``-Y tau`` and the accelerations by ``Z tau``.
    """

    unknowns: np.ndarray
    gain: np.ndarray


class ChainParts(Protocol):
    """What :class:`ClosedChainModel` reads of a :class:`~cooppin.system.cooperative.CooperativeSystem`.

    Attributes:
        stack: The arms as one Pinocchio model.
        payload: The payload.
        grasps: The grasps, in arm order.
        task: The task space of the payload and of every arm.
        N: The joints of all arms; ``m`` the number of arms.
    """

    stack: ArmStack
    payload: Payload
    grasps: GraspMap
    task: TaskSpace
    N: int
    m: int


class ClosedChainModel:
    """One Pinocchio model of the arms, the payload and the welds (``cooppin/system/closed_chain.py`` says how).

    Args:
        system: The cooperative system (its arms, payload and grasps).
        baumgarte: (K_p [1/s^2], K_d [1/s]) of the welds' drift correction, >= 0.
        mu: The proximal solver's damping, in (0, :data:`PROXIMAL_MU_MAX`].

    Attributes:
        model, data: The Pinocchio model and its data.
        constraint_models, constraint_datas: The welds (``pin.StdVec_RigidConstraintModel`` /
            ``...Data``), in arm order.
        settings: The ``pin.ProximalSettings`` of every solve.
        payload_joint: The payload's joint id; ``payload_frame`` its frame id.
        ee_frames: Each arm's end-effector frame id in :attr:`model`.
    """

    def __init__(self, system: ChainParts, baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD),
                 mu: float = PROXIMAL_MU) -> None:
        self.baumgarte = check_baumgarte(baumgarte)
        self.mu = check_mu(mu)
        self.system = system
        stack, payload, task = system.stack, system.payload, system.task
        model = pin.Model(stack.model)
        inertia = np.asarray(payload.inertia, dtype=float)
        body = np.eye(3) * float(inertia) if inertia.ndim == 0 else inertia
        jid = model.addJoint(0, task.payload_joint(), pin.SE3.Identity(), "payload")
        model.appendBodyToJoint(jid, pin.Inertia(payload.mass, np.zeros(3), body), pin.SE3.Identity())
        self.payload_frame = model.addFrame(pin.Frame("payload", jid, 0, pin.SE3.Identity(), pin.FrameType.BODY))
        model.gravity = stack.model.gravity
        self.model, self.data = model, model.createData()
        self.payload_joint = jid
        self.N = system.N
        self.ee_frames = list(stack.frame_ids)
        self._in_plane = task.in_plane
        self.constraint_models = pin.StdVec_RigidConstraintModel()
        for i, placement in enumerate(self._grasp_placements()):
            frame = model.frames[self.ee_frames[i]]
            weld = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, frame.parentJoint, frame.placement,
                                            jid, placement, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            weld.name = f"grasp{i + 1}"
            gains = weld.m_baumgarte_parameters
            gains.Kp, gains.Kd = self.baumgarte
            weld.m_baumgarte_parameters = gains
            self.constraint_models.append(weld)
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        for weld in self.constraint_models:
            self.constraint_datas.append(weld.createData())
        pin.initConstraintDynamics(model, self.data, self.constraint_models, self.constraint_datas)
        self.settings = pin.ProximalSettings(1e-13, self.mu, 20)
        self.nc = 6 * system.m
        self._tau = np.zeros(model.nv)
        # the task rows of each weld and the arms' columns, as flat indices into the welds' Jacobian
        weld_rows = np.array([6 * i + r for i in range(system.m) for r in task.rows])
        self._arm_entries = (weld_rows[:, None] * model.nv + np.arange(self.N)).reshape(-1)
        self._unit_torques = np.zeros((self.nc + model.nv, self.N))
        self._unit_torques[self.nc : self.nc + self.N] = np.eye(self.N)

    def _grasp_placements(self) -> list[pin.SE3]:
        """Each gripper frame in the payload frame, with a planar arm's out-of-plane offset."""
        s = self.system
        grasps = [pin.SE3(pin.rpy.rpyToMatrix(rpy), r) for r, rpy in s.grasps.placements()]
        if not self._in_plane:
            return grasps
        # A planar arm's end-effector frame is Rz(theta(q)) R_c at a constant height z_c: read
        # both off the neutral configuration and carry them into the weld.
        stack = s.stack
        q = pin.neutral(stack.model)
        poses = stack.poses(q)  # framesForwardKinematics: stack.data.oMf holds the frames now
        out = []
        for grasp, fid, pose in zip(grasps, self.ee_frames, poses):
            oMe = stack.data.oMf[fid]
            R_c = pin.rpy.rpyToMatrix(np.array([0.0, 0.0, -float(pose[2])])) @ oMe.rotation
            r = grasp.translation.copy()
            r[2] = oMe.translation[2]
            out.append(pin.SE3(grasp.rotation @ R_c, r))
        return out

    # ------------------------------------------------------------ coordinates
    def configuration(self, q: np.ndarray, pose: Pose) -> np.ndarray:
        """The model's configuration ``[q, payload coordinates]`` for joint positions q and the payload pose."""
        return np.concatenate([q, self.system.task.to_coords(pose)])

    def velocity(self, dq: np.ndarray, pose: Pose, velocity: np.ndarray) -> np.ndarray:
        """The model's velocity ``[dq, payload joint velocity]``.

        For the payload's world-aligned task ``velocity`` at ``pose``.
        """
        task = self.system.task
        v = np.array(velocity, dtype=float)
        R = task.body_rotation(pose)
        if R is not None:
            v[task.position_dims :] = R.T @ v[task.position_dims :]
        return np.concatenate([dq, v])

    # ------------------------------------------------------------ dynamics
    def solve(self, q_model: np.ndarray, v_model: np.ndarray, tau_d: np.ndarray | None) -> ChainSolution:
        """``pin.constraintDynamics`` at (``q_model``, ``v_model``) with the arms' torques tau_d, and the gains in tau.

        The gains come from the factorisation of the damped KKT matrix that the solve leaves in
        ``data.constraint_chol``: with ``K^-1 = [[X, Y], [Y^T, Z]]`` (constraints first),
        ``d a / d tau = Z`` and ``d lambda / d tau = -Y`` on the arms' columns: one ``solve`` of
        the unit torques.
        """
        tau = self._tau
        tau[: self.N] = 0.0 if tau_d is None else tau_d
        data = self.data
        a = pin.constraintDynamics(self.model, data, q_model, v_model, tau, self.constraint_models,
                                   self.constraint_datas, self.settings)
        return ChainSolution(np.concatenate([data.lambda_c, a]), data.constraint_chol.solve(self._unit_torques))

    def acceleration(self, q_model: np.ndarray, v_model: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The model's acceleration at (``q_model``, ``v_model``) for the arms' torques tau (N).

        One ``constraintDynamics``, no gains.
        """
        full = self._tau
        full[: self.N] = tau
        a: np.ndarray = pin.constraintDynamics(self.model, self.data, q_model, v_model, full, self.constraint_models,
                                               self.constraint_datas, self.settings)
        return a

    def arm_jacobian(self) -> np.ndarray:
        """J_e = blockdiag(J_ei), mn x N, the end effectors' task rows, at the latest :meth:`solve`.

        ``pin.constraintDynamics`` leaves the joint Jacobians in ``data.J``; the welds' Jacobian
        J_c (``pin.getConstraintsJacobian``, world-aligned: the end effector's velocity minus the
        grasp point's, both at the end-effector point) holds each J_ei in its arm's columns. (Its
        payload columns are J_o only on the constraint manifold: off it they are taken at the end
        effector, not at the grasp point.)
        """
        J_c = pin.getConstraintsJacobian(self.model, self.data, self.constraint_models, self.constraint_datas)
        J_e: np.ndarray = J_c.take(self._arm_entries).reshape(-1, self.N)
        return J_e

    def weld_gaps(self, q_model: np.ndarray) -> np.ndarray:
        """Each weld's gap ``log6(c1Mc2)`` at the configuration ``q_model``, m x 6 [m, rad].

        In joint 1's constraint frame.
        """
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q_model)
        out = np.empty((len(self.constraint_models), 6))
        for i, weld in enumerate(self.constraint_models):
            oMc1 = data.oMi[weld.joint1_id] * weld.joint1_placement
            oMc2 = data.oMi[weld.joint2_id] * weld.joint2_placement
            out[i] = pin.log6(oMc1.actInv(oMc2)).vector
        return out
