"""The tube of payload poses the bounds are taken over, and what one of its poses contributes.

The tube is ``x_od(t) (+) delta`` for t in [0, horizon] and every ``delta`` in
a box (:class:`Region`); at sampling level L it has ``N 2^L`` time intervals
and ``2^L + 1`` box points per axis (:func:`box_offsets`). Each pose is mapped
to joint angles by the arms' inverse kinematics and gives a
:class:`PoseSample` (:func:`pose_sample`): the object-space terms of eq. (25)
from :meth:`CooperativeSystem.terms <cooppin.system.cooperative.CooperativeSystem.terms>`
(the one assembly of eq. (25)) and the per-arm matrices the bounds need.
:class:`Tube` samples a level, keeping every evaluated pose for the finer levels.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from cooppin.errors import KinematicsError, OptionError, SingularityError
from cooppin.model.task_space import Pose, TaskSpace
from cooppin.sim.trajectories import Trajectory
from cooppin.system.cooperative import ClosedChainTerms, CooperativeSystem


@dataclass(frozen=True)
class Region:
    """The part of state space over which the bounds are taken.

    Attributes:
        horizon: Time span [s] of the desired path x_od(t), t in [0, horizon].
        position_margin: Half-width [m] of the box of payload positions about x_od(t).
        angle_margin: Half-width [rad] of the box of payload orientations about x_od(t).
        velocity_fraction: Relative half-width of the velocity box about dx_od(t) [-].
        velocity_offset: Absolute half-width added to it [m/s or rad/s].
    """

    horizon: float
    position_margin: float = 0.02
    angle_margin: float = 0.05
    velocity_fraction: float = 0.2
    velocity_offset: float = 0.1

    def __post_init__(self) -> None:
        for name in ("horizon", "position_margin", "angle_margin", "velocity_fraction", "velocity_offset"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise OptionError(f"region {name} must be a finite number >= 0, got {value}")
        if self.horizon <= 0.0:
            raise OptionError(f"region horizon must be > 0 s, got {self.horizon}")

    def margins(self, task: TaskSpace) -> np.ndarray:
        """Half-widths of the pose box per task coordinate of ``task`` (positions, then angles).

        Args:
            task: The task space of the payload's poses.
        """
        return np.array([self.position_margin] * task.position_dims + [self.angle_margin] * task.angle_dims)

    def velocity_half_widths(self, dx: np.ndarray) -> np.ndarray:
        """Half-widths of the velocity box about ``dx``: ``velocity_fraction |dx| + velocity_offset`` [m/s, rad/s].

        Args:
            dx: The desired velocity dx_od(t) at the box's centre.
        """
        return np.asarray(self.velocity_fraction * np.abs(dx) + self.velocity_offset)

    def to_dict(self) -> dict[str, float]:
        """The region's fields, JSON-ready, under names that carry their units."""
        return {"horizon_s": self.horizon, "position_margin_m": self.position_margin,
                "angle_margin_rad": self.angle_margin, "velocity_fraction": self.velocity_fraction,
                "velocity_offset": self.velocity_offset}


def box_offsets(margins: np.ndarray, level: int) -> np.ndarray:
    """Pose offsets sampled at ``level``: 2^level + 1 points per axis (up to 3 axes), and the centre.

    For more than 3 axes (spatial tasks) the full grid is too large: the box's
    corners, the centre and the points on each axis at the level's spacing.

    Args:
        margins: The box's half-widths per task coordinate (:meth:`Region.margins`).
        level: The sampling level.
    """
    d = margins.size
    ticks = np.linspace(-1.0, 1.0, 2**level + 1)
    if d <= 3:
        pts = np.array(list(itertools.product(ticks, repeat=d)))
    else:
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=d)))
        star = [np.eye(d)[k] * t for k in range(d) for t in ticks]
        pts = np.vstack([corners, star])
    pts = np.vstack([np.zeros(d), pts])
    _, keep = np.unique(np.round(pts, 12), axis=0, return_index=True)
    result: np.ndarray = pts[np.sort(keep)] * margins
    return result


@dataclass
class PoseSample:
    """What one sampled pose contributes: raw matrices (reduced in batches) and the velocity-linear bases.

    Attributes:
        t: The time on the desired path [s].
        offset: The pose's offset in the box about x_od(t).
        M_c: M_c of eq. (25).
        J_o: The stacked grasp Jacobian (10).
        J_e: Each arm's J_ei.
        D: Each arm's D_i.
        G: The gravity torques stacked over the arms.
        D_o, G_o: The payload's D_o and G_o.
        bases: Per bound name, the bases over unit velocities of its velocity-linear matrices.
        Gc0: ``G_o + sum A_i^T G_i`` (G_c without tau_d).
        AT: ``[A_1^T ... A_m^T]``, n x N, so that ``G_c = Gc0 - AT tau_d``.
        polished: Per bound name, the polished maxima of :attr:`bases` (filled by the reduction).
    """

    t: float
    offset: np.ndarray
    M_c: np.ndarray
    J_o: np.ndarray
    J_e: list[np.ndarray]
    D: list[np.ndarray]
    G: np.ndarray
    D_o: np.ndarray
    G_o: np.ndarray
    bases: dict[str, list[np.ndarray]]
    Gc0: np.ndarray
    AT: np.ndarray
    polished: dict[str, list[float]] = field(default_factory=dict, repr=False)


