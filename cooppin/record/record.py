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

import contextlib
import csv
import glob
import hashlib
import io
import json
import math
import os
import secrets
import shutil
import threading
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: records are still written atomically, without the lock
    fcntl = None  # type: ignore[assignment]

import numpy as np

from cooppin.errors import InputError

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


def _table(t: np.ndarray, data: dict[str, np.ndarray], n: int, dofs: Sequence[int], measured: bool) -> np.ndarray:
    """Arrange logged arrays in column order."""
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


#: Entries that make a folder a run record (one of them is enough to call it one).
RECORD_ENTRIES = (TIMESERIES, SUMMARY, "urdf")
#: Largest ``summary.json`` read back [bytes] (a summary is a few hundred kilobytes).
MAX_SUMMARY_BYTES = 64 * 1024 * 1024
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


def _sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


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
                 summary: dict, files: Mapping[str, str | Path] | None = None, overwrite: bool = False) -> Path:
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
    measured = _JOINT_MEASURED[0] in data
    header = column_names(n, dofs, measured)
    table = _table(t, data, n, dofs, measured)
    for rel in files or {}:
        parts = Path(rel).parts
        if Path(rel).is_absolute() or not parts or ".." in parts or parts[0] in RECORD_ENTRIES[:2]:
            raise InputError(f"a record file must have a plain relative name, got {rel!r}")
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
            csv_path = tmp / TIMESERIES
            with open(csv_path, "w", newline="", encoding="utf-8") as fh:
                writer = csv.writer(fh)
                writer.writerow(header)
                for row in table:
                    writer.writerow([repr(float(v)) for v in row])
                fh.flush()
                os.fsync(fh.fileno())
            info = dict(_clean(summary))
            info["timeseries_sha256"] = _sha256_file(csv_path)
            text = json.dumps(info, indent=2, allow_nan=False) + "\n"
            with open(tmp / SUMMARY, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            _fsync(tmp)
            _install(tmp, out)
            _fsync(out.parent)
        except OSError as exc:
            raise _write_error(out, exc) from None
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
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
        return _inside(self.path, relative)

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
        return f"{_JOINT_MEASURED[0]}1_1" in self.columns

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


def _check_copies(folder: Path, data: dict) -> None:
    """Every URDF the record names is its own copy, inside it, with the content the run used (sha256)."""
    for k, arm in enumerate(data["system"]["arms"]):
        target = _inside(folder, arm["urdf"])
        try:
            digest = _sha256_file(target)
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


class _Summary:
    """Checks on the parsed ``summary.json`` (each failure one line naming the file and the key)."""

    def __init__(self, path: Path, data: object):
        self.path = path
        if not isinstance(data, dict):
            raise InputError(f"{path}: not a run summary (a JSON object), got {type(data).__name__}")
        self.data = data

    def fail(self, key: str, what: str, value) -> InputError:
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        return InputError(f"{self.path}: {key} must be {what}, got {shown}")

    def get(self, table: dict, key: str, where: str):
        if not isinstance(table, dict) or key not in table:
            raise InputError(f"{self.path}: {where}{key} is missing (not a complete cooppin run summary)")
        return table[key]

    def number(self, table, key, where, positive=False, optional=False):
        v = self.get(table, key, where)
        if v is None and optional:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
            raise self.fail(where + key, "a finite number" + (" > 0" if positive else ""), v)
        return float(v)

    def vector(self, table, key, where, size=None):
        v = self.get(table, key, where)
        if (not isinstance(v, list) or (size is not None and len(v) != size)
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)):
            want = "a list of finite numbers" if size is None else f"a list of {size} finite numbers"
            raise self.fail(where + key, want, v)
        return v

    def string(self, table, key, where):
        v = self.get(table, key, where)
        if not isinstance(v, str) or not v:
            raise self.fail(where + key, "a non-empty string", v)
        return v

    def layout(self) -> tuple[int, tuple[int, ...]]:
        """(n, dofs): what the CSV's columns follow (see also :meth:`measured`)."""
        d = self.data
        layout = self.get(d, "layout", "")
        n = self.get(layout, "n", "layout.")
        dofs = self.get(layout, "dofs", "layout.")
        if isinstance(n, bool) or not isinstance(n, int) or n not in (3, 6):
            raise self.fail("layout.n", "3 (planar) or 6 (spatial)", n)
        if (not isinstance(dofs, list) or not dofs or len(dofs) > 64
                or any(isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64 for k in dofs)):
            raise self.fail("layout.dofs", "a list of joint counts (1 to 64 arms)", dofs)
        return n, tuple(dofs)

    def measured(self) -> bool:
        """``layout.measured``: the CSV also holds what a sampled controller saw (absent: False)."""
        value = self.data["layout"].get("measured", False)
        if not isinstance(value, bool):
            raise self.fail("layout.measured", "true or false", value)
        return value

    def check(self, n: int, dofs: tuple[int, ...]) -> int:
        """The sample count, once every part the record's readers use is well formed."""
        d = self.data
        self.string(d, "status", "")
        samples = self.get(d, "samples", "")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
            raise self.fail("samples", "a count >= 0", samples)
        metrics = self.get(d, "metrics", "")
        for key in ("ISE", "IAE", "ITAE"):
            self.number(metrics, key, "metrics.", optional=True)
        sha = d.get("timeseries_sha256")
        if sha is not None and not (isinstance(sha, str) and len(sha) == 64):
            raise self.fail("timeseries_sha256", "a SHA-256 in hex", sha)
        system = self.get(d, "system", "")
        task = self.get(system, "task", "system.")
        if task not in ("planar", "spatial") or (task == "planar") != (n == 3):
            raise self.fail("system.task", f"the task of layout.n = {n}", task)
        self.vector(system, "gravity", "system.", 3)
        payload = self.get(system, "payload", "system.")
        self.number(payload, "mass", "system.payload.", positive=True)
        inertia = self.get(payload, "inertia", "system.payload.")
        flat = inertia if not isinstance(inertia, list) else [x for row in inertia for x in
                                                               (row if isinstance(row, list) else [row])]
        flat = flat if isinstance(flat, list) else [flat]
        if (not flat or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
                            for x in flat) or len(flat) not in ((1,) if task == "planar" else (3, 9))):
            raise self.fail("system.payload.inertia", "the payload's inertia (finite numbers)", inertia)
        arms = self.get(system, "arms", "system.")
        if not isinstance(arms, list) or len(arms) != len(dofs):
            raise self.fail("system.arms", f"a list of {len(dofs)} arms (layout.dofs)", arms)
        for k, (arm, dof) in enumerate(zip(arms, dofs)):
            where = f"system.arms[{k}]."
            if not isinstance(arm, dict):
                raise self.fail(where[:-1], "a table", arm)
            for key in ("name", "urdf", "urdf_sha256", "ee_frame"):
                self.string(arm, key, where)
            for key in ("base_xyz", "base_rpy", "grasp_xyz", "grasp_rpy"):
                self.vector(arm, key, where, 3)
            for key in ("link_mass_scale", "link_inertia_scale", "link_com_scale"):
                self.number(arm, key, where, positive=True)
            joints = self.get(arm, "joints", where)
            if not isinstance(joints, list) or len(joints) != dof or not all(isinstance(j, str) and j for j in joints):
                raise self.fail(where + "joints", f"{dof} joint names (layout.dofs)", joints)
        return samples


