"""Desired payload trajectories x_od(t) with exact first and second derivatives.

Each :class:`Trajectory` returns ``(x_od, dx_od, ddx_od)`` in task coordinates
(planar: x [m], y [m], theta [rad]). The paper's two cases are eqs. (99) and
(100); the others are building blocks for scenarios. Derivatives are written
out by hand (no finite differences); tests check them against finite
differences.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from cooppin.errors import ScenarioError, name_list
from cooppin.suggest import did_you_mean

T = TypeVar("T")
#: What a trajectory's sample is: (x, dx, ddx), each an n-vector.
Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


class Trajectory(ABC):
    """Interface: ``sample(t) -> (x, dx, ddx)``, each an n-vector."""

    #: Name used in scenario files (``kind = ...``).
    kind: str
    dim: int = 3

    @abstractmethod
    def sample(self, t: float) -> Sample:
        """x_od(t), dx_od/dt and d2x_od/dt2.

        Args:
            t: Time [s].
        """

    @abstractmethod
    def params(self) -> dict[str, Any]:
        """The parameters that rebuild this trajectory (for run records)."""

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": kind, **params()}``: the scenario table that rebuilds this trajectory."""
        return {"kind": self.kind, **self.params()}


@dataclass(frozen=True)
class PaperCase1(Trajectory):
    """Eq. (99): x = 0.5 cos(t+4) / (1 + sin^2 t), y = 0.5 cos t sin t / (1 + sin(t+4) sin t) + 1.65, theta = 0."""

    kind = "paper_case1"

    def sample(self, t: float) -> Sample:
        """Eq. (99) with its derivatives by the quotient rule [m, m/s, m/s^2]; theta stays 0."""
        s, c = math.sin(t), math.cos(t)
        s4, c4 = math.sin(t + 4.0), math.cos(t + 4.0)
        # x = N / M with N = 0.5 cos(t+4), M = 1 + sin^2 t
        N, dN, ddN = 0.5 * c4, -0.5 * s4, -0.5 * c4
        M, dM, ddM = 1.0 + s * s, 2.0 * s * c, 2.0 * (c * c - s * s)
        x, dx, ddx = _quotient(N, dN, ddN, M, dM, ddM)
        # y = P / Q + 1.65 with P = 0.5 sin t cos t = 0.25 sin 2t, Q = 1 + sin(t+4) sin t
        P, dP, ddP = 0.25 * math.sin(2 * t), 0.5 * math.cos(2 * t), -math.sin(2 * t)
        Q = 1.0 + s4 * s
        dQ = c4 * s + s4 * c
        ddQ = -s4 * s + 2.0 * c4 * c - s4 * s
        y, dy, ddy = _quotient(P, dP, ddP, Q, dQ, ddQ)
        return np.array([x, y + 1.65, 0.0]), np.array([dx, dy, 0.0]), np.array([ddx, ddy, 0.0])

    def params(self) -> dict[str, Any]:
        """No parameters: eq. (99) is fixed."""
        return {}


@dataclass(frozen=True)
class PaperCase2(Trajectory):
    """Eq. (100): x = 0.125 (sin 11t + sin 2t), y = 0.125 (sin(11t+1.6) + sin(2t+1.6)) + 2, theta = 0."""

    kind = "paper_case2"

    def sample(self, t: float) -> Sample:
        """Eq. (100) with its derivatives, term by term [m, m/s, m/s^2]; theta stays 0."""
        a = 0.125
        s11, c11 = math.sin(11 * t), math.cos(11 * t)
        s2, c2 = math.sin(2 * t), math.cos(2 * t)
        s11p, c11p = math.sin(11 * t + 1.6), math.cos(11 * t + 1.6)
        s2p, c2p = math.sin(2 * t + 1.6), math.cos(2 * t + 1.6)
        return (
            np.array([a * (s11 + s2), a * (s11p + s2p) + 2.0, 0.0]),
            np.array([a * (11 * c11 + 2 * c2), a * (11 * c11p + 2 * c2p), 0.0]),
            np.array([-a * (121 * s11 + 4 * s2), -a * (121 * s11p + 4 * s2p), 0.0]),
        )

    def params(self) -> dict[str, Any]:
        """No parameters: eq. (100) is fixed."""
        return {}


def _quotient(N: float, dN: float, ddN: float, M: float, dM: float, ddM: float) -> tuple[float, float, float]:
    """The quotient f = N/M and its first two derivatives in t."""
    f = N / M
    df = (dN - f * dM) / M
    ddf = (ddN - 2.0 * df * dM - f * ddM) / M
    return f, df, ddf


@dataclass(frozen=True)
class Constant(Trajectory):
    """x_od(t) = value."""

    value: tuple[float, ...]
    kind = "constant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", tuple(float(v) for v in self.value))
        object.__setattr__(self, "dim", len(self.value))

    def sample(self, t: float) -> Sample:
        """The constant value, with zero velocity and acceleration, at every t."""
        x = np.array(self.value)
        return x, np.zeros_like(x), np.zeros_like(x)

    def params(self) -> dict[str, Any]:
        """``{"value": [...]}``, the constant pose."""
        return {"value": list(self.value)}


