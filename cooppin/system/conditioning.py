"""The one conditioning check of the package: when J_ei or J_o^T J_o is too ill-conditioned to invert.

Every check (the simulation loop's at each logged sample, a user's call of
:meth:`~cooppin.system.cooperative.CooperativeSystem.terms`, the force split
(12)) computes condition numbers with :func:`condition_numbers` and turns one
past its threshold into an error with :func:`singular`.
"""

from __future__ import annotations

import numpy as np

from cooppin.errors import SingularityError

#: Largest condition number of an arm's task Jacobian J_ei accepted before the
#: configuration is called singular (J_ei^-1 appears in eqs. (21)-(25)). At 1e4
#: a planar 3R of the paper's size has its elbow within about 1e-3 rad of
#: straight; J_e^-1 then amplifies task-space errors ten-thousandfold and the
#: paper's Assumption 3 no longer holds in any practical sense.
JE_COND_MAX = 1e4
#: Largest condition number of J_o^T J_o accepted before a grasp configuration
#: is called singular (its inverse appears in (J_o^T)^+, eq. (12)).
JOJ_COND_MAX = 1e8


def condition_numbers(matrices: np.ndarray) -> np.ndarray:
    """sigma_max / sigma_min of ``matrices``, a matrix or a stack of them (inf when singular), one batched SVD."""
    sv = np.linalg.svd(matrices, compute_uv=False)
    small = sv[..., -1]
    # one masked division: sigma_max / sigma_min where sigma_min > 0, inf where it is not
    ratio: np.ndarray = np.divide(sv[..., 0], small, out=np.full(small.shape, np.inf), where=small > 0)
    return ratio


def singular(what: str, cond: float, limit: float) -> SingularityError:
    """The error for ``what`` (``"arm1: J_e"``, ``"J_o^T J_o"``) whose condition number ``cond`` passed ``limit``."""
    return SingularityError(f"{what} is singular (condition number {cond:.3g} > {limit:.0e})")
