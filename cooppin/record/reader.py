"""A run record read back (:func:`load_record`), as strictly as :mod:`.record` writes it.

A :class:`Record` holds the columns by name and the parsed summary; the checks on the
summary are :mod:`.summary_checks`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from cooppin.errors import InputError
from cooppin.record.layout import MEASURED_JOINT, SUMMARY, TIMESERIES, column_names, sha256_file
from cooppin.record.summary_checks import SummaryChecks

#: Largest ``summary.json`` read back [bytes] (a summary is a few hundred kilobytes).
MAX_SUMMARY_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class Record:
    """A run record read back: columns by name, and the summary.

    Attributes:
        columns: Column name -> 1-D array, in file order.
        summary: The parsed ``summary.json``.
        n: Task dimension; ``dofs``: joints per arm.
        path: The record folder it was read from (None: made in code).
    """

    columns: dict[str, np.ndarray]
    summary: dict[str, Any]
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
        return _inside(self.path, relative)

    def to_frame(self) -> Any:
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
        """Sample times, T [s]."""
        return self.columns["t"]

    @property
    def m(self) -> int:
        """Number of arms."""
        return len(self.dofs)

    @property
    def measured(self) -> bool:
        """True when the record holds the measured columns: what a sampled controller saw.

        Those are ``xom``, ``dxom``, ``qm``, ``dqm``, ``taucmd`` and ``Fem``, in the record of a
        digital-control run (whose summary has ``layout.measured``); read from the columns, so a
        record made in code without a summary answers too.
        """
        return f"{MEASURED_JOINT}1_1" in self.columns

    def task(self, name: str) -> np.ndarray:
        """A task-space quantity (``xd``, ``xo``, ``e``, ...) as T x n.

        Args:
            name: The quantity's column prefix.
        """
        return np.column_stack([self.columns[f"{name}_{k}"] for k in range(1, self.n + 1)])

    def joints(self, name: str, arm: int | None = None) -> np.ndarray:
        """A joint quantity (``q``, ``tau``, ...) as T x n_i for arm i (1-based), or T x N for all.

        Args:
            name: The quantity's column prefix.
            arm: The arm, from 1 (None: every arm).
        """
        arms = range(1, self.m + 1) if arm is None else [arm]
        return np.column_stack([self.columns[f"{name}{i}_{j}"] for i in arms for j in range(1, self.dofs[i - 1] + 1)])

    def grasp(self, name: str, arm: int | None = None) -> np.ndarray:
        """A grasp wrench (``Fe``, ``FI``, ``FId``) as T x n for arm i, or T x mn for all.

        Args:
            name: The wrench's column prefix.
            arm: The arm, from 1 (None: every arm).
        """
        arms = range(1, self.m + 1) if arm is None else [arm]
        return np.column_stack([self.columns[f"{name}{i}_{k}"] for i in arms for k in range(1, self.n + 1)])


def _inside(folder: Path, relative: object) -> Path:
    """The file ``relative`` names inside the record ``folder``: a plain relative name, no symbolic link on the way.

    Raises:
        InputError: The name is absolute, climbs out (``..``), passes a symbolic link, or the file is missing.
    """
    parts = Path(str(relative)).parts
    if not isinstance(relative, str) or Path(relative).is_absolute() or not parts or ".." in parts:
        shown = repr(relative)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        raise InputError(f"{folder}: the record names the file {shown}, which is not a plain relative name inside "
                         "the record")
    target = folder
    for part in parts:
        target = target / part
        if target.is_symlink():
            raise InputError(f"{folder}: the record's {relative} is a symbolic link; a record holds its own copies "
                             "(copy the whole record folder)")
    if not target.is_file():
        raise InputError(f"{folder}: the record's {relative} is missing (copy the whole record folder)")
    return target


def _check_copies(folder: Path, data: Any) -> None:
    """Every URDF the record names is its own copy, inside it, with the content the run used (sha256)."""
    for k, arm in enumerate(data["system"]["arms"]):
        target = _inside(folder, arm["urdf"])
        try:
            digest = sha256_file(target)
        except OSError as exc:
            raise InputError(f"cannot read {target}: {exc.strerror or exc}") from None
        if digest != arm["urdf_sha256"]:
            raise InputError(f"{target}: its content differs from the URDF the run used (sha256 mismatch in "
                             f"system.arms[{k}].urdf_sha256)")
    arms = data.get("scenario", {}).get("arms") if isinstance(data.get("scenario"), dict) else None
    for arm in arms if isinstance(arms, list) else ():
        robot = arm.get("robot") if isinstance(arm, dict) else None
        if isinstance(robot, str) and (Path(robot).suffix.lower() in (".urdf", ".xml") or "/" in robot
                                       or "\\" in robot):
            _inside(folder, robot)  # a file the replay would read: the record's own copy, or refused


def _read_text(path: Path, limit: int | None = None) -> str:
    try:
        size = path.stat().st_size
        if limit is not None and size > limit:
            raise InputError(f"{path}: {size} bytes, more than the {limit} a record's summary may have")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start}): not written by cooppin") from None
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from None


class _Hashing(io.RawIOBase):
    """A binary file read through a hash (the CSV is hashed as it is parsed, in one pass)."""

    def __init__(self, fh: Any, digest: Any) -> None:
        self.fh, self.digest = fh, digest

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        count = self.fh.readinto(buffer)
        if count:
            self.digest.update(memoryview(buffer)[:count])
        return count or 0


def _read_rows(csv_path: Path, reader: Any, summary: SummaryChecks, n: int,
               dofs: tuple[int, ...]) -> tuple[list[str], list[list[float]], int]:
    """(header, rows, samples the summary promises) of the CSV, every value a finite number."""
    try:
        header = next(reader)
    except StopIteration:
        raise InputError(f"{csv_path}: empty file") from None
    measured = summary.measured()
    if header != column_names(n, dofs, measured):
        raise InputError(f"{csv_path}: columns do not match the layout in {SUMMARY} (n={n}, dofs={list(dofs)}"
                         + (", measured" if measured else "") + ")")
    samples = summary.check(n, dofs)
    rows: list[list[float]] = []
    for row in reader:
        line = reader.line_num
        if not row:
            continue
        if len(row) != len(header):
            raise InputError(f"{csv_path}: line {line} has {len(row)} values, the header {len(header)}")
        try:
            values = [float(v) for v in row]
        except ValueError as exc:
            raise InputError(f"{csv_path}: line {line}: {exc}") from None
        if not all(math.isfinite(v) for v in values):
            bad = next(name for name, v in zip(header, values) if not math.isfinite(v))
            raise InputError(f"{csv_path}: line {line}: {bad} is not a finite number (a record holds finite "
                             "samples only)")
        rows.append(values)
        if len(rows) > samples:
            raise InputError(f"{csv_path}: more than the {samples} samples {SUMMARY} says: the two files are "
                             "not of one run")
    return header, rows, samples


def load_record(directory: str | Path) -> Record:
    """Read a run record written by :func:`~cooppin.record.record.write_record`, as strictly as it was written.

    Args:
        directory: The record folder.

    Raises:
        InputError: A file is missing, is not UTF-8, is malformed or incomplete; a value in the
            CSV is not a finite number; the CSV's columns, row count or content differ from what
            ``summary.json`` says (a CSV and a summary of different runs); a URDF the record names
            is not its own copy (a name outside the record, a symbolic link, another content than
            its sha256). One line each. Every reader of a record (``check-record``, ``compare``,
            ``plot``, ``--replay``) reads it here.
    """
    folder = Path(directory)
    csv_path, json_path = _record_files(folder)
    try:  # both open before either is read: a record replaced meanwhile is read whole, old or new
        csv_fh = open(csv_path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise InputError(f"cannot read {csv_path}: {exc.strerror or exc}") from None
    digest = hashlib.sha256()
    with csv_fh:
        raw = _read_summary(json_path)
        summary = SummaryChecks(json_path, raw)
        n, dofs = summary.layout()
        header, rows, samples = _read_csv(csv_path, csv_fh, digest, summary, n, dofs)
    _check_copies(folder, raw)
    if len(rows) != samples:
        raise InputError(f"{csv_path}: {len(rows)} samples, but {SUMMARY} says {samples}: the two files are not "
                         "of one run (or one was cut short)")
    table = np.array(rows, dtype=float).reshape(-1, len(header))
    t = table[:, 0]
    if t.size and (t[0] < 0 or np.any(np.diff(t) <= 0)):
        raise InputError(f"{csv_path}: the times t do not start at >= 0 and increase")
    sha = raw.get("timeseries_sha256")
    if sha is not None and digest.hexdigest() != sha:
        raise InputError(f"{csv_path}: its content differs from the one {SUMMARY} was written with (sha256): "
                         "the two files are not of one run")
    # the hash ties the two files together; it says nothing of the run, so the summary read back
    # is the one the run produced (what compare and the viewer look at)
    info = {k: v for k, v in raw.items() if k != "timeseries_sha256"}
    return Record({name: table[:, k] for k, name in enumerate(header)}, info, n, dofs, folder)


def _record_files(folder: Path) -> tuple[Path, Path]:
    """The record's CSV and JSON, each a regular file of its own (no symbolic link)."""
    if not folder.is_dir():
        raise InputError(f"{folder}: not a run record folder ({'missing' if not folder.exists() else 'not a folder'})")
    csv_path, json_path = folder / TIMESERIES, folder / SUMMARY
    for p in (csv_path, json_path):
        if p.is_symlink():
            raise InputError(f"{folder}: the record's {p.name} is a symbolic link; a record holds its own files")
        if not p.is_file():
            raise InputError(f"{folder}: not a run record ({p.name} is missing)")
    return csv_path, json_path