class _Hashing(io.RawIOBase):
    """A binary file read through a hash (the CSV is hashed as it is parsed, in one pass)."""

    def __init__(self, fh, digest):
        self.fh, self.digest = fh, digest

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        count = self.fh.readinto(buffer)
        if count:
            self.digest.update(memoryview(buffer)[:count])
        return count or 0


def _read_rows(csv_path: Path, reader, summary: _Summary, n: int, dofs: tuple[int, ...]):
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
    rows = []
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
    """Read a run record written by :func:`write_record`, as strictly as it was written.

    Raises:
        InputError: A file is missing, is not UTF-8, is malformed or incomplete; a value in the
            CSV is not a finite number; the CSV's columns, row count or content differ from what
            ``summary.json`` says (a CSV and a summary of different runs); a URDF the record names
            is not its own copy (a name outside the record, a symbolic link, another content than
            its sha256). One line each. Every reader of a record (``check-record``, ``compare``,
            ``plot``, ``--replay``) reads it here.
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a run record folder ({'missing' if not folder.exists() else 'not a folder'})")
    csv_path, json_path = folder / TIMESERIES, folder / SUMMARY
    for p in (csv_path, json_path):
        if p.is_symlink():
            raise InputError(f"{folder}: the record's {p.name} is a symbolic link; a record holds its own files")
        if not p.is_file():
            raise InputError(f"{folder}: not a run record ({p.name} is missing)")
    try:  # both open before either is read: a record replaced meanwhile is read whole, old or new
        csv_fh = open(csv_path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise InputError(f"cannot read {csv_path}: {exc.strerror or exc}") from None
    digest = hashlib.sha256()
    with csv_fh:
        text = _read_text(json_path, MAX_SUMMARY_BYTES)
        try:
            raw = json.loads(text, parse_constant=_refuse_constant)
        except (json.JSONDecodeError, ValueError) as exc:
            raise InputError(f"{json_path}: invalid JSON: {exc}") from None
        except RecursionError:
            raise InputError(f"{json_path}: invalid JSON: nested too deeply") from None
        summary = _Summary(json_path, raw)
        n, dofs = summary.layout()
        stream = io.TextIOWrapper(io.BufferedReader(_Hashing(csv_fh, digest)), encoding="utf-8", newline="")
        try:
            header, rows, samples = _read_rows(csv_path, csv.reader(stream), summary, n, dofs)
            while stream.read(1 << 20):  # the rest (blank lines), into the hash
                pass
        except UnicodeDecodeError as exc:
            raise InputError(f"{csv_path}: not UTF-8 text (byte {exc.start} of a block): not written by "
                             "cooppin") from None
        except csv.Error as exc:
            raise InputError(f"{csv_path}: {exc}") from None
        except OSError as exc:
            raise InputError(f"cannot read {csv_path}: {exc.strerror or exc}") from None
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


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows")
