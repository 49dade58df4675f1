"""The matrices of Lemma 1 and Theorems 1-2: P (37), H (49), Q1 (50), Q2 (52) and their extreme eigenvalues.

With the nonlinear PID's effective gains (68) the same functions give P-bar (70),
H-bar (82), Q1 (83) and Q2 (84). Every function of ``mu`` broadcasts: a scalar
or an array of values of mu gives a stack of matrices (see
:mod:`cooppin.theory.conditions`).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike


def P_matrix(M_c: np.ndarray, kp: ArrayLike, ki: ArrayLike, kd: ArrayLike, mu: float) -> np.ndarray:
    """P of eq. (37) (or P-bar of (70) with the Gammas), 3n x 3n; M_c may be stacked (..., n, n).

    The matrix, with M = M_c::

        P = 1/2 [[mu kp + mu kI + mu^2 M, mu kd + kI + mu^2 M, mu M],
                 [mu kd + kI + mu^2 M,    mu kd + kp + mu^2 M, mu M],
                 [mu M,                   mu M,                M   ]]

    Args:
        M_c: M_c of eq. (25), (n, n) or a stack (..., n, n).
        kp: The proportional gains (an n-vector or a scalar).
        ki: The integral gains.
        kd: The derivative gains.
        mu: The mu of Lemma 1.
    """
    M = np.asarray(M_c, dtype=float)
    n = M.shape[-1]
    Kp, Ki, Kd = (np.diag(np.broadcast_to(np.asarray(k, dtype=float), (n,))) for k in (kp, ki, kd))
    m2 = mu * mu
    shape = M.shape[:-2] + (3 * n, 3 * n)
    P = np.empty(shape)
    b = [slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)]
    P[..., b[0], b[0]] = mu * Kp + mu * Ki + m2 * M
    P[..., b[0], b[1]] = mu * Kd + Ki + m2 * M
    P[..., b[1], b[0]] = mu * Kd + Ki + m2 * M
    P[..., b[1], b[1]] = mu * Kd + Kp + m2 * M
    P[..., b[0], b[2]] = P[..., b[2], b[0]] = mu * M
    P[..., b[1], b[2]] = P[..., b[2], b[1]] = mu * M
    P[..., b[2], b[2]] = M
    return 0.5 * P


def H_matrix(kp: ArrayLike, ki: ArrayLike, kd: ArrayLike, mu: ArrayLike) -> np.ndarray:
    """H of eq. (49) / H-bar of (82): ``blockdiag(mu kI, mu kp - mu kd - kI, kd)``; (..., 3n, 3n).

    Args:
        kp: The proportional gains (an n-vector).
        ki: The integral gains.
        kd: The derivative gains.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    m = np.asarray(mu, dtype=float)[..., None]
    p, i, d = (np.asarray(k, dtype=float) for k in (kp, ki, kd))
    diag = np.concatenate([np.broadcast_to(m * i, m.shape[:-1] + i.shape),
                           m * p - m * d - i,
                           np.broadcast_to(d, m.shape[:-1] + d.shape)], axis=-1)
    result: np.ndarray = diag[..., :, None] * np.eye(diag.shape[-1])
    return result


def _kron_identity(core: np.ndarray, n: int) -> np.ndarray:
    """``core (x) I_n`` for a (..., 3, 3) stack of cores: (..., 3n, 3n)."""
    out = np.einsum("...ij,kl->...ikjl", core, np.eye(n))
    result: np.ndarray = out.reshape(core.shape[:-2] + (3 * n, 3 * n))
    return result


def Q1_matrix(n: int, mu: ArrayLike) -> np.ndarray:
    """Q1 of eq. (50) / (83): ``1/2 [[0, mu^2, mu^2], [mu^2, 2 mu^2, mu^2 + mu], [mu^2, mu^2 + mu, 2 mu]] (x) I_n``.

    Args:
        n: The number of task coordinates.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    m = np.asarray(mu, dtype=float)
    m2 = m * m
    core = 0.5 * np.stack([np.stack([0.0 * m, m2, m2], -1),
                           np.stack([m2, 2.0 * m2, m2 + m], -1),
                           np.stack([m2, m2 + m, 2.0 * m], -1)], -2)
    return _kron_identity(core, n)


def Q2_matrix(n: int, mu: ArrayLike) -> np.ndarray:
    """Q2 of eq. (52) / (84): ``[[mu^2, mu^2, mu], [mu^2, mu^2, mu], [mu, mu, 1]] (x) I_n``.

    Args:
        n: The number of task coordinates.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    m = np.asarray(mu, dtype=float)
    m2 = m * m
    core = np.stack([np.stack([m2, m2, m], -1), np.stack([m2, m2, m], -1),
                     np.stack([m, m, np.ones_like(m)], -1)], -2)
    return _kron_identity(core, n)


@functools.lru_cache(maxsize=8)
def _q_eigs(n: int, shape: tuple[int, ...], mu_bytes: bytes) -> tuple[np.ndarray, np.ndarray]:
    """lambda_max(Q1), lambda_max(Q2) at each mu (they depend on mu and n only; cached for gain searches)."""
    mu = np.frombuffer(mu_bytes, dtype=float).reshape(shape)
    return np.linalg.eigvalsh(Q1_matrix(n, mu))[..., -1], np.linalg.eigvalsh(Q2_matrix(n, mu))[..., -1]


def extreme_eigenvalues(kp: ArrayLike, ki: ArrayLike, kd: ArrayLike, n: int,
                        mu: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """lambda_min(H), lambda_max(Q1), lambda_max(Q2), numerically (eigvalsh) at each mu.

    Args:
        kp: The proportional gains (an n-vector).
        ki: The integral gains.
        kd: The derivative gains.
        n: The number of task coordinates.
        mu: The mu of Lemma 1, a scalar or an array of values.
    """
    m = np.asarray(mu, dtype=float)
    lH = np.linalg.eigvalsh(H_matrix(kp, ki, kd, m))[..., 0]
    lQ1, lQ2 = _q_eigs(n, m.shape, np.ascontiguousarray(m).tobytes())
    return lH, lQ1, lQ2
