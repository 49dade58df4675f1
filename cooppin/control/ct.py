"""Object-space computed torque on the nominal model, with the internal-force law (34)-(35).

The computed-torque controller of ``examples/custom_controller.py``, built in:

    ddx_r = ddx_od + k_d de_o + k_p e_o                                 (reference acceleration)
    u     = M_c(x_o) ddx_r + C_c(x_o, dx_o) dx_o + G_c(x_o)             (eq. (25) read left to right)
    tau   = J_e^T [(I + K_I) F_Id + (J_o^T)^+ u] - J_e^T K_I N F_e      (eqs. (34), (35))

with e_o = x_od - x_o (26). On a plant equal to the nominal model and without tau_d the applied
object wrench J_o^T J_e^-T tau is u (J_o^T N = 0, J_o^T F_Id = 0 for an internal F_Id and a
uniform K_I), so eq. (25) gives ddx_o = ddx_r and the error obeys, per task coordinate,

    de_o'' + k_d de_o' + k_p e_o = 0,

which ``tests/test_baselines.py`` checks against its closed form. The internal wrench follows
(35) as in the paper's controllers.

Redundant arms (J_ei of n x n_i, n_i > n) have no eq. (25) in x_o alone (the nominal model's
``terms`` refuses them). There M_c and C_c dx_o + G_c are formed from each arm's operational-space
dynamics (Khatib): Lambda_i = (J_ei D_i^-1 J_ei^T)^-1 and mu_i = Lambda_i (J_ei D_i^-1 (C_i dq_i +
G_i) - dJ_ei dq_i), so that the torques J_ei^T F_ei give Lambda_i ddx_ei + mu_i = F_ei - F_ei,load:

    M_c = D_o + sum_i J_oi^T Lambda_i J_oi
    C_c dx_o + G_c = C_o dx_o + G_o + sum_i J_oi^T (Lambda_i dJ_oi dx_o + mu_i).

For square J_ei these are the terms of eq. (25) exactly (``Lambda_i = J_ei^-T D_i J_ei^-1``); the
self-motion is left to the null-space posture term the loop adds (``Controller.torque_law``).
:func:`object_dynamics` is that model, shared with :mod:`cooppin.control.impedance` and
:mod:`cooppin.control.bonitz_hsia`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cooppin.control.base import Controller, diagonal
from cooppin.control.kinematics import Kinematics
from cooppin.errors import OptionError
from cooppin.linalg import inv, mv, solve
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.system.cooperative import CooperativeSystem

Array = NDArray[np.float64]

#: Default gains: critically damped at 50 rad/s [1/s^2], [1/s]; K_I of (35) as the paper's [-].
CT_KP, CT_KD, CT_FORCE_KI = 2500.0, 100.0, 100.0


class ObjectDynamics(NamedTuple):
    """Eq. (25) at one state of the nominal model: ``M_c ddx_o + h = u``.

    Attributes:
        M_c: The object-space inertia (n x n, or B x n x n for a batch).
        h: ``C_c dx_o + G_c`` (n, or B x n) [N, N m].
    """

    M_c: Array
    h: Array

    def inverse_dynamics(self, ddx: Array) -> Array:
        """The object wrench u = M_c ddx + C_c dx_o + G_c that gives the acceleration ``ddx`` [N, N m].

        Args:
            ddx: The payload acceleration wanted (n, or B x n) [m/s^2, rad/s^2].
        """
        return np.asarray(mv(self.M_c, np.asarray(ddx, dtype=float)) + self.h, dtype=float)


class ArmInverseDynamics(NamedTuple):
    """Eq. (25)'s inverse dynamics split between the arms and the payload.

    Attributes:
        tau_arms: The torques that give the arms the joint accelerations of ddx_o with no load,
            ``D_i ddq_i + C_i dq_i + G_i`` (N, or B x N) [N m].
        payload: The wrench the grasps must apply to the payload, ``D_o ddx_o + C_o dx_o + G_o``
            (n, or B x n) [N, N m].

    ``J_o^T J_e^-T tau_arms + payload`` is the u of eq. (25); applying ``tau_arms + J_e^T [F_Ic +
    (J_o^T)^+ payload]`` leaves the arms' own dynamics out of the internal wrench.
    """

    tau_arms: Array
    payload: Array


def arm_inverse_dynamics(model: CooperativeSystem, meas: Measurement, ddx: Array) -> ArmInverseDynamics:
    """The arms' and the payload's parts of the inverse dynamics of the payload acceleration ``ddx``.

    Square arms: ``ddq_i = A_i ddx + dA_i dx_o`` (23) in each arm's eq. (1) (one state or a batch);
    redundant arms: ``J_ei^T (Lambda_i (J_oi ddx + dJ_oi dx_o) + mu_i)``, their operational-space
    form (the same torques for a square J_ei).

    Args:
        model: The nominal system.
        meas: The measured state.
        ddx: The payload acceleration wanted [m/s^2, rad/s^2].
    """
    v = np.asarray(meas.velocity, dtype=float)
    if not model.redundant:
        t = model.terms(meas.q, meas.pose, v, check=False)
        taus = [mv(a.D, mv(A, ddx) + mv(dA, v)) + mv(a.C, dq) + a.G
                for a, A, dA, dq in zip(t.arms, t.A, t.dA, t.dq)]
        return ArmInverseDynamics(np.concatenate(taus, axis=-1), mv(t.D_o, ddx) + mv(t.C_o, v) + t.G_o)
    return operational_space_torques(model, meas, ddx)


class ArmOperationalSpace(NamedTuple):
    """One arm's operational-space dynamics at its grasp (Khatib), for any J_ei of full row rank.

    Attributes:
        J_oi: The grasp Jacobian (20), (93) (n x n).
        dJ_oi: Its time derivative.
        J: J_ei (n x n_i).
        Lam: Lambda_i = (J_ei D_i^-1 J_ei^T)^-1 (n x n).
        mu: Lambda_i (J_ei D_i^-1 (C_i dq_i + G_i) - dJ_ei dq_i) (n).
    """

    J_oi: Array
    dJ_oi: Array
    J: Array
    Lam: Array
    mu: Array


def operational_space(model: CooperativeSystem, meas: Measurement) -> list[ArmOperationalSpace]:
    """Every arm's :class:`ArmOperationalSpace` at the measured state (one state; the arms' own dq).

    Args:
        model: The nominal system.
        meas: The measured state.
    """
    v = np.asarray(meas.velocity, dtype=float)
    out = []
    for arm, q_i, dq_i, Jo, dJo in zip(model.arms, model.split_joints(meas.q), model.split_joints(meas.dq),
                                       model.grasps.jacobians(meas.pose),
                                       model.grasps.jacobian_derivatives(meas.pose, v)):
        a = arm.terms(q_i, dq_i)
        DinvJT = solve(a.D, np.ascontiguousarray(a.J.T))  # D_i^-1 J_ei^T
        Lam = inv(a.J @ DinvJT)
        out.append(ArmOperationalSpace(Jo, dJo, a.J, Lam, Lam @ (DinvJT.T @ (a.C @ dq_i + a.G) - a.dJ @ dq_i)))
    return out


def payload_wrench(model: CooperativeSystem, meas: Measurement, ddx: Array) -> Array:
    """D_o ddx + C_o dx_o + G_o, eq. (9): what the grasps apply for the payload acceleration ``ddx``.

    Args:
        model: The nominal system.
        meas: The measured state (one state).
        ddx: The payload acceleration [m/s^2, rad/s^2].
    """
    payload, v = model.payload, np.asarray(meas.velocity, dtype=float)
    return np.asarray(payload.mass_matrix(meas.pose) @ ddx + payload.coriolis_matrix(meas.pose, v) @ v
                      + payload.gravity_vector(meas.pose), dtype=float)


def operational_space_dynamics(model: CooperativeSystem, meas: Measurement) -> ObjectDynamics:
    """M_c and C_c dx_o + G_c from the arms' operational-space dynamics (any J_ei of full row rank).

    Args:
        model: The nominal system.
        meas: The measured state (one state, not a batch); the arms' own dq is used.
    """
    v = np.asarray(meas.velocity, dtype=float)
    M_c = np.array(model.payload.mass_matrix(meas.pose), dtype=float)
    h = payload_wrench(model, meas, np.zeros_like(v))
    for arm in operational_space(model, meas):
        M_c += arm.J_oi.T @ arm.Lam @ arm.J_oi
        h = h + arm.J_oi.T @ (arm.Lam @ (arm.dJ_oi @ v) + arm.mu)
    return ObjectDynamics(M_c=M_c, h=h)


def operational_space_torques(model: CooperativeSystem, meas: Measurement, ddx: Array) -> ArmInverseDynamics:
    """:func:`arm_inverse_dynamics` in the operational-space form, for any J_ei of full row rank (one state).

    ``tau_i = J_ei^T (Lambda_i (J_oi ddx + dJ_oi dx_o) + mu_i)``.

    Args:
        model: The nominal system.
        meas: The measured state; the arms' own dq is used.
        ddx: The payload acceleration wanted [m/s^2, rad/s^2].
    """
    v = np.asarray(meas.velocity, dtype=float)
    taus = [a.J.T @ (a.Lam @ (a.J_oi @ ddx + a.dJ_oi @ v) + a.mu) for a in operational_space(model, meas)]
    return ArmInverseDynamics(np.concatenate(taus), payload_wrench(model, meas, ddx))


def split_law(controller: Controller, model: CooperativeSystem, meas: Measurement, ref: Reference, ddx: Array,
              F_c: Array) -> ControlLaw:
    """The torques ``tau_arms + J_e^T [F_c + (J_o^T)^+ payload]`` of :func:`arm_inverse_dynamics`.

    The payload accelerates at ``ddx`` on the nominal plant, and the grasps add the internal
    wrench ``F_c`` (its part in the null space of J_o^T).

    Args:
        controller: The controller whose :meth:`~cooppin.control.base.Controller.object_law` maps
            grasp wrenches to torques.
        model: The nominal system.
        meas: The measured state.
        ref: The desired motion (its F_Id is replaced by ``F_c``).
        ddx: The payload acceleration wanted [m/s^2, rad/s^2].
        F_c: The commanded internal wrench (mn) [N, N m].
    """
    split = arm_inverse_dynamics(model, meas, ddx)
    law = controller.object_law(meas, ref._replace(F_Id=F_c), split.payload)
    return law._replace(tau_free=law.tau_free + split.tau_arms)


def object_dynamics(model: CooperativeSystem, meas: Measurement) -> ObjectDynamics:
    """Eq. (25)'s M_c and C_c dx_o + G_c of the nominal model at the measured state.

    Square arms: ``model.terms`` (one state or a batch); redundant arms: the operational-space
    form of :func:`operational_space_dynamics`.

    Args:
        model: The nominal system.
        meas: The measured state.
    """
    if model.redundant:
        return operational_space_dynamics(model, meas)
    terms = model.terms(meas.q, meas.pose, meas.velocity, check=False)
    return ObjectDynamics(M_c=terms.M_c, h=mv(terms.C_c, np.asarray(meas.velocity, dtype=float)) + terms.G_c)


def nominal(model: CooperativeSystem | None, label: str) -> CooperativeSystem:
    """``model``, once it is given.

    Args:
        model: The nominal system a controller with ``needs_model`` receives.
        label: The controller's name, for the message.

    Raises:
        OptionError: No model.
    """
    if model is None:
        raise OptionError(f"controller {label!r} needs the nominal model and got none")
    return model


def batches(kinematics: Kinematics, model: CooperativeSystem) -> bool:
    """True when the model-based laws here broadcast over a batch: planar poses and square arms.

    Args:
        kinematics: The controller's kinematics.
        model: The nominal system.
    """
    return bool(kinematics.task.batchable) and not model.redundant


class ComputedTorqueController(Controller):
    """Object-space computed torque on the nominal model with the internal-force law (35).

    Args:
        kinematics: The arms' kinematics and grasps.
        model: The nominal system (eq. (25) or its operational-space form).
        kp: k_p [1/s^2], 1 or n values > 0.
        kd: k_d [1/s], 1 or n values > 0.
        force_ki: K_I of (35) [-], 1 or mn values >= 0 (0: no internal-force feedback).

    The equations are at the top of ``cooppin/control/ct.py``.
    """

    name = "ct"
    needs_model = True

    def __init__(self, kinematics: Kinematics, model: CooperativeSystem | None = None, kp: ArrayLike = CT_KP,
                 kd: ArrayLike = CT_KD, force_ki: ArrayLike = CT_FORCE_KI):
        super().__init__(kinematics, model)
        self.nominal = nominal(model, self.label())
        self.kp = diagonal("k_p", kp, kinematics.n)
        self.kd = diagonal("k_d", kd, kinematics.n)
        self.force_ki = diagonal("K_I", force_ki, kinematics.m * kinematics.n, allow_zero=True)
        self.supports_batch = batches(kinematics, self.nominal)

    def law(self, meas: Measurement, ref: Reference, z: Array) -> ControlLaw:
        """The wrench u = M_c (ddx_od + k_d de + k_p e) + C_c dx_o + G_c, applied through (34)-(35).

        Args:
            meas: The measured state.
            ref: The desired motion.
            z: The controller's state.
        """
        e, de = self.tracking_error(meas, ref)
        u = object_dynamics(self.nominal, meas).inverse_dynamics(ref.ddx + self.kd * de + self.kp * e)
        return self.object_law(meas, ref, u, force_ki=self.force_ki)
