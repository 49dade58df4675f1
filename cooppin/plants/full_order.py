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

import numpy as np

from cooppin.errors import OptionError
from cooppin.linalg import fresh, mv, solve
from cooppin.plants.base import Plant, PlantOutput, Prepared
from cooppin.signals import Measurement
from cooppin.system.cooperative import CooperativeSystem

#: Default Baumgarte gains: critically damped at 50 rad/s (K_p [1/s^2], K_d [1/s]). Measured on
#: 2 s of the default run at the default tolerances: the largest closure gap is 3.4e-7 m
#: (8.6e-7 m with 100 and 20), at no extra evaluations; the gap is set by the
#: integrator's tolerance, not by these gains.
BAUMGARTE_KP = 2500.0
BAUMGARTE_KD = 100.0


class FullOrderPlant(Plant):
    """All joints and the payload, grasps as constraints (explained at the top of ``cooppin/plants/full_order.py``).

    Args:
        system: The cooperative system.
        baumgarte: (K_p [1/s^2], K_d [1/s]) of the drift stabilization, >= 0.
    """

    name = "full"

    def __init__(self, system: CooperativeSystem, baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD)):
        super().__init__(system)
        kp, kd = (float(v) for v in baumgarte)
        if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
            raise OptionError(f"Baumgarte gains must be finite and >= 0, got {baumgarte}")
        self.baumgarte = (kp, kd)
        s = system
        self.supports_batch = s.task.batchable  # every step below broadcasts over a batch
        self._nc = s.task.coord_dim
        self._iq = slice(0, s.N)
        self._ix = slice(s.N, s.N + self._nc)
        self._idq = slice(s.N + self._nc, 2 * s.N + self._nc)
        self._iv = slice(2 * s.N + self._nc, 2 * s.N + self._nc + s.n)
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

    @property
    def state_dim(self) -> int:
        """2N + coord_dim + n: ``[q, payload coordinates (3 planar, 7 spatial), dq, dx_o]``."""
        return 2 * self.system.N + self._nc + self.system.n

    def initial_state(self, q0, pose0, velocity0=None) -> np.ndarray:
        """``[q0, coordinates of pose0, dq0, velocity0]``, with dq0 from (22) for the payload velocity."""
        s = self.system
        v0 = np.zeros(s.n) if velocity0 is None else np.asarray(velocity0, dtype=float)
        qs = s._per_arm(q0)
        dqs = s.joint_velocities(qs, pose0, v0)
        return np.concatenate([np.concatenate(qs), s.task.to_coords(pose0), np.concatenate(dqs), v0])

    def split_state(self, state: np.ndarray):
        """(q, payload coordinates, dq, dx_o) views of a state vector (or of each state of a batch)."""
        return state[..., self._iq], state[..., self._ix], state[..., self._idq], state[..., self._iv]

    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        """The entries after q (3 planar, 7 spatial), a view; of each state of a batch too."""
        return state[..., self._ix]

    def measure(self, state: np.ndarray) -> Measurement:
        """Copies of q, dq and dx_o from the state, and the payload pose of its coordinates."""
        q, xc, dq, v = self.split_state(state)
        return Measurement(q=q.copy(), dq=dq.copy(), pose=self.system.task.from_coords(xc), velocity=v.copy())

    def kkt(self, state: np.ndarray, tau_d=None):
        """KKT matrix K and right-hand side b for tau = 0 at ``state``.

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

    def prepare(self, t: float, state: np.ndarray, tau_d=None) -> _FullPrepared:
        """The :meth:`kkt` system at ``state`` solved for tau = 0 and each unit torque (``t`` is not used)."""
        return _FullPrepared(self, state, tau_d)


def _largest(gaps: np.ndarray):
    """Largest |entry| of the stacked gaps: a float, or one per state of a batch."""
    worst = np.abs(gaps).max(axis=-1)
    return float(worst) if worst.ndim == 0 else worst


class _FullPrepared(Prepared):
    def __init__(self, plant: FullOrderPlant, state: np.ndarray, tau_d):
        s = plant.system
        K, b, (pose, q, dq, v, gaps_p, gaps_v) = plant.kkt(state, tau_d)
        batch = state.shape[:-1]
        rhs = fresh(plant._rhs_template, batch)
        rhs[..., 0] = b
        X = solve(K, rhs)
        self._plant = plant
        self._z0 = X[..., 0]
        self._Z = X[..., 1:]  # d z / d tau
        self._N, self._n = s.N, s.n
        self._pose, self._q, self._dq, self._v = pose, q, dq, v
        self._rate = s.task.coords_rate(plant.payload_coords(state), v)
        self._gaps = (gaps_p, gaps_v)  # reduced to their largest entry only for outputs
        f = slice(s.N + s.n, None)
        self.force_offset = self._z0[..., f]
        self.force_gain = self._Z[..., f, :]
        self.measurement = Measurement(q=q.copy(), dq=dq.copy(), pose=pose, velocity=v.copy())

    def _unknowns(self, tau):
        return self._z0 + mv(self._Z, tau)

    def derivative(self, tau):
        z = self._unknowns(tau)
        return np.concatenate([self._dq, self._rate, z[..., : self._N + self._n]], axis=-1)

    def output(self, tau):
        s = self._plant.system
        z = self._unknowns(tau)
        N, n = self._N, self._n
        F_e = z[..., N + n :]
        F_I = mv(s.grasps.force_matrices(self._pose)[2], F_e)  # N F_e, eq. (13)
        return PlantOutput(
            derivative=np.concatenate([self._dq, self._rate, z[..., : N + n]], axis=-1),
            q=self._q.copy(),
            dq=self._dq.copy(),
            ddq=z[..., :N].copy(),
            pose=self._pose,
            velocity=self._v.copy(),
            acceleration=z[..., N : N + n].copy(),
            F_e=F_e.copy(),
            F_I=F_I,
            closure_position=_largest(self._gaps[0]),
            closure_velocity=_largest(self._gaps[1]),
        )
