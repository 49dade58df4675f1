"""The closed chain of m arms rigidly holding one payload: :class:`CooperativeSystem`.

Its kinematics (eqs. (19)-(22)), its conditioning, and eq. (25) with the grasp forces of (1),
(9), (11)-(14), assembled by :mod:`cooppin.system.object_space` (whose docstring derives them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import block_diag

from cooppin.errors import OptionError, ScenarioError, SingularityError
from cooppin.linalg import mv, solve
from cooppin.model.arm import Arm, ArmTerms
from cooppin.model.arm_stack import ArmStack
from cooppin.model.task_space import Pose
from cooppin.model.urdf_intake import require_square
from cooppin.system.closed_chain import BAUMGARTE_KD, BAUMGARTE_KP, PROXIMAL_MU, ClosedChainModel
from cooppin.system.conditioning import JE_COND_MAX, JOJ_COND_MAX, condition_numbers, singular
from cooppin.system.grasp import GraspMap
from cooppin.system.object_space import (
    ClosedChainResponse,
    ClosedChainTerms,
    JointValues,
    ObjectSpaceDynamics,
    coriolis_gravity,
    object_space_dynamics,
    velocity_map,
)
from cooppin.system.payload import Payload

#: eq. (25)'s pieces are public here too, where they were before :mod:`cooppin.system.object_space` held them.
__all__ = ["ClosedChainResponse", "ClosedChainTerms", "CooperativeSystem", "JointValues", "ObjectSpaceDynamics",
           "coriolis_gravity", "object_space_dynamics", "velocity_map"]


class CooperativeSystem:
    """m arms, a payload and the grasps that join them.

    Args:
        arms: The arms, each placed at its base, all in one task space.
        payload: The payload.
        grasps: Where each arm's end effector holds the payload, in arm order.

    Raises:
        ScenarioError: If the counts or task spaces do not match.
    """

    def __init__(self, arms: Sequence[Arm], payload: Payload, grasps: GraspMap) -> None:
        self.arms = tuple(arms)
        self.payload = payload
        self.grasps = grasps
        self.task = payload.task
        if not self.arms:
            raise ScenarioError("a cooperative system needs at least one arm")
        if len(self.arms) != grasps.m:
            raise ScenarioError(f"{len(self.arms)} arms but {grasps.m} grasps")
        for arm in self.arms:
            if arm.task is not self.task:
                raise ScenarioError(f"{arm.name} works in the {arm.task.name} task space, "
                                    f"the payload in {self.task.name}")
            if not np.allclose(arm.gravity_vector, payload.gravity):
                raise ScenarioError(f"{arm.name} and the payload see different gravity vectors")
        names = [a.name for a in self.arms]
        if len(set(names)) != len(names):
            raise ScenarioError(f"arm names must be unique, got {names}")
        self.n = self.task.dim
        self.m = len(self.arms)
        #: All arms as one Pinocchio model: the stacked D, h, J_e of eq. (3) in one call each.
        self.stack = ArmStack(self.arms)
        self.dofs = tuple(a.dof for a in self.arms)
        self.N = sum(self.dofs)
        self._chains: dict[tuple[float, float, float], ClosedChainModel] = {}
        self._slices: list[slice] = []
        start = 0
        for d in self.dofs:
            self._slices.append(slice(start, start + d))
            start += d

    def pinocchio_model(self, baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD),
                        mu: float = PROXIMAL_MU) -> ClosedChainModel:
        """The whole closed chain as one Pinocchio model: the arms, the payload on a free-flyer, a weld per grasp.

        Built once per (``baumgarte`` gains (K_p, K_d), proximal ``mu``) and kept: the Pinocchio plant
        solves on it, and its ``model``, ``data``, ``constraint_models`` and ``constraint_datas`` are
        there for Pinocchio's other algorithms (see :class:`~cooppin.system.closed_chain.ClosedChainModel`).
        """
        key = (float(baumgarte[0]), float(baumgarte[1]), float(mu))
        chain = self._chains.get(key)
        if chain is None:
            chain = self._chains[key] = ClosedChainModel(self, baumgarte, mu)
        return chain

    # ------------------------------------------------------------ layout
    def split_joints(self, vector: ArrayLike) -> tuple[np.ndarray, ...]:
        """Cut a stacked joint vector (length N) into one piece per arm."""
        v = np.asarray(vector, dtype=float)
        return tuple(v[s] for s in self._slices)

    def per_arm(self, values: JointValues | None) -> tuple[np.ndarray, ...]:
        """Per-arm pieces of joint values, however given.

        Args:
            values: A stacked N-vector, a sequence of m per-arm vectors (as float arrays), or
                None (zeros).
        """
        if values is None:
            return tuple(np.zeros(d) for d in self.dofs)
        if isinstance(values, (tuple, list)) and len(values) == self.m and np.ndim(values[0]) == 1:
            return tuple(np.asarray(v, dtype=float) for v in values)
        return self.split_joints(values)

    @property
    def joint_slices(self) -> tuple[slice, ...]:
        """Each arm's slice of a stacked joint vector (length N), in arm order."""
        return tuple(self._slices)

    # -------------------------------------------------------- kinematics
    def joint_positions(self, pose: Pose, seeds: Sequence[np.ndarray | None] | None = None,
                        branches: Sequence[int | str | None] | None = None,
                        rests: Sequence[np.ndarray | None] | None = None) -> tuple[np.ndarray, ...]:
        """q_i from x_o: every arm's IK to its gripper pose.

        Args:
            pose: The payload pose x_o.
            seeds: Per-arm previous q_i (keeps branches and turns continuous).
            branches: Per-arm elbow branch for closed-form IK (or None).
            rests: Per-arm rest posture a redundant arm's IK settles toward (or None).

        Raises:
            KinematicsError: If an arm cannot reach its gripper pose.
        """
        targets = self.grasps.gripper_poses(pose)
        out = []
        for i, (arm, target) in enumerate(zip(self.arms, targets)):
            seed = None if seeds is None else seeds[i]
            branch = None if branches is None else branches[i]
            rest = None if rests is None else rests[i]
            out.append(arm.ik(target, seed=seed, branch=branch, rest=rest))
        return tuple(out)

    def payload_pose(self, q: JointValues, arm_index: int = 0) -> Pose:
        """x_o implied by arm ``arm_index``'s end-effector pose at joint positions ``q`` (forward kinematics)."""
        qs = self.per_arm(q)
        return self.grasps.payload_pose_from_gripper(arm_index, self.arms[arm_index].pose(qs[arm_index]))

    def closure_errors(self, q: JointValues, pose: Pose) -> np.ndarray:
        """Per-arm task-space gap between each end effector (at ``q``) and its grasp on the payload at ``pose``.

        An m x n array.
        """
        qs = self.per_arm(q)
        targets = self.grasps.gripper_poses(pose)
        return np.array([self.task.difference(t, a.pose(qi)) for a, qi, t in zip(self.arms, qs, targets)])

    def joint_velocities(self, q: JointValues, pose: Pose, velocity: ArrayLike) -> tuple[np.ndarray, ...]:
        """dq_i = J_ei^-1 J_oi dx_o, eqs. (21)-(22), at joint positions ``q``, ``pose`` and ``velocity`` dx_o.

        A batch, as in :meth:`terms`, is solved state by state. For a redundant arm (J_ei n x n_i,
        n_i > n) the minimum-norm solution ``J_ei^T (J_ei J_ei^T)^-1 J_oi dx_o``: no self-motion at the start.
        """
        if np.ndim(velocity) == 2:  # Pinocchio's calls are per state anyway
            rows = [self.joint_velocities(qk, pk, vk) for qk, pk, vk in zip(*self._batch(q, pose, velocity))]
            return tuple(np.stack(parts) for parts in zip(*rows))
        qs = self.per_arm(q)
        J_oi = self.grasps.jacobians(pose)
        return tuple(self._solve_je(arm, arm.jacobian(qi), Jo @ velocity) for arm, qi, Jo in zip(self.arms, qs, J_oi))

    # ------------------------------------------------------------ health
    def condition_numbers(self, q: np.ndarray, pose: Pose) -> np.ndarray:
        """[cond(J_e1), ..., cond(J_em), cond(J_o^T J_o)] from one batched SVD (inf when singular).

        ``q`` is the stacked joint vector (or B x N for a batch of planar
        states, giving one row per state), ``pose`` the payload's. This is the one conditioning
        check of the package: the simulation loop applies it at every logged sample.
        """
        J = self.stack.jacobian(q)
        n = self.n
        blocks = [J[..., i * n : (i + 1) * n, sl] for i, sl in enumerate(self._slices)]
        J_o = self.grasps.force_matrices(pose).J_o
        if len(set(self.dofs)) == 1 and self.dofs[0] == n:
            return condition_numbers(np.stack([*blocks, J_o.mT @ J_o], axis=-3))
        # rectangular or unequal blocks (redundant arms): one SVD per shape; sigma_max / sigma_min of J_ei
        return np.stack([condition_numbers(b) for b in (*blocks, J_o.mT @ J_o)], axis=-1)

    @property
    def condition_limits(self) -> np.ndarray:
        """The thresholds of :meth:`condition_numbers`' entries (:data:`JE_COND_MAX`, :data:`JOJ_COND_MAX`)."""
        return np.array([JE_COND_MAX] * self.m + [JOJ_COND_MAX])

    def regular(self, conds: np.ndarray) -> np.ndarray:
        """For rows ``conds`` of :meth:`condition_numbers`: True where every condition number is below its threshold."""
        regular: np.ndarray = np.all(conds < self.condition_limits, axis=-1)
        return regular

    def singularity(self, conds: np.ndarray) -> SingularityError | None:
        """The error for a row ``conds`` of :meth:`condition_numbers` past its threshold (None when regular)."""
        for arm, c in zip(self.arms, conds[:-1]):
            if not c < JE_COND_MAX:
                return singular(f"{arm.name}: J_e", c, JE_COND_MAX)
        if not conds[-1] < JOJ_COND_MAX:
            return singular("J_o^T J_o", conds[-1], JOJ_COND_MAX)
        return None

    @staticmethod
    def _check_je(arm: Arm, J: np.ndarray) -> None:
        cond = float(condition_numbers(J))
        if not cond < JE_COND_MAX:
            raise singular(f"{arm.name}: J_e", cond, JE_COND_MAX)

    def _solve_je(self, arm: Arm, J: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        self._check_je(arm, J)
        if J.shape[0] == J.shape[1]:
            return solve(J, rhs)
        dq: np.ndarray = J.T @ solve(J @ J.T, rhs)  # minimum norm, for a redundant arm
        return dq

    @property
    def redundant(self) -> bool:
        """True when some arm has more joints than the task has coordinates (a rectangular J_ei)."""
        return any(d != self.n for d in self.dofs)

    # ----------------------------------------------------------- dynamics
    def terms(self, q: JointValues, pose: Pose, velocity: ArrayLike, tau_d: JointValues | None = None,
              check: bool = True) -> ClosedChainTerms:
        """All terms of eqs. (19)-(25) at (x_o, dx_o), with q the arms' joint positions there.

        Args:
            q: Per-arm joint positions (tuple) or the stacked N-vector; must
                close the chain at ``pose`` (see :meth:`joint_positions`).
            pose: x_o.
            velocity: dx_o (world-aligned).
            tau_d: Per-arm or stacked disturbance torques (enter G_c), or None.
            check: Check each J_ei's conditioning (the simulation loop's hot
                path skips it and checks at every logged sample instead).

        A batch (what a controller with ``supports_batch = True`` receives) is a stacked
        ``q`` of B x N, poses of B x 3 and velocities of B x n (planar tasks); every field of
        the result then has a leading batch axis, equal row by row to the one-state result.

        Raises:
            SingularityError: If ``check`` and some J_ei is singular.
            DOFMismatch: For a redundant arm (eq. (25) needs square J_ei, Assumption 1).
        """
        require_square(self.arms, "eq. (25) (M_c, C_c, G_c)")
        if np.ndim(velocity) == 2:
            return self._terms_batch(q, pose, velocity, tau_d, check)
        qs = self.per_arm(q)
        v = np.asarray(velocity, dtype=float)
        td = np.concatenate(self.per_arm(tau_d))
        payload = self.payload
        J_oi = self.grasps.jacobians(pose)
        dJ_oi = self.grasps.jacobian_derivatives(pose, v)
        J_o, dJ_o = np.vstack(J_oi), np.vstack(dJ_oi)
        D_o, C_o, G_o = payload.mass_matrix(pose), payload.coriolis_matrix(pose, v), payload.gravity_vector(pose)
        jacobians = [arm.jacobian(qi) for arm, qi in zip(self.arms, qs)]
        if check:
            for arm, J in zip(self.arms, jacobians):
                self._check_je(arm, J)
        J_e_inv, A, dq = velocity_map(block_diag(*jacobians), J_o, v)
        dqs = self.split_joints(dq)
        arm_terms = tuple(arm.terms(qi, dqi) for arm, qi, dqi in zip(self.arms, qs, dqs))
        D, C, dJ = (block_diag(*(getattr(t, k) for t in arm_terms)) for k in ("D", "C", "dJ"))
        G = np.concatenate([t.G for t in arm_terms])
        dyn = object_space_dynamics(J_e_inv, A, dq, D, C @ dq + G, dJ @ dq, dJ_o, v, td, D_o, C_o @ v + G_o)
        dA, C_c, G_c = coriolis_gravity(J_e_inv, A, D, C, G, dJ, dJ_o, td, C_o, G_o)
        return ClosedChainTerms(q=tuple(qs), dq=tuple(dqs), arms=arm_terms, J_oi=tuple(J_oi), dJ_oi=tuple(dJ_oi),
                                J_o=J_o, A=self.split_joints(A), dA=self.split_joints(dA), M_c=dyn.M_c, C_c=C_c,
                                G_c=G_c, D_o=D_o, C_o=C_o, G_o=G_o)

    def _batch(self, q: Any, pose: Any, velocity: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A batch's stacked q (B x N), poses and velocities (B x n), checked against each other."""
        if not self.task.batchable:
            raise OptionError(f"a batch of states needs poses as arrays (planar tasks), not the {self.task.name} task")
        v = np.asarray(velocity, dtype=float)
        qb = np.asarray(q, dtype=float)
        poses = np.asarray(pose, dtype=float)
        B = v.shape[0]
        if qb.shape != (B, self.N) or poses.shape[0] != B or v.shape != (B, self.n):
            raise OptionError(f"a batch needs q of {(B, self.N)}, poses and velocities of {(B, self.n)}; got "
                              f"{qb.shape}, {poses.shape} and {v.shape}")
        return qb, poses, v

    def _terms_batch(self, q: Any, pose: Any, velocity: ArrayLike, tau_d: JointValues | None,
                     check: bool) -> ClosedChainTerms:
        """:meth:`terms` for a batch: Pinocchio per state, the rest of eqs. (19)-(25) in one vectorised pass."""
        qb, poses, v = self._batch(q, pose, velocity)
        B, N, n = v.shape[0], self.N, self.n
        td = np.zeros((B, N)) if tau_d is None else np.broadcast_to(np.asarray(tau_d, dtype=float), (B, N))
        J_o, dJ_o, _ = self.grasps.stacked_kinematics(poses, v)
        payload = self.payload
        D_o = np.stack([payload.mass_matrix(p) for p in poses])
        C_o = np.stack([payload.coriolis_matrix(p, vk) for p, vk in zip(poses, v)])
        G_o = np.broadcast_to(payload.gravity_vector(), (B, n)).copy()
        J_e = np.zeros((B, self.m * n, N))
        for i, (arm, sl) in enumerate(zip(self.arms, self._slices)):
            for k in range(B):
                J_e[k, i * n : (i + 1) * n, sl] = arm.jacobian(qb[k, sl])
        if check:
            for k in range(B):
                for i, (arm, sl) in enumerate(zip(self.arms, self._slices)):
                    self._check_je(arm, J_e[k, i * n : (i + 1) * n, sl])
        J_e_inv, A, dq = velocity_map(J_e, J_o, v)
        D, C, dJ = np.zeros((B, N, N)), np.zeros((B, N, N)), np.zeros((B, self.m * n, N))
        G = np.zeros((B, N))
        arm_terms = []
        for i, (arm, sl) in enumerate(zip(self.arms, self._slices)):
            rows = [arm.terms(qb[k, sl], dq[k, sl]) for k in range(B)]
            stacked = ArmTerms(*(np.stack([getattr(r, f) for r in rows]) for f in ArmTerms._fields))
            arm_terms.append(stacked)
            D[:, sl, sl], C[:, sl, sl], G[:, sl] = stacked.D, stacked.C, stacked.G
            dJ[:, i * n : (i + 1) * n, sl] = stacked.dJ
        dyn = object_space_dynamics(J_e_inv, A, dq, D, mv(C, dq) + G, mv(dJ, dq), dJ_o, v, td, D_o,
                                    mv(C_o, v) + G_o)
        dA, C_c, G_c = coriolis_gravity(J_e_inv, A, D, C, G, dJ, dJ_o, td, C_o, G_o)
        return ClosedChainTerms(
            q=tuple(qb[:, sl] for sl in self._slices),
            dq=tuple(dq[:, sl] for sl in self._slices),
            arms=tuple(arm_terms),
            J_oi=tuple(J_o[:, i * n : (i + 1) * n] for i in range(self.m)),
            dJ_oi=tuple(dJ_o[:, i * n : (i + 1) * n] for i in range(self.m)),
            J_o=J_o,
            A=tuple(A[:, sl] for sl in self._slices),
            dA=tuple(dA[:, sl] for sl in self._slices),
            M_c=dyn.M_c, C_c=C_c, G_c=G_c, D_o=D_o, C_o=C_o, G_o=G_o,
        )

    def response(self, terms: ClosedChainTerms, velocity: ArrayLike, tau: JointValues,
                 tau_d: JointValues | None = None) -> ClosedChainResponse:
        """Payload acceleration (25), joint accelerations (23) and grasp forces (1), (12).

        Args:
            terms: :meth:`terms` at this state, computed with the same ``tau_d``.
            velocity: dx_o [m/s, rad/s] (B x n for a batch).
            tau: The joint torques, stacked or per arm (B x N for a batch) [N m].
            tau_d: The disturbance torques, as ``tau`` (None: zero).
        """
        v = np.asarray(velocity, dtype=float)
        if v.ndim == 2:  # a batch (see terms): stacked B x N torques, cut per arm along the last axis
            shape = (v.shape[0], self.N)
            tau_b = np.broadcast_to(np.asarray(tau, dtype=float), shape)
            td_b = np.zeros(shape) if tau_d is None else np.broadcast_to(np.asarray(tau_d, dtype=float), shape)
            taus = tuple(tau_b[:, sl] for sl in self._slices)
            tds = tuple(td_b[:, sl] for sl in self._slices)
        else:
            taus = self.per_arm(tau)
            tds = self.per_arm(tau_d)
        rhs = terms.u(taus) - mv(terms.C_c, v) - terms.G_c
        ddx = solve(terms.M_c, rhs)
        ddqs, forces = [], []
        for t, A, dA, dqi, ti, td in zip(terms.arms, terms.A, terms.dA, terms.dq, taus, tds):
            ddqi = mv(A, ddx) + mv(dA, v)
            ddqs.append(ddqi)
            forces.append(solve(t.J.mT, ti + td - mv(t.D, ddqi) - mv(t.C, dqi) - t.G))
        F_e = np.concatenate(forces, axis=-1)
        if v.ndim == 1:
            F_o, F_I, _ = self.grasps.split(terms.J_o, F_e)
        else:  # eqs. (11)-(13) as GraspMap.split, for each state of the batch
            F_o = mv(terms.J_o.mT, F_e)
            F_I = F_e - mv(terms.J_o, solve(terms.J_o.mT @ terms.J_o, F_o))
        return ClosedChainResponse(ddx_o=ddx, ddq=tuple(ddqs), F_e=F_e, F_I=F_I, F_o=F_o)

    # ------------------------------------------------------------- energy
    def kinetic_energy(self, q: JointValues, dq: JointValues, pose: Pose, velocity: ArrayLike) -> float:
        """Kinetic energy of every arm (Pinocchio) at ``q``, ``dq`` and the payload at ``pose``, ``velocity`` [J]."""
        qs = self.per_arm(q)
        dqs = self.per_arm(dq)
        arms = sum(a.kinetic_energy(qi, dqi) for a, qi, dqi in zip(self.arms, qs, dqs))
        return arms + self.payload.kinetic_energy(pose, velocity)

    def potential_energy(self, q: JointValues, pose: Pose) -> float:
        """Gravitational potential energy of every arm at ``q`` and the payload at ``pose`` [J]."""
        qs = self.per_arm(q)
        return sum(a.potential_energy(qi) for a, qi in zip(self.arms, qs)) + self.payload.potential_energy(pose)
