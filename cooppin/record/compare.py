"""Run records side by side: what each run measured, and every setting in which they differ."""

from __future__ import annotations

from collections.abc import Sequence

from cooppin.record.record import Record

#: Entries always listed, in this order (the rest only where the runs differ, unless asked for).
MAIN = ("status", "metrics.ISE", "metrics.IAE", "metrics.ITAE", "controller.name", "plant.name", "integrator.method",
        "control.rate_hz", "duration_s", "wall_time_s", "max_constraint_violation.position")
#: Entries that differ from run to run by nature; never marked as a difference.
VOLATILE = ("wall_time_s", "command", "versions.", "scenario_file")


def _flat(value, prefix: str, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(v, f"{prefix}{k}.", out)
    elif isinstance(value, list) and value and any(isinstance(v, (dict, list)) for v in value):
        for i, v in enumerate(value, start=1):
            _flat(v, f"{prefix}{i}.", out)
    else:
        out[prefix[:-1]] = value


def _entries(record: Record) -> dict:
    out: dict = {}
    summary = {k: v for k, v in record.summary.items() if k not in ("system",)}
    if isinstance(summary.get("controller"), dict):  # gains under a short name
        summary["controller"] = {k: v for k, v in summary["controller"].items() if k != "class"}
    _flat(summary, "", out)
    return out


def compare(records: Sequence[Record], names: Sequence[str] | None = None, everything: bool = False) -> dict:
    """The comparison as ``{"runs": [...], "rows": [{"key", "values", "differs"}]}``.

    The main entries (:data:`MAIN`) come first; then, in record order, every
    entry whose value is not the same in all runs (all entries with ``everything``).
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


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_cell(v) for v in value) + "]" if len(value) <= 6 else f"[{len(value)} values]"
    return "-" if value is None else str(value)


def format_comparison(table: dict, width: int = 32) -> str:
    """A plain-text table: one column per run, ``*`` before each entry that differs."""
    runs = table["runs"]
    key_w = max([len("entry")] + [len(r["key"]) for r in table["rows"]]) + 2
    cols = [min(width, max(len(n), *(len(_cell(r["values"][i])) for r in table["rows"]))) for i, n in
            enumerate(runs)] if table["rows"] else [len(n) for n in runs]
    lines = ["  " + "entry".ljust(key_w) + "  ".join(n[-w:].ljust(w) for n, w in zip(runs, cols))]
    lines.append("-" * len(lines[0]))
    for r in table["rows"]:
        mark = "* " if r["differs"] else "  "
        cells = [_cell(v)[:w].ljust(w) for v, w in zip(r["values"], cols)]
        lines.append(mark + r["key"].ljust(key_w) + "  ".join(cells))
    lines.append("* differs between the runs")
    return "\n".join(lines)
