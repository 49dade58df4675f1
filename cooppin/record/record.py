"""The run record, a public format (docs/run-record.md): ``timeseries.csv`` + ``summary.json``, written.

``timeseries.csv`` has a header row and one row per logged sample, in the columns of
:mod:`.layout`. F_e is the wrench gripper i applies to the payload, world-aligned, in task
coordinates (F_o = J_o^T F_e, eq. (11)). SI units, angles in radians. Spatial poses are
written as position and rotation vector (SO(3) log); velocities are (v, w) world-aligned.

``summary.json`` holds the status, the metrics (101)-(103), the controller,
plant, integrator, duration, wall time, constraint violation, package versions
and the fully resolved scenario.

This module writes a record (atomically, under a lock); :mod:`.reader` reads it back
(:class:`Record`, :func:`load_record`), and both names are here too.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import json
import os
import secrets
import shutil
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # not POSIX: records are still written atomically, without the lock
    fcntl = None  # type: ignore[assignment]

import numpy as np

from cooppin.errors import InputError
from cooppin.record.layout import (
    MEASURED_JOINT,
    RECORD_ENTRIES,
    SUMMARY,
    TIMESERIES,
    arrange,
    column_names,
    json_safe,
    sha256_file,
)
from cooppin.record.reader import MAX_SUMMARY_BYTES, Record, load_record

__all__ = ["MAX_SUMMARY_BYTES", "RECORD_ENTRIES", "SUMMARY", "TIMESERIES", "Record", "check_record_target",
           "column_names", "load_record", "record_lock", "write_record"]

_held_locks: dict[tuple[str, int], int] = {}


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


def _write_error(out: Path, exc: OSError) -> InputError:
    return InputError(f"cannot write the run record {out}: {exc.strerror or exc}")


@contextlib.contextmanager
def record_lock(directory: str | Path, busy: str | None = None) -> Iterator[Path]:
    """Hold the lock of the record folder ``directory`` (a lock file beside it), or refuse at once.

    Two runs writing one record folder would mix their files; the second is refused with one
    line (``busy``, or one naming a run record) while the first holds the lock. The lock is
    released when the process ends, however it ends. Re-entrant within a process.
    """
    out = Path(directory)
    if not out.name or out.name in (".", ".."):
        raise InputError(f"{directory!s}: not a usable record folder name")
    key = (str(out.absolute()), threading.get_ident())
    if key in _held_locks:
        _held_locks[key] += 1
        try:
            yield out
        finally:
            _held_locks[key] -= 1
        return
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _write_error(out, exc) from None
    lock = _lock_path(out)
    fd = -1
    try:
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    fd = -1
                    raise InputError(busy or f"{out}: another cooppin run is writing this record folder now; "
                                     "wait for it to finish, or choose another --out") from None
            try:  # the lock file may have been removed by its last holder after we opened it: retry
                same = os.path.samestat(os.fstat(fd), os.stat(lock))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
            fd = -1
    except OSError as exc:
        if fd >= 0:
            os.close(fd)
        raise _write_error(out, exc) from None
    _held_locks[key] = 1
    try:
        yield out
    finally:
        del _held_locks[key]
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)


def _record_entries(out: Path) -> list[str]:
    try:
        return sorted(os.listdir(out))
    except OSError as exc:
        raise InputError(f"cannot read the record folder {out}: {exc.strerror or exc}") from None


def check_record_target(directory: str | Path, overwrite: bool = False) -> None:
    """Refuse a record folder that cannot take a new record.

    Checked before a run starts, and again before the record is written.

    Args:
        directory: The record folder.
        overwrite: Whether an existing record there may be replaced.

    Raises:
        InputError: ``directory`` is a file or a symbolic link; it holds a record and
            ``overwrite`` is false; or it holds other files and no record (never replaced).
    """
    out = Path(directory)
    if out.is_symlink():
        raise InputError(f"{out}: is a symbolic link; give the folder it points to")
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    entries = _record_entries(out)
    if not entries:
        return
    if not any(name in RECORD_ENTRIES for name in entries):
        raise InputError(f"{out}: the folder holds other files and no run record; a record is written only into "
                         "a new or empty folder, or over a record (choose another --out)")
    if not overwrite:
        raise InputError(f"{out}: already holds a run record; give --overwrite to replace it (the whole folder), "
                         "or choose another --out")


def _remove_stale(out: Path) -> None:
    """Scratch folders a killed writer of ``out`` left behind (we hold its lock: nobody uses them)."""
    for prefix in (f".{out.name}.tmp-", f".{out.name}.old-"):
        for p in out.parent.glob(glob.escape(prefix) + "*"):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:  # some file systems cannot sync a folder; the data was written
        pass
    finally:
        os.close(fd)


def _install(tmp: Path, out: Path) -> None:
    """Put the finished folder ``tmp`` in place of ``out`` by renames.

    ``out`` is whole, old or new, at every moment except between the two renames of an
    overwrite, when the old one is beside it.
    """
    if not out.exists() or (out.is_dir() and not _record_entries(out)):
        os.replace(tmp, out)  # atomic; replaces an empty folder
        return
    old = out.parent / f".{out.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
    os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.replace(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_record(directory: str | Path, t: np.ndarray, data: dict[str, np.ndarray], n: int, dofs: Sequence[int],
                 summary: Mapping[str, Any], files: Mapping[str, str | Path] | None = None,
                 overwrite: bool = False) -> Path:
    """Write ``timeseries.csv``, ``summary.json`` and ``files`` as the record folder ``directory``.

    The record is written into a scratch folder beside ``directory`` and renamed into place
    when complete, so that a reader sees the old record or the new one, never a mix, and an
    interrupted or failed write leaves the old one as it was. ``summary.json`` gets the
    ``timeseries_sha256`` of the CSV it goes with. The folder is locked while it is written
    (:func:`record_lock`).

    Args:
        directory: The record folder.
        t: Sample times, T [s].
        data: Logged arrays by name: each task quantity (``xd``, ``dxd``, ``ddxd``, ``xo``,
            ``dxo``, ``ddxo``, ``e``) T x n, each joint quantity (``q``, ``dq``, ``ddq``,
            ``tau``, ``taud``) T x N (all arms' joints), each grasp wrench (``Fe``, ``FI``,
            ``FId``) T x mn; for a digital-control run also what the controller saw
            (``xom``, ``dxom``, ``qm``, ``dqm``, ``taucmd``, ``Fem``), which adds those columns.
        n: Task dimension (3 planar, 6 spatial).
        dofs: Joints per arm.
        summary: The ``summary.json`` content (``timeseries_sha256`` is added).
        files: Record-relative name -> file to copy into the record (the URDFs
            the run used, so that the record checks and replays on another machine).
        overwrite: Replace an existing record (the whole folder). Without it an
            existing record is refused.

    Raises:
        InputError: The folder cannot take the record (:func:`check_record_target`), another
            process is writing it, or writing failed (a full disk, no permission): one line.
    """
    out = Path(directory)
    measured = MEASURED_JOINT in data
    header = column_names(n, dofs, measured)
    table = arrange(t, data, n, dofs, measured)
    _check_file_names(files or {})
    with record_lock(out):
        check_record_target(out, overwrite)
        _remove_stale(out)
        tmp = out.parent / f".{out.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            os.mkdir(tmp)
            for rel, src in (files or {}).items():
                target = tmp / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, target)
            _write_csv(tmp / TIMESERIES, header, table)
            _write_summary(tmp / SUMMARY, summary, tmp / TIMESERIES)
            _fsync(tmp)
            _install(tmp, out)
            _fsync(out.parent)
        except OSError as exc:
            raise _write_error(out, exc) from None
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return out


def _check_file_names(files: Mapping[str, str | Path]) -> None:
    """Each record file's name is a plain relative one, and not one of the record's own two files."""
    for rel in files:
        parts = Path(rel).parts
        if Path(rel).is_absolute() or not parts or ".." in parts or parts[0] in RECORD_ENTRIES[:2]:
            raise InputError(f"a record file must have a plain relative name, got {rel!r}")


def _write_csv(path: Path, header: list[str], table: np.ndarray) -> None:
    """``timeseries.csv``: the header, then each row's values as Python writes floats (round-trip exact)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in table:
            writer.writerow([repr(float(v)) for v in row])
        fh.flush()
        os.fsync(fh.fileno())


def _write_summary(path: Path, summary: Mapping[str, Any], csv_path: Path) -> None:
    """``summary.json``: ``summary`` made JSON-safe, with the SHA-256 of the CSV it goes with."""
    info = dict(json_safe(summary))
    info["timeseries_sha256"] = sha256_file(csv_path)
    text = json.dumps(info, indent=2, allow_nan=False) + "\n"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