@dataclass(frozen=True)
class SumOfSines(Trajectory):
    """x_od,k(t) = offset_k + sum_j amplitude_kj sin(omega_kj t + phase_kj).

    ``amplitude``, ``omega`` [rad/s] and ``phase`` [rad] are n x J (one row per
    coordinate). A circle of radius r about c is ``offset = c``, amplitudes
    ``[[r], [r], [0]]``, ``omega = w`` and phases ``[[pi/2], [0], [0]]``.
    """

    offset: tuple[float, ...]
    amplitude: tuple[tuple[float, ...], ...]
    omega: tuple[tuple[float, ...], ...]
    phase: tuple[tuple[float, ...], ...]
    kind = "sum_of_sines"
    #: (offset, amplitude, omega, phase) as float arrays, set once the fields are checked.
    _arrays: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        off = np.asarray(self.offset, dtype=float).reshape(-1)
        arrays = []
        for name in ("amplitude", "omega", "phase"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.shape[0] != off.size:
                raise ScenarioError(f"sum_of_sines: {name} has {arr.shape[0]} rows, offset has {off.size}")
            arrays.append(arr)
        if not (arrays[0].shape == arrays[1].shape == arrays[2].shape):
            raise ScenarioError("sum_of_sines: amplitude, omega and phase must have the same shape")
        if not all(np.all(np.isfinite(a)) for a in arrays) or not np.all(np.isfinite(off)):
            raise ScenarioError("sum_of_sines: values must be finite")
        object.__setattr__(self, "dim", off.size)
        object.__setattr__(self, "_arrays", (off, *arrays))

    def sample(self, t: float) -> Sample:
        """The sums and their derivatives, term by term (per coordinate: its unit, per s, per s^2)."""
        off, amp, om, ph = self._arrays
        arg = om * t + ph
        x = off + np.sum(amp * np.sin(arg), axis=1)
        dx = np.sum(amp * om * np.cos(arg), axis=1)
        ddx = -np.sum(amp * om * om * np.sin(arg), axis=1)
        return x, dx, ddx

    def params(self) -> dict[str, Any]:
        """The offset, amplitude, omega [rad/s] and phase [rad] as lists (the last three n x J)."""
        off, amp, om, ph = self._arrays
        return {"offset": off.tolist(), "amplitude": amp.tolist(), "omega": om.tolist(), "phase": ph.tolist()}


def circle(center: Sequence[float], radius: float, omega: float, theta: float = 0.0) -> SumOfSines:
    """A planar circle of ``radius`` [m] about ``center`` at ``omega`` [rad/s], payload angle ``theta``.

    Args:
        center: (x, y) of the centre [m].
        radius: Radius [m].
        omega: Angular rate [rad/s].
        theta: The payload's constant angle [rad].
    """
    return ellipse(center, radius, radius, omega, theta)


def ellipse(center: Sequence[float], ax: float, ay: float, omega: float, theta: float = 0.0) -> SumOfSines:
    """A planar ellipse with semi-axes ``ax``, ``ay`` [m] about ``center``, starting at angle 0.

    Args:
        center: (x, y) of the centre [m].
        ax: Semi-axis along x [m].
        ay: Semi-axis along y [m].
        omega: Angular rate [rad/s].
        theta: The payload's constant angle [rad].
    """
    c = [float(center[0]), float(center[1]), float(theta)]
    return SumOfSines(
        offset=tuple(c),
        amplitude=((ax,), (ay,), (0.0,)),
        omega=((omega,), (omega,), (0.0,)),
        phase=((np.pi / 2,), (0.0,), (0.0,)),
    )


@dataclass(frozen=True)
class FigureEight(Trajectory):
    """A spatial figure-eight with a slow yaw (6-D: position, then rotation vector).

    Position: ``c + R_tilt [a sin(w t), b sin(2 w t), 0]`` with ``R_tilt`` a
    rotation by ``tilt`` [rad] about the world x axis. Orientation:
    ``R(t) = Rz(psi(t)) R_0`` with ``psi(t) = yaw sin(w_yaw t)`` and ``R_0``
    from roll-pitch-yaw ``rpy``; the angular velocity is ``psi'(t) z`` in
    world axes (so dx_od = (v, w) is world-aligned, as the task space's).
    The pose is written as position and rotation vector (SO(3) log of R).
    """

    center: tuple[float, float, float]
    a: float
    b: float
    omega: float
    tilt: float = 0.0
    yaw: float = 0.0
    omega_yaw: float = 0.0
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind = "figure_eight"
    dim = 6
    #: The rotation by ``tilt`` about x, and R_0 from ``rpy``, set once the fields are checked.
    _tilt: np.ndarray = field(init=False, repr=False, compare=False)
    _R0: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        vals = [*self.center, self.a, self.b, self.omega, self.tilt, self.yaw, self.omega_yaw, *self.rpy]
        if len(self.center) != 3 or len(self.rpy) != 3 or not np.all(np.isfinite(vals)):
            raise ScenarioError("figure_eight: center and rpy need 3 finite values; the rest finite numbers")
        import pinocchio as pin

        c, s = math.cos(self.tilt), math.sin(self.tilt)
        object.__setattr__(self, "_tilt", np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]))
        object.__setattr__(self, "_R0", pin.rpy.rpyToMatrix(np.asarray(self.rpy, dtype=float)))

    def sample(self, t: float) -> Sample:
        """(position [m], rotation vector of R(t) [rad]), then the world-aligned (v, psi' z) and (a, psi'' z)."""
        import pinocchio as pin

        w = self.omega
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        T = self._tilt
        p = np.asarray(self.center, dtype=float) + T @ np.array([self.a * s1, self.b * s2, 0.0])
        v = T @ np.array([self.a * w * c1, 2 * self.b * w * c2, 0.0])
        acc = T @ np.array([-self.a * w * w * s1, -4 * self.b * w * w * s2, 0.0])
        wy = self.omega_yaw
        psi = self.yaw * math.sin(wy * t)
        dpsi = self.yaw * wy * math.cos(wy * t)
        ddpsi = -self.yaw * wy * wy * math.sin(wy * t)
        cz, sz = math.cos(psi), math.sin(psi)
        R = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]]) @ self._R0
        x = np.concatenate([p, pin.log3(R)])
        return x, np.concatenate([v, [0.0, 0.0, dpsi]]), np.concatenate([acc, [0.0, 0.0, ddpsi]])

    def params(self) -> dict[str, Any]:
        """Every field, with ``center`` and ``rpy`` as lists."""
        return {"center": list(self.center), "a": self.a, "b": self.b, "omega": self.omega, "tilt": self.tilt,
                "yaw": self.yaw, "omega_yaw": self.omega_yaw, "rpy": list(self.rpy)}


