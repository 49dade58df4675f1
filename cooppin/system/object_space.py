"""Eq. (25) assembled from the stacked arm terms: the closed chain reduced to object space.

Eqs. (19)-(25) and the grasp forces of (1), (9), (11)-(14); the system they describe is
:class:`~cooppin.system.cooperative.CooperativeSystem`, whose ``terms`` and ``response`` use them.

For arm i let ``A_i = J_ei^-1 J_oi`` (n_i x n), so that eq. (22) is
``dq_i = A_i dx_o`` and eq. (23) is ``ddq_i = A_i ddx_o + dA_i dx_o`` with
``dA_i = d/dt(J_ei^-1 J_oi) = J_ei^-1 (dJ_oi - dJ_ei A_i)``. Because D, C and
J_e are block diagonal (3), the terms under eq. (25) are sums over the arms:

- ``M_c = D_o + J_o^T J_e^-T D J_e^-1 J_o = D_o + sum_i A_i^T D_i A_i``
- ``C_c = C_o + J_o^T J_e^-T (D d/dt(J_e^-1 J_o) + C J_e^-1 J_o)
        = C_o + sum_i A_i^T (D_i dA_i + C_i A_i)``
- ``G_c = G_o + J_o^T J_e^-T (G - tau_d) = G_o + sum_i A_i^T (G_i - tau_di)``
- ``u   = J_o^T J_e^-T tau = sum_i A_i^T tau_i``

and eq. (25) is ``M_c ddx_o + C_c dx_o + G_c = u``: the arms' equation (2)
with F_e from (14) and dq, ddq from (22), (23) substituted is eq. (24);
multiplying (24) by J_o^T J_e^-T removes F_I (13) and leaves (25). The grasp forces follow
from each arm's eq. (1): ``F_ei = J_ei^-T (tau_i + tau_di - D_i ddq_i - C_i dq_i
- G_i)``, split by eq. (12) into ``F_I`` and ``(J_o^T)^+ F_o``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from cooppin.linalg import inv, mv
from cooppin.model.arm import ArmTerms

#: Joint values of all arms: a stacked N-vector (B x N for a batch) or one vector per arm.
JointValues: TypeAlias = "np.ndarray | Sequence[np.ndarray]"


@dataclass(frozen=True)
class ClosedChainTerms:
    """Every quantity of eqs. (19)-(25) at one state of the closed chain.

    Attributes:
        q, dq: Joint positions and velocities per arm (dq from eq. (22)).
        arms: Each arm's D_i, C_i, G_i, J_ei, dJ_ei at (q_i, dq_i).
        J_oi, dJ_oi: Grasp Jacobians (20), (93) and their time derivatives.
        J_o: Stacked grasp Jacobian (10), mn x n.
        A, dA: ``J_ei^-1 J_oi`` and its time derivative, per arm.
        M_c, C_c, G_c: The matrices under eq. (25) (G_c includes -tau_d).
        D_o, C_o, G_o: The payload's terms of eq. (9).
    """

    q: tuple[np.ndarray, ...]
    dq: tuple[np.ndarray, ...]
    arms: tuple[ArmTerms, ...]
    J_oi: tuple[np.ndarray, ...]
    dJ_oi: tuple[np.ndarray, ...]
    J_o: np.ndarray
    A: tuple[np.ndarray, ...]
    dA: tuple[np.ndarray, ...]
    M_c: np.ndarray
    C_c: np.ndarray
    G_c: np.ndarray
    D_o: np.ndarray
    C_o: np.ndarray
    G_o: np.ndarray

    def u(self, tau: Sequence[np.ndarray]) -> np.ndarray:
        """The object-space wrench u = J_o^T J_e^-T tau of eq. (25), from per-arm torques [N, N m]."""
        u: np.ndarray = np.sum([mv(A.mT, np.asarray(t, dtype=float)) for A, t in zip(self.A, tau)], axis=0)
        return u

    def inverse_dynamics(self, ddx_o: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The object-space wrench u that gives the payload acceleration ``ddx_o``: eq. (25) read left to right.

        ``u = M_c ddx_o + C_c dx_o + G_c`` [N, N m], with ``velocity`` dx_o; for one state or, like
        every field, a batch.
        """
        ddx, v = np.asarray(ddx_o, dtype=float), np.asarray(velocity, dtype=float)
        u: np.ndarray = mv(self.M_c, ddx) + mv(self.C_c, v) + self.G_c
        return u


@dataclass(frozen=True)
class ClosedChainResponse:
    """What eqs. (25), (23), (1) and (12) give for one torque at one state."""

    ddx_o: np.ndarray
    ddq: tuple[np.ndarray, ...]
    F_e: np.ndarray  # mn, wrench each gripper applies to the payload, task coordinates
    F_I: np.ndarray  # mn, internal part (null space of J_o^T)
    F_o: np.ndarray  # n, J_o^T F_e


