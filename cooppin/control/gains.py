"""Gain validation shared by the controllers, the null-space posture term and the theory.

A gain is a diagonal: a scalar that broadcasts, or one value per task coordinate, grasp-wrench
component or joint. :func:`diagonal` checks a controller's (finite, > 0 or >= 0);
:func:`finite_diagonal` only that it is finite (the theory also takes gains no controller runs with).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cooppin.errors import OptionError


def diagonal(name: str, values: ArrayLike, size: int, allow_zero: bool = False) -> np.ndarray:
    """A validated diagonal gain: a scalar or ``size`` finite values, > 0 (>= 0 with allow_zero).

    ``name`` is the gain's name in the error messages.
    """
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"gain {name} must be a number or a list of numbers, got {values!r}") from None
    if arr.size == 1:
        arr = np.full(size, arr[0])
    if arr.size != size:
        raise OptionError(f"gain {name} needs 1 or {size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise OptionError(f"gain {name} has non-finite values: {arr.tolist()}")
    if np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise OptionError(f"gain {name} must be {bound}, got {arr.tolist()}")
    return arr


def finite_diagonal(name: str, values: ArrayLike) -> np.ndarray:
    """A diagonal as a 1-D float array of finite ``values``, with no range check (``name``: for the errors).

    The theory also takes gains that no controller would run with.
    """
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"gain {name} must be a number or a list of numbers, got {values!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise OptionError(f"gain {name} must hold finite values, got {arr.tolist()}")
    return arr
