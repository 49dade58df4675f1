"""The reduced plant: integrates eq. (25) in x_o, with q from each arm's IK.

State: ``[payload coordinates (3 planar, 7 spatial), dx_o (n)]``. At each
evaluation the joint positions come from inverse kinematics of the grippers'
poses (branch fixed at the start, seeded with the previous solution so angles
stay continuous), joint velocities from (22), and

    M_c ddx_o = u - C_c dx_o - G_c        (25)

with ddq from (23) and the grasp forces from (1) and (12). With ``Abar`` the
stack of ``A_i = J_ei^-1 J_oi`` (N x n), ``u = Abar^T tau``, so

    d ddx_o / d tau = M_c^-1 Abar^T,
    d F_e / d tau   = J_e^-T (I - D Abar M_c^-1 Abar^T)   (J_e, D block diagonal).
"""

from __future__ import annotations

import numpy as np

from cooppin.linalg import inv
from cooppin.plants.base import Measurement, Plant, PlantOutput, Prepared
from cooppin.system.cooperative import CooperativeSystem


class ReducedPlant(Plant):
    """Object-space plant of eq. (25) (see the module docstring)."""

    name = "reduced"

    def __init__(self, system: CooperativeSystem):
        super().__init__(system)
        self._nc = system.task.coord_dim
        self._seeds: tuple[np.ndarray, ...] | None = None
        self._branches: tuple | None = None

    @property
    def state_dim(self) -> int:
        return self._nc + self.system.n

    def initial_state(self, q0, pose0, velocity0=None) -> np.ndarray:
        s = self.system
        qs = s._per_arm(q0)
        self._seeds = tuple(q.copy() for q in qs)
        self._branches = tuple(a.elbow_branch(q) if a.has_closed_form_ik else None for a, q in zip(s.arms, qs))
        v0 = np.zeros(s.n) if velocity0 is None else np.asarray(velocity0, dtype=float)
        return np.concatenate([s.task.to_coords(pose0), v0])

    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        return state[: self._nc]

    def joint_positions(self, pose) -> tuple[np.ndarray, ...]:
        """q from x_o by IK, on the branches of the initial state, continuous in time."""
        qs = self.system.joint_positions(pose, seeds=self._seeds, branches=self._branches)
        self._seeds = qs
        return qs

    def measure(self, state: np.ndarray) -> Measurement:
        s = self.system
        pose = s.task.from_coords(state[: self._nc])
        v = state[self._nc :].copy()
        qs = self.joint_positions(pose)
        dqs = s.joint_velocities(qs, pose, v)
        return Measurement(q=np.concatenate(qs), dq=np.concatenate(dqs), pose=pose, velocity=v)

    def prepare(self, t: float, state: np.ndarray, tau_d=None) -> _ReducedPrepared:
        return _ReducedPrepared(self, state, tau_d)


class _ReducedPrepared(Prepared):
    def __init__(self, plant: ReducedPlant, state: np.ndarray, tau_d):
        s = plant.system
        xc = state[: plant._nc]
        v = state[plant._nc :].copy()
        pose = s.task.from_coords(xc)
        qs = plant.joint_positions(pose)
        terms = s.terms(qs, pose, v, tau_d, check=False)
        tds = s._per_arm(tau_d)
        Abar = np.vstack(terms.A)
        Minv = inv(terms.M_c)
        ddx0 = Minv @ (-terms.C_c @ v - terms.G_c)
        ddx_gain = Minv @ Abar.T  # n x N
        N = s.N
        ddq0, ddq_gain, F0, Fg = [], [], [], []
        for t, A, dA, dqi, td, sl in zip(terms.arms, terms.A, terms.dA, terms.dq, tds, s.joint_slices):
            d0 = A @ ddx0 + dA @ v
            dg = A @ ddx_gain
            JinvT = inv(t.J).T
            sel = np.zeros((len(dqi), N))
            sel[:, sl] = np.eye(len(dqi))
            ddq0.append(d0)
            ddq_gain.append(dg)
            F0.append(JinvT @ (td - t.D @ d0 - t.C @ dqi - t.G))
            Fg.append(JinvT @ (sel - t.D @ dg))
        self._system = s
        self._terms = terms
        self._pose, self._v = pose, v
        self._rate = s.task.coords_rate(xc, v)
        self._ddx0, self._ddx_gain = ddx0, ddx_gain
        self._ddq0, self._ddq_gain = np.concatenate(ddq0), np.vstack(ddq_gain)
        self.force_offset = np.concatenate(F0)
        self.force_gain = np.vstack(Fg)
        self.measurement = Measurement(q=np.concatenate(qs), dq=np.concatenate(terms.dq), pose=pose, velocity=v)

    def derivative(self, tau):
        return np.concatenate([self._rate, self._ddx0 + self._ddx_gain @ tau])

    def output(self, tau):
        s = self._system
        F_e = self.forces(tau)
        F_I = s.grasps.force_matrices(self._pose)[2] @ F_e  # N F_e, eq. (13)
        return PlantOutput(
            derivative=self.derivative(tau),
            q=self.measurement.q.copy(),
            dq=self.measurement.dq.copy(),
            ddq=self._ddq0 + self._ddq_gain @ tau,
            pose=self._pose,
            velocity=self._v.copy(),
            acceleration=self._ddx0 + self._ddx_gain @ tau,
            F_e=F_e,
            F_I=F_I,
            closure_position=0.0,
            closure_velocity=0.0,
        )
