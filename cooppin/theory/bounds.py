"""Numerical estimates of the bounds of Section 2 and Appendix II for a real system.

The paper's bounds are suprema over all states; a robot arm has no useful
bound over all states (near a singularity J_e^-1 blows up), so they are
estimated over the region the run visits: the *tube* of payload poses
``x_od(t) (+) delta`` for t in [0, horizon] and every ``delta`` in a box of
half-widths :attr:`Region.position_margin` [m] and :attr:`Region.angle_margin`
[rad] (``(+)`` is the task space's integrate). Each sampled pose is mapped to
joint angles by the arms' inverse kinematics on the elbow branches of the
initial state, seeded along the path.

What is sampled, per quantity:

- xi_m, xi_M: extreme eigenvalues of M_c(x_o) (Property 1) at the tube's poses.
- sigma_min_Jo, sigma_max_Jo: extreme singular values of J_o (18).
- xi_Je_min (and xi_Je_max): extreme singular values of every J_ei. The paper
  says "eigenvalue"; the smallest *singular* value is what
  ``||J_e^-1|| <= 1 / xi_Je_min`` needs in (B1)-(B3).
- xi_D: largest eigenvalue of every D_i (4); xi_G: largest ``||G(q)||`` of the
  stacked gravity torques (6); xi_Do, xi_Go likewise for the payload (15), (17).
- xi_C (5), xi_Co (16), L0 (B3), and xi_dJe, xi_dJo (the derivative bounds of
  the (B3) formula): each matrix is linear in its velocity (C_i in dq_i, C_o,
  dJ_o and C_c in dx_o, dJ_ei in dq_i), so each bound is the largest
  ``max_{|u| = 1} ||X(q, u)||_2`` over the tube's poses. That inner maximum is
  taken over a fixed set of directions (the nonzero points of {-1, 0, 1}^k up
  to sign) and then, at the few poses with the largest values, polished by
  alternating ascent (u -> top singular pair -> u), which never decreases it.
  Only those few poses need their exact sampled maximum, so a (pose,
  direction) pair is evaluated only if an upper bound of its value (the
  Frobenius norm, then ``(sum sigma_i^4)^(1/4)``) reaches the values already
  found (:func:`sampled_maxima`): the same poses, the same values, without an
  SVD at every pair (364 directions a pose for a spatial task).
- xi_tau (8), V_M and A_M (27): suprema over t in [0, horizon] of ``||tau_d||``,
  ``||dx_od||``, ``||ddx_od||`` on a dense uniform grid, polished by a bounded
  scalar maximisation around the best grid points.

Velocities enter the bounds only through their direction (the linearity
above), so the velocity box of :class:`Region` (each component of dx_od(t)
widened by ``velocity_fraction |dx_od,k| + velocity_offset``) is used for two
diagnostics: ``L0_box``, the largest ``||C_c(x, v)|| / ||v||`` over the box's
corners (how much smaller L0 is over realistic velocities), and the
sup of ``||Delta(t)||`` (33) on the nominal path (against beta0).

Sampling levels: at level L the time grid has ``N 2^L`` intervals and the box
``2^L + 1`` points per axis (level 0: its corners and centre), so each level
doubles the density in every direction and holds the previous one. N is set so
that x_od moves at most 8 cm / 0.2 rad per level-0 step. Level 1 is always
computed; a level is accepted when no bound moved by more than ``tolerance``
(1 %) from the previous level, else the next level is tried (up to
``max_level``); the reported values are the finest level's.
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from cooppin.sim.disturbances import Disturbance
from cooppin.sim.trajectories import Trajectory
from cooppin.system.cooperative import CooperativeSystem
from cooppin.theory.conditions import Bounds
from cooppin.theory.maxima import (
    PRUNE_SLACK,
    max_norm_over_unit,
    sampled_maxima,
    shared_unit_directions,
    unit_directions,
)
from cooppin.theory.tube import PoseSample, Region, Tube, box_offsets, pose_sample

__all__ = [
    "DEFAULT_TOLERANCE", "DENSE_RATE", "PATH_STEP_ANGLE", "PATH_STEP_POSITION", "POLISHED_POSES", "PRUNE_SLACK",
    "BoundsEstimate", "PoseSample", "Region", "Tube", "box_offsets", "estimate_bounds", "max_norm_over_unit",
    "pose_sample", "sampled_maxima", "unit_directions",
]

#: Largest relative change of any bound accepted between two sampling levels.
DEFAULT_TOLERANCE = 0.01
#: Poses whose inner maximum over unit velocities is polished by ascent, per quantity.
POLISHED_POSES = 12
#: Samples a second [1/s] of the dense 1-D grids for V_M, A_M and xi_tau (level 0).
DENSE_RATE = 500.0
#: Largest motion of x_od per level-0 time step [m], [rad] (each level halves it).
PATH_STEP_POSITION, PATH_STEP_ANGLE = 0.08, 0.2

#: Bounds taken as a minimum over the samples (the others are maxima).
_MINIMA = ("xi_m", "sigma_min_Jo", "xi_Je_min")
#: Velocity-linear bounds (max over poses of the max over unit velocities).
_LINEAR = ("L0", "xi_C", "xi_Co", "xi_dJe", "xi_dJo")

#: Per bound, where it is attained: ``{"t": ...}`` and, for a pose bound, ``"offset"``.
Where = dict[str, dict[str, Any]]


@dataclass(frozen=True)
class BoundsEstimate:
    """The estimated bounds and how they were obtained.

    Attributes:
        bounds: The bounds the conditions use (:class:`~cooppin.theory.conditions.Bounds`).
        extras: Further estimates: xi_Je_max (7), xi_dJe, xi_dJo, L0_B3 (the
            (B3) formula), xi_M_B1 (B1), Gc_B2 (B2), L0_box, Delta_path_sup.
        where: For the main bounds, the time and pose offset of the sample that sets it.
        sampling: Levels, sample counts, spacing, and the relative change of each
            bound at the last refinement (``changes``); ``converged``.
        region: The region sampled.
        M_c_samples: Every sampled M_c (for the direct check of P's eigenvalues).
    """

    bounds: Bounds
    extras: dict[str, float]
    where: Where
    sampling: dict[str, Any]
    region: Region
    M_c_samples: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Bounds, extras, where, sampling and region, JSON-ready (not the M_c samples)."""
        return {"bounds": self.bounds.to_dict(), "extras": self.extras, "where": self.where,
                "sampling": self.sampling, "region": self.region.to_dict()}


@dataclass
class _Level:
    """One sampling level's outcome."""

    level: int
    poses: int
    values: dict[str, float]
    where: Where
    samples: list[PoseSample]


def _dense_sup(f: Callable[[float], float], horizon: float, samples: int) -> tuple[float, float]:
    """The sup of f over [0, horizon] from ``samples`` + 1 grid points, polished around the 5 best local maxima."""
    t = np.linspace(0.0, horizon, samples + 1)
    vals = np.array([f(ti) for ti in t])
    h = t[1] - t[0]
    left = np.concatenate([[True], vals[1:] >= vals[:-1]])
    right = np.concatenate([vals[:-1] >= vals[1:], [True]])
    peaks = np.flatnonzero(left & right).tolist()
    peaks = sorted(peaks, key=lambda i: -vals[i])[:5]
    best, where = float(vals[peaks[0]]), float(t[peaks[0]])
    for i in peaks:
        lo, hi = max(0.0, t[i] - h), min(horizon, t[i] + h)
        res = minimize_scalar(lambda s: -f(s), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if -res.fun > best:
            best, where = float(-res.fun), float(res.x)
    return best, where


def _path_sups(trajectory: Trajectory, disturbance: Disturbance, horizon: float,
               samples: int) -> tuple[dict[str, float], Where]:
    """V_M, A_M and xi_tau: the sups of ``||dx_od||``, ``||ddx_od||`` and ``||tau_d||`` over [0, horizon]."""
    vm, tv = _dense_sup(lambda s: float(np.linalg.norm(trajectory.sample(s)[1])), horizon, samples)
    am, ta = _dense_sup(lambda s: float(np.linalg.norm(trajectory.sample(s)[2])), horizon, samples)
    xt, tt = _dense_sup(lambda s: float(np.linalg.norm(disturbance(s))), horizon, samples)
    return {"V_M": vm, "A_M": am, "xi_tau": xt}, {"V_M": {"t": tv}, "A_M": {"t": ta}, "xi_tau": {"t": tt}}


def _scalar_table(samples: list[PoseSample]) -> dict[str, np.ndarray]:
    """Per-sample values of the pose-only bounds, computed in batches."""
    m = len(samples[0].J_e)
    eig_M = np.linalg.eigvalsh(np.array([s.M_c for s in samples]))
    sv_o = np.linalg.svd(np.array([s.J_o for s in samples]), compute_uv=False)
    sv_e = [np.linalg.svd(np.array([s.J_e[i] for s in samples]), compute_uv=False) for i in range(m)]
    eig_D = [np.linalg.eigvalsh(np.array([s.D[i] for s in samples])) for i in range(m)]
    return {
        "xi_m": eig_M[:, 0], "xi_M": eig_M[:, -1],
        "sigma_min_Jo": sv_o[:, -1], "sigma_max_Jo": sv_o[:, 0],
        "xi_Je_min": np.min([sv[:, -1] for sv in sv_e], axis=0),
        "xi_Je_max": np.max([sv[:, 0] for sv in sv_e], axis=0),
        "xi_D": np.max([e[:, -1] for e in eig_D], axis=0),
        "xi_G": np.linalg.norm(np.array([s.G for s in samples]), axis=1),
        "xi_Do": np.linalg.eigvalsh(np.array([s.D_o for s in samples]))[:, -1],
        "xi_Go": np.linalg.norm(np.array([s.G_o for s in samples]), axis=1),
    }


def _reduce(samples: list[PoseSample]) -> tuple[dict[str, float], Where]:
    """Bounds over one level's samples (velocity-linear ones sampled, then polished at the top poses)."""
    values, where = {}, {}
    for name, column in _scalar_table(samples).items():
        i = int(np.argmin(column) if name in _MINIMA else np.argmax(column))
        values[name] = float(column[i])
        where[name] = {"t": samples[i].t, "offset": samples[i].offset.tolist()}
    for name in _LINEAR:
        k = samples[0].bases[name][0].shape[0]
        stacks = [np.array([s.bases[name][part] for s in samples])  # (P, k, a, b)
                  for part in range(len(samples[0].bases[name]))]
        per_pose = sampled_maxima(stacks, shared_unit_directions(k), POLISHED_POSES)
        best, at = 0.0, int(np.argmax(per_pose))
        for i in np.argsort(per_pose)[::-1][:POLISHED_POSES]:
            for val in _polished(samples[i], name):
                if val > best:
                    best, at = val, int(i)
        values[name] = float(max(best, per_pose.max()))
        where[name] = {"t": samples[at].t, "offset": samples[at].offset.tolist()}
    return values, where


def _polished(sample: PoseSample, name: str) -> list[float]:
    """:func:`max_norm_over_unit` of each of ``sample``'s bases of ``name``, computed once.

    A finer level holds the coarser one's poses (the same cached samples), and the
    poses polished at both levels are mostly the same.
    """
    vals = sample.polished.get(name)
    if vals is None:
        vals = sample.polished[name] = [max_norm_over_unit(basis)[0] for basis in sample.bases[name]]
    return vals


def _relative_change(a: float, b: float) -> float:
    scale = max(abs(a), abs(b))
    return 0.0 if scale <= 1e-12 else abs(a - b) / scale


def default_intervals(system: CooperativeSystem, trajectory: Trajectory, horizon: float) -> int:
    """Time intervals at level 0: x_od moves at most :data:`PATH_STEP_POSITION` / :data:`PATH_STEP_ANGLE` a step.

    At least 32; the speed is read on 201 points of [0, horizon].

    Args:
        system: The closed chain (its task space's coordinates).
        trajectory: x_od(t).
        horizon: The time span [s].
    """
    task = system.task
    steps = np.array([PATH_STEP_POSITION] * task.position_dims + [PATH_STEP_ANGLE] * task.angle_dims)
    rate = max(np.max(np.abs(trajectory.sample(float(s))[1]) / steps) for s in np.linspace(0.0, horizon, 201))
    return max(32, int(math.ceil(horizon * rate)))


def _sample_levels(tube: Tube, trajectory: Trajectory, disturbance: Disturbance, dense: int, tolerance: float,
                   max_level: int, progress: bool | None) -> tuple[list[_Level], dict[str, float], list[float], bool]:
    """Levels 0, 1, ... until no bound moves by more than ``tolerance``: (levels, changes, max changes, converged)."""
    history: list[_Level] = []
    changes: dict[str, float] = {}
    max_changes: list[float] = []
    for level in range(max_level + 1):
        bar = _progress_bar(tube.size(level), level, progress)
        try:
            samples = tube.level(level, None if bar is None else bar.update)
            if bar is not None:
                bar.set_description(f"bounds, level {level}, reducing")
            values, where = _reduce(samples)
        finally:
            if bar is not None:
                bar.close()
        tv, tw = _path_sups(trajectory, disturbance, tube.region.horizon, dense * 2**level)
        values.update(tv)
        where.update(tw)
        history.append(_Level(level, len(samples), values, where, samples))
        if level > 0:
            prev = history[-2].values
            changes = {k: _relative_change(prev[k], values[k]) for k in values}
            max_changes.append(max(changes.values()))
            if max_changes[-1] <= tolerance:
                return history, changes, max_changes, True
    return history, changes, max_changes, False


def estimate_bounds(system: CooperativeSystem, trajectory: Trajectory, disturbance: Disturbance, region: Region,
                    q0: Any, branches: Any = None, base_intervals: int | None = None,
                    tolerance: float = DEFAULT_TOLERANCE, max_level: int = 2,
                    progress: bool | None = False) -> BoundsEstimate:
    """Estimate every bound of :class:`~cooppin.theory.conditions.Bounds` over ``region``.

    Args:
        system: The closed chain.
        trajectory: x_od(t).
        disturbance: tau_d(t) (stacked over the arms).
        region: Horizon and margins of the sampled tube.
        q0: Per-arm joint angles at x_od(0) (seed of the path's IK).
        branches: Per-arm elbow branches (planar 3R), as in the initial condition.
        base_intervals: Time intervals at level 0 (default: :func:`default_intervals`,
            such that x_od moves by at most :data:`PATH_STEP_POSITION` /
            :data:`PATH_STEP_ANGLE` per time step in every coordinate; at least 32).
        tolerance: Largest relative change of any bound accepted between levels.
        max_level: Finest level tried. For a planar task level 1 costs about 6 times
            level 0 and level 2 about 9 times level 1 (poses already sampled are reused).
        progress: Show a tqdm bar of each level's poses on stderr (after 1 s of wall
            time); None: when stderr is a terminal.

    Raises:
        KinematicsError: If the tube leaves an arm's workspace.
        SingularityError: If some J_ei is singular on the tube.
    """
    dense = max(2000, int(DENSE_RATE * region.horizon))
    if base_intervals is None:
        base_intervals = default_intervals(system, trajectory, region.horizon)
    tube = Tube(system, trajectory, region, q0, branches, base_intervals)
    history, changes, max_changes, converged = _sample_levels(tube, trajectory, disturbance, dense, tolerance,
                                                              max_level, progress)
    last = history[-1]
    values = last.values
    bounds = Bounds(**{f.name: values[f.name] for f in fields(Bounds)})
    extras = _extras(system, trajectory, disturbance, bounds, values, tube, last.level)
    times = tube.times(last.level)
    sampling = {
        "level": last.level,
        "levels_tried": [h.level for h in history],
        "pose_samples": [h.poses for h in history],
        "time_intervals": [tube.N * 2**h.level for h in history],
        "time_step_s": float(times[1] - times[0]),
        "box_points_per_axis": [2**h.level + 1 for h in history],
        "box_offsets": int(box_offsets(tube.margins, last.level).shape[0]),
        "dense_time_samples": [dense * 2**h.level + 1 for h in history],
        "unit_directions": {name: int(shared_unit_directions(last.samples[0].bases[name][0].shape[0]).shape[0])
                            for name in _LINEAR},
        "polished_poses": POLISHED_POSES,
        "tolerance": tolerance,
        "changes": changes,
        "max_change": max(changes.values()) if changes else None,
        "max_change_by_level": max_changes,
        "converged": converged,
    }
    M = np.array([s.M_c for s in last.samples])
    return BoundsEstimate(bounds, extras, dict(last.where), sampling, region, M)


def _progress_bar(total: int, level: int, progress: bool | None) -> Any:
    """A tqdm bar over ``total`` poses (as :meth:`cooppin.sim.loop.Simulation.run` shows one), or None."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"bounds, level {level}", unit="pose", delay=1.0, leave=False)


def _extras(system: CooperativeSystem, trajectory: Trajectory, disturbance: Disturbance, b: Bounds,
            values: dict[str, float], tube: Tube, level: int) -> dict[str, float]:
    """The paper's formula values (B1)-(B3) and two diagnostics over the velocity box and the path."""
    r = b.sigma_max_Jo / b.xi_Je_min
    dJe, dJo = values["xi_dJe"], values["xi_dJo"]
    L0_B3 = (r * b.xi_D * (b.sigma_max_Jo**2 * dJe / b.xi_Je_min**3 + dJo / b.xi_Je_min)
             + (r**3 * b.xi_C + b.xi_Co))
    out = {
        "xi_Je_max": values["xi_Je_max"],
        "xi_dJe": dJe,
        "xi_dJo": dJo,
        "L0_B3": float(L0_B3),
        "xi_M_B1": float(r**2 * b.xi_D + b.xi_Do),
        "Gc_B2": float(b.xi_Go + r * (b.xi_G + b.xi_tau)),
    }
    # Diagnostics on the nominal path (t on the level's grid): the velocity box and Delta (33).
    box = np.array(list(itertools.product((-1.0, 1.0), repeat=system.n)))
    L0_box, delta_sup = 0.0, 0.0
    for t in tube.times(level):
        sample = tube.nominal_sample(float(t))
        _, dx, ddx = trajectory.sample(float(t))
        Cc = sample.bases["L0"][0]
        V = dx[None, :] + box * tube.region.velocity_half_widths(dx)[None, :]
        norms = np.linalg.norm(V, axis=1)
        mats = np.einsum("vk,kab->vab", V, Cc)
        ratio = np.linalg.svd(mats, compute_uv=False)[:, 0] / np.where(norms > 0, norms, np.inf)
        L0_box = max(L0_box, float(ratio.max()))
        Gc = sample.Gc0 - sample.AT @ disturbance(float(t))
        delta = Gc + np.tensordot(dx, Cc, axes=1) @ dx + sample.M_c @ ddx
        delta_sup = max(delta_sup, float(np.linalg.norm(delta)))
    out["L0_box"] = L0_box
    out["Delta_path_sup"] = delta_sup
    return out
