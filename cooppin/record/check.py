"""Re-check a run record independently of the simulator.

From ``summary.json`` and the URDF copies a record holds (base placements,
end-effector frames, the chain's joints and the locked rest of the robot, grasp
offsets, link scales, payload, gravity) this rebuilds each arm with Pinocchio
directly (not through :class:`cooppin.model.Arm`) and evaluates, at every
logged sample of ``timeseries.csv``:

- eq. (1): ``D_i ddq_i + C_i dq_i + G_i + J_ei^T F_ei - tau_i - tau_di``, with
  J_ei n x n_i (rectangular for a redundant arm);
- eq. (9) with (11): ``D_o ddx_o + C_o dx_o + G_o - J_o^T F_e``;
- the closure: each end effector's pose against its grasp on the payload;
- the split (12)-(13): ``F_I = N F_e`` and ``J_o^T F_I = 0``;
- e = x_od - x_o, and the metrics (101)-(103) recomputed from e.

Residuals are reported relative to the size of the terms they balance.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from cooppin.errors import InputError
from cooppin.model.urdf_intake import read_urdf
from cooppin.record.metrics import performance_indices
from cooppin.record.record import Record, load_record

_ROWS = {"planar": [0, 1, 5], "spatial": [0, 1, 2, 3, 4, 5]}


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class _ArmCheck:
    """One arm rebuilt with Pinocchio from the record's URDF copy and its resolved placement and scales."""

    def __init__(self, spec: dict[str, Any], urdf: Path, gravity: np.ndarray, task: str) -> None:
        read_urdf(urdf, spec["ee_frame"])  # the one URDF intake: refuses unsafe or malformed files
        full = pin.buildModelFromUrdf(str(urdf))
        for i in range(1, full.njoints):  # the plant's truth: the record's link scales
            I = full.inertias[i]  # noqa: E741
            full.inertias[i] = pin.Inertia(I.mass * spec["link_mass_scale"], I.lever * spec["link_com_scale"],
                                           I.inertia * spec["link_inertia_scale"])
        names = [j.split(":", 1)[-1] for j in spec["joints"]]
        missing = [j for j in names if j not in list(full.names)]
        if missing:
            raise InputError(f"{urdf}: the record names joints {missing} that this URDF does not have")
        lock = [i for i in range(1, full.njoints) if full.names[i] not in names]
        q_lock = pin.neutral(full)  # the rest of the robot (a torso, the other arm) where the run locked it
        for name, value in (spec.get("locked") or {}).items():
            if not full.existJointName(name) or full.joints[full.getJointId(name)].nq != 1:
                raise InputError(f"{urdf}: the record locks joint {name!r}, which this URDF does not have")
            q_lock[full.joints[full.getJointId(name)].idx_q] = float(value)
        model = pin.buildReducedModel(full, lock, q_lock) if lock else full
        if model.nv != len(names) or model.nq != model.nv:
            raise InputError(f"{urdf}: the record's joints {names} are not {len(names)} one-DOF joints here")
        base = pin.SE3(pin.rpy.rpyToMatrix(np.array(spec["base_rpy"])), np.array(spec["base_xyz"]))
        self.model = pin.appendModel(pin.Model(), model, 0, base)
        self.model.gravity = pin.Motion(gravity, np.zeros(3))
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(spec["ee_frame"])
        self.rows = _ROWS[task]
        self.task = task

    def eq1_terms(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
        """(D ddq + C dq + G, J_e n x n_i, the end effector's placement) at one sample of eq. (1).

        Args:
            q: Joint positions.
            dq: Joint velocities.
            ddq: Joint accelerations.
        """
        D = pin.crba(self.model, self.data, q)
        nle = pin.nonLinearEffects(self.model, self.data, q, dq)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.fid, pin.LOCAL_WORLD_ALIGNED)[self.rows]
        return D @ ddq + nle, J, self.data.oMf[self.fid]


