"""The Pinocchio plant: the closed chain's constrained dynamics solved by Pinocchio itself.

The whole chain is one Pinocchio model, :class:`~cooppin.system.closed_chain.ClosedChainModel`:
the arms appended at their bases, the payload on a free-flyer joint, each grasp a
6-D weld with Baumgarte drift correction. At each evaluation one
``pin.constraintDynamics`` call gives the accelerations and the weld wrenches
at the disturbance torque, and the factorisation it leaves behind gives their
gains in the joint torques, so that

    [ddq, ddx_o, F_e] = z0 + Z tau

as for the numpy full-order plant (:class:`~cooppin.plants.full_order.FullOrderPlant`),
whose state layout it shares, ``[q (N), payload coordinates, dq (N), dx_o (n)]``.
The two are independent formulations of the same physics: the numpy plant
assembles the KKT system of eqs. (1), (9) and the grasp constraints from each
arm's D_i, C_i, G_i, J_ei; this one leaves all of it to Pinocchio's
algorithms. On the constraint manifold they agree to rounding; off it, the
Baumgarte terms differ (world-aligned task coordinates there, each weld's own
frame here) by the closure gaps times the gains.

Conversions, per state:

- the payload's world-aligned task velocity dx_o becomes the free-flyer's body
  twist ``[R^T v_o, R^T w_o]``;
- the free-flyer's acceleration a_b (the derivative of that twist) becomes
  ``ddx_o = [R (a_lin + w_b x v_b), R a_ang]`` (the classical acceleration of the
  centre of mass, and the angular acceleration in world axes);
- each weld's force lambda_i (the wrench on the arm, world axes: the welds are
  ``LOCAL_WORLD_ALIGNED``) becomes ``F_ei = -lambda_i``, the gripper's wrench on
  the payload about the end-effector point.

Only the task rows (:attr:`TaskSpace.rows`) are kept: a planar payload's
out-of-plane accelerations and wrenches are zero.
"""

from __future__ import annotations

import math

import numpy as np

from cooppin.errors import SimulationError, SingularityError
from cooppin.plants.base import ChainPrepared, JointSpacePlant
from cooppin.system.closed_chain import BAUMGARTE_KD, BAUMGARTE_KP, PROXIMAL_MU, WELD_TOLERANCE
from cooppin.system.cooperative import CooperativeSystem


class PinocchioPlant(JointSpacePlant):
    """All joints and the payload, solved by ``pin.constraintDynamics`` (see the module docstring).

    Args:
        system: The cooperative system.
        baumgarte: (K_p [1/s^2], K_d [1/s]) of each weld's drift correction, >= 0.
        mu: Damping of Pinocchio's proximal constraint solver, in (0, 1e-6].

    Attributes:
        chain: The :class:`~cooppin.system.closed_chain.ClosedChainModel` (its ``model`` and
            ``data`` are Pinocchio's, for users to take further).
    """

    name = "pinocchio"

    def __init__(self, system: CooperativeSystem, baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD),
                 mu: float = PROXIMAL_MU):
        super().__init__(system, baumgarte)
        self.chain = system.pinocchio_model(self.baumgarte, mu)
        self.mu = self.chain.mu
        s = system
        self.supports_batch = s.task.batchable  # a batch is solved state by state, outputs stacked
        self._rows = list(s.task.rows)
        self._size = s.N + s.n + s.m * s.n
        self._weld_rows = [6 * i + r for i in range(s.m) for r in self._rows]
        self._embed = np.eye(6)[:, self._rows]  # 6 x n: a task vector's place in a 6-D twist
        self._blocks = np.zeros((6, 6))  # blockdiag(R, R), rewritten per state
        nc, N, n = self.chain.nc, s.N, s.n
        self._map = np.zeros((self._size, nc + N + 6))  # W of _solve
        self._map[np.arange(N), nc + np.arange(N)] = 1.0
        self._map[N + n + np.arange(s.m * n), self._weld_rows] = 1.0
        self._payload_rows, self._payload_cols = slice(N, N + n), slice(nc + N, nc + N + 6)

    def initial_state(self, q0, pose0, velocity0=None) -> np.ndarray:
        """As the full-order plant's, once every weld is checked closed at the start.

        Raises:
            SimulationError: If a weld's gap exceeds 1e-6 m or rad at the start (q0 does not hold
                the payload at ``pose0`` with the scenario's grasps).
        """
        state = super().initial_state(q0, pose0, velocity0)
        q, xc, _, _ = self.split_state(state)
        gaps = np.abs(self.chain.weld_gaps(self.chain.configuration(q, self.system.task.from_coords(xc))))
        worst = gaps.max(axis=1)
        i = int(np.argmax(worst))
        if not worst[i] <= WELD_TOLERANCE:
            arm = self.system.arms[i].name
            raise SimulationError(f"the welds are inconsistent at t = 0: {arm}'s end effector is "
                                  f"{worst[i]:.3g} m or rad from its grasp on the payload (at most "
                                  f"{WELD_TOLERANCE:g}); the start must close the chain")
        return state

    def prepare(self, t: float, state: np.ndarray, tau_d=None) -> ChainPrepared:
        """Pinocchio's solution at ``state`` as z0 + Z tau (a batch: state by state; ``t`` is not used)."""
        if state.ndim == 1:
            z0, Z, pose = self._solve(state, tau_d)
            return ChainPrepared(self, state, z0, Z, pose)
        B = state.shape[0]
        z0 = np.empty((B, self._size))
        Z = np.empty((B, self._size, self.system.N))
        td = None if tau_d is None else np.broadcast_to(tau_d, (B, self.system.N))
        for k in range(B):
            z0[k], Z[k], _ = self._solve(state[k], None if td is None else td[k])
        return ChainPrepared(self, state, z0, Z, self.system.task.from_coords(self.payload_coords(state)))

    def _solve(self, state: np.ndarray, tau_d):
        """(z0, Z, pose) at one state.

        ``z = W u`` maps Pinocchio's unknowns u (:class:`~cooppin.system.closed_chain.ChainSolution`)
        to cooppin's ``[ddq, ddx_o, F_e]``: identities for ddq and for the task rows of the grasp
        wrenches, and ``E^T blockdiag(R, R)`` for the payload, plus the classical acceleration's
        ``w x v`` (E: the task rows of a 6-D twist). Only that block of W changes with the state.
        """
        s = self.system
        q, xc, dq, v = self.split_state(state)
        pose = s.task.from_coords(xc)
        coords, R = s.task.free_flyer(pose)
        Rb, W = self._blocks, self._map
        Rb[:3, :3] = R
        Rb[3:, 3:] = R
        ER = self._embed.T @ Rb  # n x 6: world-aligned task rows of a body-frame twist
        W[self._payload_rows, self._payload_cols] = ER
        sol = self.chain.solve(np.concatenate([q, coords]), np.concatenate([dq, ER.T @ v]), tau_d)
        z0 = W @ sol.unknowns
        if not math.isfinite(float(z0.sum())):
            raise SingularityError("Pinocchio's constraint solver returned non-finite accelerations or "
                                   "grasp wrenches: the welds are singular at this state")
        s.stack.remember_jacobian(q, self.chain.arm_jacobian())  # for a controller on these arms
        vx, vy, vz, wx, wy, wz = (self._embed @ v).tolist()  # w x v in floats: np.cross costs 30 us
        z0[self._payload_rows] += self._embed[:3].T @ (wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx)
        return z0, W @ sol.gain, pose
