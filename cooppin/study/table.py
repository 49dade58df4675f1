"""The results table of a study: a parquet dataset folder, one row per finished point.

``DIR/results.parquet/`` is a folder of part files. Rows are appended by
writing a new part file under a temporary name and renaming it into place, so
an interrupted study (Ctrl-C, a killed process) leaves only whole part files:
every row written stays, none is half written. :meth:`ResultsTable.compact`
merges the parts into one file (written and renamed the same way; a row seen
twice is kept once, by its point id).

Columns (units SI):

- ``point`` (study order), ``sample`` (draw), ``point_id``, ``controller``;
- one column per factor (its ``name``): the drawn value, a float, or JSON text
  for lists and strings;
- ``status``: ``ok``; ``diverged`` (finished, but max ||e_o|| > the study's
  ``diverge_error``); ``stopped`` (the run had to stop: singular J_e or
  J_o^T J_o, non-finite numbers, too many evaluations); ``error`` (it raised);
- ``reason`` (why it is not ``ok``), ``t_stop`` [s] (time reached);
- ``ISE`` [m^2 s], ``IAE`` [m s], ``ITAE`` [m s^2] (eqs. (101)-(103), units of
  the task error, m and rad mixed for a planar pose), ``rms_error`` [m]
  (sqrt(ISE / t_stop)), ``max_error`` [m] (max ||e_o||);
- ``peak_tau`` [N m] (max |tau| over joints and samples), ``peak_force_error``
  [N] (max over samples of ||F_I - F_Id||), ``closure_gap`` [m] (largest
  grasp-closure position violation);
- ``wall_time_s`` [s], ``rhs_evaluations``, ``record`` (the kept run record
  folder, relative to DIR, or null).
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from pathlib import Path
from typing import Any

from cooppin.errors import InputError, MissingOptionalDependency, name_list
from cooppin.study.folder import read_study

try:
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError:  # pragma: no cover - a dependency of cooppin
    raise MissingOptionalDependency("studies need pyarrow for their results table: pip install pyarrow") from None

#: Name of the dataset folder inside a study's folder.
TABLE_NAME = "results.parquet"

#: Identity columns of a row.
BASE_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("point", pa.int64()), ("sample", pa.int64()), ("point_id", pa.string()), ("controller", pa.string()))
#: Outcome columns of a row (explained at the top of ``cooppin/study/table.py``).
RESULT_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("status", pa.string()), ("reason", pa.string()), ("t_stop", pa.float64()),
    ("ISE", pa.float64()), ("IAE", pa.float64()), ("ITAE", pa.float64()), ("rms_error", pa.float64()),
    ("max_error", pa.float64()), ("peak_tau", pa.float64()), ("peak_force_error", pa.float64()),
    ("closure_gap", pa.float64()), ("wall_time_s", pa.float64()), ("rhs_evaluations", pa.int64()),
    ("record", pa.string()))
#: The metrics the report summarises.
METRICS = ("ISE", "IAE", "ITAE", "rms_error", "peak_tau", "peak_force_error", "closure_gap")
#: Statuses of a row; every one but ``ok`` is a failure.
STATUSES = ("ok", "diverged", "stopped", "error")


def one_line(text: str, limit: int = 500) -> str:
    """``text`` on one line, cut to ``limit`` characters.

    Args:
        text: Any text (a message, an exception's).
        limit: The most characters kept.
    """
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def failed_row(status: str, reason: str, wall: float = math.nan) -> dict[str, Any]:
    """The outcome columns of a point that has no run to measure (NaN metrics), with its status and reason.

    Args:
        status: The row's status (``error``, ``interrupted``).
        reason: Why, on one line.
        wall: Wall time spent on the point [s].
    """
    row: dict[str, Any] = {name: math.nan for name in ("t_stop", "ISE", "IAE", "ITAE", "rms_error", "max_error",
                                                       "peak_tau", "peak_force_error", "closure_gap")}
    row.update(status=status, reason=reason, wall_time_s=wall, rhs_evaluations=0, record=None)
    return row


def factor_cell(value: Any, numeric: bool) -> Any:
    """A factor value as stored: a float for a numeric factor, else JSON text (None: NaN, or null).

    Args:
        value: The drawn value.
        numeric: Whether the factor is numeric.
    """
    if numeric:
        return math.nan if value is None else float(value)
    return json.dumps(value, separators=(",", ":"))


def schema(factors: list[tuple[str, bool]]) -> pa.Schema:
    """The table's schema for factors given as (name, numeric)."""
    fields = [pa.field(n, t) for n, t in BASE_COLUMNS]
    fields += [pa.field(name, pa.float64() if numeric else pa.string()) for name, numeric in factors]
    fields += [pa.field(n, t) for n, t in RESULT_COLUMNS]
    return pa.schema(fields)


class ResultsTable:
    """Append rows to, and read rows from, ``DIR/results.parquet/``.

    Args:
        folder: The study's folder (created if missing).
        factors: (name, numeric) per factor, for the schema of new rows.
        flush_rows: Write a part file once this many rows wait...
        flush_seconds: ...or once the oldest waiting row is this old [s].
    """

    def __init__(self, folder: str | Path, factors: list[tuple[str, bool]] | None = None,
                 flush_rows: int = 50, flush_seconds: float = 2.0):
        self.folder = Path(folder)
        self.path = self.folder / TABLE_NAME
        self.schema = schema(factors or [])
        self.flush_rows, self.flush_seconds = flush_rows, flush_seconds
        self._buffer: list[dict[str, Any]] = []
        self._since = 0.0

    # ------------------------------------------------------------ writing
    def append(self, row: dict[str, Any]) -> None:
        """Queue one row; it is on disk after the next :meth:`flush` (automatic by size and age)."""
        if not self._buffer:
            self._since = time.monotonic()
        self._buffer.append(row)
        if len(self._buffer) >= self.flush_rows or time.monotonic() - self._since >= self.flush_seconds:
            self.flush()

    def flush(self) -> Path | None:
        """Write the queued rows as one new part file (temporary name, then renamed). Returns it."""
        if not self._buffer:
            return None
        table = pa.Table.from_pylist(self._buffer, schema=self.schema)
        part = self._write(table)
        self._buffer = []
        return part

    def _write(self, table: pa.Table, prefix: str = "part") -> Path:
        self.path.mkdir(parents=True, exist_ok=True)
        name = f"{prefix}-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path / name)
        return self.path / name

    def parts(self) -> list[Path]:
        """The part files, oldest first.

        Raises:
            InputError: ``results.parquet`` is not a folder (a plain file, a symbolic link), or a part is
                not a plain file.
        """
        if self.path.is_symlink() or (self.path.exists() and not self.path.is_dir()):
            raise InputError(f"{self.path}: not the folder of parquet parts a study's results are (move it away "
                             "to start the table afresh)")
        if not self.path.is_dir():
            return []
        parts = sorted(self.path.glob("*.parquet"))
        bad = [p.name for p in parts if p.is_symlink() or not p.is_file()]
        if bad:
            raise InputError(f"{self.path}: {name_list(bad)} not plain files (a study's parts are written by cooppin)")
        return parts

    def _read(self, part: Path, columns: list[str] | None = None) -> pa.Table:
        """One part file, once it is parquet with the identity columns (one line naming it, else)."""
        try:
            table = pq.read_table(part, columns=columns)
        except (pa.ArrowException, OSError) as exc:
            raise InputError(f"{part}: not a parquet part written by cooppin ({type(exc).__name__}: "
                             f"{one_line(str(exc))}); move it away to resume without its rows") from None
        missing = [name for name, _ in BASE_COLUMNS if name not in table.column_names and
                   (columns is None or name in columns)]
        if missing:
            raise InputError(f"{part}: a parquet file without the column(s) {name_list(missing)}: not a part of "
                             "a study's results")
        return table

    def compact(self) -> None:
        """Merge every part into one file (rows deduplicated by point id, sorted by point)."""
        parts = self.parts()
        if len(parts) <= 1:
            return
        self._write(self.read_all(), prefix="compact")
        for p in parts:
            p.unlink(missing_ok=True)
        for tmp in self.path.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    # ------------------------------------------------------------ reading
    def read_all(self) -> pa.Table:
        """Every stored row, the last one per point id, sorted by ``point``."""
        parts = self.parts()
        tables = [self._read(p) for p in parts]
        if not tables:
            return self.schema.empty_table()
        try:
            table = pa.concat_tables(tables, promote_options="permissive")
        except pa.ArrowException as exc:
            raise InputError(f"{self.path}: its parts do not make one table ({one_line(str(exc))})") from None
        ids = table.column("point_id").to_pylist()
        last = {pid: i for i, pid in enumerate(ids)}
        if len(last) < len(ids):
            table = table.take(sorted(last.values()))
        return table.sort_by("point")

    def rows(self) -> dict[str, dict[str, Any]]:
        """Point id -> stored row (a dict)."""
        return {row["point_id"]: row for row in self.read_all().to_pylist()}

    def done_ids(self) -> set[str]:
        """Ids of the points that have a row."""
        if not self.parts():
            return set()
        tables = [self._read(p, columns=["point_id"]) for p in self.parts()]
        return {pid for t in tables for pid in t.column("point_id").to_pylist()}


def study_table(folder: str | Path) -> pa.Table:
    """The results of the study last run in ``folder``, in its point order.

    Rows are matched to the points of ``folder/study.json`` by id: the identity
    and factor columns come from the study, the outcome columns from the stored
    rows. Points without a row yet are left out; rows of other studies run in
    the same folder are ignored.

    Args:
        folder: The study's folder.
    """
    study = read_study(folder)
    factors = [(f["name"], f["numeric"]) for f in study["spec"]["factors"]]
    stored = ResultsTable(folder, factors).rows()
    out = []
    for p in study["points"]:
        row = stored.get(p["point_id"])
        if row is None:
            continue
        merged = {"point": p["index"], "sample": p["sample"], "point_id": p["point_id"],
                  "controller": p["controller"]}
        for name, numeric in factors:
            merged[name] = factor_cell(p["values"][name], numeric)
        merged.update({name: row.get(name) for name, _ in RESULT_COLUMNS})
        out.append(merged)
    return pa.Table.from_pylist(out, schema=schema(factors))


def load_results(folder: str | Path) -> Any:
    """:func:`study_table` as a pandas DataFrame (needs pandas: ``pip install 'cooppin[pandas]'``).

    Args:
        folder: The study's folder.
    """
    return study_table(folder).to_pandas()