def _payload_terms(task: str, mass: float, inertia: Any, gravity: np.ndarray, xo: np.ndarray,
                   dxo: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(D_o, C_o dx_o, G_o) of eq. (9) at one sample."""
    if task == "planar":
        D = np.diag([mass, mass, float(inertia)])
        return D, np.zeros(3), np.array([-mass * gravity[0], -mass * gravity[1], 0.0])
    R = pin.exp3(xo[3:])
    Ib = np.array(inertia, dtype=float)
    Ib = np.diag(Ib) if Ib.shape == (3,) else Ib
    Iw = R @ Ib @ R.T
    D = np.zeros((6, 6))
    D[:3, :3] = mass * np.eye(3)
    D[3:, 3:] = Iw
    w = dxo[3:]
    Cdx = np.concatenate([np.zeros(3), np.cross(w, Iw @ w)])
    return D, Cdx, np.concatenate([-mass * gravity, np.zeros(3)])


def _grasp(task: str, xo: np.ndarray, spec: Any) -> tuple[np.ndarray, Any]:
    """(J_oi, gripper pose) for a grasp at spec's offset (the conventions of cooppin.system.grasp)."""
    r = np.array(spec["grasp_xyz"], dtype=float)
    rpy = np.array(spec["grasp_rpy"], dtype=float)
    if task == "planar":
        c, s = np.cos(xo[2]), np.sin(xo[2])
        p = np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]])
        J = np.array([[1.0, 0.0, -p[1]], [0.0, 1.0, p[0]], [0.0, 0.0, 1.0]])
        return J, np.array([xo[0] + p[0], xo[1] + p[1], xo[2] + rpy[2]])
    R = pin.exp3(xo[3:])
    p = R @ r
    J = np.eye(6)
    J[:3, 3:] = -_skew(p)
    return J, pin.SE3(R @ pin.rpy.rpyToMatrix(rpy), xo[:3] + p)


def check_record(record: Record | str | Path, every: int = 1) -> dict[str, float]:
    """Largest relative residuals of a record (explained at the top of ``cooppin/record/check.py``).

    Args:
        record: A :class:`Record` or its folder.
        every: Check every ``every``-th sample (1: all).

    Returns:
        ``{"eq1", "eq9", "closure", "split", "null_space", "error", "metrics"}`` -> largest residual.
    """
    rec = load_record(record) if not isinstance(record, Record) else record
    if rec.t.size == 0:
        raise InputError(f"{rec.path}: the record holds no samples: there is nothing to check")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InputError(f"check every k-th sample needs an integer k >= 1, got {every!r}")
    sc: Any = rec.summary.get("system")  # None is caught below (TypeError), like a missing key
    arms, gravity = _arm_checks(rec, sc)
    task = sc["task"]
    series = {name: rec.task(name) for name in ("xd", "xo", "dxo", "ddxo", "e")}
    series.update({name: rec.grasp(name) for name in ("Fe", "FI")})
    worst = dict.fromkeys(("eq1", "eq9", "closure", "split", "null_space", "error"), 0.0)
    for k in range(0, rec.t.size, every):
        at = {name: values[k] for name, values in series.items()}
        Jos = [_check_arm(worst, rec, k, at, i, arm, spec, task)
               for i, (arm, spec) in enumerate(zip(arms, sc["arms"]), start=1)]
        _check_payload(worst, rec, k, at, np.vstack(Jos), task, sc["payload"], gravity)
    worst["metrics"] = _metrics_residual(rec)
    if not all(np.isfinite(v) for v in worst.values()):
        raise InputError(f"{rec.path}: the recomputed metrics are not finite numbers")
    return worst


def _arm_checks(rec: Record, sc: Any) -> tuple[list[_ArmCheck], np.ndarray]:
    """Each arm rebuilt from the record's own URDF copy (its hash checked), and gravity."""
    try:
        task = sc["task"]
        gravity = np.array(sc["gravity"], dtype=float)
        arms = []
        for a in sc["arms"]:
            urdf = rec.file(a["urdf"])
            if hashlib.sha256(urdf.read_bytes()).hexdigest() != a["urdf_sha256"]:
                raise InputError(f"{urdf}: its content differs from the URDF the run used (sha256 mismatch)")
            arms.append(_ArmCheck(a, urdf, gravity, task))
    except (KeyError, TypeError) as exc:
        raise InputError(f"{rec.path}: summary.json lacks the resolved system ({exc})") from None
    return arms, gravity


def _check_arm(worst: dict[str, float], rec: Record, k: int, at: dict[str, np.ndarray], i: int, arm: _ArmCheck,
               spec: Any, task: str) -> np.ndarray:
    """Eq. (1) and the closure of arm ``i`` at sample ``k`` (``at``: the task and grasp values there); its J_oi."""
    n = rec.n
    q, dq, ddq = (rec.joints(name, i)[k] for name in ("q", "dq", "ddq"))
    tau, taud = rec.joints("tau", i)[k], rec.joints("taud", i)[k]
    lhs, J, oMf = arm.eq1_terms(q, dq, ddq)
    Fi = at["Fe"][(i - 1) * n : i * n]
    res = lhs + J.T @ Fi - tau - taud
    scale = max(1.0, np.abs(lhs).max(), np.abs(tau).max(), np.abs(J.T @ Fi).max())
    _worse(worst, "eq1", np.abs(res).max() / scale, rec, k)
    J_oi, target = _grasp(task, at["xo"], spec)
    if task == "planar":
        theta = np.arctan2(oMf.rotation[1, 0], oMf.rotation[0, 0])
        gap = np.r_[oMf.translation[:2] - target[:2], np.angle(np.exp(1j * (theta - target[2])))]
    else:
        gap = np.r_[oMf.translation - target.translation, pin.log3(oMf.rotation @ target.rotation.T)]
    _worse(worst, "closure", np.abs(gap).max(), rec, k)
    return J_oi


