"""Disturbance torques tau_d(t), injected on every arm.

They are the plant's truth only: controllers never see them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cooppin.errors import ScenarioError
from cooppin.sim.trajectories import build_from_table


class Disturbance(ABC):
    """Interface: ``disturbance(t) -> tau_d`` stacked over the arms (N) [N m]."""

    kind: str

    @abstractmethod
    def __call__(self, t: float) -> np.ndarray:
        """tau_d(t).

        Args:
            t: Time [s].
        """

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The parameters that rebuild it (for run records)."""


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    """tau_d = 0."""

    dofs: tuple[int, ...]
    kind = "none"

    def __call__(self, t: float) -> np.ndarray:
        """Zeros, one per joint of every arm (N) [N m]."""
        return np.zeros(sum(self.dofs))

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "none"}`` (the joint counts come from the arms)."""
        return {"kind": self.kind}


@dataclass(frozen=True)
class PaperDisturbance(Disturbance):
    """Eq. (98) on every arm, times ``scale``.

    ``tau_d,i(t) = scale [2 + cos 2t, sin t + cos t, 2 + 2 sin 2t]`` [N m].

    Defined for 3-joint arms (the paper's); other arms need another kind.
    """

    dofs: tuple[int, ...]
    scale: float = 1.0
    kind = "paper"

    def __post_init__(self) -> None:
        if any(d != 3 for d in self.dofs):
            raise ScenarioError("disturbance (98) is defined for 3-joint arms; "
                                f"these arms have {list(self.dofs)} joints")
        if not np.isfinite(self.scale):
            raise ScenarioError(f"disturbance scale must be finite, got {self.scale}")

    def __call__(self, t: float) -> np.ndarray:
        """Eq. (98) times ``scale``, the same three torques on every arm [N m]."""
        one = [2.0 + math.cos(2 * t), math.sin(t) + math.cos(t), 2.0 + 2.0 * math.sin(2 * t)]
        tau: np.ndarray = self.scale * np.array(one * len(self.dofs))
        return tau

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "paper", "scale": scale}`` (the joint counts come from the arms)."""
        return {"kind": self.kind, "scale": self.scale}


@dataclass(frozen=True)
class SinusoidalDisturbance(Disturbance):
    """``tau_d,j(t) = bias_j + amplitude_j sin(omega_j t + phase_j)`` for every joint j of every arm."""

    dofs: tuple[int, ...]
    bias: tuple[float, ...]
    amplitude: tuple[float, ...]
    omega: tuple[float, ...]
    phase: tuple[float, ...]
    kind = "sines"

    def __post_init__(self) -> None:
        n = sum(self.dofs)
        for name in ("bias", "amplitude", "omega", "phase"):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.size == 1:
                arr = np.full(n, arr[0])
            if arr.size != n or not np.all(np.isfinite(arr)):
                raise ScenarioError(f"disturbance {name} needs 1 or {n} finite values")
            object.__setattr__(self, name, tuple(arr.tolist()))

    def __call__(self, t: float) -> np.ndarray:
        """``bias + amplitude sin(omega t + phase)``, joint by joint (N) [N m]."""
        tau: np.ndarray = np.asarray(self.bias) + np.asarray(self.amplitude) * np.sin(
            np.asarray(self.omega) * t + np.asarray(self.phase))
        return tau

    def to_dict(self) -> dict[str, Any]:
        """The kind and the N values of bias, amplitude, omega [rad/s] and phase [rad], as lists."""
        return {"kind": self.kind, "bias": list(self.bias), "amplitude": list(self.amplitude),
                "omega": list(self.omega), "phase": list(self.phase)}


def disturbance_from_dict(spec: Mapping[str, Any] | None, dofs: Sequence[int]) -> Disturbance:
    """Build a disturbance from a scenario table (``kind = "paper" | "none" | "sines"``).

    Args:
        spec: The table (None: eq. (98)).
        dofs: Joints of each arm.
    """
    spec = dict(spec or {"kind": "paper"})
    kind = spec.pop("kind", "paper")
    dofs = tuple(int(d) for d in dofs)
    builders: dict[str, Callable[[dict[str, Any]], Disturbance]] = {
        "none": lambda p: NoDisturbance(dofs),
        "paper": lambda p: PaperDisturbance(dofs, float(p.pop("scale", 1.0))),
        "sines": lambda p: SinusoidalDisturbance(dofs, p.pop("bias", 0.0), p.pop("amplitude"), p.pop("omega"),
                                                 p.pop("phase", 0.0)),
    }
    return build_from_table("disturbance", kind, spec, builders)
