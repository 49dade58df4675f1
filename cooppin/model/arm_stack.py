"""Several arms as one Pinocchio model: the stacked terms of the paper's eq. (3).

Eq. (3) stacks the m arms' equations (1) into one, with block-diagonal
``D = blockdiag(D_i)``, ``C``, ``G`` and ``J_e = blockdiag(J_ei)``. An
:class:`ArmStack` builds exactly that as a single Pinocchio model, every arm
appended to the world at its own base (the arms' joint and frame names are
prefixed, so they never clash). One ``pin.crba`` then gives the whole
block-diagonal D, one ``pin.nonLinearEffects`` the stacked ``h = C dq + G``,
and the end-effector frames' Jacobians the block rows of J_e: per closed-loop
evaluation that is half the per-arm calls, and none of the per-arm slicing
that assembling the blocks costs in Python. The terms come in two passes,
:meth:`ArmStack.positions` (D, J_e, poses) and :meth:`ArmStack.rates` (h,
dJ_e dq), so that the reduced plant can find dq = J_e^-1 J_o dx_o in between.

Each has a one-state path and a batch path for a measured reason: a state as a
batch of one costs 5.6 us in ``positions`` and 6.3 us in ``rates`` against 3.6
and 3.9 us, and the integrator asks for single states far more often.

The arms stay the source of truth: the stack is built from their (reduced,
placed) models, and the tests hold every block to the arm's own
:meth:`~cooppin.model.arm.Arm.terms` (whose C, G and dJ/dt come from other
Pinocchio algorithms: the Coriolis matrix, the gravity torque and the
Jacobians' time variation).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError
from cooppin.linalg import array_key
from cooppin.model.arm import Arm
from cooppin.model.task_space import Pose


class StackedTerms(NamedTuple):
    """The stacked terms of eq. (3) at one state (or, with a leading batch axis, at each of a batch).

    Attributes:
        D: Block-diagonal joint-space inertia, N x N.
        h: ``C dq + G`` stacked, N.
        J: ``J_e = blockdiag(J_ei)``, mn x N (world-aligned task rows).
        dJdq: ``dJ_e dq``, mn.
        poses: End-effector poses: planar, an m x 3 array of ``[x, y, theta]``
            (theta continuous in q); spatial, a list of ``pin.SE3`` (single state only).
    """

    D: np.ndarray
    h: np.ndarray
    J: np.ndarray
    dJdq: np.ndarray
    poses: Pose


class ArmStack:
    """The arms of a cooperative system as one Pinocchio model (see the module docstring).

    Args:
        arms: The arms, in order; one task space and one gravity vector for all.
    """

    def __init__(self, arms: Sequence[Arm]) -> None:
        self.arms = tuple(arms)
        if not self.arms:
            raise OptionError("an arm stack needs at least one arm")
        self.task = self.arms[0].task
        model = pin.Model()
        for arm in self.arms:
            model = pin.appendModel(model, arm.model, 0, pin.SE3.Identity())
        model.gravity = self.arms[0].model.gravity
        self.model = model
        self.data = model.createData()
        self.m = len(self.arms)
        self.n = self.task.dim
        self.N = model.nv
        self.frame_ids = [model.getFrameId(arm.model.frames[arm.ee_frame_id].name) for arm in self.arms]
        self._rows = np.array(self.task.rows)
        chains = [arm.planar_chain for arm in self.arms]
        self._planar = all(chain is not None for chain in chains)
        if self._planar:
            # theta_i = theta0_i + a_i . q: each arm's end-effector angle is linear in its own joints
            planar = [chain for chain in chains if chain is not None]
            self._theta0 = np.array([chain.theta0 for chain in planar])
            self._angle = np.zeros((self.m, self.N))
            start = 0
            for i, (arm, chain) in enumerate(zip(self.arms, planar)):
                self._angle[i, start : start + arm.dof] = chain.a
                start += arm.dof
        self._jac_key: tuple[tuple[int, ...], bytes] | None = None
        self._jac = np.zeros((self.m * self.n, self.N))
        self._zero = np.zeros(self.N)

    def terms(self, q: np.ndarray, dq: np.ndarray) -> StackedTerms:
        """:class:`StackedTerms` at the joint state ``q``, ``dq``, stacked N-vectors (float64, not checked).

        Or at each row of batches B x N (planar arms only: results get a leading batch axis).
        """
        D, J, poses = self.positions(q)
        h, dJdq = self.rates(q, dq)
        return StackedTerms(D, h, J, dJdq, poses)

    def positions(self, q: np.ndarray, with_poses: bool = True) -> tuple[np.ndarray, np.ndarray, Pose | None]:
        """(D, J_e, end-effector poses) at ``q``, the terms that need no velocity (see :meth:`terms`).

        The poses are None unless ``with_poses``.
        """
        if q.ndim == 2:
            return self._positions_batch(q, with_poses)
        model, data = self.model, self.data
        D = pin.crba(model, data, q).copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, lwa = self._rows, pin.LOCAL_WORLD_ALIGNED
        J = np.concatenate([pin.getFrameJacobian(model, data, f, lwa).take(rows, axis=0) for f in self.frame_ids])
        self._jac_key, self._jac = array_key(q), J
        return D, J, self._poses(q) if with_poses else None

    def poses(self, q: np.ndarray) -> Pose:
        """End-effector poses at ``q`` (one state, or a batch of planar ones), as in :class:`StackedTerms`."""
        model, data = self.model, self.data
        if q.ndim == 2:
            if not self._planar:
                raise OptionError("batched arm poses are for planar arms only")
            out = np.empty((q.shape[0], self.m, 3))
            for k, qk in enumerate(q):
                pin.framesForwardKinematics(model, data, qk)
                out[k] = self._poses(qk)
            return out
        pin.framesForwardKinematics(model, data, q)
        return self._poses(q)

    def rates(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h = C dq + G, dJ_e dq) at the joint state ``q``, ``dq`` (see :meth:`terms`).

        dJ_e dq is the end effectors' classical acceleration at zero joint
        acceleration (world-aligned: the derivative of the origin's velocity, and of
        the angular velocity), which is exactly the time variation of the
        world-aligned frame Jacobian times dq.
        """
        if q.ndim == 2:
            return self._rates_batch(q, dq)
        model, data = self.model, self.data
        h = pin.nonLinearEffects(model, data, q, dq).copy()
        pin.forwardKinematics(model, data, q, dq, self._zero)
        rows, lwa = self._rows, pin.LOCAL_WORLD_ALIGNED
        dJdq = np.concatenate([pin.getFrameClassicalAcceleration(model, data, f, lwa).vector.take(rows)
                               for f in self.frame_ids])
        return h, dJdq

    def _poses(self, q: np.ndarray) -> Pose:
        oMf = self.data.oMf
        if not self._planar:
            return [oMf[f].copy() for f in self.frame_ids]  # copies: data.oMf is overwritten by the next call
        out = np.array([oMf[f].translation for f in self.frame_ids])
        out[:, 2] = self._theta0 + self._angle @ q
        return out

    def _positions_batch(self, q: np.ndarray, with_poses: bool) -> tuple[np.ndarray, np.ndarray, Pose | None]:
        # Each distinct q once: the columns of a finite-difference Jacobian that perturb a
        # velocity, the payload or a controller state share the base state's q.
        if not self._planar:
            raise OptionError("batched arm terms are for planar arms only")
        model, data = self.model, self.data
        firsts, inverse = _distinct_rows(q)
        U, N, n = len(firsts), self.N, self.n
        D, J, pos = np.empty((U, N, N)), np.empty((U, self.m * n, N)), np.empty((U, self.m, 2))
        rows, lwa = self._rows, pin.LOCAL_WORLD_ALIGNED
        oMf = data.oMf
        for u, k in enumerate(firsts):
            qk = q[k]
            D[u] = pin.crba(model, data, qk)
            pin.computeJointJacobians(model, data, qk)
            pin.updateFramePlacements(model, data)
            for i, f in enumerate(self.frame_ids):
                J[u, i * n : (i + 1) * n] = pin.getFrameJacobian(model, data, f, lwa).take(rows, axis=0)
                if with_poses:
                    pos[u, i] = oMf[f].translation[:2]
        if U < len(q):
            D, J, pos = D[inverse], J[inverse], pos[inverse]
        self._jac_key, self._jac = array_key(q), J
        if not with_poses:
            return D, J, None
        poses = np.empty((q.shape[0], self.m, 3))
        poses[:, :, :2] = pos
        poses[:, :, 2] = self._theta0 + q @ self._angle.T
        return D, J, poses

    def _rates_batch(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data = self.model, self.data
        firsts, inverse = _distinct_rows(q, dq)
        n = self.n
        h, dJdq = np.empty((len(firsts), self.N)), np.empty((len(firsts), self.m * n))
        rows, lwa = self._rows, pin.LOCAL_WORLD_ALIGNED
        for u, k in enumerate(firsts):
            qk, dqk = q[k], dq[k]
            h[u] = pin.nonLinearEffects(model, data, qk, dqk)
            pin.forwardKinematics(model, data, qk, dqk, self._zero)
            for i, f in enumerate(self.frame_ids):
                dJdq[u, i * n : (i + 1) * n] = pin.getFrameClassicalAcceleration(model, data, f, lwa).vector.take(rows)
        if len(firsts) < len(q):
            h, dJdq = h[inverse], dJdq[inverse]
        return h, dJdq

    def remember_jacobian(self, q: np.ndarray, J: np.ndarray) -> None:
        """Keep ``J = J_e(q)`` (computed elsewhere from the same arms) for the next :meth:`jacobian` at q.

        A plant that already has the end effectors' Jacobians at a state hands them on this way,
        so that a controller built on the same arms reads them instead of computing them again.
        """
        self._jac_key, self._jac = array_key(q), J

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_e(q) = blockdiag(J_ei), mn x N (B x mn x N for a batch).

        The latest :meth:`terms`, :meth:`positions` or :meth:`jacobian` result is reused at
        the same q. The array is shared with those calls' results: read it, do not modify it.
        """
        key = array_key(q)
        if key != self._jac_key:
            if q.ndim == 2:
                J = np.stack([self._jacobian(qk) for qk in q])
            else:
                J = self._jacobian(q)
            self._jac_key, self._jac = key, J
        return self._jac

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, lwa = self._rows, pin.LOCAL_WORLD_ALIGNED
        return np.concatenate([pin.getFrameJacobian(model, data, f, lwa).take(rows, axis=0) for f in self.frame_ids])


def _distinct_rows(*arrays: np.ndarray) -> tuple[list[int], np.ndarray]:
    """The first index of each distinct row of the arrays side by side, and each row's distinct row.

    The second result gives, for every row, the position of its distinct row among those firsts.
    """
    table = np.concatenate(arrays, axis=1) if len(arrays) > 1 else np.ascontiguousarray(arrays[0])
    raw, width = table.tobytes(), table.shape[1] * table.itemsize
    seen: dict[bytes, int] = {}
    firsts: list[int] = []
    inverse = np.empty(table.shape[0], dtype=np.intp)
    for k in range(table.shape[0]):
        key = raw[k * width : (k + 1) * width]
        u = seen.get(key)
        if u is None:
            u = seen[key] = len(firsts)
            firsts.append(k)
        inverse[k] = u
    return firsts, inverse
