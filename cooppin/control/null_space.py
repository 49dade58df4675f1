"""The null-space posture term of redundant arms, added on the controller seam.

An object-space controller (PID (28), NPID (63), CNN (94), a user's own) commands
torques ``tau = J_e^T F``: it acts on the end effectors and leaves the self-motion
of a redundant arm (n_i > n joints, J_ei n x n_i) to itself, so gravity and the
Coriolis terms let an elbow drift. Every redundant arm gets a posture PD through
the dynamically consistent null-space projector of J_ei,

    tau_null_i = (I - J_ei^T Jbar_ei^T) (-k_p (q_i - q_rest_i) - k_d dq_i),
    Jbar_ei    = D_i^-1 J_ei^T (J_ei D_i^-1 J_ei^T)^-1,

with D_i the arm's inertia of the *nominal* model (the controller's knowledge, as
for the CNN). Because ``J_ei D_i^-1 (I - J_ei^T Jbar_ei^T) = 0``, the term
produces no acceleration of the end effector and so no grasp wrench: in the
closed chain's KKT system (docs/design.md) the torques reach the constraint
forces only through ``J_e D^-1 tau``. With the plant's D equal to the nominal
one it changes neither F_e nor the payload's motion at that instant.

:meth:`cooppin.control.base.Controller.torque_law` adds it to whatever law a
controller returns, so no controller needs code of its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.control.gains import diagonal
from cooppin.system.cooperative import CooperativeSystem


class NullSpacePosture:
    """The posture PD of every redundant arm through its dynamically consistent null-space projector.

    Args:
        model: The nominal cooperative system (its arms' D_i and J_ei).
        rests: Per arm, the rest posture q_rest_i [rad] (None for a non-redundant arm).
        kp: Per arm, the posture stiffness [N m/rad] (a number, or one per joint).
        kd: Per arm, the posture damping [N m s/rad].

    Arms with n_i = n, and redundant arms whose gains are both zero, get no term.
    """

    def __init__(self, model: CooperativeSystem, rests: Sequence[np.ndarray | None], kp: Sequence[ArrayLike],
                 kd: Sequence[ArrayLike]) -> None:
        self.model = model
        self.slices = model.joint_slices
        self.arms: list[int] = []
        self.rests: list[np.ndarray | None] = []
        self.kp: list[np.ndarray] = []
        self.kd: list[np.ndarray] = []
        for i, arm in enumerate(model.arms):
            p = diagonal(f"{arm.name}.null_kp", kp[i], arm.dof, allow_zero=True)
            d = diagonal(f"{arm.name}.null_kd", kd[i], arm.dof, allow_zero=True)
            redundant = arm.dof > model.n
            rest = None if rests[i] is None else np.asarray(rests[i], dtype=float).reshape(arm.dof)
            self.rests.append(rest)
            self.kp.append(p)
            self.kd.append(d)
            if redundant and rest is not None and (np.any(p > 0) or np.any(d > 0)):
                self.arms.append(i)

    @property
    def active(self) -> bool:
        """True when some arm gets a term."""
        return bool(self.arms)

    def projector(self, i: int, q_i: np.ndarray) -> np.ndarray:
        """``I - J_ei^T Jbar_ei^T`` of arm i at q_i (n_i x n_i), the dynamically consistent null-space projector."""
        arm = self.model.arms[i]
        J = arm.jacobian(q_i)
        Dinv_JT = np.linalg.solve(arm.mass_matrix(q_i), J.T)  # D^-1 J^T
        Lambda_J_Dinv = np.linalg.solve(J @ Dinv_JT, Dinv_JT.T)  # (J D^-1 J^T)^-1 J D^-1 = Jbar^T
        P: np.ndarray = np.eye(arm.dof) - J.T @ Lambda_J_Dinv
        return P

    def torque(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """tau_null stacked over the arms (N) at joint positions ``q`` and rates ``dq``, zeros for arms without a term.

        A batch (B x N) row by row.
        """
        if q.ndim == 2:
            return np.stack([self.torque(qk, dqk) for qk, dqk in zip(q, dq)])
        out = np.zeros(q.shape[-1])
        for i in self.arms:
            sl = self.slices[i]
            rest = self.rests[i]
            assert rest is not None  # arms with a term have a rest posture
            q_i, dq_i = q[sl], dq[sl]
            out[sl] = self.projector(i, q_i) @ (-self.kp[i] * (q_i - rest) - self.kd[i] * dq_i)
        return out

    def describe(self) -> dict[str, Any]:
        """JSON-ready: per arm with a term, its rest posture and gains."""
        return {self.model.arms[i].name: {"q_rest": self.rests[i].tolist(),  # type: ignore[union-attr]
                                          "null_kp": self.kp[i].tolist(), "null_kd": self.kd[i].tolist()}
                for i in self.arms}
