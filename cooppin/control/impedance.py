"""Object-level impedance with an internal-force impedance, after Caccavale, Chiacchio, Marino and Villani.

F. Caccavale, P. Chiacchio, A. Marino, L. Villani, "Six-DOF impedance control of dual-arm
cooperative manipulators", IEEE/ASME Trans. Mechatronics 13(5), 576-586, 2008. Their scheme has
two impedances: an *external* one at the object, between the desired frame and a compliant
frame, driven by the wrench the environment applies to the object,

    M_E dde + D_E de + K_E e = h_E,                                          (C1)

and an *internal* one at each end effector, between the grasp frame the object's compliant frame
implies and the reference of the arm's motion loop, driven by the internal wrench,

    M_I ddd_i + D_I dd_i + K_I d_i = h_I,i,                                  (C2)

the arms' inverse-dynamics motion loops tracking the references so obtained. The paper's
equations were not available to this project; the reading below is the project's.

Reading of (C1). The payload in cooppin touches no environment: h_E = 0, so the compliant frame is
the desired one and (C1) is imposed on the tracking error e_o = x_od - x_o (26) itself, realised
by inverse dynamics on the nominal model (eq. (25), or its operational-space form for redundant
arms, :func:`cooppin.control.ct.object_dynamics`):

    ddx_r = ddx_od + M_d^-1 (D_d de_o + K_d e_o),   u = M_c ddx_r + C_c dx_o + G_c.

On the nominal plant without tau_d the error then obeys M_d dde_o + D_d de_o + K_d e_o = 0 per
task coordinate; a disturbance tau_d meets the impedance as an unmodelled wrench on the object
(static compliance K_d^-1 M_d M_c^-1 of it).

Reading of (C2). The grasps are rigid, so the internal displacement d (mn values, one per grasp
wrench component) cannot become motion: it is the controller's state, moved by the internal-force
error through a mass and a damper, and the grasps' stiffness turns it into the commanded
internal wrench,

    M_I ddd + D_I dd = N (F_Id - F_e),   F_Ic = F_Id + N K_I d,
    tau = tau_arms + J_e^T [F_Ic + (J_o^T)^+ (D_o ddx_r + C_o dx_o + G_o)],

with tau_arms = D ddq_r + C dq + G the arms' own inverse dynamics at the joint accelerations
(23) of ddx_r (:func:`cooppin.control.ct.arm_inverse_dynamics`): the inverse-dynamics motion
loops of the arms, as in the paper. Its object wrench J_o^T J_e^-T tau is the u above, and the
arms' dynamics stay out of the internal wrench. F_I = N F_e is the measured internal wrench and
N the projector (13). Eliminating d, the
internal-force error e_F = F_I - F_Id obeys (uniform K_I)

    M_I dde_F + D_I de_F + K_I e_F = M_I ddw + D_I dw,

w being the internal wrench the command does not account for (model errors, tau_d): a
constant one is rejected, and e_F then decays with the characteristic polynomial
M_I s^2 + D_I s + K_I (time constant about D_I / K_I when heavily damped), which
``tests/test_baselines.py`` checks. The state z = (d, dd) starts at zero; its rate depends on the
measured F_e, so it comes from :meth:`ImpedanceController.state_derivative`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cooppin.control.base import Controller, diagonal
from cooppin.control.ct import batches, nominal, split_law
from cooppin.control.kinematics import Kinematics
from cooppin.linalg import mv
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.system.cooperative import CooperativeSystem

Array = NDArray[np.float64]

#: Default object impedance: 1 [kg, kg m^2], critically damped at 50 rad/s.
MASS, DAMPING, STIFFNESS = 1.0, 100.0, 2500.0
#: Default internal impedance: 1 [-], critically damped at 100 rad/s.
INTERNAL_MASS, INTERNAL_DAMPING, INTERNAL_STIFFNESS = 1.0, 200.0, 1.0e4


class ImpedanceController(Controller):
    """Object impedance (C1) by inverse dynamics and an internal-force impedance (C2).

    Args:
        kinematics: The arms' kinematics and grasps.
        model: The nominal system.
        mass: M_d [kg, kg m^2], 1 or n values > 0.
        damping: D_d [N s/m, N m s/rad], 1 or n values > 0.
        stiffness: K_d [N/m, N m/rad], 1 or n values > 0.
        internal_mass: M_I [s^2], 1 or mn values > 0.
        internal_damping: D_I [s], 1 or mn values > 0.
        internal_stiffness: K_I [-], 1 or mn values > 0.

    The equations and the reading of the paper are at the top of ``cooppin/control/impedance.py``.
    """

    name = "impedance"
    needs_model = True

    def __init__(self, kinematics: Kinematics, model: CooperativeSystem | None = None, mass: ArrayLike = MASS,
                 damping: ArrayLike = DAMPING, stiffness: ArrayLike = STIFFNESS,
                 internal_mass: ArrayLike = INTERNAL_MASS, internal_damping: ArrayLike = INTERNAL_DAMPING,
                 internal_stiffness: ArrayLike = INTERNAL_STIFFNESS):
        super().__init__(kinematics, model)
        self.nominal = nominal(model, self.label())
        n, mn = kinematics.n, kinematics.m * kinematics.n
        self.mass = diagonal("M_d", mass, n)
        self.damping = diagonal("D_d", damping, n)
        self.stiffness = diagonal("K_d", stiffness, n)
        self.internal_mass = diagonal("M_I", internal_mass, mn)
        self.internal_damping = diagonal("D_I", internal_damping, mn)
        self.internal_stiffness = diagonal("K_I", internal_stiffness, mn)
        self.supports_batch = batches(kinematics, self.nominal)

    @property
    def state_dim(self) -> int:
        """2mn: the internal displacement d and its rate."""
        return 2 * self.kin.m * self.kin.n

    def reference_acceleration(self, meas: Measurement, ref: Reference) -> Array:
        """ddx_r = ddx_od + M_d^-1 (D_d de_o + K_d e_o), the acceleration (C1) asks for.

        Args:
            meas: The measured state.
            ref: The desired motion.
        """
        e, de = self.tracking_error(meas, ref)
        return np.asarray(ref.ddx + (self.damping * de + self.stiffness * e) / self.mass, dtype=float)

    def law(self, meas: Measurement, ref: Reference, z: Array) -> ControlLaw:
        """The torques of ddx_r by inverse dynamics, arms and payload apart, with F_Ic = F_Id + N K_I d (C2).

        Args:
            meas: The measured state.
            ref: The desired motion.
            z: The controller's state.
        """
        mn = self.kin.m * self.kin.n
        N = self.kin.grasps.force_matrices(meas.pose).N
        F_Ic = ref.F_Id + mv(N, self.internal_stiffness * z[..., :mn])
        return split_law(self, self.nominal, meas, ref, self.reference_acceleration(meas, ref), F_Ic)

    def state_derivative(self, meas: Measurement, ref: Reference, z: Array, F_e: Array) -> Array:
        """(dd, ddd) with M_I ddd = N (F_Id - F_e) - D_I dd, from the measured grasp wrenches.

        Args:
            meas: The measured state.
            ref: The desired motion.
            z: The internal displacement d and its rate dd (2mn).
            F_e: The grasp wrenches measured (mn) [N, N m].
        """
        mn = self.kin.m * self.kin.n
        N = self.kin.grasps.force_matrices(meas.pose).N
        d_rate = z[..., mn:]
        push = mv(N, np.asarray(ref.F_Id - F_e, dtype=float)) - self.internal_damping * d_rate
        return np.concatenate([d_rate, push / self.internal_mass], axis=-1)