@dataclass(frozen=True)
class ObjectSpaceDynamics:
    """Eq. (25) at one state, stacked over the arms (every array may carry a leading batch axis).

    Attributes:
        J_e_inv: blockdiag(J_ei^-1), N x mn.
        A: ``J_e^-1 J_o`` (N x n), so that dq = A dx_o, eq. (22).
        dq: The joint velocities of eq. (22) (N).
        dAv: ``(dA/dt) dx_o`` (N), so that ddq = A ddx_o + dAv, eq. (23).
        M_c: ``D_o + A^T D A``, eq. (25).
        rhs0: Eq. (25)'s right side at tau = 0, ``-(C_c dx_o + G_c)`` with tau_d in G_c.
    """

    J_e_inv: np.ndarray
    A: np.ndarray
    dq: np.ndarray
    dAv: np.ndarray
    M_c: np.ndarray
    rhs0: np.ndarray

    def u(self, tau: np.ndarray) -> np.ndarray:
        """The object-space wrench u = J_o^T J_e^-T tau = A^T tau of eq. (25), from stacked torques [N, N m]."""
        return mv(self.A.mT, tau)


def velocity_map(J_e: np.ndarray, J_o: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J_e^-1, A = J_e^-1 J_o, dq = A dx_o) of eqs. (21)-(22), for block-diagonal J_e (or a batch).

    ``velocity`` is the payload velocity dx_o [m/s, rad/s].
    """
    J_e_inv = inv(J_e)  # block diagonal: each block J_ei^-1
    A = J_e_inv @ J_o
    return J_e_inv, A, mv(A, velocity)


def object_space_dynamics(J_e_inv: np.ndarray, A: np.ndarray, dq: np.ndarray, D: np.ndarray, h: np.ndarray,
                          dJdq: np.ndarray, dJ_o: np.ndarray, velocity: np.ndarray, tau_d: np.ndarray,
                          D_o: np.ndarray, payload_bias: np.ndarray) -> ObjectSpaceDynamics:
    """Eq. (25) assembled from the stacked arm terms: the one place that forms M_c and its right side.

    Args:
        J_e_inv: blockdiag(J_ei^-1), N x mn, from :func:`velocity_map`.
        A: ``J_e^-1 J_o`` (N x n), from :func:`velocity_map`.
        dq: The joint velocities A dx_o of eq. (22) (N), from :func:`velocity_map`.
        D: blockdiag(D_i) [kg m^2].
        h: Stacked C_i dq_i + G_i [N m].
        dJdq: Stacked dJ_ei dq_i [m/s^2, rad/s^2].
        dJ_o: dJ_o/dt (mn x n).
        velocity: The payload velocity dx_o [m/s, rad/s].
        tau_d: Stacked disturbance torques (N) [N m].
        D_o: The payload's D_o [kg, kg m^2].
        payload_bias: The payload's C_o dx_o + G_o [N, N m].
    """
    dAv = mv(J_e_inv, mv(dJ_o, velocity) - dJdq)  # dA dx_o, eq. (23)
    AT = A.mT
    M_c = D_o + AT @ D @ A
    rhs0 = mv(AT, tau_d - h - mv(D, dAv)) - payload_bias
    return ObjectSpaceDynamics(J_e_inv=J_e_inv, A=A, dq=dq, dAv=dAv, M_c=M_c, rhs0=rhs0)


def coriolis_gravity(J_e_inv: np.ndarray, A: np.ndarray, D: np.ndarray, C: np.ndarray, G: np.ndarray,
                     dJ: np.ndarray, dJ_o: np.ndarray, tau_d: np.ndarray, C_o: np.ndarray,
                     G_o: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dA, C_c, G_c) of eq. (25) as matrices, beside :func:`object_space_dynamics` (which forms M_c).

    The plants need only ``C_c dx_o + G_c`` (``object_space_dynamics``'s right side); the users of
    :meth:`CooperativeSystem.terms` (the theory's bounds, a model-based controller) take the matrices,
    which this one place forms (every array may carry a leading batch axis):
    ``dA = J_e^-1 (dJ_o - dJ_e A)``, ``C_c = C_o + A^T (D dA + C A)``, ``G_c = G_o + A^T (G - tau_d)``.

    Args:
        J_e_inv: blockdiag(J_ei^-1), from :func:`velocity_map`.
        A: ``J_e^-1 J_o``, from :func:`velocity_map`.
        D: blockdiag(D_i) (N x N) [kg m^2].
        C: blockdiag(C_i) (N x N).
        G: Stacked G_i (N) [N m].
        dJ: blockdiag(dJ_ei) (mn x N).
        dJ_o: dJ_o/dt (mn x n).
        tau_d: Stacked disturbance torques (N) [N m].
        C_o: The payload's C_o of eq. (9).
        G_o: The payload's G_o of eq. (9) [N, N m].
    """
    dA = J_e_inv @ (dJ_o - dJ @ A)  # d/dt (J_e^-1 J_o), so that ObjectSpaceDynamics.dAv = dA dx_o
    AT = A.mT
    return dA, C_o + AT @ (D @ dA + C @ A), G_o + mv(AT, G - tau_d)
