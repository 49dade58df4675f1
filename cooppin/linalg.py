"""Small dense linear algebra without numpy.linalg's per-call overhead.

The closed loop solves a handful of small systems (3x3 to 15x15) at every
evaluation; ``numpy.linalg`` spends most of its time there on argument
checking and dispatch (about 10 us per call on the project's machines, against
2 us for LAPACK's dgesv called through scipy). These wrappers call LAPACK
directly and raise ``numpy.linalg.LinAlgError`` for a singular matrix, as
numpy would.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

_dgesv = lapack.dgesv


def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """X with A X = B (A square; B a vector or a matrix). A and B are not modified."""
    _, _, x, info = _dgesv(A, B)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular matrix (LAPACK dgesv info {info})")
    return x


def inv(A: np.ndarray) -> np.ndarray:
    """A^-1 for a small square A."""
    return solve(A, np.eye(A.shape[0]))
