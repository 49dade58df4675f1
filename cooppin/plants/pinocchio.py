"""The Pinocchio plant: the closed chain's constrained dynamics solved by Pinocchio itself.

The whole chain is one Pinocchio model, :class:`~cooppin.system.closed_chain.ClosedChainModel`:
the arms appended at their bases, the payload on one joint whose coordinates
are cooppin's, each grasp a 6-D weld with Baumgarte drift correction. At each
evaluation one ``pin.constraintDynamics`` call gives the accelerations and the
weld forces at the disturbance torque, and the factorisation it leaves behind
gives their gains in the joint torques, so that

    [ddq, ddx_o, F_e] = z0 + Z tau

as for the numpy full-order plant (:class:`~cooppin.plants.full_order.FullOrderPlant`),
whose state layout it shares, ``[q (N), payload coordinates, dq (N), dx_o (n)]``.
The two are independent formulations of the same physics: the numpy plant
assembles the KKT system of eqs. (1), (9) and the grasp constraints from each
arm's D_i, C_i, G_i, J_ei; this one leaves all of it to Pinocchio's
algorithms. On the constraint manifold they agree to rounding; off it, the
Baumgarte terms differ (task coordinates there, each weld's 6-D gap here) by
the closure gaps times the gains.

The state is the model's configuration and velocity as it stands, but for a
spatial payload's angular velocity, which the model holds in the payload's
axes. Out of Pinocchio's unknowns, ``ddx_o`` is the payload joint's acceleration
(its angular part turned to world axes, spatial) and ``F_ei = -lambda_i`` on
the task rows: each weld's force lambda_i is the wrench on the arm, in world
axes about the end-effector point (the welds are ``LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cooppin.errors import SimulationError, SingularityError
from cooppin.model.task_space import Pose
from cooppin.plants.base import ChainPrepared, JointSpacePlant, Torques
from cooppin.signals import Measurement
from cooppin.system.closed_chain import BAUMGARTE_KD, BAUMGARTE_KP, PROXIMAL_MU, WELD_TOLERANCE
from cooppin.system.cooperative import CooperativeSystem
from cooppin.system.object_space import JointValues


class PinocchioPlant(JointSpacePlant):
    """All joints and the payload, solved by ``pin.constraintDynamics`` (``cooppin/plants/pinocchio.py`` says how).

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
                 mu: float = PROXIMAL_MU) -> None:
        super().__init__(system, baumgarte)
        self.chain = system.pinocchio_model(self.baumgarte, mu)
        self.mu = self.chain.mu
        s = system
        self.supports_batch = s.task.batchable  # a batch is solved state by state, outputs stacked
        self._rows = list(s.task.rows)
        self._size = s.N + s.n + s.m * s.n
        weld_rows = [6 * i + r for i in range(s.m) for r in self._rows]
        self._force_rows = np.array(weld_rows)
        nc, N, n = self.chain.nc, s.N, s.n
        self._map = np.zeros((self._size, nc + N + n))  # W of _solve, for the unknowns
        self._map[np.arange(N + n), nc + np.arange(N + n)] = 1.0
        self._map[N + n + np.arange(s.m * n), weld_rows] = -1.0
        self._gain_map = self._map.copy()  # and for their gains
        self._gain_map[N + n + np.arange(s.m * n), weld_rows] = 1.0
        p = s.task.position_dims  # a spatial payload's angular rows, turned per state
        self._angular, self._angular_cols = slice(N + p, N + n), slice(nc + N + p, nc + N + n)

    def initial_state(self, q0: JointValues, pose0: Pose, velocity0: ArrayLike | None = None) -> np.ndarray:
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

    def prepare(self, t: float, state: np.ndarray, tau_d: np.ndarray | None = None) -> ChainPrepared:
        """Pinocchio's solution at ``state`` with ``tau_d`` as z0 + Z tau (a batch: state by state; ``t`` unused)."""
        s = self.system
        if state.ndim == 1:
            z0, Z, pose, J_e = self._solve(state, tau_d)
            s.stack.remember_jacobian(state[self._iq], J_e)  # for a controller on these arms
            return ChainPrepared(self, state, z0, Z, pose)
        B = state.shape[0]
        z0 = np.empty((B, self._size))
        Z = np.empty((B, self._size, s.N))
        J_e = np.empty((B, s.m * s.n, s.N))
        td = None if tau_d is None else np.broadcast_to(tau_d, (B, s.N))
        seen: dict[bytes, int] = {}  # a Jacobian's columns that perturb a controller state share the plant's
        for k in range(B):
            key = state[k].tobytes() + (b"" if td is None else td[k].tobytes())
            j = seen.setdefault(key, k)
            if j < k:
                z0[k], Z[k], J_e[k] = z0[j], Z[j], J_e[j]
            else:
                z0[k], Z[k], _, J_e[k] = self._solve(state[k], None if td is None else td[k])
        s.stack.remember_jacobian(state[..., self._iq], J_e)
        return ChainPrepared(self, state, z0, Z, s.task.from_coords(self.payload_coords(state)))

    def derivative(self, t: float, state: np.ndarray, tau: Torques, tau_d: np.ndarray | None = None) -> np.ndarray:
        """The state's rate at torques tau: one ``constraintDynamics`` at tau + tau_d, without the gains (``t`` unused).

        What a loop that holds the torque between samples asks for (the sampled loop's RK4 stages).
        """
        s = self.system
        torque = self._stack(tau) if tau_d is None else self._stack(tau) + tau_d
        if state.ndim != 1:
            return super().derivative(t, state, tau, tau_d)
        pose = s.task.from_coords(state[self._ix])
        R = s.task.body_rotation(pose)
        q_model, v_model = self._model_state(state, pose, R)
        a = self.chain.acceleration(q_model, v_model, torque)
        if R is not None:
            a[self._angular] = R @ a[self._angular]
        rate = np.concatenate([state[self._idq], s.task.coords_rate(state[self._ix], state[self._iv]), a])
        if not math.isfinite(float(rate.sum())):
            raise SingularityError("Pinocchio's constraint solver returned non-finite accelerations: "
                                   "the welds are singular at this state")
        return rate

    def sense(self, t: float, state: np.ndarray, tau: Torques,
              tau_d: np.ndarray | None = None) -> tuple[Measurement, np.ndarray]:
        """The measurement and F_e at torques tau: one ``constraintDynamics`` at tau + tau_d (``t`` unused)."""
        if state.ndim != 1:
            return super().sense(t, state, tau, tau_d)
        s = self.system
        torque = self._stack(tau) if tau_d is None else self._stack(tau) + tau_d
        pose = s.task.from_coords(state[self._ix])
        self.chain.acceleration(*self._model_state(state, pose, s.task.body_rotation(pose)), torque)
        F_e = -self.chain.data.lambda_c[self._force_rows]
        if not math.isfinite(float(F_e.sum())):
            raise SingularityError("Pinocchio's constraint solver returned non-finite grasp wrenches: "
                                   "the welds are singular at this state")
        q, _, dq, v = self.split_state(state)
        s.stack.remember_jacobian(q, self.chain.arm_jacobian())  # for a controller on these arms
        return Measurement(q=q.copy(), dq=dq.copy(), pose=pose, velocity=v.copy()), F_e

    def _model_state(self, state: np.ndarray, pose: Pose, R: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The model's configuration and velocity at a state (its slices when the payload joint is in world axes)."""
        if R is None:
            return state[: self._ix.stop], state[self._idq.start :]
        s = self.system
        q, v = state[self._iq], state[self._iv]
        p = s.task.position_dims
        return (np.concatenate([q, s.task.to_coords(pose)]),
                np.concatenate([state[self._idq], v[:p], R.T @ v[p:]]))

    def _solve(self, state: np.ndarray,
               tau_d: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, Pose, np.ndarray]:
        """(z0, Z, pose, J_e) at one state.

        ``z = W u`` maps Pinocchio's unknowns ``u = [lambda, a]`` to cooppin's ``[ddq, ddx_o, F_e]``:
        identities for the accelerations, minus the identity for the task rows of the welds' forces
        (plus the identity for their gains, which are ``-Y``), and, spatial, the payload's rotation for
        its angular acceleration (the one block of W that changes with the state).
        """
        pose = self.system.task.from_coords(state[self._ix])
        R = self.system.task.body_rotation(pose)
        W, W_gain = self._map, self._gain_map
        q_model, v_model = self._model_state(state, pose, R)  # slices of the state, planar
        if R is not None:
            W[self._angular, self._angular_cols] = R
            W_gain[self._angular, self._angular_cols] = R
        sol = self.chain.solve(q_model, v_model, tau_d)
        z0 = W @ sol.unknowns
        if not math.isfinite(float(z0.sum())):
            raise SingularityError("Pinocchio's constraint solver returned non-finite accelerations or "
                                   "grasp wrenches: the welds are singular at this state")
        return z0, W_gain @ sol.gain, pose, self.chain.arm_jacobian()
