"""Inverse kinematics of one arm: the closed form of a planar 3R, and damped least squares otherwise.

:meth:`cooppin.model.arm.Arm.ik` and its relatives call these functions; the
system's IK for every arm (:meth:`~cooppin.system.cooperative.CooperativeSystem.joint_positions`),
the reduced plant and the bounds along the path (:mod:`cooppin.theory.bounds`)
all go through them.

Two paths of the closed form exist for a measured speed reason: one pose in
Python floats (:func:`closed_form_floats`, 3 us against up to 54 us of numpy
on 3-vectors; the reduced plant solves one at every evaluation) and a batch
(:func:`closed_form`), which solves each distinct pose of the batch with the
same float code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from cooppin.errors import KinematicsError, OptionError
from cooppin.model.task_space import Pose

if TYPE_CHECKING:
    from cooppin.model.arm import Arm

_TWO_PI = 2.0 * math.pi
#: Elbow branches of the closed-form planar 3R IK, by name.
BRANCHES = {"positive": 1, "+": 1, "+1": 1, "ccw": 1, "negative": -1, "-": -1, "-1": -1, "cw": -1}


@dataclass(frozen=True)
class Planar3R:
    """Geometry of a planar 3R chain for closed-form IK, measured at q = 0.

    Absolute link angles are ``alpha_k = phi[k] + sum_{j<=k} s[j] q[j]``;
    joint k+1 sits at ``o_k + l[k] (cos alpha_k, sin alpha_k)``.

    Attributes:
        origin: First joint's position in the world x-y plane [m].
        lengths: l1, l2, l3 [m].
        phi: Link angles at q = 0 [rad].
        signs: +1 if a joint turns about +z in the world, -1 about -z.
        theta0: The end-effector angle at q = 0 [rad] (``theta = theta0 + sum_j s_j q_j``).
        values: :meth:`floats`, computed once (the one-pose IK reads them at every call).
    """

    origin: np.ndarray
    lengths: np.ndarray
    phi: np.ndarray
    signs: np.ndarray
    theta0: float = 0.0
    values: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", self.floats())

    def floats(self) -> tuple[float, ...]:
        """(s0, s1, s2, l1, l2, l3, phi1, phi2, phi3, ox, oy) as Python floats."""
        return tuple(float(v) for v in (*self.signs, *self.lengths, *self.phi, *self.origin[:2]))


def _pose_text(arm: Arm, pose: Pose) -> str:
    """``pose`` as ``arm``'s task vector, 4 decimals, for messages."""
    return np.array2string(arm.task.to_vector(pose), precision=4)


def branch_sign(branch: int | str) -> int:
    """+1 or -1 from a ``branch`` given as a number or a name of :data:`BRANCHES`.

    Raises:
        OptionError: If it is neither.
    """
    if isinstance(branch, str):
        sign = BRANCHES.get(branch.strip().lower())
    else:
        sign = int(branch) if branch in (1, -1) else None
    if sign is None:
        raise OptionError(f"unknown elbow branch {branch!r}; use +1/-1 or positive/negative")
    return sign


def solve(arm: Arm, pose: Pose, seed: ArrayLike | None = None, branch: int | str | None = None,
          tol: float = 1e-10, max_iter: int = 200, rest: ArrayLike | None = None) -> np.ndarray:
    """Joint angles that put ``arm``'s end effector at ``pose``.

    A planar 3R is solved in closed form, on the elbow ``branch`` (+1 /
    ``"positive"``: link 2 turns counter-clockwise from link 1; -1 /
    ``"negative"``), or, without a branch, on the solution nearest ``seed``.
    Joints 1 and 2 are shifted by whole turns to lie nearest ``seed``
    (continuity along a run), or in (-pi, pi] without one; joint 3 then makes
    the end-effector angle exactly the target's (angles are never wrapped).
    Other arms use damped least squares from ``seed`` (default: mid-range of
    the joint limits). A redundant arm (more joints than task coordinates) uses
    :func:`redundant`: among the joint states that reach the pose, the one the
    posture term settles on, toward ``rest`` (default: ``seed``, else the
    joint-limit centres), within the joint limits. The result is checked by
    forward kinematics.

    Raises:
        KinematicsError: If the pose is out of reach or DLS does not converge
            to ``tol`` (norm of the task-space error) in ``max_iter`` steps.
    """
    seed_arr = None if seed is None else arm.check_state(seed)[0]
    if arm.has_closed_form_ik:
        q = closed_form(arm, np.asarray(pose, dtype=float).reshape(3), seed_arr, branch)
    else:
        if branch is not None:
            raise OptionError(f"{arm.name}: an IK branch is only defined for planar 3R arms; give a seed")
        if arm.dof > arm.task.dim:
            rest_arr = seed_arr if rest is None else arm.check_state(rest)[0]
            q = redundant(arm, pose, seed_arr, rest_arr, tol, max(max_iter, REDUNDANT_MAX_ITER))
        else:
            q = damped_least_squares(arm, pose, seed_arr, tol, max_iter)
    residual = np.linalg.norm(arm.task.difference(pose, arm.pose(q)))
    if not residual <= max(tol, 1e-9) * 10:
        raise KinematicsError(f"{arm.name}: IK residual {residual:.3g} after solving for {_pose_text(arm, pose)}")
    return q


