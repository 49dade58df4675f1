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

import functools
import itertools
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from cooppin.errors import KinematicsError, OptionError, SingularityError
from cooppin.linalg import solve
from cooppin.sim.disturbances import Disturbance
from cooppin.sim.trajectories import Trajectory
from cooppin.system.cooperative import CooperativeSystem
from cooppin.theory.conditions import Bounds

#: Largest relative change of any bound accepted between two sampling levels.
DEFAULT_TOLERANCE = 0.01
#: Poses whose inner maximum over unit velocities is polished by ascent, per quantity.
POLISHED_POSES = 12
#: Samples a second [1/s] of the dense 1-D grids for V_M, A_M and xi_tau (level 0).
DENSE_RATE = 500.0
#: Largest motion of x_od per level-0 time step [m], [rad] (each level halves it).
PATH_STEP_POSITION, PATH_STEP_ANGLE = 0.08, 0.2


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

    def __post_init__(self):
        for name in ("horizon", "position_margin", "angle_margin", "velocity_fraction", "velocity_offset"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise OptionError(f"region {name} must be a finite number >= 0, got {value}")
        if self.horizon <= 0.0:
            raise OptionError(f"region horizon must be > 0 s, got {self.horizon}")

    def margins(self, task) -> np.ndarray:
        """Half-widths of the pose box per task coordinate of ``task`` (positions, then angles)."""
        return np.array([self.position_margin] * task.position_dims + [self.angle_margin] * task.angle_dims)

    def velocity_half_widths(self, dx: np.ndarray) -> np.ndarray:
        """Half-widths of the velocity box about ``dx``: ``velocity_fraction |dx| + velocity_offset`` [m/s, rad/s]."""
        return self.velocity_fraction * np.abs(dx) + self.velocity_offset

    def to_dict(self) -> dict:
        """The region's fields, JSON-ready, under names that carry their units."""
        return {"horizon_s": self.horizon, "position_margin_m": self.position_margin,
                "angle_margin_rad": self.angle_margin, "velocity_fraction": self.velocity_fraction,
                "velocity_offset": self.velocity_offset}


def box_offsets(margins: np.ndarray, level: int) -> np.ndarray:
    """Pose offsets sampled at ``level``: 2^level + 1 points per axis (up to 3 axes), and the centre.

    For more than 3 axes (spatial tasks) the full grid is too large: the box's
    corners, the centre and the points on each axis at the level's spacing.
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
    return pts[np.sort(keep)] * margins


def unit_directions(k: int) -> np.ndarray:
    """The nonzero points of {-1, 0, 1}^k up to sign, normalised (13 for k = 3)."""
    return _unit_directions(k).copy()


@functools.cache
def _unit_directions(k: int) -> np.ndarray:
    out = []
    for point in itertools.product((-1, 0, 1), repeat=k):
        p = np.array(point, dtype=float)
        nz = np.flatnonzero(p)
        if nz.size and p[nz[0]] > 0:
            out.append(p / np.linalg.norm(p))
    dirs = np.array(out)
    dirs.setflags(write=False)  # cached: shared by every caller
    return dirs


def max_norm_over_unit(basis: np.ndarray, starts: np.ndarray | None = None, iterations: int = 100,
                       tol: float = 1e-10) -> tuple[float, np.ndarray]:
    """``max_{|u| = 1} ||sum_k u_k B_k||_2`` for ``basis`` (k, a, b), and the maximiser.

    Sampled over :func:`unit_directions` (or ``starts``), then polished from the
    three best by alternating ascent: with (v, w) the top singular pair of
    X(u), the next u is ``t / |t|`` with ``t_k = v^T B_k w``; the value never decreases.
    """
    basis = np.asarray(basis, dtype=float)
    k = basis.shape[0]
    dirs = unit_directions(k) if starts is None else np.atleast_2d(starts)
    vals = np.linalg.svd(np.einsum("dk,kab->dab", dirs, basis), compute_uv=False)[:, 0]
    best_val, best_u = -1.0, dirs[0]
    for idx in np.argsort(vals)[::-1][:3]:
        u = dirs[idx]
        val = vals[idx]
        for _ in range(iterations):
            U, S, Vt = np.linalg.svd(np.tensordot(u, basis, axes=1))
            t = np.einsum("a,kab,b->k", U[:, 0], basis, Vt[0])
            nt = np.linalg.norm(t)
            if nt == 0.0:
                break
            u = t / nt
            new = np.linalg.svd(np.tensordot(u, basis, axes=1), compute_uv=False)[0]
            done = new - val <= tol * max(1.0, new)
            val = max(val, new)
            if done:
                break
        if val > best_val:
            best_val, best_u = float(val), u
    return max(best_val, 0.0), best_u


#: Relative slack on the upper bounds that prune (pose, direction) pairs in :func:`sampled_maxima`
#: (far above their rounding error, so that no pair that could reach the threshold is skipped).
PRUNE_SLACK = 1e-6
#: Pairs evaluated at once by :func:`sampled_maxima` (bounds the memory of the gathered bases).
_CHUNK = 8192


def sampled_maxima(parts: Sequence[np.ndarray], dirs: np.ndarray, keep: int) -> np.ndarray:
    """Per pose, ``max_j max_{u in dirs} ||sum_k u_k B_jk||_2`` where it matters: at the ``keep`` largest.

    ``parts[j]`` is a stack of bases, (P, k, a, b), over the same P poses. The
    result equals that maximum at every pose whose maximum is among the ``keep``
    largest (so also at the largest); at every other pose it is a value the pose
    attains (a lower bound of its maximum), and below the ``keep``-th largest
    maximum. So the ``keep`` poses with the largest entries, their values and the
    largest value are those of the exhaustive evaluation of all P x len(dirs)
    matrices, up to the order in which floating point adds.

    Without an SVD at every pair: with T the ``keep``-th largest of the values
    found so far (first, each pose's value at its direction of largest Frobenius
    norm), a pair is skipped when its Frobenius norm ``sqrt(u^T Phi u)``
    (``Phi_kl = <B_k, B_l>``), or else its ``||X^T X||_F^(1/2) = (sum sigma_i^4)^(1/4)``,
    is below T: both bound ``sigma_max(X)`` from above, and T never exceeds the
    ``keep``-th largest maximum, so no pair that sets one of the ``keep`` largest is skipped.
    """
    stacks = [np.asarray(B, dtype=float) for B in parts]
    P = stacks[0].shape[0]
    dirs = np.asarray(dirs, dtype=float)
    k = dirs.shape[1]
    outer = (dirs[:, :, None] * dirs[:, None, :]).reshape(len(dirs), k * k)
    best = np.zeros(P)
    if P == 0:
        return best
    frob = []
    for B in stacks:
        flat = B.reshape(P, k, -1)
        phi = (flat @ flat.transpose(0, 2, 1)).reshape(P, k * k)  # <B_k, B_l>_F
        F = np.sqrt(np.maximum(phi @ outer.T, 0.0))  # (P, d): ||X(p, u)||_F >= sigma_max
        frob.append(F)
        u = np.argmax(F, axis=1)
        best = np.maximum(best, _sigma_max(dirs[u], B))

    def threshold() -> float:
        return -np.inf if P <= keep else float(np.partition(best, P - keep)[P - keep])

    for B, F in zip(stacks, frob):
        T = threshold()
        p_idx, u_idx = np.nonzero(F * (1.0 + PRUNE_SLACK) >= T)
        order = np.argsort(-F[p_idx, u_idx], kind="stable")  # largest first: T rises soonest
        p_idx, u_idx = p_idx[order], u_idx[order]
        for start in range(0, p_idx.size, _CHUNK):
            T = threshold()
            pi, ui = p_idx[start:start + _CHUNK], u_idx[start:start + _CHUNK]
            keep_f = F[pi, ui] * (1.0 + PRUNE_SLACK) >= T
            if not keep_f.any():
                break  # sorted: no later pair reaches T either
            pi, ui = pi[keep_f], ui[keep_f]
            X = np.einsum("nk,nkab->nab", dirs[ui], B[pi])
            S = X.transpose(0, 2, 1) @ X if X.shape[1] >= X.shape[2] else X @ X.transpose(0, 2, 1)
            schatten4 = np.sqrt(np.sqrt(np.einsum("nab,nab->n", S, S)))
            sel = schatten4 * (1.0 + PRUNE_SLACK) >= T
            if sel.any():
                np.maximum.at(best, pi[sel], np.linalg.svd(X[sel], compute_uv=False)[:, 0])
    return best


def _sigma_max(u: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``sigma_max(sum_k u[p, k] B[p, k])`` for each p."""
    return np.linalg.svd(np.einsum("pk,pkab->pab", u, B), compute_uv=False)[:, 0]


@dataclass
class _PoseSample:
    """What one sampled pose contributes: raw matrices (reduced in batches) and the velocity-linear bases."""

    t: float
    offset: np.ndarray
    M_c: np.ndarray
    J_o: np.ndarray
    J_e: list[np.ndarray]  # per arm
    D: list[np.ndarray]  # per arm
    G: np.ndarray  # stacked over the arms
    D_o: np.ndarray
    G_o: np.ndarray
    bases: dict[str, list[np.ndarray]]
    Gc0: np.ndarray  # G_o + sum A_i^T G_i (G_c without tau_d)
    AT: np.ndarray  # [A_1^T ... A_m^T], n x N, so that G_c = Gc0 - AT tau_d
    polished: dict[str, list[float]] = field(default_factory=dict, repr=False)  # see _polished


def pose_sample(system: CooperativeSystem, pose, q: Sequence[np.ndarray], t: float = 0.0,
                offset: np.ndarray | None = None) -> _PoseSample:
    """Every pose-dependent quantity of the bounds at one closed-chain configuration.

    The velocity-linear matrices are returned as bases over unit velocities:
    ``C_c(x, v) = sum_k v_k Cc[k]`` with, per arm, ``dq_i = A_i v``,
    ``C_i(q, dq) = sum_j dq_j C_ij``, ``dJ_ei = sum_j dq_j dJ_ij`` and
    ``dA_i = J_ei^-1 (dJ_oi - dJ_ei A_i)``, as in eq. (25) and
    :meth:`CooperativeSystem.terms`.
    """
    n = system.n
    payload, grasps = system.payload, system.grasps
    eye = np.eye(n)
    J_oi = grasps.jacobians(pose)
    dJo = np.array([grasps.jacobian_derivatives(pose, eye[k]) for k in range(n)])  # (k, m, n, n): dJ_oi(x, e_k)
    D_o = payload.mass_matrix(pose)
    Co_basis = np.array([payload.coriolis_matrix(pose, eye[k]) for k in range(n)])
    G_o = payload.gravity_vector(pose)
    M_c = D_o.copy()
    Cc_basis = Co_basis.copy()
    Gc0 = G_o.copy()
    Ci_bases, dJe_bases, ATs, Gs, Js, Ds = [], [], [], [], [], []
    for i, (arm, qi, Jo) in enumerate(zip(system.arms, q, J_oi)):
        ni = arm.dof
        unit = np.eye(ni)
        terms = [arm.terms(qi, unit[j]) for j in range(ni)]
        D, G, J = terms[0].D, terms[0].G, terms[0].J
        Cb = np.array([tj.C for tj in terms])  # (ni, ni, ni): C_i(q, e_j)
        dJb = np.array([tj.dJ for tj in terms])  # (ni, n, ni): dJ_ei(q, e_j)
        A = solve(J, Jo)
        AT = A.T
        M_c += AT @ D @ A
        Gc0 += AT @ G
        Cs = (AT @ Cb.reshape(ni, -1)).reshape(n, ni, ni)  # C_i(q, A e_k)
        dJs = (AT @ dJb.reshape(ni, -1)).reshape(n, n, ni)  # dJ_ei(q, A e_k)
        rhs = dJo[:, i] - dJs @ A  # (k, n, n): dJ_oi - dJ_ei A
        dA = solve(J, rhs.transpose(1, 0, 2).reshape(n, n * n)).reshape(ni, n, n).transpose(1, 0, 2)
        Cc_basis += AT @ (D @ dA + Cs @ A)
        Ci_bases.append(Cb)
        dJe_bases.append(dJb)
        ATs.append(AT)
        Gs.append(G)
        Js.append(J)
        Ds.append(D)
    dJo_stacked = dJo.reshape(n, -1, n)  # (k, mn, n)
    bases = {"L0": [Cc_basis], "xi_C": Ci_bases, "xi_Co": [Co_basis], "xi_dJe": dJe_bases, "xi_dJo": [dJo_stacked]}
    return _PoseSample(t, np.zeros(n) if offset is None else offset, M_c, np.vstack(J_oi), Js, Ds,
                       np.concatenate(Gs), D_o, G_o, bases, Gc0, np.hstack(ATs))


#: Bounds taken as a minimum over the samples (the others are maxima).
_MINIMA = ("xi_m", "sigma_min_Jo", "xi_Je_min")
#: Velocity-linear bounds (max over poses of the max over unit velocities).
_LINEAR = ("L0", "xi_C", "xi_Co", "xi_dJe", "xi_dJo")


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
    where: dict[str, dict]
    sampling: dict
    region: Region
    M_c_samples: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        """Bounds, extras, where, sampling and region, JSON-ready (not the M_c samples)."""
        return {"bounds": self.bounds.to_dict(), "extras": self.extras, "where": self.where,
                "sampling": self.sampling, "region": self.region.to_dict()}


def _dense_sup(f, horizon: float, samples: int) -> tuple[float, float]:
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


class _Tube:
    """Samples the tube of poses about x_od(t), caching every evaluated pose across levels."""

    def __init__(self, system: CooperativeSystem, trajectory: Trajectory, region: Region, q0, branches,
                 base_intervals: int):
        self.system, self.trajectory, self.region = system, trajectory, region
        self.q0 = tuple(np.asarray(qi, dtype=float) for qi in q0)
        self.branches = branches
        self.N = int(base_intervals)
        self.margins = region.margins(system.task)
        self._nominal: dict[float, tuple] = {}
        self._cache: dict[tuple, _PoseSample] = {}

    def times(self, level: int) -> np.ndarray:
        return np.linspace(0.0, self.region.horizon, self.N * 2**level + 1)

    def nominal_q(self, times: np.ndarray) -> list[tuple]:
        """Joint angles on the nominal path, seeded continuously from q(0)."""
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

    def _ik(self, pose, seed, t: float):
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
        """Poses sampled at ``level`` (those of the coarser levels included)."""
        return self.times(level).size * box_offsets(self.margins, level).shape[0]

    def level(self, level: int, on_pose: Callable[[], object] | None = None) -> list[_PoseSample]:
        """Every pose of ``level`` (cached ones reused); ``on_pose()`` after each."""
        task = self.system.task
        times = self.times(level)
        offsets = box_offsets(self.margins, level)
        qs = self.nominal_q(times)
        out = []
        for t, qn in zip(times, qs):
            x, _, _ = self.trajectory.sample(float(t))
            nominal = task.from_vector(x)
            for off in offsets:
                key = (round(float(t), 9), tuple(np.round(np.asarray(off), 12).tolist()))
                sample = self._cache.get(key)
                if sample is None:
                    pose = task.integrate(nominal, off) if np.any(off) else nominal
                    q = qn if not np.any(off) else self._ik(pose, qn, float(t))
                    try:
                        sample = pose_sample(self.system, pose, q, float(t), off)
                    except np.linalg.LinAlgError:
                        raise SingularityError(f"bounds: J_e is singular on the tube at t = {t:.4g} s") from None
                    self._cache[key] = sample
                out.append(sample)
                if on_pose is not None:
                    on_pose()
        return out


def _scalar_table(samples: list[_PoseSample]) -> dict[str, np.ndarray]:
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


def _reduce(samples: list[_PoseSample]) -> tuple[dict[str, float], dict[str, dict]]:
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
        per_pose = sampled_maxima(stacks, _unit_directions(k), POLISHED_POSES)
        best, at = 0.0, int(np.argmax(per_pose))
        for i in np.argsort(per_pose)[::-1][:POLISHED_POSES]:
            for val in _polished(samples[i], name):
                if val > best:
                    best, at = val, int(i)
        values[name] = float(max(best, per_pose.max()))
        where[name] = {"t": samples[at].t, "offset": samples[at].offset.tolist()}
    return values, where


def _polished(sample: _PoseSample, name: str) -> list[float]:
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


def estimate_bounds(system: CooperativeSystem, trajectory: Trajectory, disturbance: Disturbance, region: Region,
                    q0, branches=None, base_intervals: int | None = None, tolerance: float = DEFAULT_TOLERANCE,
                    max_level: int = 2, progress: bool | None = False) -> BoundsEstimate:
    """Estimate every bound of :class:`~cooppin.theory.conditions.Bounds` over ``region``.

    Args:
        system: The closed chain.
        trajectory: x_od(t).
        disturbance: tau_d(t) (stacked over the arms).
        region: Horizon and margins of the sampled tube.
        q0: Per-arm joint angles at x_od(0) (seed of the path's IK).
        branches: Per-arm elbow branches (planar 3R), as in the initial condition.
        base_intervals: Time intervals at level 0 (default: such that x_od moves by
            at most :data:`PATH_STEP_POSITION` / :data:`PATH_STEP_ANGLE` per time
            step in every coordinate; at least 32).
        tolerance: Largest relative change of any bound accepted between levels.
        max_level: Finest level tried. For a planar task level 1 costs about 6 times
            level 0 and level 2 about 9 times level 1 (poses already sampled are reused).
        progress: Show a tqdm bar of each level's poses on stderr (after 1 s of wall
            time); None: when stderr is a terminal.

    Raises:
        KinematicsError: If the tube leaves an arm's workspace.
        SingularityError: If some J_ei is singular on the tube.
    """
    T = region.horizon
    dense = max(2000, int(DENSE_RATE * T))

    def traj_sups(level: int) -> tuple[dict[str, float], dict[str, dict]]:
        samples = dense * 2**level
        vm, tv = _dense_sup(lambda s: float(np.linalg.norm(trajectory.sample(s)[1])), T, samples)
        am, ta = _dense_sup(lambda s: float(np.linalg.norm(trajectory.sample(s)[2])), T, samples)
        xt, tt = _dense_sup(lambda s: float(np.linalg.norm(disturbance(s))), T, samples)
        return {"V_M": vm, "A_M": am, "xi_tau": xt}, {"V_M": {"t": tv}, "A_M": {"t": ta}, "xi_tau": {"t": tt}}

    if base_intervals is None:
        task = system.task
        steps = np.array([PATH_STEP_POSITION] * task.position_dims + [PATH_STEP_ANGLE] * task.angle_dims)
        rate = max(np.max(np.abs(trajectory.sample(float(s))[1]) / steps) for s in np.linspace(0.0, T, 201))
        base_intervals = max(32, int(math.ceil(T * rate)))
    tube = _Tube(system, trajectory, region, q0, branches, base_intervals)

    history = []
    changes: dict[str, float] = {}
    max_changes: list[float] = []
    converged = False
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
        tv, tw = traj_sups(level)
        values.update(tv)
        where.update(tw)
        history.append((level, len(samples), values, where, samples))
        if level > 0:
            prev = history[-2][2]
            changes = {k: _relative_change(prev[k], values[k]) for k in values}
            max_changes.append(max(changes.values()))
            if max_changes[-1] <= tolerance:
                converged = True
                break
    level, _, values, where, samples = history[-1]

    bounds = Bounds(
        xi_m=values["xi_m"], xi_M=values["xi_M"], sigma_min_Jo=values["sigma_min_Jo"],
        sigma_max_Jo=values["sigma_max_Jo"], xi_Je_min=values["xi_Je_min"], xi_D=values["xi_D"],
        xi_C=values["xi_C"], xi_G=values["xi_G"], xi_tau=values["xi_tau"], xi_Do=values["xi_Do"],
        xi_Co=values["xi_Co"], xi_Go=values["xi_Go"], L0=values["L0"], V_M=values["V_M"], A_M=values["A_M"],
    )
    extras = _extras(system, trajectory, disturbance, region, bounds, values, tube, level)
    times = tube.times(level)
    sampling = {
        "level": level,
        "levels_tried": [h[0] for h in history],
        "pose_samples": [h[1] for h in history],
        "time_intervals": [tube.N * 2**h[0] for h in history],
        "time_step_s": float(times[1] - times[0]),
        "box_points_per_axis": [2**h[0] + 1 for h in history],
        "box_offsets": int(box_offsets(tube.margins, level).shape[0]),
        "dense_time_samples": [dense * 2**h[0] + 1 for h in history],
        "unit_directions": {name: int(unit_directions(samples[0].bases[name][0].shape[0]).shape[0])
                            for name in _LINEAR},
        "polished_poses": POLISHED_POSES,
        "tolerance": tolerance,
        "changes": changes,
        "max_change": max(changes.values()) if changes else None,
        "max_change_by_level": max_changes,
        "converged": converged,
    }
    M = np.array([s.M_c for s in samples])
    return BoundsEstimate(bounds, extras, {k: where[k] for k in where}, sampling, region, M)


def _progress_bar(total: int, level: int, progress: bool | None):
    """A tqdm bar over ``total`` poses (as :meth:`cooppin.sim.loop.Simulation.run` shows one), or None."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"bounds, level {level}", unit="pose", delay=1.0, leave=False)


def _extras(system, trajectory, disturbance, region, b: Bounds, values, tube: _Tube, level: int) -> dict[str, float]:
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
    n = system.n
    box = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
    L0_box, delta_sup = 0.0, 0.0
    for t in tube.times(level):
        sample = tube._cache[(round(float(t), 9), tuple(np.zeros(n)))]
        _, dx, ddx = trajectory.sample(float(t))
        Cc = sample.bases["L0"][0]
        V = dx[None, :] + box * region.velocity_half_widths(dx)[None, :]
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
