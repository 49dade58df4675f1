"""Run records side by side: what each run measured, and every setting in which they differ.

:func:`compare_records` is the Python form (rows ready for ``pandas.DataFrame``);
``cooppin compare`` prints :func:`format_comparison` of :func:`compare`. Metrics of a run that
stopped early cover its start only: they are marked partial (``metrics_partial``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cooppin.record.record import Record, load_record

#: Entries always listed, in this order (the rest only where the runs differ, unless asked for).
MAIN = ("status", "metrics.ISE", "metrics.IAE", "metrics.ITAE", "metrics_partial", "controller.name", "plant.name",
        "integrator.method",
        "control.rate_hz", "duration_s", "wall_time_s", "max_constraint_violation.position")
#: Entries that differ from run to run by nature; never marked as a difference.
VOLATILE = ("wall_time_s", "command", "versions.", "scenario_file")


def _flat(value: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(v, f"{prefix}{k}.", out)
    elif isinstance(value, list) and value and any(isinstance(v, (dict, list)) for v in value):
        for i, v in enumerate(value, start=1):
            _flat(v, f"{prefix}{i}.", out)
    else:
        out[prefix[:-1]] = value


def _entries(record: Record) -> dict[str, Any]:
    out: dict[str, Any] = {}
    summary = {k: v for k, v in record.summary.items() if k not in ("system",)}
    if isinstance(summary.get("controller"), dict):  # gains under a short name
        summary["controller"] = {k: v for k, v in summary["controller"].items() if k != "class"}
    _flat(summary, "", out)
    return out


def compare(records: Sequence[Record], names: Sequence[str] | None = None,
            everything: bool = False) -> dict[str, Any]:
    """The comparison as ``{"runs": [...], "rows": [{"key", "values", "differs"}]}``.

    The main entries (:data:`MAIN`) come first; then, in record order, every
    entry whose value is not the same in all runs (all entries with ``everything``).

    Args:
        records: The records read back.
        names: A column name per record (None: their folders).
        everything: List every entry, not only the main ones and those that differ.
    """
    names = list(names) if names is not None else [str(r.path) for r in records]
    flats = [_entries(r) for r in records]
    keys = list(MAIN) + [k for f in flats for k in f if k not in MAIN]
    rows, seen = [], set()
    for key in keys:
        if key in seen:
            continue
        seen.add(key)
        values = [f.get(key) for f in flats]
        differs = any(v != values[0] for v in values[1:]) and not key.startswith(VOLATILE)
        if key in MAIN or differs or everything:
            rows.append({"key": key, "values": values, "differs": differs})
    return {"runs": names, "rows": rows}


def compare_records(records: Sequence[Record | str | Path], names: Sequence[str] | None = None,
                    everything: bool = False) -> list[dict[str, Any]]:
    """Run records side by side, one row per entry: ``{"entry", "differs", <run name>: value, ...}``.

    ``pandas.DataFrame(compare_records(...)).set_index("entry")`` is the table ``cooppin compare``
    prints. The main entries come first (the metrics, ``metrics_partial``, the controller, plant,
    integrator...), then every entry whose value differs between the runs (all with ``everything``).

    Args:
        records: Run records, or their folders (read with :func:`~cooppin.record.load_record`).
        names: Column names (default: each record's folder; repeated names get ``#2``, ``#3``).
        everything: List every entry, not only the main ones and those that differ.
    """
    loaded = [r if isinstance(r, Record) else load_record(r) for r in records]
    given = list(names) if names is not None else [Path(str(r.path)).name or str(r.path) for r in loaded]
    unique: list[str] = []
    for name in given:
        label, k = name, 1
        while label in unique or label in ("entry", "differs"):
            k += 1
            label = f"{name} #{k}"
        unique.append(label)
    table = compare(loaded, names=unique, everything=everything)
    return [{"entry": r["key"], "differs": r["differs"], **dict(zip(unique, r["values"]))} for r in table["rows"]]


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_cell(v) for v in value) + "]" if len(value) <= 6 else f"[{len(value)} values]"
    return "-" if value is None else str(value)


def format_comparison(table: dict[str, Any]) -> str:
    """A plain-text table: one column per run, ``*`` before each entry that differs; cells are never cut.

    A partial run's metrics (``metrics_partial``: it stopped early) are marked ``(partial)``.
    """
    runs = table["runs"]
    partial = next((r["values"] for r in table["rows"] if r["key"] == "metrics_partial"), [False] * len(runs))

    def cell(key: str, value: Any, i: int) -> str:
        text = _cell(value)
        return f"{text} (partial)" if key.startswith("metrics.") and partial[i] and value is not None else text

    cells = [[cell(r["key"], v, i) for i, v in enumerate(r["values"])] for r in table["rows"]]
    key_w = max([len("entry")] + [len(r["key"]) for r in table["rows"]]) + 2
    cols = [max([len(n)] + [len(row[i]) for row in cells]) for i, n in enumerate(runs)]
    lines = ["  " + "entry".ljust(key_w) + "  ".join(n.ljust(w) for n, w in zip(runs, cols))]
    lines.append("-" * len(lines[0]))
    for r, row in zip(table["rows"], cells):
        mark = "* " if r["differs"] else "  "
        lines.append((mark + r["key"].ljust(key_w) + "  ".join(c.ljust(w) for c, w in zip(row, cols))).rstrip())
    lines.append("* differs between the runs")
    if any(partial):
        lines.append("(partial): the run stopped early; its metrics cover only its start")
    return "\n".join(lines)
