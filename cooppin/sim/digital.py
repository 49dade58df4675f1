"""Digital control: what a lab controller sees and does, as one option table.

The paper's controllers and their analysis are continuous-time, and its
internal-force law (35) is closed instantaneously. A lab implementation
differs, and :class:`DigitalControl` says how:

- the controller runs at ``rate_hz`` with a zero-order hold, its command
  applied ``delay_samples`` samples late; its own state (integrals, adaptive
  weights) is advanced once per sample by forward Euler, as control code does;
- joint angles come from encoders of ``encoder_counts_per_rev`` counts (rounded
  to the nearest count; prismatic joints are not quantised), velocities from a
  backward difference or a first-order filter of it;
- the payload pose and velocity come from arm 1's measured joints (forward
  kinematics and eq. (21)), as a lab without a payload tracker has them;
- the wrist force/torque sensors add Gaussian noise (std ``ft_force_std`` N and
  ``ft_torque_std`` N m per task component) and are low-pass filtered at
  ``ft_cutoff_hz``;
- the joint torques saturate at ``torque_limit`` (a value per joint, one for
  all, or ``"urdf"``: each joint's ``effort`` limit);
- the internal-force feedback is the paper's law fed with the sampled reading
  (``force_law = "direct"``), or its integral form (``"integral"``, rate
  ``force_integral_rate`` [1/s]): see :mod:`cooppin.theory.sampled` for when
  each is stable.

Every option defaults to the continuous behaviour. Torque limits apply in the
continuous loop too (the torques solved with the plant are clipped); every
other option needs ``rate_hz > 0``. The sampled loop itself is
:func:`cooppin.sim.sampled.run_sampled` (:meth:`cooppin.sim.loop.Simulation.run` hands it
a run when ``rate_hz > 0``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from cooppin.errors import OptionError
from cooppin.signals import Measurement
from cooppin.suggest import did_you_mean

if TYPE_CHECKING:  # numpy only at run time: cooppin.theory imports this module
    from cooppin.system.cooperative import CooperativeSystem

#: Velocity estimates: the true joint velocity, the backward difference of the
#: encoder readings, or that difference through a first-order low-pass filter.
VELOCITY_ESTIMATES = ("exact", "difference", "filter")
#: Internal-force feedback in a sampled loop (docs/digital.md).
FORCE_LAWS = ("direct", "integral")
#: The ``--noise`` preset: sensors typical of a lab arm, used where a scenario names none.
#: A 17-bit absolute encoder (4.8e-5 rad), velocity from the filtered difference at 200 Hz
#: (at most :data:`PRESET_VELOCITY_CUTOFF_FRACTION` of the control rate, so that slow
#: controllers can have it too), a six-axis wrist sensor with 0.5 N and 0.02 N m of noise per sample.
NOISE_PRESET: dict[str, Any] = {
    "encoder_counts_per_rev": 2**17,
    "velocity": "filter",
    "velocity_cutoff_hz": 200.0,
    "ft_force_std": 0.5,
    "ft_torque_std": 0.02,
}
#: The preset's velocity cutoff is at most this fraction of the control rate (below Nyquist's 0.5).
PRESET_VELOCITY_CUTOFF_FRACTION = 0.4
#: Highest control rate [Hz] and longest delay [samples] accepted.
MAX_RATE_HZ = 1e6
MAX_DELAY = 1000
#: Longest integration step within one control period [s] (RK4 on the plant under held torques).
DEFAULT_SUBSTEP = 5e-4


def _number(name: str, value: Any, lo: float = 0.0, hi: float = math.inf, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise OptionError(f"control.{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < lo or v > hi or (positive and v <= 0):
        bound = "> 0" if positive else f">= {lo:g}"
        raise OptionError(f"control.{name} must be a finite number {bound}"
                          + (f" and <= {hi:g}" if math.isfinite(hi) else "") + f", got {value!r}")
    return v


def _count(name: str, value: Any, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) <= hi:
        raise OptionError(f"control.{name} must be a whole number from 0 to {hi}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class DigitalControl:
    """How the controller is implemented: rate, delay, sensors, saturation.

    Explained at the top of ``cooppin/sim/digital.py``.

    Attributes:
        rate_hz: Control rate [Hz]; 0 is the continuous loop.
        delay_samples: Computation delay [samples]: the command of sample k acts from sample k + d.
        encoder_counts_per_rev: Encoder counts per revolution (0: exact angles).
        velocity: Joint-velocity estimate, one of :data:`VELOCITY_ESTIMATES`.
        velocity_cutoff_hz: Cutoff of the ``"filter"`` estimate [Hz].
        ft_force_std: Force noise of the wrist sensors, per component [N].
        ft_torque_std: Torque noise of the wrist sensors, per component [N m].
        ft_cutoff_hz: First-order low-pass cutoff of the wrist sensors [Hz] (0: unfiltered).
        torque_limit: Joint torque limits [N m or N]: None, one value, one per joint, or ``"urdf"``.
        force_law: Internal-force feedback, one of :data:`FORCE_LAWS`.
        force_integral_rate: Rate w_I [1/s] of the ``"integral"`` law.
        seed: Seed of the sensor noise (the same seed gives the same record).
        substep: Longest integration step within a control period [s].
    """

    rate_hz: float = 0.0
    delay_samples: int = 0
    encoder_counts_per_rev: int = 0
    velocity: str = "exact"
    velocity_cutoff_hz: float = 0.0
    ft_force_std: float = 0.0
    ft_torque_std: float = 0.0
    ft_cutoff_hz: float = 0.0
    torque_limit: float | tuple[float, ...] | str | None = None
    force_law: str = "direct"
    force_integral_rate: float = 0.0
    seed: int = 0
    substep: float = DEFAULT_SUBSTEP

    def __post_init__(self) -> None:
        rate = _number("rate_hz", self.rate_hz, hi=MAX_RATE_HZ)
        object.__setattr__(self, "rate_hz", rate)
        object.__setattr__(self, "delay_samples", _count("delay_samples", self.delay_samples, MAX_DELAY))
        object.__setattr__(self, "encoder_counts_per_rev",
                           _count("encoder_counts_per_rev", self.encoder_counts_per_rev, 2**40))
        object.__setattr__(self, "seed", _count("seed", self.seed, 2**63 - 1))
        for name in ("velocity_cutoff_hz", "ft_force_std", "ft_torque_std", "ft_cutoff_hz", "force_integral_rate"):
            object.__setattr__(self, name, _number(name, getattr(self, name)))
        object.__setattr__(self, "substep", _number("substep", self.substep, hi=1.0, positive=True))
        if self.velocity not in VELOCITY_ESTIMATES:
            raise OptionError(f"control.velocity must be one of {', '.join(VELOCITY_ESTIMATES)}, "
                              f"got {self.velocity!r}{did_you_mean(self.velocity, VELOCITY_ESTIMATES)}")
        if self.force_law not in FORCE_LAWS:
            raise OptionError(f"control.force_law must be one of {', '.join(FORCE_LAWS)}, got {self.force_law!r}"
                              f"{did_you_mean(self.force_law, FORCE_LAWS)}")
        object.__setattr__(self, "torque_limit", _limit(self.torque_limit))
        if self.velocity == "filter" and self.velocity_cutoff_hz <= 0:
            raise OptionError("control.velocity = 'filter' needs control.velocity_cutoff_hz > 0")
        if self.force_law == "integral" and self.force_integral_rate <= 0:
            raise OptionError("control.force_law = 'integral' needs control.force_integral_rate > 0 [1/s]")
        if rate == 0:
            sampled_only = [f.name for f in fields(self)
                            if f.name not in ("rate_hz", "torque_limit", "seed", "substep")
                            and getattr(self, f.name) != f.default]
            if sampled_only:
                raise OptionError(f"control.{sampled_only[0]} needs control.rate_hz > 0 (a sampled controller); "
                                  "the continuous loop has exact sensors and no delay")
        else:
            for name, cutoff in (("velocity_cutoff_hz", self.velocity_cutoff_hz), ("ft_cutoff_hz", self.ft_cutoff_hz)):
                if cutoff >= rate / 2:
                    raise OptionError(f"control.{name} = {cutoff:g} Hz must be below half the control rate "
                                      f"({rate / 2:g} Hz)")

    # ------------------------------------------------------------- reading
    @property
    def sampled(self) -> bool:
        """True when the controller is sampled (``rate_hz > 0``)."""
        return self.rate_hz > 0

    @property
    def period(self) -> float:
        """The control period h = 1 / rate [s] (inf when continuous)."""
        return 1.0 / self.rate_hz if self.sampled else math.inf

    @property
    def exact_motion_sensing(self) -> bool:
        """True when the controller sees the true q, dq, x_o and dx_o."""
        return self.encoder_counts_per_rev == 0 and self.velocity == "exact"

    @property
    def default(self) -> bool:
        """True when every option is the continuous loop's (nothing to record)."""
        return self == DigitalControl()

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dict (``torque_limit`` a list or string; None values dropped)."""
        out = asdict(self)
        if isinstance(out["torque_limit"], tuple):
            out["torque_limit"] = list(out["torque_limit"])
        return {k: v for k, v in out.items() if v is not None}

    @classmethod
    def from_dict(cls, table: Mapping[str, Any] | None) -> DigitalControl:
        """The options of a ``[control]`` table (unknown keys refused, named)."""
        table = dict(table or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known - {"noise"})
        if unknown:
            raise OptionError(f"control.{unknown[0]} is not an option{did_you_mean(unknown[0], known | {'noise'})}; "
                              f"known: {', '.join(sorted(known | {'noise'}))}")
        noise = table.pop("noise", False)
        if not isinstance(noise, bool):
            raise OptionError(f"control.noise must be true or false, got {noise!r}")
        limit = table.get("torque_limit")
        if isinstance(limit, list):
            table["torque_limit"] = tuple(limit)
        spec = cls(**table)
        return spec.with_noise_preset(explicit=set(table)) if noise else spec

    def with_noise_preset(self, explicit: set[str] | None = None) -> DigitalControl:
        """These options with :data:`NOISE_PRESET` for every sensor option not set explicitly.

        ``explicit`` names the options a scenario set (default: those that differ from the defaults).
        """
        if not self.sampled:
            raise OptionError("control.noise needs control.rate_hz > 0 (sensor noise is sampled)")
        defaults = DigitalControl()
        if explicit is None:
            explicit = {k for k in NOISE_PRESET if getattr(self, k) != getattr(defaults, k)}
        preset = dict(NOISE_PRESET)
        preset["velocity_cutoff_hz"] = min(preset["velocity_cutoff_hz"], PRESET_VELOCITY_CUTOFF_FRACTION * self.rate_hz)
        return replace(self, **{k: v for k, v in preset.items() if k not in explicit})

    def torque_limits(self, system: CooperativeSystem) -> np.ndarray | None:
        """The N joint torque limits [N m or N], or None when unlimited.

        Args:
            system: The cooperative system (its joints, and their URDF effort limits).

        Raises:
            OptionError: Wrong number of limits, or ``"urdf"`` with a joint whose URDF gives no
                positive, finite ``effort``.
        """
        limit = self.torque_limit
        if limit is None:
            return None
        if limit == "urdf":
            values = np.concatenate([np.asarray(arm.model.effortLimit, dtype=float) for arm in system.arms])
            names = [f"{arm.name}:{j}" for arm in system.arms for j in arm.joint_names]
            bad = [name for name, v in zip(names, values) if not (math.isfinite(v) and v > 0)]
            if bad:
                raise OptionError(f"control.torque_limit = 'urdf', but the URDF gives joint {bad[0]} no "
                                  "effort limit > 0")
            return values
        values = np.asarray(limit, dtype=float).reshape(-1)
        if values.size == 1:
            return np.full(system.N, values[0])
        if values.size != system.N:
            raise OptionError(f"control.torque_limit needs 1 or {system.N} values (one per joint), got {values.size}")
        return values


def _limit(value: Any) -> float | tuple[float, ...] | str | None:
    """A torque limit option, checked: None, ``"urdf"``, or finite values > 0."""
    if value is None:
        return None
    if value == "urdf":
        return "urdf"
    if isinstance(value, str):
        raise OptionError(f"control.torque_limit must be 'urdf' or numbers > 0, got {value!r}")
    values = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
    checked = tuple(_number("torque_limit", v, positive=True) for v in values)
    if not checked:
        raise OptionError("control.torque_limit must hold at least one value")
    return checked[0] if not isinstance(value, (list, tuple, np.ndarray)) else checked


def lowpass_coefficient(cutoff_hz: float, rate_hz: float) -> float:
    """The coefficient alpha of the sampled first-order filter ``y_k = y_k-1 + alpha (x_k - y_k-1)`` (1: no filter).

    ``alpha = 1 - exp(-2 pi f_c / f_s)``, the exact discretisation of a first-order lag; a cutoff
    <= 0 is no filter. A very low cutoff against a very high rate keeps alpha > 0.

    Args:
        cutoff_hz: The cutoff f_c [Hz].
        rate_hz: The sample rate f_s [Hz].
    """
    if cutoff_hz <= 0:
        return 1.0
    return max(-math.expm1(-2.0 * math.pi * cutoff_hz / rate_hz), math.ulp(0.0))


class Sensors:
    """The sampled sensors of one run: encoders, velocity estimate, wrist F/T sensors.

    Args:
        spec: The options.
        system: The cooperative system (for forward kinematics and the joint kinds).
        rng: The noise source (seeded by the caller).
    """

    def __init__(self, spec: DigitalControl, system: CooperativeSystem, rng: np.random.Generator):
        self.spec = spec
        self.system = system
        self.rng = rng
        h = spec.period
        revolute = np.concatenate([[j.type in ("revolute", "continuous") for j in arm.info.actuated_joints]
                                   for arm in system.arms])
        counts = spec.encoder_counts_per_rev
        self._resolution = np.where(revolute, 2 * math.pi / counts, 0.0) if counts else None
        self._h = h
        self._alpha_v = lowpass_coefficient(spec.velocity_cutoff_hz, spec.rate_hz)
        self._alpha_f = lowpass_coefficient(spec.ft_cutoff_hz, spec.rate_hz)
        task = system.task
        per_grasp = np.r_[np.full(task.position_dims, spec.ft_force_std), np.full(task.angle_dims, spec.ft_torque_std)]
        self._noise_std = np.tile(per_grasp, system.m)
        self._noisy = bool(np.any(self._noise_std > 0))
        self._q_prev: np.ndarray | None = None
        self._v: np.ndarray | None = None
        self._F: np.ndarray | None = None

    def quantise(self, q: np.ndarray) -> np.ndarray:
        """Encoder readings of the joint positions q (rounded to the nearest count)."""
        if self._resolution is None:
            return q
        step = self._resolution
        return np.where(step > 0, np.round(q / np.where(step > 0, step, 1.0)) * step, q)

    def read(self, true: Measurement, F_e: np.ndarray) -> tuple[Measurement, np.ndarray]:
        """What the controller sees at this sample: (measurement, filtered wrist wrenches F_e).

        The first call starts every estimate and filter at its reading (no start-up transient).

        Args:
            true: The true measurement.
            F_e: The true grasp wrenches.
        """
        meas = true if self.spec.exact_motion_sensing else self._motion(true)
        F = F_e + self.rng.standard_normal(F_e.shape) * self._noise_std if self._noisy else F_e
        if self._F is None or self._alpha_f == 1.0:
            self._F = np.array(F, dtype=float)
        else:
            self._F = self._F + self._alpha_f * (F - self._F)
        return meas, self._F

    def _motion(self, true: Measurement) -> Measurement:
        q = self.quantise(np.asarray(true.q, dtype=float))
        if self.spec.velocity == "exact":
            dq = np.asarray(true.dq, dtype=float)
        elif self._q_prev is None:
            dq = np.asarray(true.dq, dtype=float)  # the estimate starts at the initial velocity
        else:
            raw = (q - self._q_prev) / self._h
            assert self._v is not None
            dq = raw if self.spec.velocity == "difference" else self._v + self._alpha_v * (raw - self._v)
        self._q_prev, self._v = q, dq
        return Measurement(q, dq, *payload_motion(self.system, q, dq))


def payload_motion(system: CooperativeSystem, q: np.ndarray, dq: np.ndarray) -> tuple[Any, np.ndarray]:
    """Payload pose and velocity from arm 1's joints: forward kinematics and eq. (21), J_o1 dx_o = J_e1 dq_1.

    Args:
        system: The cooperative system.
        q: The stacked joint positions.
        dq: The stacked joint velocities.
    """
    sl = system.joint_slices[0]
    pose = system.payload_pose(q, 0)
    J_e1 = system.arms[0].jacobian(q[sl])
    J_o1 = system.grasps.jacobians(pose)[0]
    return pose, np.linalg.solve(J_o1, J_e1 @ dq[sl])

