"""The full-order plant: every joint of every arm plus the payload, the grasps as bilateral constraints.

It is the independent truth: it never uses M_c, C_c or G_c of eq. (25), and its
constraint forces are the grasp wrenches F_e.

At each evaluation it solves the constrained equations of motion (a KKT
system built from each arm's D_i, C_i, G_i, J_ei, dJ_ei from Pinocchio and the
payload's D_o, C_o, G_o):

    D_i ddq_i + J_ei^T F_ei              = tau_i + tau_di - C_i dq_i - G_i    (1)
    D_o ddx_o - sum_i J_oi^T F_ei         = -C_o dx_o - G_o                   (9), (11)
    J_ei ddq_i - J_oi ddx_o               = dJ_oi dx_o - dJ_ei dq_i - K_d e_v - K_p e_p

The last row is the grasp constraint x_ei(q_i) = x_oi(x_o) differentiated
twice, with Baumgarte drift stabilization: ``e_p`` is the pose gap between
end effector and grasp point, ``e_v = J_ei dq_i - J_oi dx_o`` the velocity gap.
The KKT matrix is inverted once per evaluation, so every unknown (accelerations
and F_e) is available as an affine function of tau.

State: ``[q (N), payload coordinates (3 planar, 7 spatial), dq (N), dx_o (n)]``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cooppin.linalg import fresh, mv, solve
from cooppin.plants.base import ChainPrepared, JointSpacePlant
from cooppin.system.closed_chain import BAUMGARTE_KD, BAUMGARTE_KP
from cooppin.system.cooperative import CooperativeSystem

__all__ = ["BAUMGARTE_KD", "BAUMGARTE_KP", "FullOrderPlant"]


class FullOrderPlant(JointSpacePlant):
    """All joints and the payload, grasps as constraints: the KKT system of eqs. (1), (9) in numpy.

    Args:
        system: The cooperative system.
        baumgarte: (K_p [1/s^2], K_d [1/s]) of the drift stabilization, >= 0.
    """

    name = "full"

    def __init__(self, system: CooperativeSystem,
                 baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD)) -> None:
        super().__init__(system, baumgarte)
        s = system
        self.supports_batch = s.task.batchable  # every step below broadcasts over a batch
        self._size = s.N + s.n + s.m * s.n  # unknowns of the KKT system
        # Right-hand sides [b | E]: column 0 for tau = 0, columns 1..N the unit torques.
        self._rhs_template = np.zeros((self._size, 1 + s.N))
        self._rhs_template[: s.N, 1:] = np.eye(s.N)
        # Constant parts of the KKT matrix and right-hand side (a planar payload's D_o, and -G_o).
        self._K0 = np.zeros((self._size, self._size))
        if s.payload.constant_dynamics:
            self._K0[s.N : s.N + s.n, s.N : s.N + s.n] = s.payload.mass_matrix(None)
        self._b0 = np.zeros(self._size)
        self._b0[s.N : s.N + s.n] = -s.payload.gravity_vector(None)

    def kkt(self, state: np.ndarray,
            tau_d: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, tuple[Any, ...]]:
        """KKT matrix K and right-hand side b for tau = 0 at ``state`` with the disturbance torques ``tau_d``.

        With torques, ``K z = b + [tau; 0; 0]`` where ``z = [ddq, ddx_o, F_e]``.
        Returns ``(K, b, context)`` with context ``(pose, q, dq, dx_o, position
        gaps, velocity gaps)``, the gaps stacked over the grasps (e_p, e_v of the
        module docstring, mn each). With a planar task, ``state`` may be a batch
        (B x state_dim); every result then has a leading batch axis, and ``tau_d``
        may be one (N) or B x N.
        """
        s = self.system
        q, xc, dq, v = self.split_state(state)
        batch = state.shape[:-1]
        pose = s.task.from_coords(xc)
        J_o, dJ_o, targets = s.grasps.stacked_kinematics(pose, v)
        arms = s.stack.terms(q, dq)  # blockdiag D, stacked h, J_e = blockdiag(J_ei), dJ_e dq, end-effector poses
        n, N = s.n, s.N
        f = N + n  # first force / constraint row
        kp, kd = self.baumgarte
        # zeros, with the planar payload's constant D_o and -G_o in place
        K, b = fresh(self._K0, batch), fresh(self._b0, batch)
        if not s.payload.constant_dynamics:
            K[N:f, N:f] = s.payload.mass_matrix(pose)
            b[N:f] -= s.payload.coriolis_matrix(pose, v) @ v
        K[..., :N, :N] = arms.D
        K[..., :N, f:] = arms.J.mT
        K[..., f:, :N] = arms.J
        K[..., N:f, f:] = -J_o.mT
        K[..., f:, N:f] = -J_o
        b[..., :N] = -arms.h if tau_d is None else tau_d - arms.h
        e_p = s.task.closure_gaps(arms.poses, targets)
        e_v = mv(arms.J, dq) - mv(J_o, v)
        b[..., f:] = mv(dJ_o, v) - arms.dJdq - kd * e_v - kp * e_p
        return K, b, (pose, q, dq, v, e_p, e_v)

    def prepare(self, t: float, state: np.ndarray, tau_d: np.ndarray | None = None) -> ChainPrepared:
        """The :meth:`kkt` system at ``state`` solved for tau = 0 and each unit torque (``t`` is not used)."""
        K, b, (pose, _, _, _, gaps_p, gaps_v) = self.kkt(state, tau_d)
        rhs = fresh(self._rhs_template, state.shape[:-1])
        rhs[..., 0] = b
        X = solve(K, rhs)
        return ChainPrepared(self, state, X[..., 0], X[..., 1:], pose, (gaps_p, gaps_v))
