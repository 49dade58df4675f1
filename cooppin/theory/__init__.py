"""The paper's stability theory, checked numerically.

- :mod:`.conditions`: Lemma 1 and Theorems 1-2 (Sections 3.2, 4.2) as pure
  functions of bounds and gains (numpy only), over :mod:`.inputs` (the bounds
  and gains they take), :mod:`.matrices` (P, H, Q1, Q2) and :mod:`.psi`.
- :mod:`.bounds`: the bounds of Section 2 and Appendix II estimated for a real
  system over the region a run visits (loaded on first use: it needs Pinocchio),
  over :mod:`.tube` (the sampled poses, eq. (25) from the closed chain) and
  :mod:`.maxima` (the maxima over unit velocities).
- :mod:`.check`: the theory of ``check-gains`` (run end to end by :func:`cooppin.gain_check.check_gains`);
  :mod:`.report`: its report as text. The command is :mod:`cooppin.cli.check_gains`.
- :mod:`.sampled`: stability of the sampled (digital) internal-force and motion
  loops: zero-order hold, computation delay, F/T filter (numpy only).
"""

from cooppin.theory.conditions import (
    Bounds,
    Evaluation,
    LinearGains,
    NonlinearGains,
    choose_mu,
    evaluate,
    scan,
)
from cooppin.theory.sampled import (
    ForceLoopDesign,
    continuous_pid_stable,
    filter_coefficient,
    force_loop_design,
    force_loop_matrix,
    force_loop_radius,
    integral_step,
    lowest_stable_rate,
    motion_loop_matrix,
    motion_loop_radius,
    spectral_radius,
)

_LAZY = {"BoundsEstimate", "Region", "estimate_bounds"}

__all__ = [
    "Bounds",
    "BoundsEstimate",
    "Evaluation",
    "ForceLoopDesign",
    "LinearGains",
    "NonlinearGains",
    "Region",
    "choose_mu",
    "continuous_pid_stable",
    "estimate_bounds",
    "evaluate",
    "filter_coefficient",
    "force_loop_design",
    "force_loop_matrix",
    "force_loop_radius",
    "integral_step",
    "lowest_stable_rate",
    "motion_loop_matrix",
    "motion_loop_radius",
    "scan",
    "spectral_radius",
]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        from cooppin.theory import bounds

        return getattr(bounds, name)
    raise AttributeError(f"module 'cooppin.theory' has no attribute {name!r}")
