"""The benchmark's results table: ``DIR/results.parquet``, and the cached baseline table the package ships.

One row per (scenario, condition, controller). Columns: ``suite``, ``scenario``, ``condition``,
``controller`` (its name as the sweep runs it), ``label`` (as the leaderboard shows it),
``source`` (``run``: run by this benchmark; ``cached``: read from the cached baseline table),
``point_id`` (the sweep's id of the resolved run), ``status`` (``ok``, ``diverged``, ``stopped``,
``error``), ``reason``, ``t_stop`` [s], the metrics of :mod:`cooppin.benchmark.metrics`,
``wall_time_s`` [s] and ``record`` (the run record's folder relative to DIR, or null).

The cached table (``sweeps/benchmark/baselines-SUITE.csv``, written by
``scripts/benchmark_baselines.py``) is CSV with the same columns but ``source``, after ``#`` lines
that give the suite, the cooppin version, the git commit and the date it was made from. Floats are
written with ``repr``, so they read back bit for bit.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from cooppin.benchmark.metrics import METRICS
from cooppin.errors import InputError

#: Text columns, in table order (before the numbers).
TEXT_COLUMNS = ("suite", "scenario", "condition", "controller", "label", "source", "point_id", "status", "reason")
#: Number columns, in table order.
NUMBER_COLUMNS = ("t_stop", *METRICS, "wall_time_s")
#: Every column, in table order.
COLUMNS = (*TEXT_COLUMNS, *NUMBER_COLUMNS, "record")
#: Columns of the cached table (``source`` is ``cached`` for every row read from it).
CACHE_COLUMNS = tuple(c for c in COLUMNS if c != "source")


def write_results(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Write ``rows`` as one parquet file at ``path`` (columns explained at the top of this module).

    Args:
        rows: Result rows.
        path: The file to write (replaced whole: written beside it, then renamed).
    """
    import os

    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [pa.field(c, pa.string()) for c in TEXT_COLUMNS] + [pa.field(c, pa.float64()) for c in NUMBER_COLUMNS]
    fields.append(pa.field("record", pa.string()))
    table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows], schema=pa.schema(fields))
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_results(path: Path) -> list[dict[str, Any]]:
    """The rows of a ``results.parquet`` written by :func:`write_results`.

    Args:
        path: The file.
    """
    import pyarrow.parquet as pq

    rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    return rows


def cache_text(rows: Iterable[dict[str, Any]], header: dict[str, str]) -> str:
    """The cached table's text: ``# key: value`` lines, then CSV.

    Args:
        rows: Result rows (their ``source`` column is left out).
        header: What made the table (``suite``, ``cooppin``, ``commit``, ``date``, ...).
    """
    out = io.StringIO()
    out.write("# cooppin benchmark: cached baseline results (regenerate: python scripts/benchmark_baselines.py)\n")
    for key, value in header.items():
        out.write(f"# {key}: {' '.join(str(value).split())}\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CACHE_COLUMNS)
    for r in rows:
        writer.writerow([_cell(r.get(c)) for c in CACHE_COLUMNS])
    return out.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_cache(path: Path) -> tuple[dict[str, str], list[dict[str, Any]]]:
    """The header and the rows of a cached baseline table (``source`` = ``cached``).

    Args:
        path: The CSV file.

    Raises:
        InputError: Not a table :func:`cache_text` writes (one line).
    """
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the cached baselines: {exc}") from None
    header: dict[str, str] = {}
    body = []
    for line in lines:
        if line.startswith("#"):
            key, _, value = line[1:].partition(":")
            header[key.strip()] = value.strip()
        else:
            body.append(line)
    reader = csv.DictReader(body)
    if tuple(reader.fieldnames or ()) != CACHE_COLUMNS:
        raise InputError(f"{path}: not a cached baseline table (columns {reader.fieldnames})")
    rows = []
    for raw in reader:
        row: dict[str, Any] = {c: raw[c] for c in TEXT_COLUMNS if c != "source"}
        try:
            row.update({c: float(raw[c]) if raw[c] != "" else math.nan for c in NUMBER_COLUMNS})
        except ValueError as exc:
            raise InputError(f"{path}: line {reader.line_num}: {exc}") from None
        row["source"] = "cached"
        row["record"] = raw["record"] or None
        rows.append(row)
    return header, rows
