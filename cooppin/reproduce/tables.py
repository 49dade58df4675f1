"""Tables 1 and 2 of a case: rows, markdown and csv."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.reproduce.paper import (
    LABELS,
    METRICS,
    PAPER_COUNT,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE2_CASE,
    SCENARIO_KEYS,
)
from cooppin.reproduce.run import CaseResult


def fmt(value: float | None, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, ``-`` when absent or not finite.

    Args:
        value: The number, or None.
        digits: Significant digits.
    """
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def _md_cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table of ``header`` and ``rows`` (each cell escaped for markdown).

    Args:
        header: The column names.
        rows: The rows, a cell per column.
    """
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _shape(shape: tuple[int, ...]) -> str:
    return "x".join(map(str, shape)) if shape else "scalar"


def table1_rows(result: CaseResult) -> list[dict[str, Any]]:
    """Table 1 as rows (one per controller): the paper's parameters beside ours.

    Args:
        result: The case's runs.
    """
    rows = []
    for pc in result.parameters:
        paper = PAPER_TABLE1.get(pc.controller, ())
        keys = SCENARIO_KEYS.get(pc.controller, {})
        paper_names = [keys.get(name, name) for name, _ in paper]  # ours are named by the scenario's keys
        ours = list(pc.shapes)
        rows.append({
            "case": result.case,
            "controller": pc.controller,
            "status": pc.status,
            "paper_parameters": "; ".join((name if s is None else f"{name} [{s}]")
                                          + (f" ({keys[name]})" if name in keys else "") for name, s in paper),
            "paper_count": PAPER_COUNT.get(pc.controller, ""),
            "our_parameters": "; ".join(f"{name} [{_shape(s)}]" for name, s in pc.shapes.items()),
            "our_count": "" if pc.count is None else pc.count,
            "our_count_paper_names": "" if pc.count is None else sum(
                int(np.prod(s)) for name, s in pc.shapes.items() if name in paper_names),
            "missing_from_ours": "" if pc.count is None else "; ".join(n for n in paper_names if n not in ours),
            "extra_in_ours": "" if pc.count is None else "; ".join(n for n in ours if n not in paper_names),
        })
    return rows


def table2_rows(result: CaseResult) -> list[dict[str, Any]]:
    """Table 2 as rows: our ISE, IAE, ITAE, the paper's (Case 2 only) and the ratios ours/paper.

    Args:
        result: The case's runs.
    """
    rows = []
    with_paper = result.case == PAPER_TABLE2_CASE
    for run in result.runs:
        row: dict[str, Any] = {"case": result.case, "controller": run.controller, "status": run.status,
                     "duration_s": run.summary.get("duration_s", ""),
                     "logged_until_s": float(run.record.t[-1]) if run.record is not None and run.record.t.size else ""}
        paper = PAPER_TABLE2.get(run.controller, {}) if with_paper else {}
        for key in METRICS:
            ours = None if run.metrics is None else run.metrics[key]
            theirs = paper.get(key)
            row[key] = "" if ours is None else ours
            row[f"paper_{key}"] = "" if theirs is None else theirs
            row[f"ratio_{key}"] = "" if ours is None or theirs is None else ours / theirs
        rows.append(row)
    return rows


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})


def table1_markdown(result: CaseResult) -> str:
    """Table 1 for one case, as markdown.

    Args:
        result: The case's runs.
    """
    header = ["Controller", "Paper's adjustable parameters", "Paper's scalar count", "Ours (name [shape])",
              "Our scalar count", "of which the paper's names", "Paper's not in ours", "Ours not in paper's"]
    body = []
    for row in table1_rows(result):
        ours = row["our_parameters"] if row["status"] == "ok" else row["status"]
        body.append([LABELS.get(row["controller"], row["controller"]), row["paper_parameters"], row["paper_count"],
                     ours, row["our_count"] if row["our_count"] != "" else "-",
                     row["our_count_paper_names"] if row["our_count_paper_names"] != "" else "-",
                     row["missing_from_ours"] or "-", row["extra_in_ours"] or "-"])
    return (f"### Table 1 (Case {result.case}): adjustable parameters\n\n"
            + md_table(header, body) + "\n\n"
            "Ours are counted from each controller object's `parameters()`: a shape [k] is k values (a "
            "diagonal gain counts its diagonal entries). The paper's Section 5 writes the integral gains as "
            "kappa_f and K_f; its Table 1 calls them kappa_I and K_I, as we do. In the PID laws K_I is the "
            "gain of the internal-force error (35); in the CNN law (94) K_I multiplies the integral of that "
            "error.\n")


def table2_markdown(result: CaseResult) -> str:
    """Table 2 for one case, as markdown (paper's values and ratios only for Case 2).

    Args:
        result: The case's runs.
    """
    with_paper = result.case == PAPER_TABLE2_CASE
    header = ["Controller", "Status"] + [f"{k}" for k in METRICS]
    if with_paper:
        header += [f"paper {k}" for k in METRICS] + [f"{k} ours/paper" for k in METRICS]
    body = []
    for row in table2_rows(result):
        line = [LABELS.get(row["controller"], row["controller"]), row["status"]]
        line += [fmt(row[k] if row[k] != "" else None) for k in METRICS]
        if with_paper:
            line += [fmt(row[f"paper_{k}"] if row[f"paper_{k}"] != "" else None) for k in METRICS]
            line += [fmt(row[f"ratio_{k}"] if row[f"ratio_{k}"] != "" else None, 3) for k in METRICS]
        body.append(line)
    if with_paper:
        note = ("The paper's values are its Table 2, which follows the Case 2 text; it does not state the "
                "simulated duration.")
    else:
        note = ("The paper gives no performance indices for Case 1 (its Table 2 follows Case 2), so there is "
                "nothing to compare with here. For reference, its Table 2 (Case 2) reads: "
                + "; ".join(f"{LABELS[c]} ISE {fmt(v['ISE'])}, IAE {fmt(v['IAE'])}, ITAE {fmt(v['ITAE'])}"
                            for c, v in PAPER_TABLE2.items()) + ".")
    return (f"### Table 2 (Case {result.case}): performance indices (101)-(103)\n\n"
            + md_table(header, body) + "\n\n"
            "ISE = int ||e_o||^2 dt [m^2 s], IAE = int ||e_o|| dt [m s], ITAE = int t ||e_o|| dt [m s^2] "
            "(the norm mixes metres and radians, as in the paper), recomputed from each record's `e` columns "
            "by trapezoids over the logged samples. A stopped run's indices cover only the part that ran. "
            + note + "\n")


def write_tables(result: CaseResult) -> list[Path]:
    """Write ``table1`` and ``table2`` (.md and .csv) into the case folder.

    Args:
        result: The case's runs.
    """
    folder = result.folder
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "table1.md", folder / "table1.csv", folder / "table2.md", folder / "table2.csv"]
    paths[0].write_text(table1_markdown(result))
    _write_csv(paths[1], table1_rows(result))
    paths[2].write_text(table2_markdown(result))
    _write_csv(paths[3], table2_rows(result))
    return paths
