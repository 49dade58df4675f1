"""The layout of a run record (docs/run-record.md): its file names and the columns of ``timeseries.csv``.

``timeseries.csv`` has a header row and one row per logged sample. Columns,
in this order: ``t``; for each task coordinate k = 1..n: ``xd_k``, ``dxd_k``,
``ddxd_k``, ``xo_k``, ``dxo_k``, ``ddxo_k``, ``e_k`` (e = x_od - x_o); for
each arm i = 1..m and joint j = 1..n_i: ``q{i}_{j}``, ``dq{i}_{j}``,
``ddq{i}_{j}``, ``tau{i}_{j}``, ``taud{i}_{j}``; for each arm i and k = 1..n:
``Fe{i}_{k}``, ``FI{i}_{k}``, ``FId{i}_{k}``; a digital-control run's record then
holds what the controller saw (:data:`MEASURED_JOINT` and the rest). Shared by the
writer (:mod:`.record`) and the reader (:mod:`.reader`).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

TIMESERIES = "timeseries.csv"
SUMMARY = "summary.json"
_TASK = ("xd", "dxd", "ddxd", "xo", "dxo", "ddxo", "e")
_JOINT = ("q", "dq", "ddq", "tau", "taud")
_GRASP = ("Fe", "FI", "FId")
#: What a sampled controller saw at its latest sample (digital control runs only), after the rest:
#: payload pose and velocity, joint readings and the commanded torque, filtered wrist wrenches.
_TASK_MEASURED = ("xom", "dxom")
_JOINT_MEASURED = ("qm", "dqm", "taucmd")
_GRASP_MEASURED = ("Fem",)


def _groups(measured: bool) -> list[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]]:
    groups: list[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]] = [(_TASK, _JOINT, _GRASP)]
    if measured:
        groups.append((_TASK_MEASURED, _JOINT_MEASURED, _GRASP_MEASURED))
    return groups


def column_names(n: int, dofs: Sequence[int], measured: bool = False) -> list[str]:
    """The header of ``timeseries.csv`` for task dimension n and arms with ``dofs`` joints.

    ``measured``: a digital-control run, whose record also holds what the controller saw.
    """
    cols = ["t"]
    for task, joint, grasp in _groups(measured):
        for k in range(1, n + 1):
            cols += [f"{name}_{k}" for name in task]
        for i, d in enumerate(dofs, start=1):
            for j in range(1, d + 1):
                cols += [f"{name}{i}_{j}" for name in joint]
        for i in range(1, len(dofs) + 1):
            for k in range(1, n + 1):
                cols += [f"{name}{i}_{k}" for name in grasp]
    return cols


def arrange(t: np.ndarray, data: dict[str, np.ndarray], n: int, dofs: Sequence[int], measured: bool) -> np.ndarray:
    """Arrange logged arrays in column order (:func:`column_names`), T x columns.

    Args:
        t: Sample times, T [s].
        data: Logged arrays by name (see :func:`~cooppin.record.record.write_record`).
        n: Task dimension.
        dofs: Joints per arm.
        measured: Also the columns of what a sampled controller saw.
    """
    cols = [np.asarray(t, dtype=float)]
    for task, joint, grasp in _groups(measured):
        for k in range(n):
            cols += [data[name][:, k] for name in task]
        start = 0
        for d in dofs:
            for j in range(start, start + d):
                cols += [data[name][:, j] for name in joint]
            start += d
        for i in range(len(dofs)):
            for k in range(i * n, (i + 1) * n):
                cols += [data[name][:, k] for name in grasp]
    return np.column_stack(cols) if cols[0].size else np.zeros((0, len(cols)))


def json_safe(value: Any) -> Any:
    """JSON-safe: numpy to Python, non-finite floats to None.

    Args:
        value: A value of a summary (nested dicts, lists, numpy arrays and scalars).
    """
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value


#: Entries that make a folder a run record (one of them is enough to call it one).
RECORD_ENTRIES = (TIMESERIES, SUMMARY, "urdf")
#: The first of the measured columns' joint quantities: its presence marks a digital-control run's record.
MEASURED_JOINT = _JOINT_MEASURED[0]


def sha256_file(path: Path) -> str:
    """The SHA-256 of a file's content, in hex (read in 1 MiB blocks).

    Args:
        path: The file.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()
