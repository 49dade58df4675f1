"""The CNN controller's network: the Chebyshev basis, the functional-link features and the weights' layout.

The basis functions Z_M, Z_C, Z_G, Z_tau of eq. (94) and where the weights W_M, W_C, W_G, W_tau
of (97) sit in the controller's state; the control law and the adaptation that use them are
:class:`~cooppin.control.cnn.CNNController`'s (``cooppin/control/cnn.py`` explains the choices).
"""

from __future__ import annotations

import numpy as np

from cooppin.errors import OptionError


class ChebyshevBasis:
    """Chebyshev polynomials of the first kind T_0..T_p on [-1, 1], as ``T_k(cos t) = cos(k t)``.

    T_k(x) = cos(k arccos x), the same polynomials as the recurrence T_0 = 1,
    T_1 = x, T_(k+1) = 2 x T_k - T_(k-1) (to about k^2 machine epsilons). A
    measured speed reason: the closed form is three numpy calls where the
    recurrence is 3 (p - 1), and on one state the cost is per-call overhead:
    for the 12 inputs of one evaluation (6 angles, 6 rates), 3.3 us against
    13 us. On batches it is the other way round (a batch of 40 logged samples:
    47 us against 28 us; a Jacobian's 2,693 states: 6.3 ms against 0.6 ms), but
    the integrator (CVODE with GMRES, see :attr:`CNNController.preferred_integrator`)
    makes ~9,500 one-state evaluations, 31 sample batches and no Jacobian in a 6 s run.

    Args:
        degree: The highest degree p (>= 0).
    """

    def __init__(self, degree: int) -> None:
        if degree < 0:
            raise OptionError(f"Chebyshev degree must be >= 0, got {degree}")
        self.degree = int(degree)
        self._k = np.arange(self.degree + 1, dtype=float)

    @property
    def size(self) -> int:
        """Terms per input, p + 1."""
        return self.degree + 1

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """T_k(x) for every input x in [-1, 1] (NaN outside), on a new last axis: ``x.shape + (p + 1,)``.

        For a vector x, row j is [T_0..T_p](x_j); a batch (B x len) gives B such blocks.
        """
        T: np.ndarray = np.cos(np.arccos(np.asarray(x, dtype=float))[..., None] * self._k)
        return T


class FunctionalLinkFeatures:
    """The CNN's basis functions Z_M, Z_C, Z_G, Z_tau of (94) (explained at the top of ``cooppin/control/cnn.py``).

    Args:
        n: Task dimension (blocks of Z_M and Z_C).
        angle_scale, velocity_scale: Per-joint normalizations [rad], [rad/s] (N each).
        order: Highest degree p of the angle terms; velocity terms go to p - 1.
    """

    def __init__(self, n: int, angle_scale: np.ndarray, velocity_scale: np.ndarray, order: int) -> None:
        self.n = int(n)
        self.angle_scale = np.asarray(angle_scale, dtype=float)
        self.velocity_scale = np.asarray(velocity_scale, dtype=float)
        self.joints = self.angle_scale.size
        self.order = int(order)
        self._basis = ChebyshevBasis(order)  # T_0..T_p; the velocity terms are its first p columns
        self._scales = np.concatenate([self.angle_scale, self.velocity_scale])

    @property
    def angle_size(self) -> int:
        """Length of phi_q: N (p + 1) (42 for the paper)."""
        return self.joints * (self.order + 1)

    @property
    def coriolis_size(self) -> int:
        """Length of phi_c: N (2p + 1) (78 for the paper)."""
        return self.angle_size + self.joints * self.order

    def terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(phi_q, phi_c) at q, dq (B x len each for a batch).

        phi_q = [T_0..T_p](tanh(q_j / angle_scale_j)), joint by joint: Z_G, Z_tau and the
        block of Z_M; phi_c = [phi_q, [T_0..T_(p-1)](tanh(dq_j / velocity_scale_j))], the
        block of Z_C. One pass over the 2N inputs (half the numpy calls of two).
        """
        x = np.tanh(np.concatenate([q, dq], axis=-1) / self._scales)
        T = self._basis(x)  # (..., 2N, p + 1)
        batch, N = x.shape[:-1], self.joints
        phi_q = T[..., :N, :].reshape(batch + (-1,))
        return phi_q, np.concatenate([phi_q, T[..., N:, : self.order].reshape(batch + (-1,))], axis=-1)

    def angle_terms(self, q: np.ndarray) -> np.ndarray:
        """phi_q at q (see :meth:`terms`)."""
        q = np.asarray(q, dtype=float)
        return self.terms(q, np.zeros_like(q))[0]

    def coriolis_terms(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """phi_c at q, dq (see :meth:`terms`)."""
        return self.terms(np.asarray(q, dtype=float), np.asarray(dq, dtype=float))[1]

    def block_diagonal(self, phi: np.ndarray) -> np.ndarray:
        """blockdiag(phi, ..., phi) with n blocks: Z_M from phi_q, Z_C from phi_c (n len(phi) x n).

        In the control law only ``Z @ w = kron(w, phi)`` is used, without forming Z.
        """
        return np.kron(np.eye(self.n), phi.reshape(-1, 1))

    def Z_M(self, q: np.ndarray) -> np.ndarray:
        """The block-diagonal basis Z_M of (94) at the joint angles q (126 x 3 for the paper)."""
        return self.block_diagonal(self.angle_terms(q))

    def Z_C(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The block-diagonal basis Z_C of (94) at the joint angles and rates q, dq (234 x 3 for the paper)."""
        return self.block_diagonal(self.coriolis_terms(q, dq))


