"""Internal force-based impedance control, after Bonitz and Hsia.

R. G. Bonitz, T. C. Hsia, "Internal force-based impedance control for cooperating manipulators",
IEEE Trans. Robotics and Automation 12(1), 78-89, 1996. Their idea: each end effector gets a
target impedance driven by the *internal* part of its contact wrench rather than the whole of it,

    M_e dde_e + D_e de_e + K_e e_e = -(F_I - F_Id),                          (B1)

e_e the stacked end-effector pose errors, so that the object's motion and its internal wrench are
controlled at once and without fighting each other. The paper's equations were not available to
this project; the reading below is the project's.

Reading. The grasps are rigid, so e_e = J_o e_o (eq. (10)) and (B1) splits along the force split
(12)-(13). Its J_o^T part is free of the internal wrench (J_o^T F_I = 0): the object's impedance
is the grasps' impedances summed through the grasp map,

    M_g dde_o + D_g de_o + K_g e_o = 0,   M_g = J_o^T M_e J_o, D_g = J_o^T D_e J_o, K_g = J_o^T K_e J_o,

realised by inverse dynamics on the nominal model (:func:`cooppin.control.ct.object_dynamics`):
ddx_r = ddx_od + M_g^-1 (D_g de_o + K_g e_o), u = M_c ddx_r + C_c dx_o + G_c. With
proportional gains (D_e = 2 zeta omega M_e, K_e = omega^2 M_e, the defaults) the object error obeys
dde_o + 2 zeta omega de_o + omega^2 e_o = 0 whatever the grasp geometry. Its N part (13) cannot
become motion; it sets the internal wrench the impedance asks for,

    F_Ir = N (F_Id - M_e J_o (ddx_od - ddx_r) - D_e J_o de_o - K_e J_o e_o),

which equals F_Id for an internal F_Id (N F_Id = F_Id, as the paper's) when the grasps' gains are
the same in every direction (N J_o = 0); a part of F_Id outside the null space is dropped. The
internal wrench is brought to F_Ir by a proportional-integral law on the internal-force error,
fed back only through the projector N (13):

    F_c = (J_o^T)^+ u_o + F_Ir + N [K_F (F_Ir - F_I) + K_FI xi],   dxi/dt = N (F_Ir - F_I),
    tau = tau_arms + J_e^T F_c,

with F_I = N F_e measured, u_o = D_o ddx_r + C_o dx_o + G_o the payload's part of u and
tau_arms = D ddq_r + C dq + G the arms' own inverse dynamics at the joint accelerations (23) of
ddx_r (:func:`cooppin.control.ct.arm_inverse_dynamics`, the model-based part of the scheme), which
keeps the arms' dynamics out of the internal wrench; J_o^T J_e^-T tau is u. Every force
correction lies in the null space of J_o^T (J_o^T N = 0), so it leaves the object wrench
unchanged for any diagonal K_F, K_FI (unlike (35) with a non-uniform K_I). With a constant
unmodelled internal wrench the internal-force error decays as exp(-K_FI t / (1 + K_F)) (uniform
gains): both properties are checked in ``tests/test_baselines.py``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cooppin.control.base import Controller, diagonal
from cooppin.control.ct import batches, nominal, split_law
from cooppin.control.kinematics import Kinematics
from cooppin.linalg import mv, solve
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.system.cooperative import CooperativeSystem

Array = NDArray[np.float64]

#: Default grasp impedance per wrench component: 1 [kg, kg m^2], critically damped at 50 rad/s.
MASS, DAMPING, STIFFNESS = 1.0, 100.0, 2500.0
#: Default internal-force gains: K_F [-], K_FI [1/s]. K_F < 1 keeps the direct force loop stable
#: when sampled (its loop gain per sample is K_F, docs/digital.md); K_FI h = 0.1 at 1 kHz.
FORCE_KP, FORCE_KI = 0.5, 100.0


class Targets(NamedTuple):
    """What the law and the state's rate share at one state.

    Attributes:
        ddx_r: The payload acceleration the object impedance asks for (n) [m/s^2, rad/s^2].
        F_Ir: The internal wrench the impedance asks for (mn).
        N: The projector (13) (mn x mn).
    """

    ddx_r: Array
    F_Ir: Array
    N: Array


class BonitzHsiaController(Controller):
    """Grasp impedances (B1) on the internal wrench: object motion by inverse dynamics, F_I through N.

    Args:
        kinematics: The arms' kinematics and grasps.
        model: The nominal system.
        mass: M_e per grasp wrench component [kg, kg m^2], 1 or mn values > 0.
        damping: D_e [N s/m, N m s/rad], 1 or mn values > 0.
        stiffness: K_e [N/m, N m/rad], 1 or mn values > 0.
        force_kp: K_F [-], 1 or mn values >= 0.
        force_ki: K_FI [1/s], 1 or mn values >= 0.

    The equations and the reading of the paper are at the top of ``cooppin/control/bonitz_hsia.py``.
    """

    name = "bonitz_hsia"
    needs_model = True

    def __init__(self, kinematics: Kinematics, model: CooperativeSystem | None = None, mass: ArrayLike = MASS,
                 damping: ArrayLike = DAMPING, stiffness: ArrayLike = STIFFNESS, force_kp: ArrayLike = FORCE_KP,
                 force_ki: ArrayLike = FORCE_KI):
        super().__init__(kinematics, model)
        self.nominal = nominal(model, self.label())
        mn = kinematics.m * kinematics.n
        self.mass = diagonal("M_e", mass, mn)
        self.damping = diagonal("D_e", damping, mn)
        self.stiffness = diagonal("K_e", stiffness, mn)
        self.force_kp = diagonal("K_F", force_kp, mn, allow_zero=True)
        self.force_ki = diagonal("K_FI", force_ki, mn, allow_zero=True)
        self.supports_batch = batches(kinematics, self.nominal)

    @property
    def state_dim(self) -> int:
        """mn: xi, the integral of the projected internal-force error."""
        return self.kin.m * self.kin.n

    def targets(self, meas: Measurement, ref: Reference) -> Targets:
        """The acceleration ddx_r and the wrench F_Ir of (B1) split by the grasp map, and N, at this state.

        Args:
            meas: The measured state.
            ref: The desired motion.
        """
        e, de = self.tracking_error(meas, ref)
        J_o, _, N = self.kin.grasps.force_matrices(meas.pose)
        JoT = J_o.mT
        Je, dJe = mv(J_o, e), mv(J_o, de)
        M_g = JoT @ (self.mass[:, None] * J_o)  # the object impedance the grasps give
        ddx_r = ref.ddx + solve(M_g, mv(JoT, self.damping * dJe + self.stiffness * Je))
        residual = self.mass * mv(J_o, ref.ddx - ddx_r) + self.damping * dJe + self.stiffness * Je
        return Targets(ddx_r=ddx_r, F_Ir=mv(N, ref.F_Id - residual), N=N)

    def law(self, meas: Measurement, ref: Reference, z: Array) -> ControlLaw:
        """The torques of ddx_r by inverse dynamics, arms and payload apart, with F_c of (B1); affine in F_e.

        Args:
            meas: The measured state.
            ref: The desired motion.
            z: The controller's state.
        """
        tg = self.targets(meas, ref)
        N, kp = tg.N, self.force_kp
        F_c = tg.F_Ir + mv(N, kp * tg.F_Ir + self.force_ki * z)
        JT = self.kin.joint_jacobian(meas.q).mT
        law = split_law(self, self.nominal, meas, ref, tg.ddx_r, F_c)
        return law._replace(force_gain=-(JT @ (N @ (kp[:, None] * N))))

    def state_derivative(self, meas: Measurement, ref: Reference, z: Array, F_e: Array) -> Array:
        """The rate dxi/dt = N (F_Ir - N F_e), from the measured grasp wrenches.

        Args:
            meas: The measured state.
            ref: The desired motion.
            z: xi, the integral of the projected internal-force error (mn).
            F_e: The grasp wrenches as measured (mn) [N, N m].
        """
        tg = self.targets(meas, ref)
        return mv(tg.N, tg.F_Ir - mv(tg.N, np.asarray(F_e, dtype=float)))