def build_from_table(what: str, kind: Any, spec: dict[str, Any],
                     builders: Mapping[str, Callable[[dict[str, Any]], T]]) -> T:
    """``builders[kind](spec)``, where each builder pops its parameters from ``spec``.

    Shared by the scenario tables that name a ``kind`` (trajectories, disturbances).

    Args:
        what: What is built, for messages (``"trajectory"``, ``"disturbance"``).
        kind: The table's ``kind``.
        spec: The table's other entries (each builder pops its own; any left over is an error).
        builders: Kind -> builder.

    Raises:
        ScenarioError: Unknown kind, a missing parameter, a bad value, or parameters left over.
    """
    if kind not in builders:
        raise ScenarioError(f"unknown {what} kind {kind!r}; choose one of: {', '.join(sorted(builders))}"
                            f"{did_you_mean(kind, builders)}")
    try:
        built = builders[kind](spec)
    except KeyError as exc:
        raise ScenarioError(f"{what} {kind!r} needs parameter {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{what} {kind!r}: {exc}") from None
    if spec:
        raise ScenarioError(f"{what} {kind!r} has unknown parameters: {name_list(sorted(spec))}")
    return built


def trajectory_from_dict(spec: Mapping[str, Any]) -> Trajectory:
    """Build a trajectory from a scenario table (``kind = ...`` plus parameters).

    Args:
        spec: The table.

    Raises:
        ScenarioError: For an unknown kind, a missing or unknown parameter, or a bad value.
    """
    spec = dict(spec)
    kind = spec.pop("kind", None)
    builders: dict[str, Callable[[dict[str, Any]], Trajectory]] = {
        "paper_case1": lambda p: PaperCase1(),
        "paper_case2": lambda p: PaperCase2(),
        "constant": lambda p: Constant(tuple(p.pop("value"))),
        "sum_of_sines": lambda p: SumOfSines(p.pop("offset"), p.pop("amplitude"), p.pop("omega"), p.pop("phase")),
        "circle": lambda p: circle(p.pop("center"), p.pop("radius"), p.pop("omega"), p.pop("theta", 0.0)),
        "ellipse": lambda p: ellipse(p.pop("center"), p.pop("ax"), p.pop("ay"), p.pop("omega"), p.pop("theta", 0.0)),
        "figure_eight": lambda p: FigureEight(tuple(p.pop("center")), float(p.pop("a")), float(p.pop("b")),
                                              float(p.pop("omega")), float(p.pop("tilt", 0.0)),
                                              float(p.pop("yaw", 0.0)), float(p.pop("omega_yaw", 0.0)),
                                              tuple(p.pop("rpy", (0.0, 0.0, 0.0)))),
    }
    return build_from_table("trajectory", kind, spec, builders)
