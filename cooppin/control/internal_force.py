"""The object-space torque map (34) and the internal-force law (35).

Eq. (34): ``J_e^-T tau = F_Ic + (J_o^T)^+ u``; eq. (35): ``F_Ic = K_I (F_Id -
F_I) + F_Id`` with the measured internal wrench ``F_I = N F_e``, N the
projector onto the null space of J_o^T (13). Hence

    tau = J_e^T [(I + K_I) F_Id + (J_o^T)^+ u]  -  J_e^T K_I N F_e,

affine in the measured F_e (no filter, as in the paper; the loop closes it
instantaneously). With no K_I (no force feedback) it is ``tau = J_e^T [F_Id +
(J_o^T)^+ u]``. For a diagonal K_I that is not a multiple of the identity,
K_I (F_Id - F_I) leaves the null space of J_o^T; the law is kept as printed.

A digital controller may close the internal-force loop through an integral
instead (:class:`IntegralForceLaw`, ``force_law = "integral"`` of
:mod:`cooppin.sim.digital`).
"""

from __future__ import annotations

import numpy as np

from cooppin.control.kinematics import Kinematics
from cooppin.linalg import mv, solve
from cooppin.signals import ControlLaw, Measurement, Reference


class InternalForceLaw:
    """Eqs. (34)-(35) with a fixed diagonal K_I (mn values, or None for no force feedback).

    Call it with an object-space command u [N, N m].

    Singular J_ei or J_o^T J_o are not checked here (the hot path); the
    simulation loop checks them at every logged sample. With a batch of planar
    measurements (leading axis B) every output has that axis too.
    """

    def __init__(self, K_I: np.ndarray | None = None):
        self.K_I = None if K_I is None else np.asarray(K_I, dtype=float)
        self._feedback: np.ndarray | None = None
        self._feedforward: float | np.ndarray = 1.0  # F_Ic = K_I (F_Id - F_I) + F_Id
        if self.K_I is not None:
            self._feedback = -self.K_I[:, None]  # d F_Ic / d F_I = -K_I, applied to F_I = N F_e
            self._feedforward = 1.0 + self.K_I

    def __call__(self, kin: Kinematics, meas: Measurement, ref: Reference, u: np.ndarray,
                 state_rate: np.ndarray | None = None) -> ControlLaw:
        """The :class:`~cooppin.signals.ControlLaw` of (34)-(35) for the command ``u`` [N, N m].

        ``tau_free = J_e^T [(I + K_I) F_Id + (J_o^T)^+ u]`` and ``force_gain = -J_e^T K_I N`` (None
        without K_I); ``state_rate`` is passed through unchanged.

        Args:
            kin: The controller's kinematics.
            meas: The measurement (q and the payload pose are read).
            ref: The reference (F_Id is read).
            u: The object-space command.
            state_rate: The controller's dz/dt, or None.
        """
        JT = kin.joint_jacobian(meas.q).mT  # J_e^T = blockdiag(J_ei^T)
        fm = kin.grasps.force_matrices(meas.pose)  # J_o, (J_o^T)^+, N: eqs. (10), (12), (13)
        tau_free = mv(JT, self._feedforward * ref.F_Id + mv(fm.pinv_T, u))
        gain = None if self._feedback is None else JT @ (self._feedback * fm.N)
        return ControlLaw(tau_free=tau_free, force_gain=gain, state_rate=state_rate)


class IntegralForceLaw:
    """A sampled controller's internal-force feedback through a wrench integral (``force_law = "integral"``).

    At each control sample, with the law ``tau = tau_free + L F_e`` and the sampled
    wrench reading y: ``cmd = tau_free + L F_Id + J_e^T N psi``, where
    ``psi <- psi + w_I h G (y - F_Id)``, ``G = J_e^-T L`` (``-K_I N`` for the paper's
    law). The integral is projected onto the internal-force subspace N of the
    current pose, so that it never pushes the payload: a torque-space integral
    would, once the grasp geometry has turned.

    Args:
        kin: The controller's own (nominal) kinematics.
        rate: The integral's rate w_I [1/s].
        period: The control period h [s].
        F_Id: Desired internal wrenches (mn).
    """

    def __init__(self, kin: Kinematics, rate: float, period: float, F_Id: np.ndarray):
        self.kin = kin
        self.rate = rate
        self.period = period
        self.F_Id = F_Id
        #: The wrench integral psi (mn).
        self.psi = np.zeros(F_Id.shape[0])

    def command(self, meas: Measurement, law: ControlLaw, F: np.ndarray, F_start: np.ndarray | None) -> np.ndarray:
        """The command of one control sample, the integral advanced by it.

        Args:
            meas: What the controller read (q and the payload pose are used).
            law: The controller's law at this sample, with a ``force_gain``.
            F: The sampled wrench reading y.
            F_start: At the first sample, the true wrenches: psi starts where the continuous
                loop is (it then gives the continuous torque); None afterwards.
        """
        assert law.force_gain is not None
        JT = self.kin.joint_jacobian(meas.q).T
        # G = J_e^-T L; for redundant arms J_e^T is tall and L lies in its range: least squares is exact
        G = (solve(JT, law.force_gain) if JT.shape[0] == JT.shape[1]
             else np.linalg.lstsq(JT, law.force_gain, rcond=None)[0])
        if F_start is not None:
            self.psi = G @ (F_start - self.F_Id)
        self.psi = self.psi + self.rate * self.period * (G @ (F - self.F_Id))
        N = self.kin.grasps.force_matrices(meas.pose).N
        cmd: np.ndarray = law.tau_free + law.force_gain @ self.F_Id + JT @ (N @ self.psi)
        return cmd
