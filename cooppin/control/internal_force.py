"""The object-space torque map (34) and the internal-force law (35).

Eq. (34): ``J_e^-T tau = F_Ic + (J_o^T)^+ u``; eq. (35): ``F_Ic = K_I (F_Id -
F_I) + F_Id`` with the measured internal wrench ``F_I = N F_e``, N the
projector onto the null space of J_o^T (13). Hence

    tau = J_e^T [(I + K_I) F_Id + (J_o^T)^+ u]  -  J_e^T K_I N F_e,

affine in the measured F_e (no filter, as in the paper; the loop closes it
instantaneously). With no K_I (no force feedback) it is ``tau = J_e^T [F_Id +
(J_o^T)^+ u]``. For a diagonal K_I that is not a multiple of the identity,
K_I (F_Id - F_I) leaves the null space of J_o^T; the law is kept as printed.
"""

from __future__ import annotations

import numpy as np

from cooppin.control.kinematics import Kinematics
from cooppin.linalg import mv
from cooppin.signals import ControlLaw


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

    def __call__(self, kin: Kinematics, meas, ref, u: np.ndarray, state_rate: np.ndarray | None = None) -> ControlLaw:
        """The :class:`~cooppin.signals.ControlLaw` of (34)-(35) for the command ``u`` [N, N m].

        ``tau_free = J_e^T [(I + K_I) F_Id + (J_o^T)^+ u]`` and ``force_gain = -J_e^T K_I N`` (None
        without K_I); ``state_rate`` is passed through unchanged.
        """
        JT = kin.joint_jacobian(meas.q).mT  # J_e^T = blockdiag(J_ei^T)
        _, P, Nproj = kin.grasps.force_matrices(meas.pose)  # J_o, (J_o^T)^+, N: eqs. (10), (12), (13)
        tau_free = mv(JT, self._feedforward * ref.F_Id + mv(P, u))
        gain = None if self._feedback is None else JT @ (self._feedback * Nproj)
        return ControlLaw(tau_free=tau_free, force_gain=gain, state_rate=state_rate)
