"""The run record, a public format (docs/run-record.md): ``timeseries.csv`` + ``summary.json``.

``timeseries.csv`` has a header row and one row per logged sample. Columns,
in this order: ``t``; for each task coordinate k = 1..n: ``xd_k``, ``dxd_k``,
``ddxd_k``, ``xo_k``, ``dxo_k``, ``ddxo_k``, ``e_k`` (e = x_od - x_o); for
each arm i = 1..m and joint j = 1..n_i: ``q{i}_{j}``, ``dq{i}_{j}``,
``ddq{i}_{j}``, ``tau{i}_{j}``, ``taud{i}_{j}``; for each arm i and k = 1..n:
``Fe{i}_{k}``, ``FI{i}_{k}``, ``FId{i}_{k}``. F_e is the wrench gripper i
applies to the payload, world-aligned, in task coordinates (F_o = J_o^T F_e,
eq. (11)). SI units, angles in radians. Spatial poses are written as position
and rotation vector (SO(3) log); velocities are (v, w) world-aligned.

``summary.json`` holds the status, the metrics (101)-(103), the controller,
plant, integrator, duration, wall time, constraint violation, package versions
and the fully resolved scenario.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cooppin.errors import InputError

TIMESERIES = "timeseries.csv"
SUMMARY = "summary.json"
_TASK = ("xd", "dxd", "ddxd", "xo", "dxo", "ddxo", "e")
_JOINT = ("q", "dq", "ddq", "tau", "taud")
_GRASP = ("Fe", "FI", "FId")


def column_names(n: int, dofs: Sequence[int]) -> list[str]:
    """The header of ``timeseries.csv`` for task dimension n and arms with ``dofs`` joints."""
    cols = ["t"]
    for k in range(1, n + 1):
        cols += [f"{name}_{k}" for name in _TASK]
    for i, d in enumerate(dofs, start=1):
        for j in range(1, d + 1):
            cols += [f"{name}{i}_{j}" for name in _JOINT]
    for i in range(1, len(dofs) + 1):
        for k in range(1, n + 1):
            cols += [f"{name}{i}_{k}" for name in _GRASP]
    return cols


def _table(t: np.ndarray, data: dict[str, np.ndarray], n: int, dofs: Sequence[int]) -> np.ndarray:
    """Arrange logged arrays in column order."""
    cols = [np.asarray(t, dtype=float)]
    for k in range(n):
        cols += [data[name][:, k] for name in _TASK]
    start = 0
    for d in dofs:
        for j in range(start, start + d):
            cols += [data[name][:, j] for name in _JOINT]
        start += d
    for i in range(len(dofs)):
        for k in range(i * n, (i + 1) * n):
            cols += [data[name][:, k] for name in _GRASP]
    return np.column_stack(cols) if cols[0].size else np.zeros((0, len(cols)))


def _clean(value):
    """JSON-safe: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_record(directory: str | Path, t: np.ndarray, data: dict[str, np.ndarray], n: int, dofs: Sequence[int],
                 summary: dict, files: Mapping[str, str | Path] | None = None) -> Path:
    """Write ``timeseries.csv`` and ``summary.json`` into ``directory`` (created if needed).

    Args:
        files: Record-relative name -> file to copy into the record (the URDFs
            the run used, so that the record checks and replays on another machine).
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for rel, src in (files or {}).items():
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, target)
    except OSError as exc:
        raise InputError(f"cannot write the run record in {out}: {exc.strerror or exc}") from None
    header = column_names(n, dofs)
    table = _table(t, data, n, dofs)
    with open(out / TIMESERIES, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in table:
            writer.writerow([repr(float(v)) for v in row])
    (out / SUMMARY).write_text(json.dumps(_clean(summary), indent=2, allow_nan=False) + "\n")
    return out


@dataclass(frozen=True)
class Record:
    """A run record read back: columns by name, and the summary.

    Attributes:
        columns: Column name -> 1-D array, in file order.
        summary: The parsed ``summary.json``.
        n: Task dimension; ``dofs``: joints per arm.
    """

    columns: dict[str, np.ndarray]
    summary: dict
    n: int
    dofs: tuple[int, ...]
    path: Path | None = None

    def __repr__(self) -> str:
        sc = self.summary.get("scenario") or {}
        name = (sc.get("scenario") or {}).get("name", "?") if isinstance(sc, dict) else "?"
        controller = (self.summary.get("controller") or {}).get("name", "?")
        span = f"{self.t[-1]:g} s" if self.t.size else "no samples"
        where = f" at {self.path}" if self.path is not None else ""
        return (f"Record({name}, {controller}, {self.m} arms, n={self.n}, {self.t.size} samples over {span}, "
                f"status {self.summary.get('status', '?')!r}{where})")

    def file(self, relative: str) -> Path:
        """A file the record holds (e.g. a URDF copy), from its record-relative name.

        Raises:
            InputError: If the record has no folder or the file is missing.
        """
        if self.path is None:
            raise InputError(f"the record has no folder to find {relative} in")
        target = self.path / relative
        if not target.is_file():
            raise InputError(f"{self.path}: the record's {relative} is missing (copy the whole record folder)")
        return target

    def to_frame(self):
        """The time series as a pandas DataFrame indexed by ``t`` (pandas is an optional extra)."""
        try:
            import pandas as pd
        except ImportError:
            raise InputError("Record.to_frame needs pandas: pip install 'cooppin[pandas]'") from None
        frame = pd.DataFrame({k: v for k, v in self.columns.items() if k != "t"}, index=pd.Index(self.t, name="t"))
        frame.attrs["summary"] = self.summary
        return frame

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    @property
    def m(self) -> int:
        return len(self.dofs)

    def task(self, name: str) -> np.ndarray:
        """A task-space quantity (``xd``, ``xo``, ``e``, ...) as T x n."""
        return np.column_stack([self.columns[f"{name}_{k}"] for k in range(1, self.n + 1)])

    def joints(self, name: str, arm: int | None = None) -> np.ndarray:
        """A joint quantity (``q``, ``tau``, ...) as T x n_i for arm i (1-based), or T x N for all."""
        arms = range(1, self.m + 1) if arm is None else [arm]
        return np.column_stack([self.columns[f"{name}{i}_{j}"] for i in arms for j in range(1, self.dofs[i - 1] + 1)])

    def grasp(self, name: str, arm: int | None = None) -> np.ndarray:
        """A grasp wrench (``Fe``, ``FI``, ``FId``) as T x n for arm i, or T x mn for all."""
        arms = range(1, self.m + 1) if arm is None else [arm]
        return np.column_stack([self.columns[f"{name}{i}_{k}"] for i in arms for k in range(1, self.n + 1)])


def load_record(directory: str | Path) -> Record:
    """Read a run record written by :func:`write_record`.

    Raises:
        InputError: If a file is missing or its columns are not the documented ones.
    """
    folder = Path(directory)
    csv_path, json_path = folder / TIMESERIES, folder / SUMMARY
    for p in (csv_path, json_path):
        if not p.is_file():
            raise InputError(f"{folder}: not a run record ({p.name} is missing)")
    try:
        summary = json.loads(json_path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{json_path}: invalid JSON: {exc}") from None
    with open(csv_path, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise InputError(f"{csv_path}: empty file") from None
        rows = []
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise InputError(f"{csv_path}: line {line} has {len(row)} values, the header {len(header)}")
            try:
                rows.append([float(v) for v in row])
            except ValueError as exc:
                raise InputError(f"{csv_path}: line {line}: {exc}") from None
    layout = summary.get("layout", {}) if isinstance(summary, dict) else {}
    try:
        n, dofs = int(layout.get("n", 0)), tuple(int(d) for d in layout.get("dofs", ()))
    except (TypeError, ValueError):
        raise InputError(f"{json_path}: malformed layout {layout!r}") from None
    if header != column_names(n, dofs):
        raise InputError(f"{csv_path}: columns do not match the layout in {SUMMARY} (n={n}, dofs={list(dofs)})")
    table = np.array(rows, dtype=float).reshape(-1, len(header))
    return Record({name: table[:, k] for k, name in enumerate(header)}, summary, n, dofs, folder)