def closed_form(arm: Arm, pose: np.ndarray, seed: np.ndarray | None = None,
                branch: int | str | None = None) -> np.ndarray:
    """The closed-form planar 3R solution of :func:`solve`, for one pose (3) or a batch (B x 3).

    Without the forward-kinematics residual check (for callers that check the closure
    themselves). ``seed``: one q (3) or one per pose; ``branch``: the elbow branch
    (:func:`branch_sign`), or None for the solution nearest ``seed``. Each distinct pose is
    solved once by :func:`closed_form_floats` (a finite-difference Jacobian's batch repeats poses).

    Raises:
        KinematicsError: If some pose is out of reach (or the arm is not a planar 3R).
    """
    if not arm.has_closed_form_ik:
        raise KinematicsError(f"{arm.name}: closed-form IK exists only for planar 3R arms")
    sign = None if branch is None else branch_sign(branch)
    if pose.ndim == 1:
        return np.array(closed_form_floats(arm, pose.tolist(), None if seed is None else seed.tolist(), sign))
    seeds = [None] * len(pose) if seed is None else np.broadcast_to(seed, pose.shape).tolist()
    solved: dict[tuple[float, ...], tuple[float, float, float]] = {}
    out = []
    for p, sd in zip(pose.tolist(), seeds):
        key = (*p, *(sd or ()))
        if key not in solved:
            solved[key] = closed_form_floats(arm, p, sd, sign)
        out.append(solved[key])
    return np.array(out)


def closed_form_floats(arm: Arm, pose: Sequence[float], seed: Sequence[float] | None,
                       sign: int | None) -> tuple[float, float, float]:
    """:func:`closed_form` for one pose [x, y, theta], in Python floats.

    ``arm``: a planar 3R (:attr:`Arm.planar_3r <cooppin.model.arm.Arm.planar_3r>` set).
    ``sign``: the elbow branch (+1 or -1), or None for the solution nearest ``seed``
    (the positive branch without a seed). Joints 1 and 2 are shifted by whole turns
    to lie nearest ``seed`` (or in [-pi, pi) without one); joint 3 then makes the
    end-effector angle exactly the target's.

    Raises:
        KinematicsError: If the pose is out of reach.
    """
    geometry = arm.planar_3r
    assert geometry is not None  # callers check has_closed_form_ik
    s0, s1, s2, l1, l2, l3, phi1, phi2, phi3, ox, oy = geometry.values
    x, y, theta = pose
    total = theta - geometry.theta0  # sum_j s_j q_j
    alpha3 = phi3 + total
    dx = x - l3 * math.cos(alpha3) - ox
    dy = y - l3 * math.sin(alpha3) - oy
    c = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if c > 1.0 + 1e-12 or c < -1.0 - 1e-12:
        raise KinematicsError(
            f"{arm.name}: pose {_pose_text(arm, np.array(pose, dtype=float))} is out of reach: the wrist would be "
            f"{math.sqrt(dx * dx + dy * dy):.4f} m from the shoulder, the reach is [{abs(l1 - l2):.4f}, "
            f"{l1 + l2:.4f}] m"
        )
    acos, heading = math.acos(min(1.0, max(-1.0, c))), math.atan2(dy, dx)
    r1, r2 = (0.0, 0.0) if seed is None else (seed[0], seed[1])
    best, best_distance = None, math.inf
    for branch in ((1,) if seed is None else (1, -1)) if sign is None else (sign,):
        beta = branch * acos
        alpha1 = heading - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
        q1 = s0 * (alpha1 - phi1)
        q2 = s1 * (alpha1 + beta - phi2 - s0 * q1)
        q1 = r1 + (q1 - r1 + math.pi) % _TWO_PI - math.pi  # whole turns nearest the seed
        q2 = r2 + (q2 - r2 + math.pi) % _TWO_PI - math.pi
        q = (q1, q2, s2 * (total - s0 * q1 - s1 * q2))
        if best is None:
            best = q
        else:  # no branch given: the solution nearest the seed (the positive one on a tie)
            assert seed is not None  # two branches are tried only with a seed
            if best_distance == math.inf:
                best_distance = math.dist(best, seed)
            if math.dist(q, seed) < best_distance:
                best = q
    assert best is not None
    return best


#: Iterations of the redundant IK (task steps and posture steps together), and its posture gain per step.
REDUNDANT_MAX_ITER = 400
POSTURE_STEP = 0.5
#: Largest joint step of one iteration [rad].
MAX_STEP = 0.5


def limit_centres(arm: Arm) -> np.ndarray:
    """The centre of each of ``arm``'s joint ranges (within [-pi, pi] for unlimited joints) [rad or m]."""
    lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
    hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
    centres: np.ndarray = 0.5 * (np.clip(lo, -np.pi, np.pi) + np.clip(hi, -np.pi, np.pi))
    return centres