def pose_sample(system: CooperativeSystem, pose: Pose, q: Sequence[np.ndarray], t: float = 0.0,
                offset: np.ndarray | None = None) -> PoseSample:
    """Every pose-dependent quantity of the bounds at one closed-chain configuration.

    M_c, G_c and C_c are eq. (25) as :meth:`CooperativeSystem.terms` assembles
    it: M_c and G_c at zero velocity, and C_c, linear in the payload velocity,
    as a basis over unit velocities, ``C_c(x, v) = sum_k v_k C_c(x, e_k)``
    (likewise C_o and dJ_o). The arms' own velocity-linear matrices are bases
    over unit joint velocities: ``C_i(q, dq) = sum_j dq_j C_i(q, e_j)`` and
    ``dJ_ei = sum_j dq_j dJ_ei(q, e_j)``.

    Args:
        system: The closed chain (square J_ei: eq. (25) needs them).
        pose: The payload pose x_o.
        q: Per-arm joint angles that close the chain at ``pose``.
        t: The time on the desired path the pose belongs to [s].
        offset: The pose's offset in the box about x_od(t) (default: zero).

    Raises:
        numpy.linalg.LinAlgError: If some J_ei is singular.
    """
    n = system.n
    still, unit = _object_space_terms(system, pose, q)
    Ci_bases, dJe_bases = [], []
    for arm, qi in zip(system.arms, still.q):
        per_joint = [arm.terms(qi, e) for e in np.eye(arm.dof)]
        Ci_bases.append(np.array([tj.C for tj in per_joint]))  # (ni, ni, ni): C_i(q, e_j)
        dJe_bases.append(np.array([tj.dJ for tj in per_joint]))  # (ni, n, ni): dJ_ei(q, e_j)
    bases = {
        "L0": [unit.C_c],  # (k, n, n): C_c(x, e_k)
        "xi_C": Ci_bases,
        "xi_Co": [unit.C_o],  # (k, n, n): C_o(x, e_k)
        "xi_dJo": [unit.dJ_o],  # (k, mn, n): dJ_o(x, e_k)
        "xi_dJe": dJe_bases,
    }
    return PoseSample(t, np.zeros(n) if offset is None else offset, still.M_c, still.J_o,
                      [a.J for a in still.arms], [a.D for a in still.arms],
                      np.concatenate([a.G for a in still.arms]), still.D_o, still.G_o, bases, still.G_c,
                      np.hstack([A.T for A in still.A]))


class UnitVelocityTerms(NamedTuple):
    """Eq. (25)'s velocity-linear matrices at one pose and each unit payload velocity e_k, stacked over k.

    Attributes:
        C_c: ``C_c(x, e_k)``, (n, n, n).
        C_o: ``C_o(x, e_k)``, (n, n, n).
        dJ_o: ``dJ_o(x, e_k)``, (n, mn, n).
    """

    C_c: np.ndarray
    C_o: np.ndarray
    dJ_o: np.ndarray


def _object_space_terms(system: CooperativeSystem, pose: Pose,
                        q: Sequence[np.ndarray]) -> tuple[ClosedChainTerms, UnitVelocityTerms]:
    """:meth:`CooperativeSystem.terms` at zero velocity and at each unit velocity e_k (one batch where poses batch)."""
    n = system.n
    if not system.task.batchable:
        still = system.terms(q, pose, np.zeros(n), check=False)
        unit = [system.terms(q, pose, e, check=False) for e in np.eye(n)]
        return still, UnitVelocityTerms(np.array([u.C_c for u in unit]), np.array([u.C_o for u in unit]),
                                        np.array([np.vstack(u.dJ_oi) for u in unit]))
    velocities = np.vstack([np.zeros(n), np.eye(n)])
    rows = velocities.shape[0]
    batch = system.terms(np.tile(np.concatenate(q), (rows, 1)), np.tile(np.asarray(pose, dtype=float), (rows, 1)),
                         velocities, check=False)
    still = _batch_row(batch, 0)
    dJ_o = np.concatenate(batch.dJ_oi, axis=1)
    return still, UnitVelocityTerms(batch.C_c[1:], batch.C_o[1:], dJ_o[1:])


def _batch_row(batch: ClosedChainTerms, k: int) -> ClosedChainTerms:
    """Row ``k`` of a batch of :class:`ClosedChainTerms` (every field, per-arm tuples included)."""

    def row(value: Any) -> Any:
        if isinstance(value, tuple):
            return type(value)(*map(row, value)) if hasattr(value, "_fields") else tuple(map(row, value))
        return value[k]

    return ClosedChainTerms(**{f.name: row(getattr(batch, f.name)) for f in fields(batch)})


