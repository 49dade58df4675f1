"""The paper's stability theory, checked numerically.

- :mod:`.conditions`: Lemma 1 and Theorems 1-2 (Sections 3.2, 4.2) as pure
  functions of bounds and gains (numpy only).
- :mod:`.bounds`: the bounds of Section 2 and Appendix II estimated for a real
  system over the region a run visits (loaded on first use: it needs Pinocchio).
- :mod:`.check`: ``check-gains`` computed (:func:`~cooppin.theory.check.check_gains`);
  :mod:`.report`: its report as text. The command is :mod:`cooppin.cli.check_gains`.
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

_LAZY = {"BoundsEstimate", "Region", "estimate_bounds"}

__all__ = [
    "Bounds",
    "BoundsEstimate",
    "Evaluation",
    "LinearGains",
    "NonlinearGains",
    "Region",
    "choose_mu",
    "estimate_bounds",
    "evaluate",
    "scan",
]


def __getattr__(name: str):
    if name in _LAZY:
        from cooppin.theory import bounds

        return getattr(bounds, name)
    raise AttributeError(f"module 'cooppin.theory' has no attribute {name!r}")