def redundant(arm: Arm, pose: Pose, seed: np.ndarray | None, rest: np.ndarray | None, tol: float,
              max_iter: int) -> np.ndarray:
    """Posture-regularised IK of a redundant arm: deterministic, within the joint limits.

    Each iteration takes the damped least-squares task step ``J^T (J J^T + mu^2 I)^-1 e`` plus
    a step toward ``rest`` in the null space of J, ``POSTURE_STEP (I - J^+ J)(q_rest - q)``,
    clipped to the joint limits; mu shrinks after a step that lowers the task error and grows
    (without the posture step) after one that does not. It stops when the task error is below
    ``tol`` and the posture step below ``tol``.

    Args:
        arm: The arm (more joints than task coordinates).
        pose: The end-effector pose to reach.
        seed: Where to start (default: ``rest``).
        rest: The posture to settle toward (default: the joint-limit centres).
        tol: Largest task error and posture step at convergence [m, rad].
        max_iter: Most iterations.

    Raises:
        KinematicsError: Naming the arm and the residual task error, if the pose is not reached.
    """
    lo = np.where(np.isfinite(arm.lower), arm.lower, -np.inf)
    hi = np.where(np.isfinite(arm.upper), arm.upper, np.inf)
    rest = limit_centres(arm) if rest is None else np.clip(rest, lo, hi)
    q: np.ndarray = np.clip(rest if seed is None else seed, lo, hi)
    err = arm.task.difference(pose, arm.pose(q))
    norm = float(np.linalg.norm(err))
    damping, eye_n, eye_N = 1e-2, np.eye(arm.task.dim), np.eye(arm.dof)
    for _ in range(max_iter):
        J = arm.jacobian(q)
        JJt = J @ J.T
        task_step = J.T @ np.linalg.solve(JJt + damping**2 * eye_n, err)
        null = eye_N - np.linalg.pinv(J) @ J  # I - J^+ J (pinv: a straight start, J singular, is fine)
        posture = POSTURE_STEP * (null @ (rest - q))
        if norm < tol and float(np.max(np.abs(posture))) < tol:
            return q
        for with_posture in (True, False):
            step = task_step + posture if with_posture else task_step
            biggest = float(np.max(np.abs(step)))
            if biggest > MAX_STEP:
                step *= MAX_STEP / biggest
            trial = np.clip(q + step, lo, hi)
            trial_err = arm.task.difference(pose, arm.pose(trial))
            trial_norm = float(np.linalg.norm(trial_err))
            # accept a lower task error, or a posture step that keeps it below the tolerance
            if trial_norm < norm or (with_posture and trial_norm < tol):
                q, err, norm = trial, trial_err, trial_norm
                damping = max(1e-9, damping / 3.0)
                break
        else:
            damping *= 4.0
            if damping > 1e6:
                break  # no descent even with heavy damping: a local minimum or out of reach
    if norm < max(tol, 1e-9) * 10:
        return q
    raise KinematicsError(
        f"{arm.name}: IK of the redundant arm did not reach {_pose_text(arm, pose)} within its joint limits: "
        f"residual task error {norm:.3g} (unreachable, or a bad q_seed)"
    )


def damped_least_squares(arm: Arm, pose: Pose, seed: np.ndarray | None, tol: float, max_iter: int) -> np.ndarray:
    """Levenberg-Marquardt on the task-space error.

    The damping shrinks after a step that lowers the error and grows after one that does not.

    Args:
        arm: The arm (as many joints as task coordinates).
        pose: The end-effector pose to reach.
        seed: Where to start (default: the joint-limit centres).
        tol: Largest task error at convergence.
        max_iter: Most iterations.

    Raises:
        KinematicsError: If it does not converge (unreachable, or a bad seed).
    """
    q = limit_centres(arm) if seed is None else seed.copy()
    err = arm.task.difference(pose, arm.pose(q))
    norm = float(np.linalg.norm(err))
    damping = 1e-2
    eye = np.eye(arm.task.dim)
    for _ in range(max_iter):
        if norm < tol:
            return q
        J = arm.jacobian(q)
        JJt = J @ J.T
        while damping < 1e6:
            step = J.T @ np.linalg.solve(JJt + damping**2 * eye, err)
            biggest = float(np.max(np.abs(step)))
            if biggest > 0.5:
                step *= 0.5 / biggest
            trial = q + step
            trial_err = arm.task.difference(pose, arm.pose(trial))
            trial_norm = float(np.linalg.norm(trial_err))
            if trial_norm < norm:
                q, err, norm = trial, trial_err, trial_norm
                damping = max(1e-9, damping / 3.0)
                break
            damping *= 4.0
        else:
            break  # no descent even with heavy damping: a local minimum
    if norm < tol:
        return q
    raise KinematicsError(
        f"{arm.name}: IK did not converge to {_pose_text(arm, pose)}: task error {norm:.3g} "
        f"after {max_iter} iterations (unreachable, or a bad seed)"
    )