class Tube:
    """Samples the tube of poses about x_od(t), keeping every evaluated pose across levels.

    Args:
        system: The closed chain.
        trajectory: x_od(t).
        region: Horizon and margins of the tube.
        q0: Per-arm joint angles at x_od(0) (seed of the path's IK).
        branches: Per-arm elbow branches (planar 3R), or None.
        base_intervals: Time intervals at level 0.
    """

    def __init__(self, system: CooperativeSystem, trajectory: Trajectory, region: Region,
                 q0: Sequence[np.ndarray], branches: Sequence[Any] | None, base_intervals: int):
        self.system, self.trajectory, self.region = system, trajectory, region
        self.q0 = tuple(np.asarray(qi, dtype=float) for qi in q0)
        self.branches = branches
        self.N = int(base_intervals)
        self.margins = region.margins(system.task)
        self._nominal: dict[float, tuple[np.ndarray, ...]] = {}
        self._samples: dict[tuple[float, tuple[float, ...]], PoseSample] = {}

    def times(self, level: int) -> np.ndarray:
        """The times of ``level``'s grid on [0, horizon].

        Args:
            level: The sampling level.
        """
        return np.linspace(0.0, self.region.horizon, self.N * 2**level + 1)

    def nominal_q(self, times: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        """Joint angles on the nominal path, seeded continuously from q(0).

        Args:
            times: The times on the desired path [s].
        """
        task = self.system.task
        out = []
        known = sorted(self._nominal)
        for t in times:
            key = round(float(t), 9)
            if key not in self._nominal:
                # seed from the nearest known time (the path is continuous)
                if known:
                    j = min(known, key=lambda s: abs(s - key))
                    seed = self._nominal[j]
                else:
                    seed = self.q0
                x, _, _ = self.trajectory.sample(float(t))
                self._nominal[key] = self._ik(task.from_vector(x), seed, float(t))
                known.append(key)
                known.sort()
            out.append(self._nominal[key])
        return out

    def _ik(self, pose: Pose, seed: Sequence[np.ndarray], t: float) -> tuple[np.ndarray, ...]:
        """The arms' IK at ``pose`` on the initial branches, seeded with ``seed``.

        If the seeded IK fails, it is tried once without a seed: Arm.ik shifts
        each joint by whole turns towards the seed, which can leave the
        end-effector angle a whole turn off its target and fail its residual
        check. Every bound is 2 pi-periodic in the (revolute) joint angles, so
        the turn does not matter here.
        """
        try:
            return self.system.joint_positions(pose, seeds=seed, branches=self.branches)
        except KinematicsError:
            pass
        try:
            return self.system.joint_positions(pose, branches=self.branches)
        except KinematicsError as exc:
            raise KinematicsError(f"bounds: the tube about x_od leaves the workspace at t = {t:.4g} s: {exc}") from None

    def size(self, level: int) -> int:
        """Poses sampled at ``level`` (those of the coarser levels included).

        Args:
            level: The sampling level.
        """
        return int(self.times(level).size * box_offsets(self.margins, level).shape[0])

    @staticmethod
    def _key(t: float, offset: np.ndarray) -> tuple[float, tuple[float, ...]]:
        return round(float(t), 9), tuple(np.round(np.asarray(offset), 12).tolist())

    def nominal_sample(self, t: float) -> PoseSample:
        """The sample already taken on the nominal path x_od(t) at a time ``t`` of a sampled level.

        Args:
            t: A time of a level already sampled (:meth:`times`).

        Raises:
            KeyError: If no level sampled at ``t``.
        """
        return self._samples[self._key(t, np.zeros(self.system.n))]

    def level(self, level: int, on_pose: Callable[[], object] | None = None) -> list[PoseSample]:
        """Every pose of ``level`` (the ones sampled before reused); ``on_pose()`` after each.

        Args:
            level: The sampling level.
            on_pose: Called after each pose (a progress bar's update), or None.

        Raises:
            KinematicsError: If the tube leaves an arm's workspace.
            SingularityError: If some J_ei is singular on the tube.
        """
        task = self.system.task
        times = self.times(level)
        offsets = box_offsets(self.margins, level)
        qs = self.nominal_q(times)
        out = []
        for t, qn in zip(times, qs):
            x, _, _ = self.trajectory.sample(float(t))
            nominal = task.from_vector(x)
            for off in offsets:
                key = self._key(t, off)
                sample = self._samples.get(key)
                if sample is None:
                    pose = task.integrate(nominal, off) if np.any(off) else nominal
                    q = qn if not np.any(off) else self._ik(pose, qn, float(t))
                    try:
                        sample = pose_sample(self.system, pose, q, float(t), off)
                    except np.linalg.LinAlgError:
                        raise SingularityError(f"bounds: J_e is singular on the tube at t = {t:.4g} s") from None
                    self._samples[key] = sample
                out.append(sample)
                if on_pose is not None:
                    on_pose()
        return out
