"""Small dense linear algebra without numpy.linalg's per-call overhead, for one matrix or a batch of them.

The closed loop solves a handful of small systems (3x3 to 15x15) at every
evaluation; ``numpy.linalg`` spends most of its time there on argument
checking and dispatch (about 10 us per call on the project's machines, against
2 us for LAPACK's dgesv called through scipy). For one matrix these wrappers
call LAPACK directly; for a stack of matrices (leading batch axes, as when the
simulation loop evaluates many states at once) they use numpy's batched
solver, whose overhead is then shared by the whole stack. Either way a
singular matrix raises ``numpy.linalg.LinAlgError``.

Batch convention: a stack of matrices is ``(..., r, c)`` and a stack of vectors
``(..., r)``; :func:`mv` multiplies the two without the ambiguity of ``@``
between a 3-D and a 2-D array.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

_dgesv = lapack.dgesv


def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """X with A X = B.

    A: (n, n) or a stack (..., n, n); B: a vector (n) / matrix (n, k), or, with a stacked A,
    a stack of vectors (..., n) or matrices (..., n, k). A and B are not modified.
    """
    if A.ndim == 2:
        _, _, x, info = _dgesv(A, B)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular matrix (LAPACK dgesv info {info})")
        solved: np.ndarray = x
        return solved
    if B.ndim == A.ndim - 1:
        stacked: np.ndarray = np.linalg.solve(A, B[..., None])[..., 0]
        return stacked
    return np.linalg.solve(A, B)


def inv(A: np.ndarray) -> np.ndarray:
    """A^-1 for a small square A, or for each of a stack (..., n, n)."""
    if A.ndim == 2:
        return solve(A, np.eye(A.shape[0]))
    return np.linalg.inv(A)


def mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x for a matrix or stack of matrices A (..., r, c) and a vector or stack of vectors x (..., c)."""
    if A.ndim == 2 and x.ndim == 1:
        product: np.ndarray = A @ x
        return product
    stacked: np.ndarray = (A @ x[..., None])[..., 0]
    return stacked


def transpose(A: np.ndarray) -> np.ndarray:
    """A^T of a matrix, or of each matrix of a stack (..., r, c) -> (..., c, r)."""
    return A.mT


def array_key(a: np.ndarray) -> tuple[tuple[int, ...], bytes]:
    """A cache key for an array's value: its shape with its bytes.

    One state and a batch of one state have the same bytes, not the same shape.
    """
    return a.shape, a.tobytes()


def fresh(a: np.ndarray, batch: tuple[int, ...] = ()) -> np.ndarray:
    """A writable copy of ``a``, or, for a batch shape, one copy per state (``batch + a.shape``)."""
    if not batch:
        return a.copy()
    out = np.empty(batch + a.shape, dtype=a.dtype)
    out[...] = a
    return out
