"""The largest norm of a velocity-linear matrix over unit velocities, at one pose and over many.

Each velocity-linear matrix of the bounds (C_i in dq_i; C_o, dJ_o and C_c in
dx_o; dJ_ei in dq_i) is ``X(u) = sum_k u_k B_k`` for a basis ``B`` (k, a, b),
so its bound is the largest ``max_{|u| = 1} ||X(u)||_2`` over the tube's poses
(:mod:`cooppin.theory.bounds`). The inner maximum is sampled over a fixed set of
directions (:func:`unit_directions`) and polished by alternating ascent
(:func:`max_norm_over_unit`); :func:`sampled_maxima` finds the poses where it is
largest without an SVD at every (pose, direction) pair.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

import numpy as np


def unit_directions(k: int) -> np.ndarray:
    """The nonzero points of {-1, 0, 1}^k up to sign, normalised (13 for k = 3).

    Args:
        k: The number of velocity coordinates.
    """
    return shared_unit_directions(k).copy()


@functools.cache
def shared_unit_directions(k: int) -> np.ndarray:
    """:func:`unit_directions` of ``k``, computed once and shared: read-only.

    Args:
        k: The number of velocity coordinates.
    """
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

    Args:
        basis: The matrices B_k, (k, a, b).
        starts: Unit directions to sample (default: :func:`unit_directions` of k).
        iterations: Most ascent steps from each of the three best samples.
        tol: Relative increase below which the ascent stops.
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

    Args:
        parts: Stacks of bases, each (P, k, a, b), over the same P poses.
        dirs: The unit directions u sampled, (d, k).
        keep: How many of the largest per-pose maxima must be exact.
    """
    stacks = [np.asarray(B, dtype=float) for B in parts]
    P = stacks[0].shape[0]
    dirs = np.asarray(dirs, dtype=float)
    if P == 0:
        return np.zeros(P)
    frob, best = _frobenius_norms(stacks, dirs)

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


def _frobenius_norms(stacks: list[np.ndarray], dirs: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Per stack, ``||X(p, u)||_F`` at every (pose, direction) pair, and per pose a first value it attains.

    The Frobenius norm bounds sigma_max from above; the value is the largest sigma_max
    over the stacks at each one's direction of largest Frobenius norm (a lower bound).
    """
    P, k = stacks[0].shape[0], dirs.shape[1]
    outer = (dirs[:, :, None] * dirs[:, None, :]).reshape(len(dirs), k * k)
    best = np.zeros(P)
    frob = []
    for B in stacks:
        flat = B.reshape(P, k, -1)
        phi = (flat @ flat.transpose(0, 2, 1)).reshape(P, k * k)  # <B_k, B_l>_F
        F = np.sqrt(np.maximum(phi @ outer.T, 0.0))  # (P, d): ||X(p, u)||_F >= sigma_max
        frob.append(F)
        u = np.argmax(F, axis=1)
        best = np.maximum(best, _sigma_max(dirs[u], B))
    return frob, best


def _sigma_max(u: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``sigma_max(sum_k u[p, k] B[p, k])`` for each p."""
    return np.linalg.svd(np.einsum("pk,pkab->pab", u, B), compute_uv=False)[:, 0]


