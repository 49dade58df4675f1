"""The Chebyshev neural-network (CNN) controller, eqs. (94)-(97): the paper's comparison baseline.

    e_o = x_o - x_od                                                      (95)
    s   = de_o + Lambda e_o = dx_o - v,   v = dx_od - Lambda e_o            (96)
    tau = W_M^T Z_M dv + W_C^T Z_C v + W_G^T Z_G + W_tau^T Z_tau
          - Lambda_phi K_D s + J_e^T (F_Id + K_I int_0^t (F_Id - F_I) dt)   (94)
    dW_M   = -Q_M^-1   (Z_M dv s^T Lambda_phi^T + sigma_M W_M)              (97)
    dW_C   = -Q_C^-1   (Z_C v  s^T Lambda_phi^T + sigma_C W_C)
    dW_G   = -Q_G^-1   (Z_G    s^T Lambda_phi^T + sigma_G W_G)
    dW_tau = -Q_tau^-1 (Z_tau  s^T Lambda_phi^T + sigma_tau W_tau)

Note the sign of (95): e_o here is the opposite of the PID's e_o (26); the run
record's ``e`` column stays x_od - x_o. ``dv = ddx_od - Lambda de_o``.

**Where the paper is silent, these are the project's choices.**

- *Lambda_phi(q) = J_e^T (J_o^T)^+* (N x n). Since J_o^T J_e^-T Lambda_phi = I,
  the damping torque ``-Lambda_phi K_D s`` reaches the payload (25) as exactly
  ``-K_D s``, and so does the adaptation direction ``Lambda_phi s`` of (97).
  K_D is n x n diagonal, placed next to s (the paper prints ``K_D Lambda_phi s``,
  which for an N x N K_D would not map to a payload damping unless K_D = k I).
- *Basis*: a Chebyshev functional-link expansion (Patra and Kot, the paper's
  [44]) of the joint angles and velocities, normalized smoothly into (-1, 1):
  ``x_j = tanh(q_j / angle_scale_j)``, ``y_j = tanh(dq_j / velocity_scale_j)``
  (tanh keeps every input in the polynomials' domain whatever the motion, and
  is smooth, so the torque is smooth). With ``order = p``:

  * phi_q(q): T_0..T_p of each x_j, N (p + 1) terms (42 for N = 6, p = 6);
  * phi_c(q, dq): phi_q followed by T_0..T_(p-1) of each y_j, N (2p + 1) terms
    (42 + 36 = 78);
  * Z_M = blockdiag(phi_q, ..., phi_q), n blocks (126 x 3); Z_C likewise with
    phi_c (234 x 3); Z_G = Z_tau = phi_q (42). These are the paper's dimensions.

  Each feature vector holds N copies of T_0 = 1, and Z_G = Z_tau: the basis is
  redundant, as the paper's dimensions imply; the redundancy is harmless for a
  gradient law (it only adds up learning rates).
- *Weights* W_* (basis length x N) start at zero (the paper). Q_* are
  diagonal, one value per basis function (a scalar broadcasts), sigma_* scalars.
- *Internal force*: F_I is the internal part of the measured F_e (13), so the
  force term is an integral state, not an algebraic loop: :meth:`law` returns
  no ``force_gain``. A wrench J_e^T F_c with F_c in the null space of J_o^T
  changes F_e by exactly F_c and leaves the motion alone, so this loop is a
  first-order lag of rate K_I [1/s] on F_I.

How the adaptive laws act (this is what the default values are built on): by
the same identity, (97) changes the payload wrench of each term at the rate
``-(|Z_G|^2 / q_G) s`` (G, tau), ``-(|Z_M dv|^2 / q_M) s`` (M) and
``-(|Z_C v|^2 / q_C) s`` (C) for scalar Q. They are integral actions on s of
gains ``K_int = |Z|^2 / q`` [N/m], leaking at the rate ``sigma / q`` [1/s].
With the damping, ``u = -K_D s - K_int int s``: on the payload a PID with
k_d = K_D, k_p = K_D Lambda + K_int, k_i = K_int Lambda, whose poles are
-Lambda and the roots of ``m r^2 + K_D r + K_int`` for each inertia m of M_c
(eigenvalues 1.65 to 5.9 kg along the paper's paths). The fastest pole is
about ``-K_D / m_min``.

The controller's state is ``[W_M, W_C, W_G, W_tau]`` flattened row by row,
then ``int_0^t (F_Id - F_I) dt`` (mn): 2670 numbers for the paper's system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.control.base import Controller, keyword_names, tracking_error
from cooppin.control.chebyshev import ChebyshevBasis, FunctionalLinkFeatures, WeightLayout
from cooppin.control.gains import diagonal
from cooppin.control.kinematics import Kinematics
from cooppin.errors import OptionError
from cooppin.linalg import mv, transpose
from cooppin.signals import ControlLaw, Measurement, Reference
from cooppin.system.cooperative import CooperativeSystem

__all__ = ["DEFAULT_ANGLE_SCALE", "DEFAULT_FORCE_KI", "DEFAULT_KD", "DEFAULT_LAMBDA", "DEFAULT_ORDER", "DEFAULT_Q_C",
           "DEFAULT_Q_G", "DEFAULT_Q_M", "DEFAULT_Q_TAU", "DEFAULT_SIGMA_C", "DEFAULT_SIGMA_G", "DEFAULT_SIGMA_M",
           "DEFAULT_SIGMA_TAU", "DEFAULT_VELOCITY_SCALE", "LEAK_RATE", "CNNController", "CNNParameters", "CNNSignals",
           "ChebyshevBasis", "FunctionalLinkFeatures", "WeightLayout"]  # the network's three: public here too

#: Highest Chebyshev degree of the angle terms (velocity terms: one less). Gives
#: the paper's 42 / 78 terms per block for two 3-DOF arms.
DEFAULT_ORDER = 6
#: Normalization of the joint angles, x = tanh(q / angle_scale) [rad]: a full
#: turn (-pi, pi] maps into (-0.76, 0.76], away from tanh's flat tails.
DEFAULT_ANGLE_SCALE = math.pi
#: Normalization of the joint velocities, y = tanh(dq / velocity_scale) [rad/s]:
#: the paper's paths need at most about 1.0 rad/s (Case 2) and 1.9 rad/s (Case 1).
DEFAULT_VELOCITY_SCALE = 2.0

#: Default gains (chosen by measurement on Case 2; see :class:`CNNParameters`).
DEFAULT_LAMBDA = 30.0  # [1/s]
DEFAULT_KD = 500.0  # [N s/m] (N m s/rad on rotations)
DEFAULT_FORCE_KI = 100.0  # [1/s]
DEFAULT_Q_M = 1.0
DEFAULT_Q_C = 0.02
DEFAULT_Q_G = 1e-3
DEFAULT_Q_TAU = 1e-3
#: Leak rate sigma / q of every weight under the sigma-modification [1/s]: a
#: 100 s time constant, long against the runs, so it bounds the weights without
#: biasing the tracking.
LEAK_RATE = 0.01
DEFAULT_SIGMA_M = LEAK_RATE * DEFAULT_Q_M
DEFAULT_SIGMA_C = LEAK_RATE * DEFAULT_Q_C
DEFAULT_SIGMA_G = LEAK_RATE * DEFAULT_Q_G
DEFAULT_SIGMA_TAU = LEAK_RATE * DEFAULT_Q_TAU


def _scalar(name: str, value: ArrayLike, allow_zero: bool) -> float:
    """A validated scalar gain (a number or a one-element list)."""
    size = np.asarray(value).size
    if size != 1:
        raise OptionError(f"gain {name} is a scalar, got {size} values")
    return float(diagonal(name, value, 1, allow_zero=allow_zero)[0])


def _order(value: Any) -> int:
    """A validated basis order: an integer >= 1.

    6.0 is accepted as 6, and so is ``[6]``, as :meth:`CNNController.parameters` writes it.
    """
    if isinstance(value, (list, tuple)) and len(value) == 1:
        value = value[0]
    integral = isinstance(value, (int, np.integer)) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, bool) or not integral or value < 1:
        raise OptionError(f"CNN order must be an integer >= 1 (highest Chebyshev degree), got {value!r}")
    return int(value)


@dataclass(frozen=True)
class CNNParameters:
    """Parameters of (94)-(97) (Table 1), validated; scalars broadcast.

    Attributes:
        lam: Lambda, per task coordinate (n) [1/s].
        kd: K_D, per task coordinate (n) [N s/m, N m s/rad].
        force_ki: K_I of the internal-force integral, per wrench component (mn) [1/s].
        q_m, q_c, q_g, q_tau: Diagonals of Q_M, Q_C, Q_G, Q_tau, one per basis
            function (126, 234, 42, 42 for the paper); Q^-1 is the learning rate.
        sigma_m, sigma_c, sigma_g, sigma_tau: sigma-modification gains (>= 0).
        angle_scale, velocity_scale: Basis normalizations per joint (N) [rad, rad/s].
        order: Highest Chebyshev degree p of the angle terms (velocity terms: p - 1).

    The defaults (module docstring for the reasoning; measured on Case 2, 6 s,
    full-order plant, disturbance (98)):

    - Lambda = 30 1/s, K_D = 500: the robust part alone is a payload PD of
      stiffness K_D Lambda = 1.5e4 N/m, no stiffer than the NPID's near-zero-error
      gain k_0 kbar_p = 1.6e4 (and less damped than its k_0 kbar_d = 4000), so
      what the CNN gains over the NPID comes from its weights. Alone (no
      adaptation) it tracks worse than the NPID (ISE 2.7e-5 in 2 s, NPID 6.6e-6).
      Fastest pole K_D / m_min ~ 300 1/s.
    - q_G = q_tau = 1e-3: |Z_G|^2 ~ 22 on the paper's paths, so G and tau
      together give K_int ~ 2 x 22 / 1e-3 = 4.4e4 N/m, the critically damped
      value K_D^2 / (4 m_min) = 3.8e4 at the lightest inertia. They learn the
      gravity and the slowly varying disturbance (98). Ten times more
      (q = 1e-4) tracks ~10x better (ISE 6.6e-8 on 6 s) through a lightly
      damped loop (damping ratio ~0.3 at m_min).
    - q_M = 1, q_C = 0.02: |Z_M dv|^2 = |phi_q|^2 |dv|^2 reaches 22 x 245 on
      Case 2 and |Z_C v|^2 ~ 40 x 5, giving K_int up to ~5e3 and ~1e4 N/m along
      dv and v. Measured optimum: three times faster or slower both track worse
      (fast inertia learning mixes with the 11 rad/s motion).
    - sigma = q x :data:`LEAK_RATE`: every weight leaks at 0.01 1/s, bounded
      weights without a visible bias (a constant load f leaves |s| ~ f sigma /
      |Z|^2, i.e. |e| ~ 2e-7 m for the 30 N of gravity).
    - K_I = 100 1/s: the paper's K_I = 100, here the rate of the internal-force
      integral (time constant 10 ms). K_I = 1000 halves the internal-force
      ripple and leaves the tracking unchanged, but its pole makes an explicit
      solver ~2.5 times slower.
    - angle_scale = pi rad, velocity_scale = 2 rad/s, order = 6: the paper's
      dimensions; see :data:`DEFAULT_ANGLE_SCALE`, :data:`DEFAULT_VELOCITY_SCALE`.
    """

    lam: np.ndarray
    kd: np.ndarray
    force_ki: np.ndarray
    q_m: np.ndarray
    q_c: np.ndarray
    q_g: np.ndarray
    q_tau: np.ndarray
    sigma_m: float
    sigma_c: float
    sigma_g: float
    sigma_tau: float
    angle_scale: np.ndarray
    velocity_scale: np.ndarray
    order: int

    @classmethod
    def make(cls, kin: Kinematics, lam: ArrayLike = DEFAULT_LAMBDA, kd: ArrayLike = DEFAULT_KD,
             force_ki: ArrayLike = DEFAULT_FORCE_KI, q_m: ArrayLike = DEFAULT_Q_M, q_c: ArrayLike = DEFAULT_Q_C,
             q_g: ArrayLike = DEFAULT_Q_G, q_tau: ArrayLike = DEFAULT_Q_TAU, sigma_m: ArrayLike = DEFAULT_SIGMA_M,
             sigma_c: ArrayLike = DEFAULT_SIGMA_C, sigma_g: ArrayLike = DEFAULT_SIGMA_G,
             sigma_tau: ArrayLike = DEFAULT_SIGMA_TAU, angle_scale: ArrayLike = DEFAULT_ANGLE_SCALE,
             velocity_scale: ArrayLike = DEFAULT_VELOCITY_SCALE, order: Any = DEFAULT_ORDER) -> CNNParameters:
        """Validated parameters for the system of ``kin`` (sizes follow n, m, N and ``order``).

        Each keyword is the field of the same name (the class's attributes say what it is): lam,
        kd, force_ki, q_m, q_c, q_g, q_tau (scalars broadcast), sigma_m, sigma_c, sigma_g,
        sigma_tau (scalars), angle_scale, velocity_scale (scalars broadcast) and order (an integer).

        Raises:
            OptionError: A value of the wrong size, not finite, or out of its domain.
        """
        n, m, N = kin.n, kin.m, kin.N
        p = _order(order)
        angle_size = N * (p + 1)
        coriolis_size = angle_size + N * p
        return cls(
            lam=diagonal("Lambda", lam, n),
            kd=diagonal("K_D", kd, n),
            force_ki=diagonal("K_I", force_ki, m * n, allow_zero=True),
            q_m=diagonal("Q_M", q_m, n * angle_size),
            q_c=diagonal("Q_C", q_c, n * coriolis_size),
            q_g=diagonal("Q_G", q_g, angle_size),
            q_tau=diagonal("Q_tau", q_tau, angle_size),
            sigma_m=_scalar("sigma_M", sigma_m, allow_zero=True),
            sigma_c=_scalar("sigma_C", sigma_c, allow_zero=True),
            sigma_g=_scalar("sigma_G", sigma_g, allow_zero=True),
            sigma_tau=_scalar("sigma_tau", sigma_tau, allow_zero=True),
            angle_scale=diagonal("angle_scale", angle_scale, N),
            velocity_scale=diagonal("velocity_scale", velocity_scale, N),
            order=p,
        )


@dataclass(frozen=True)
class CNNSignals:
    """The quantities of (94)-(97) at one instant (shared by the law and the adaptation).

    For a batch of states every array has a leading batch axis B.

    Attributes:
        e, de: e_o = x_o - x_od (95) and its rate [m, rad; m/s, rad/s].
        s: s = de_o + Lambda e_o (96).
        v, dv: v = dx_od - Lambda e_o and dv = ddx_od - Lambda de_o.
        Lambda_phi: J_e^T (J_o^T)^+ (N x n).
        JT: J_e^T = blockdiag(J_ei^T) (N x mn).
        J_o: The grasp matrix (10) (mn x n).
        P: (J_o^T)^+ (12) (mn x n).
        projector: The null-space projector of (13), I - P J_o^T (mn x mn): F_I = projector F_e.
        regressor: [Z_M dv, Z_C v, Z_G, Z_tau] end to end (444 for the paper), the
            regressor of the stacked weights [W_M; W_C; W_G; W_tau].
        rows: Where each of the four sits in ``regressor`` (:attr:`WeightLayout.row_slices`).
    """

    e: np.ndarray
    de: np.ndarray
    s: np.ndarray
    v: np.ndarray
    dv: np.ndarray
    Lambda_phi: np.ndarray
    JT: np.ndarray
    J_o: np.ndarray
    P: np.ndarray
    projector: np.ndarray
    regressor: np.ndarray
    rows: dict[str, slice]

    @property
    def regressors(self) -> dict[str, np.ndarray]:
        """Z_M dv, Z_C v, Z_G, Z_tau, keyed "M", "C", "G", "tau" (views of :attr:`regressor`)."""
        return {k: self.regressor[..., sl] for k, sl in self.rows.items()}


class CNNController(Controller):
    """The Chebyshev neural-network controller (94)-(97) (explained at the top of ``cooppin/control/cnn.py``).

    With a planar task it also takes a batch of states (``supports_batch``):
    every array of the measurement, the reference and z then has a leading
    batch axis B, and every formula below broadcasts over it.

    Args:
        kinematics: What the controller knows of the system.
        params: Its parameters; :meth:`CNNParameters.make` defaults if None.
    """

    name = "cnn"
    #: CVODE, tighter than the package default: its error norm is an RMS over the
    #: whole state, thousands of weights included, which lets the few physical
    #: states err by far more than the tolerance (two_ur5, 19,345 states, at the
    #: default 3e-8 / 1e-9: ITAE 1.7e-4 off). Its Newton systems
    #: are solved by matrix-free GMRES (:data:`~cooppin.sim.integrators.CVODE_DENSE_MAX`).
    #: Measured (6 s, full-order plant, one run each on the project's 2-core
    #: machine under load; error: the worst of ISE, IAE, ITAE against DOP853 at
    #: 1e-8 / 1e-10, for two_ur5 CVODE at 1e-9 / 1e-11):
    #:
    #:                      evaluations  wall    error    velocity gap
    #:     Case 2, dop853 1e-4 / 1e-6   7562  2.4 s   1.4e-6   1.2e-6 m/s  (the previous choice)
    #:     Case 2, cvode  1e-8 / 1e-10  9475  2.8 s   2e-7     1.1e-8      <- chosen
    #:     three_arms, dop853            2786  1.6 s   4.4e-5   3.0e-7
    #:     three_arms, cvode             3505  1.4 s   8e-7     1.0e-8
    #:     two_ur5, dop853              89027  36-54 s 1.5e-5   2.1e-8
    #:     two_ur5, cvode               11226  8.6 s   3.5e-5   (7e-9 at 3e-8)
    #:
    #: A dense Newton matrix would need the loop's Jacobian, a batch of 2,693 states
    #: (0.15 s), and a factorization of a 2,692 x 2,692 matrix (~0.7 s) each time:
    #: LSODA and BDF that way took 300-400 s.
    preferred_integrator = {"method": "cvode", "rtol": 1e-8, "atol": 1e-10}

    def __init__(self, kinematics: Kinematics, params: CNNParameters | None = None) -> None:
        super().__init__(kinematics)
        self.supports_batch = kinematics.task.batchable  # every operation below broadcasts
        self.params = params if params is not None else CNNParameters.make(kinematics)
        p = self.params
        self.features = FunctionalLinkFeatures(kinematics.n, p.angle_scale, p.velocity_scale, p.order)
        self.layout = WeightLayout(self.features, kinematics.N, kinematics.m * kinematics.n)
        # (97) for the stacked weights: dW = -Q^-1 (Z d^T + sigma W) = (-Q^-1 Z) d^T + (-Q^-1 sigma) W,
        # Q^-1 and sigma one value per row.
        q_inv = np.concatenate([1.0 / p.q_m, 1.0 / p.q_c, 1.0 / p.q_g, 1.0 / p.q_tau])
        sigma = np.concatenate([np.full(self.layout.rows[k], s) for k, s in
                                zip(WeightLayout.NAMES, (p.sigma_m, p.sigma_c, p.sigma_g, p.sigma_tau))])
        self._rate = -q_inv  # multiplies the regressor
        self._leak = (-q_inv * sigma)[:, None]  # multiplies the weights
        self._cache: tuple[Measurement, Reference, CNNSignals] | None = None

    @classmethod
    def accepted_parameters(cls) -> tuple[str, ...] | None:
        """The keyword names of :meth:`CNNParameters.make`, less ``kin``."""
        return keyword_names(CNNParameters.make, skip=("kin",))

    @classmethod
    def from_parameters(cls, kinematics: Kinematics, table: Mapping[str, Any] | None = None,
                        model: CooperativeSystem | None = None) -> CNNController:
        """Build with ``CNNParameters.make(kinematics, **table)`` once :meth:`checked_table` passes (no model used)."""
        return cls(kinematics, CNNParameters.make(kinematics, **cls.checked_table(table)))

    @property
    def state_dim(self) -> int:
        """Length of z: the weights W_M, W_C, W_G, W_tau, then the force integral (2670 for the paper)."""
        return self.layout.size

    def signals(self, meas: Measurement, ref: Reference) -> CNNSignals:
        """e_o, s, v, dv (95)-(96), Lambda_phi and the regressors Z dv, Z v, Z_G, Z_tau at ``meas`` and ``ref``."""
        kin, p = self.kin, self.params
        e_pid, de_pid = tracking_error(kin, ref, meas)
        e, de = -e_pid, -de_pid
        s = de + p.lam * e
        v = ref.dx - p.lam * e
        dv = ref.ddx - p.lam * de
        J_o, P, projector = kin.grasps.force_matrices(meas.pose)  # J_o (10), (J_o^T)^+ (12), N (13)
        JT = transpose(kin.joint_jacobian(meas.q))  # J_e^T = blockdiag(J_ei^T)
        Lambda_phi = JT @ P
        phi_q, phi_c = self.features.terms(meas.q, meas.dq)
        # Z @ w for Z = blockdiag(phi, ..., phi) is kron(w, phi), written as an outer product (faster).
        batch = phi_q.shape[:-1]
        regressor = np.concatenate([(dv[..., :, None] * phi_q[..., None, :]).reshape(batch + (-1,)),
                                    (v[..., :, None] * phi_c[..., None, :]).reshape(batch + (-1,)), phi_q, phi_q],
                                   axis=-1)
        return CNNSignals(e=e, de=de, s=s, v=v, dv=dv, Lambda_phi=Lambda_phi, JT=JT, J_o=J_o, P=P,
                          projector=projector, regressor=regressor, rows=self.layout.row_slices)

    def _signals_cached(self, meas: Measurement, ref: Reference) -> CNNSignals:
        """:meth:`signals`, reused when called again with the very same measurement and reference objects.

        The simulation loop calls :meth:`law` and then :meth:`state_derivative`
        with the same (frozen) objects; this halves the controller's cost.
        """
        cached = self._cache
        if cached is not None and cached[0] is meas and cached[1] is ref:
            return cached[2]
        sig = self.signals(meas, ref)
        self._cache = (meas, ref, sig)
        return sig

    def law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """Eq. (94): the torque, with the internal-force term from the integral in z (no force_gain).

        ``tau = W^T Z + J_e^T (F_Id + K_I int (F_Id - F_I) - (J_o^T)^+ K_D s)`` with the stacked
        weights and regressor (``Lambda_phi K_D s = J_e^T (J_o^T)^+ K_D s``).
        """
        sig = self._signals_cached(meas, ref)
        p = self.params
        wrench = ref.F_Id + p.force_ki * self.layout.force_integral(z) - mv(sig.P, p.kd * sig.s)
        tau = mv(transpose(self.layout.stacked_weights(z)), sig.regressor) + mv(sig.JT, wrench)
        return ControlLaw(tau_free=tau, force_gain=None)

    def state_derivative(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray) -> np.ndarray:
        """Eq. (97) for the weights and F_Id - F_I for the force integral (F_I from the measured F_e, (13))."""
        sig = self._signals_cached(meas, ref)
        layout = self.layout
        direction = mv(sig.Lambda_phi, sig.s)  # Lambda_phi s, so Z s^T Lambda_phi^T = outer(Z, Lambda_phi s)
        out = np.empty(np.shape(z))
        dW = layout.stacked_weights(out)  # a view of the new out: (97) is written in place
        np.multiply(self._leak, layout.stacked_weights(z), out=dW)
        dW += (self._rate * sig.regressor)[..., :, None] * direction[..., None, :]
        # F_I = N F_e, eq. (13): GraspMap.split without its conditioning check, which the loop
        # makes at every logged sample (and which costs more than this law).
        out[..., layout.force] = ref.F_Id - mv(sig.projector, F_e)
        return out

    def parameters(self) -> dict[str, list[Any]]:
        """Every adjustable value. Q's are diagonal: Q_M counts 126 values, not 126^2.

        For the paper's system: Lambda 3 + K_D 3 + K_I 6 + Q_M 126 + Q_C 234 +
        Q_G 42 + Q_tau 42 (Table 1: 456) + 4 sigmas + 6 + 6 basis scales + the
        order = 473 (:meth:`parameter_count`).
        """
        p = self.params
        return {"lam": p.lam.tolist(), "kd": p.kd.tolist(), "force_ki": p.force_ki.tolist(), "q_m": p.q_m.tolist(),
                "q_c": p.q_c.tolist(), "q_g": p.q_g.tolist(), "q_tau": p.q_tau.tolist(), "sigma_m": [p.sigma_m],
                "sigma_c": [p.sigma_c], "sigma_g": [p.sigma_g], "sigma_tau": [p.sigma_tau],
                "angle_scale": p.angle_scale.tolist(), "velocity_scale": p.velocity_scale.tolist(),
                "order": [p.order]}
