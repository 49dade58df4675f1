"""What cooppin reads from a URDF, as a dict (for ``python -m cooppin describe``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cooppin.errors import OptionError
from cooppin.model.arm import Arm, ArmTerms


def _matrix(a: np.ndarray) -> list[Any]:
    rows: list[Any] = np.asarray(a, dtype=float).tolist()
    return rows


def describe_arm(arm: Arm, q: Sequence[float] | None = None, dq: Sequence[float] | None = None) -> dict[str, Any]:
    """A JSON-ready description of ``arm`` and, at (q, dq), its eq. (1) terms.

    Keys: ``dof``, ``urdf``, ``robot``, ``frame``, ``task``, ``gravity``,
    ``joints`` (name, type, axis, limits), ``links`` (mass, inertia), ``q``,
    ``dq``, ``D``, ``C``, ``G``, ``J``, ``dJdq`` (dJ_e/dt dq), ``pose`` (task
    coordinates) and ``placement`` (4x4 world placement of the end effector).
    q and dq default to zeros. All in SI units, angles in radians.
    """
    qv = np.zeros(arm.dof) if q is None else np.asarray(q, dtype=float)
    dqv = np.zeros(arm.dof) if dq is None else np.asarray(dq, dtype=float)
    for label, v in (("--q", qv), ("--dq", dqv)):
        if v.shape != (arm.dof,):
            raise OptionError(f"{label} has {v.size} values; the arm has {arm.dof} joints")
    for label, v in (("--q", qv), ("--dq", dqv)):
        if not np.all(np.isfinite(v)):
            raise OptionError(f"{label} has non-finite values: {v.tolist()}")
    with np.errstate(all="ignore"):  # overflow shows as non-finite terms, refused below
        terms = arm.terms(qv, dqv)
        desc = _description(arm, qv, dqv, terms)
    bad = [key for key in ("D", "C", "G", "J", "dJdq", "pose", "placement") if not _finite(desc[key])]
    if bad:
        raise OptionError(f"{', '.join(bad)} at this state are not finite numbers (q = {qv.tolist()}, "
                          f"dq = {dqv.tolist()}): the state is beyond double precision")
    return desc


def _finite(value: object) -> bool:
    return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))


def _description(arm: Arm, qv: np.ndarray, dqv: np.ndarray, terms: ArmTerms) -> dict[str, Any]:
    info = arm.info
    return {
        "dof": arm.dof,
        "urdf": str(info.path),
        "robot": info.robot_name,
        "frame": arm.ee_frame,
        "task": arm.task.name,
        "gravity": arm.gravity_vector.tolist(),
        "joints": [
            {
                "name": j.name,
                "type": j.type,
                "axis": list(j.axis),
                "lower": j.lower,
                "upper": j.upper,
                "effort": j.effort,
                "velocity": j.velocity,
            }
            for j in info.actuated_joints
        ],
        "links": [{"name": k.name, "mass": k.mass, "inertia": k.inertia} for k in info.links],
        "q": qv.tolist(),
        "dq": dqv.tolist(),
        "D": _matrix(terms.D),
        "C": _matrix(terms.C),
        "G": _matrix(terms.G),
        "J": _matrix(terms.J),
        "dJdq": _matrix(terms.dJ @ dqv),
        "pose": arm.task.to_vector(terms.pose).tolist(),
        "placement": _matrix(arm.placement_of_ee(qv).homogeneous),
    }


def _redundancy(dof: int, n: int) -> str:
    """`` (redundant: ...)`` for an arm with more joints than task coordinates, else empty."""
    if dof <= n:
        return ""
    return (f"  (redundant: {dof - n} more than the task's {n} coordinates; full-order plants only, "
            "with a null-space posture term)")


def format_description(desc: dict[str, Any], with_state: bool) -> str:
    """Human-readable text of :func:`describe_arm`'s dict ``desc``; the state's terms too when ``with_state``."""
    lines = [
        f"URDF:        {desc['urdf']}  (robot {desc['robot']!r})",
        f"task space:  {desc['task']} (n = {len(desc['pose'])})",
        f"end effector frame: {desc['frame']}",
        f"DOF:         {desc['dof']}" + _redundancy(desc['dof'], len(desc['pose'])),
        f"gravity:     {desc['gravity']} m/s^2",
        "joints:",
    ]
    for j in desc["joints"]:
        lim = "unlimited" if j["lower"] is None else f"[{j['lower']:.4g}, {j['upper']:.4g}]"
        lines.append(f"  {j['name']:<24} {j['type']:<9} axis {j['axis']}  limits {lim}")
    lines.append("links with mass:")
    for k in desc["links"]:
        if k["mass"] is not None:
            diag = [k["inertia"][i][i] for i in range(3)]
            lines.append(f"  {k['name']:<24} {k['mass']:.6g} kg  inertia diag {np.round(diag, 6).tolist()} kg m^2")
    if with_state:
        with np.printoptions(precision=6, suppress=True, linewidth=120):
            for key, label in (
                ("q", "q [rad]"),
                ("dq", "dq [rad/s]"),
                ("D", "D(q)"),
                ("C", "C(q, dq)"),
                ("G", "G(q)"),
                ("J", "J_e(q)"),
                ("dJdq", "dJ_e/dt dq"),
                ("pose", "pose"),
            ):
                lines.append(f"{label}:")
                lines.extend("  " + row for row in str(np.array(desc[key])).splitlines())
    return "\n".join(lines)