def _check_payload(worst: dict[str, float], rec: Record, k: int, at: dict[str, np.ndarray], J_o: np.ndarray,
                   task: str, payload: Any, gravity: np.ndarray) -> None:
    """Eq. (9) with (11), the split (12)-(13) and e = x_od - x_o at sample ``k`` (``at``: the values there)."""
    xd, xo, dxo, ddxo, e = (at[name] for name in ("xd", "xo", "dxo", "ddxo", "e"))
    F_e, F_I = at["Fe"], at["FI"]
    D_o, Cdx, G_o = _payload_terms(task, payload["mass"], payload["inertia"], gravity, xo, dxo)
    lhs9 = D_o @ ddxo + Cdx + G_o
    res9 = lhs9 - J_o.T @ F_e
    _worse(worst, "eq9", np.abs(res9).max() / max(1.0, np.abs(lhs9).max()), rec, k)
    try:
        P = J_o @ np.linalg.inv(J_o.T @ J_o)
    except np.linalg.LinAlgError:
        raise InputError(f"{rec.path}: J_o^T J_o is singular at t = {rec.t[k]:.6g} s (sample {k + 1})") from None
    N = np.eye(J_o.shape[0]) - P @ J_o.T
    fscale = max(1.0, np.abs(F_e).max())
    _worse(worst, "split", np.abs(N @ F_e - F_I).max() / fscale, rec, k)
    _worse(worst, "null_space", np.abs(J_o.T @ F_I).max() / fscale, rec, k)
    if task == "planar":
        e_ref = xd - xo
    else:
        e_ref = np.r_[xd[:3] - xo[:3], pin.log3(pin.exp3(xd[3:]) @ pin.exp3(xo[3:]).T)]
    _worse(worst, "error", np.abs(e_ref - e).max(), rec, k)


def _metrics_residual(rec: Record) -> float:
    """The largest relative difference of the stored metrics (101)-(103) from those recomputed from e."""
    recomputed = performance_indices(rec.t, rec.task("e"))
    stored = rec.summary["metrics"]
    if rec.t.size < 2:  # no interval to integrate over: the metrics are null
        if any(stored.get(k) is not None for k in recomputed):
            raise InputError(f"{rec.path}: summary.json gives metrics for a single sample (they need two)")
        return 0.0
    if any(stored.get(k) is None for k in recomputed):
        raise InputError(f"{rec.path}: summary.json has no metrics for its {rec.t.size} samples")
    return float(max(abs(recomputed[k] - stored[k]) / max(abs(stored[k]), 1e-300) for k in recomputed))


#: What each residual of :func:`check_record` is measured in.
RESIDUAL_UNITS = {
    "eq1": "relative to the arm's torques", "eq9": "relative to the payload's wrench",
    "closure": "m or rad", "split": "relative to |F_e|", "null_space": "relative to |F_e|",
    "error": "m or rad", "metrics": "relative",
}


def verdict(worst: dict[str, float], tol: float) -> tuple[bool, str]:
    """(passed, one line): whether every residual of :func:`check_record` is within ``tol``, and which are not.

    Args:
        worst: The residuals :func:`check_record` returns.
        tol: The largest residual that passes.
    """
    bad = {k: v for k, v in worst.items() if not v <= tol}
    if not bad:
        key = max(worst, key=lambda k: worst[k])
        return True, (f"check-record: pass: all {len(worst)} residuals <= --tol {tol:g} (largest: {key} "
                      f"{worst[key]:.3g}, {RESIDUAL_UNITS.get(key, '')})")
    shown = ", ".join(f"{k} {v:.3g} ({RESIDUAL_UNITS.get(k, '')})" for k, v in sorted(bad.items()))
    return False, f"check-record: FAIL: {len(bad)} of {len(worst)} residuals above --tol {tol:g}: {shown}"


def _worse(worst: dict[str, float], key: str, value: Any, rec: Record, k: int) -> None:
    """Keep the larger residual.

    A residual that is not a finite number is an error (NaN would otherwise slip through ``max``).
    """
    value = float(value)
    if not np.isfinite(value):
        raise InputError(f"{rec.path}: the {key} residual at t = {rec.t[k]:.6g} s (sample {k + 1}) is not a finite "
                         "number: the record's values overflow")
    worst[key] = max(worst[key], value)
