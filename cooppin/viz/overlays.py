"""Which overlays a scene shows at first, and how long the force arrows are.

Every overlay is drawn; :class:`Overlays` says which ones the page shows
when it opens (``--hide NAME``), and the page's panel (or meshcat's own
scene tree) switches each one, and each arm, on and off.

Force arrows (:class:`ArrowScale`) are scaled robustly: the 90th percentile
of |F| over the run is drawn :data:`ARROW_TARGET` scene sizes long, with a
scale rounded to 1, 2 or 5 times a power of ten newtons per metre, so a
start-up spike does not set it. An arrow that would be longer than
:data:`ARROW_CLIP` scene sizes is cut there and marked with a dark band; the
legend states the scale and the force where arrows are cut.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace

import numpy as np

from cooppin.errors import OptionError
from cooppin.viz.geometry import nice_ceil

#: Percentile of |F| over the run that sets an automatic arrow scale.
ARROW_PERCENTILE = 90.0
#: Length of an arrow at that percentile, as a fraction of the scene size (at most).
ARROW_TARGET = 0.12
#: Arrows longer than this fraction of the scene size are cut there, with a marker.
ARROW_CLIP = 0.22


@dataclass(frozen=True)
class Overlays:
    """Which overlays the page shows when it opens (all by default), and the force-arrow scales.

    Attributes:
        ghost: The desired payload pose x_od as a translucent box.
        desired_path: The path of x_od's origin as a line.
        trace: The path of x_o's origin, growing as the run plays.
        grasp_forces: F_e, the force each gripper applies to the payload, as arrows.
        internal_forces: F_I, its internal part (eq. (12)), as arrows in a second colour.
        hud: The head-up display: time, error norm, largest |F_I - F_Id|, legend.
        plots: The plot pane beside the 3-D view.
        force_scale: Length of the F_e arrows [m/N]; None: automatic.
        internal_force_scale: Length of the F_I arrows [m/N]; None: automatic.
    """

    ghost: bool = True
    desired_path: bool = True
    trace: bool = True
    grasp_forces: bool = True
    internal_forces: bool = True
    hud: bool = True
    plots: bool = True
    force_scale: float | None = None
    internal_force_scale: float | None = None

    def __post_init__(self) -> None:
        for name in ("force_scale", "internal_force_scale"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise OptionError(f"{name} must be > 0 m/N, got {value}")

    @staticmethod
    def names() -> tuple[str, ...]:
        """Names of the switchable overlays (for command-line choices)."""
        return tuple(f.name for f in fields(Overlays) if f.type in ("bool", bool))

    def without(self, names: Iterable[str]) -> Overlays:
        """A copy with the named overlays hidden at first.

        Args:
            names: The overlays to hide (field names of :class:`Overlays`).

        Raises:
            OptionError: For a name that is not an overlay (the message lists them).
        """
        names = [str(n).strip() for n in names if str(n).strip()]
        known = self.names()
        for name in names:
            if name not in known:
                raise OptionError(f"unknown overlay {name!r}; overlays: {', '.join(known)}")
        return replace(self, **{name: False for name in names})


#: Every overlay shown (the default).
ALL_OVERLAYS = Overlays()


@dataclass(frozen=True)
class ArrowScale:
    """How force arrows of one kind are drawn.

    Attributes:
        metres_per_newton: Arrow length per newton [m/N].
        clip_length: Longest arrow drawn [m]; longer ones are cut and marked.
        percentile_force: The force at :data:`ARROW_PERCENTILE` over the run [N] (0 if unknown).
        automatic: True when the scale came from the run, False when it was given.
    """

    metres_per_newton: float
    clip_length: float
    percentile_force: float = 0.0
    automatic: bool = True

    @property
    def newtons_per_metre(self) -> float:
        """The force one metre of arrow stands for [N/m]."""
        return 1.0 / self.metres_per_newton

    @property
    def clip_force(self) -> float:
        """The force [N] above which arrows are cut."""
        return self.clip_length / self.metres_per_newton

    @staticmethod
    def of(forces: np.ndarray, scene_size: float, given: float | None = None) -> ArrowScale:
        """The scale for these forces (any shape ... x 3 [N]) in a scene of this size [m].

        Args:
            forces: The forces [N], ... x 3.
            scene_size: The scene's size [m].
            given: A scale given by the user [m/N] (wins when not None).
        """
        clip = ARROW_CLIP * scene_size
        mags = np.linalg.norm(np.asarray(forces, dtype=float).reshape(-1, 3), axis=1)
        mags = mags[np.isfinite(mags) & (mags > 0)]
        typical = float(np.percentile(mags, ARROW_PERCENTILE)) if mags.size else 0.0
        if given is not None:
            return ArrowScale(float(given), clip, typical, automatic=False)
        if not typical > 0:
            return ArrowScale(1.0 / nice_ceil(1.0 / (ARROW_TARGET * scene_size)), clip, 0.0)
        return ArrowScale(1.0 / nice_ceil(typical / (ARROW_TARGET * scene_size)), clip, typical)

    def length(self, force: np.ndarray) -> tuple[float, bool]:
        """The drawn length [m] of an arrow for this force [N], and whether it is cut."""
        full = float(np.linalg.norm(force)) * self.metres_per_newton
        if not math.isfinite(full):
            return 0.0, False
        return (self.clip_length, True) if full > self.clip_length else (full, False)

    def legend(self) -> str:
        """The legend text: the scale in N per m, and where arrows are cut."""
        return f"{_number(self.newtons_per_metre)} N per m; cut at {_number(self.clip_force)} N"


def _number(value: float) -> str:
    return f"{value:.3g}" if 1e-3 <= abs(value) < 1e5 else f"{value:.2e}"
