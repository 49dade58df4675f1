"""The reduced plant: integrates eq. (25) in x_o, with q from each arm's IK.

State: ``[payload coordinates (3 planar, 7 spatial), dx_o (n)]``. At each
evaluation the joint positions come from inverse kinematics of the grippers'
poses (branch fixed at the start, seeded with the previous solution so angles
stay continuous), joint velocities from (22), and

    M_c ddx_o = u - C_c dx_o - G_c        (25)

with the grasp forces from (1) and (12) (:meth:`CooperativeSystem.response`).
"""

from __future__ import annotations

import numpy as np

from cooppin.plants.base import Measurement, Plant, PlantOutput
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

    def evaluate(self, t: float, state: np.ndarray, tau, tau_d=None) -> PlantOutput:
        s = self.system
        xc = state[: self._nc]
        v = state[self._nc :]
        pose = s.task.from_coords(xc)
        qs = self.joint_positions(pose)
        terms = s.terms(qs, pose, v, tau_d)
        resp = s.response(terms, v, s._per_arm(tau), tau_d)
        derivative = np.concatenate([s.task.coords_rate(xc, v), resp.ddx_o])
        return PlantOutput(
            derivative=derivative,
            q=np.concatenate(qs),
            dq=np.concatenate(terms.dq),
            ddq=np.concatenate(resp.ddq),
            pose=pose,
            velocity=v.copy(),
            acceleration=resp.ddx_o,
            F_e=resp.F_e,
            F_I=resp.F_I,
            closure_position=0.0,
            closure_velocity=0.0,
        )
