"""The reduced plant: integrates eq. (25) in x_o, with q from each arm's IK.

State: ``[payload coordinates (3 planar, 7 spatial), dx_o (n)]``. At each
evaluation the joint positions come from inverse kinematics of the grippers'
poses (branch fixed at the start, seeded with the previous solution so angles
stay continuous), joint velocities from (22), and

    M_c ddx_o = u - C_c dx_o - G_c        (25)

with ddq from (23) and the grasp forces from (1) and (12). With ``A_i =
J_ei^-1 J_oi``, ``dA_i dx_o = J_ei^-1 (dJ_oi dx_o - dJ_ei dq_i)`` and ``h_i =
C_i dq_i + G_i`` (for all arms at once from the stacked model,
:class:`~cooppin.model.arm_stack.ArmStack`: ``Abar = J_e^-1 J_o`` with J_e
block diagonal), the right-hand side is assembled without forming C_c:

    C_c dx_o + G_c = C_o dx_o + G_o + sum_i A_i^T (D_i dA_i dx_o + h_i - tau_di),
    u              = sum_i A_i^T tau_i = Abar^T tau,

assembled once, by :func:`~cooppin.system.object_space.object_space_dynamics`, which
:meth:`~cooppin.system.cooperative.CooperativeSystem.terms` calls too (adding the
matrices C_c and G_c for its users). Hence

    d ddx_o / d tau = M_c^-1 Abar^T,
    d F_e / d tau   = J_e^-T (I - D Abar M_c^-1 Abar^T)   (J_e, D block diagonal).

The closure gap it reports is the residual of the IK: the distance between
each end effector, by forward kinematics, and its grasp point.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cooppin.linalg import inv, mv
from cooppin.model.task_space import Pose
from cooppin.model.urdf_intake import require_square
from cooppin.plants.base import Plant, PlantOutput, Prepared
from cooppin.signals import Measurement
from cooppin.system.cooperative import CooperativeSystem
from cooppin.system.object_space import JointValues, object_space_dynamics, velocity_map


class ReducedPlant(Plant):
    """Object-space plant of eq. (25) (explained at the top of ``cooppin/plants/reduced.py``).

    Args:
        system: The cooperative system; every arm square (n joints), for eq. (25).
    """

    name = "reduced"

    def __init__(self, system: CooperativeSystem) -> None:
        require_square(system.arms, "the reduced plant (eq. (25) in x_o, q by inverse kinematics)")
        super().__init__(system)
        self._nc = system.task.coord_dim
        self._seeds: tuple[np.ndarray, ...] | None = None
        self._branches: tuple[int | None, ...] | None = None
        # planar 3R arms: closed-form IK and every other step broadcast over a batch of states
        self._closed_form = all(a.has_closed_form_ik for a in system.arms)
        self.supports_batch = system.task.batchable and self._closed_form
        self._zero_torque, self._eye = np.zeros(system.N), np.eye(system.N)
        if system.payload.constant_dynamics:
            self._constant_D_o = system.payload.mass_matrix(None)
            self._constant_G_o = system.payload.gravity_vector(None)

    @property
    def state_dim(self) -> int:
        """coord_dim + n: ``[payload coordinates (3 planar, 7 spatial), dx_o]``."""
        return self._nc + self.system.n

    def initial_state(self, q0: JointValues, pose0: Pose, velocity0: ArrayLike | None = None) -> np.ndarray:
        """``[coordinates of pose0, velocity0]``; q0 sets the IK seeds and the elbow branches kept from then on."""
        s = self.system
        qs = s.per_arm(q0)
        self._seeds = tuple(q.copy() for q in qs)
        self._branches = tuple(a.elbow_branch(q) if a.has_closed_form_ik else None for a, q in zip(s.arms, qs))
        v0 = np.zeros(s.n) if velocity0 is None else np.asarray(velocity0, dtype=float)
        return np.concatenate([s.task.to_coords(pose0), v0])

    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        """The first coord_dim entries of one state vector (a view)."""
        return state[: self._nc]

    def joint_positions(self, pose: Pose, targets: np.ndarray | None = None) -> np.ndarray:
        """Stacked q (N, or B x N for a batch of planar poses) from x_o = ``pose`` by IK.

        On the branches of the initial state, continuous in time.

        Planar 3R arms use the closed form, whose residual the plant reports as its
        closure gap; other arms use
        :meth:`~cooppin.system.cooperative.CooperativeSystem.joint_positions`.
        The seeds follow the latest single pose (a batch, e.g. the columns of a
        finite-difference Jacobian, leaves them as they are). ``targets``: the
        grippers' poses at ``pose`` (m x 3, or B x m x 3), when the caller has them.
        """
        s = self.system
        if not self._closed_form:
            self._seeds = s.joint_positions(pose, seeds=self._seeds, branches=self._branches)
            return np.concatenate(self._seeds)
        if targets is None:
            targets = s.grasps.stacked_kinematics(pose, np.zeros_like(pose))[2]
        seeds = self._seeds if self._seeds is not None else (None,) * s.m
        branches = self._branches if self._branches is not None else (None,) * s.m
        if targets.ndim == 2:  # one pose (every evaluation): scalar arithmetic throughout, one array at the end
            q = np.array([v for a, target, seed, branch in zip(s.arms, targets.tolist(), seeds, branches)
                          for v in a.closed_form_ik_floats(target, None if seed is None else seed.tolist(), branch)])
            self._seeds = s.split_joints(q)
            return q
        return np.concatenate([a.closed_form_ik(targets[:, i], seed, branch)
                               for i, (a, seed, branch) in enumerate(zip(s.arms, seeds, branches))], axis=-1)

    def measure(self, state: np.ndarray) -> Measurement:
        """The measurement of :meth:`prepare` at ``state``: q by IK, dq by (22) (the IK seeds move as in a run)."""
        return self.prepare(0.0, state).measurement

    def prepare(self, t: float, state: np.ndarray, tau_d: np.ndarray | None = None) -> _ReducedPrepared:
        """Eq. (25) at ``state`` with ``tau_d``, q by IK and dq by (22): ddx_o and F_e affine in tau (``t`` unused)."""
        return _ReducedPrepared(self, state, tau_d)


class _ReducedPrepared(Prepared):
    def __init__(self, plant: ReducedPlant, state: np.ndarray, tau_d: np.ndarray | None) -> None:
        s = plant.system
        xc = state[..., : plant._nc]
        v = state[..., plant._nc :].copy()
        pose = s.task.from_coords(xc)
        J_o, dJ_o, targets = s.grasps.stacked_kinematics(pose, v)
        q = plant.joint_positions(pose, targets)
        # blockdiag D and J_e = blockdiag(J_ei); the end effectors' poses only serve the outputs'
        # closure gap, which batches (logged samples) ask for: one state leaves them to output()
        D, J, poses = s.stack.positions(q, with_poses=q.ndim == 2)
        Jinv, A, dq = velocity_map(J, J_o, v)  # dq = A dx_o, eq. (22)
        h, dJdq = s.stack.rates(q, dq)  # stacked h = C dq + G, dJ_e dq
        tau_d = plant._zero_torque if tau_d is None else tau_d
        if s.payload.constant_dynamics:  # e.g. a planar payload: D_o constant, no Coriolis term
            D_o, payload_bias = plant._constant_D_o, plant._constant_G_o
        else:
            D_o = s.payload.mass_matrix(pose)
            payload_bias = s.payload.coriolis_matrix(pose, v) @ v + s.payload.gravity_vector(pose)
        dyn = object_space_dynamics(Jinv, A, dq, D, h, dJdq, dJ_o, v, tau_d, D_o, payload_bias)  # eq. (25)
        dAv, AT = dyn.dAv, A.mT
        Minv = inv(dyn.M_c)
        ddx0 = mv(Minv, dyn.rhs0)  # (25) at tau = 0
        ddx_gain = Minv @ AT  # M_c^-1 A^T
        ddq0 = mv(A, ddx0) + dAv  # (23)
        ddq_gain = A @ ddx_gain
        JinvT = Jinv.mT
        self._system = s
        self._pose, self._v = pose, v
        self._rate = s.task.coords_rate(xc, v)
        self._ddx0, self._ddx_gain = ddx0, ddx_gain
        self._ddq0, self._ddq_gain = ddq0, ddq_gain
        self._q, self._poses, self._targets = q, poses, targets  # for the IK residual, reported by output()
        self.force_offset = mv(JinvT, tau_d - mv(D, ddq0) - h)  # (1): F_e = J_e^-T (tau + tau_d - D ddq - h)
        self.force_gain = JinvT @ (plant._eye - D @ ddq_gain)
        self.measurement = Measurement(q=q, dq=dq, pose=pose, velocity=v)

    def derivative(self, tau: np.ndarray) -> np.ndarray:
        return np.concatenate([self._rate, self._ddx0 + mv(self._ddx_gain, tau)], axis=-1)

    def output(self, tau: np.ndarray) -> PlantOutput:
        s = self._system
        F_e = self.forces(tau)
        F_I = mv(s.grasps.force_matrices(self._pose).N, F_e)  # N F_e, eq. (13)
        poses = self._poses if self._poses is not None else s.stack.poses(self._q)  # forward kinematics
        gaps = s.task.closure_gaps(poses, self._targets)
        worst = np.abs(gaps).max(axis=-1)
        closure = float(worst) if worst.ndim == 0 else worst
        closure_velocity = 0.0 if worst.ndim == 0 else np.zeros_like(worst)
        return PlantOutput(
            derivative=self.derivative(tau),
            q=self.measurement.q.copy(),
            dq=self.measurement.dq.copy(),
            ddq=self._ddq0 + mv(self._ddq_gain, tau),
            pose=self._pose,
            velocity=self._v.copy(),
            acceleration=self._ddx0 + mv(self._ddx_gain, tau),
            F_e=F_e,
            F_I=F_I,
            closure_position=closure,
            closure_velocity=closure_velocity,  # dq = J_e^-1 J_o dx_o closes the velocities exactly
        )