class WeightLayout:
    """Where W_M, W_C, W_G, W_tau and the force integral sit in the controller state z.

    Each W is (basis length x N), stored row by row, one after the other, so
    that together they are the stacked weights [W_M; W_C; W_G; W_tau]
    (444 x N for the paper); the force integral (mn) comes last.

    Args:
        features: The basis (its sizes give the rows of each W).
        N: The joints of all arms (the columns of each W).
        wrenches: The length of the force integral, mn.
    """

    NAMES = ("M", "C", "G", "tau")

    def __init__(self, features: FunctionalLinkFeatures, N: int, wrenches: int) -> None:
        self.rows = {"M": features.n * features.angle_size, "C": features.n * features.coriolis_size,
                     "G": features.angle_size, "tau": features.angle_size}
        self.N = int(N)
        self.slices: dict[str, slice] = {}  # in z: W_* row by row
        self.row_slices: dict[str, slice] = {}  # in the stacked weights [W_M; W_C; W_G; W_tau] and regressor
        row = 0
        for name in self.NAMES:
            self.row_slices[name] = slice(row, row + self.rows[name])
            row += self.rows[name]
            self.slices[name] = slice(self.row_slices[name].start * self.N, row * self.N)
        #: Rows of the stacked weights (444 for the paper).
        self.total_rows = row
        self.force = slice(row * self.N, row * self.N + int(wrenches))
        self.size = self.force.stop

    def weights(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Views W_M, W_C, W_G, W_tau of z, each (rows x N) (B x rows x N for a batch B x size)."""
        batch = z.shape[:-1]
        return {k: z[..., self.slices[k]].reshape(batch + (self.rows[k], self.N)) for k in self.NAMES}

    def stacked_weights(self, z: np.ndarray) -> np.ndarray:
        """[W_M; W_C; W_G; W_tau] in z (total_rows x N; B x total_rows x N for a batch).

        A view of z whenever z's last axis is contiguous (always for a C-ordered z, as the
        loop's states are), so that what is written into it lands in z.
        """
        return z[..., : self.force.start].reshape(z.shape[:-1] + (self.total_rows, self.N))

    def force_integral(self, z: np.ndarray) -> np.ndarray:
        """View of int_0^t (F_Id - F_I) dt in z (mn; B x mn for a batch) [N s, N m s]."""
        return z[..., self.force]