def _read_summary(json_path: Path) -> Any:
    """The parsed ``summary.json`` (strict JSON: no NaN, no Infinity)."""
    text = _read_text(json_path, MAX_SUMMARY_BYTES)
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, ValueError) as exc:
        raise InputError(f"{json_path}: invalid JSON: {exc}") from None
    except RecursionError:
        raise InputError(f"{json_path}: invalid JSON: nested too deeply") from None


def _read_csv(csv_path: Path, csv_fh: BinaryIO, digest: Any, summary: SummaryChecks, n: int,
              dofs: tuple[int, ...]) -> tuple[list[str], list[list[float]], int]:
    """(header, rows, samples the summary promises) of the open CSV, hashed into ``digest`` as it is read."""
    stream = io.TextIOWrapper(io.BufferedReader(_Hashing(csv_fh, digest)), encoding="utf-8", newline="")
    try:
        out = _read_rows(csv_path, csv.reader(stream), summary, n, dofs)
        while stream.read(1 << 20):  # the rest (blank lines), into the hash
            pass
    except UnicodeDecodeError as exc:
        raise InputError(f"{csv_path}: not UTF-8 text (byte {exc.start} of a block): not written by "
                         "cooppin") from None
    except csv.Error as exc:
        raise InputError(f"{csv_path}: {exc}") from None
    except OSError as exc:
        raise InputError(f"cannot read {csv_path}: {exc.strerror or exc}") from None
    return out


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows")
