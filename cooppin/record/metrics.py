"""Performance indices (101)-(103), computed from a logged error signal.

    ISE  = int_0^T ||e_o||^2 dt      (101)
    IAE  = int_0^T ||e_o|| dt        (102)
    ITAE = int_0^T t ||e_o|| dt      (103)

The integrals are trapezoidal sums over the logged samples ("over the logged
run"), so anyone can recompute them from ``timeseries.csv`` and get the same
numbers. With the default 200 Hz log the metrics of the paper's runs are
within 0.1 % of those of a 1 kHz log (measured on 2 s of Case 2, both PIDs).
"""

from __future__ import annotations

import numpy as np


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral of samples y(t)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def performance_indices(t: np.ndarray, e: np.ndarray) -> dict[str, float]:
    """ISE, IAE and ITAE of eqs. (101)-(103) for samples e (T x n) at times t (T)."""
    t = np.asarray(t, dtype=float)
    norm = np.linalg.norm(np.atleast_2d(np.asarray(e, dtype=float)).reshape(t.size, -1), axis=1)
    return {
        "ISE": trapezoid(norm**2, t),
        "IAE": trapezoid(norm, t),
        "ITAE": trapezoid(t * norm, t),
    }
