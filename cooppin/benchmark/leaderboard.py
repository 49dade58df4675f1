"""The leaderboard: ``DIR/leaderboard.md`` and ``DIR/leaderboard.html``, from one list of tables.

The page states the ranking rule (:data:`~cooppin.benchmark.ranking.RULE`), then the overall
table (a row per controller: place, score, failures, and per condition its mean rank over the
scenarios), then per scenario a table of ISE, of internal-force RMS and of the peak torque against
the URDF limits (a row per controller, a column per condition). Every cell of a run made now links
to its run record folder (relative to ``DIR``); a cell from the cached baseline table says
``cached`` (its record is on the machine that made the table; ``--baselines run`` makes it here).
A failed run is shown as ``FAILED (status ...)``, never as a number.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cooppin.benchmark.ranking import RULE, failed

if TYPE_CHECKING:
    from cooppin.benchmark.run import BenchmarkResult

#: The per-scenario tables: (metric column, title).
TABLES = (("ISE", "ISE (101) [m^2 s]"), ("force_rms", "internal force: RMS |F_I - F_Id| [N]"),
          ("tau_peak_ratio", "peak torque / URDF effort limit"))


@dataclass(frozen=True)
class Cell:
    """One cell of a table.

    Attributes:
        text: What it shows.
        href: The link (a run record folder relative to DIR), or None.
        failure: A failed run (shown as one).
    """

    text: str
    href: str | None = None
    failure: bool = False


Table = tuple[str, list[str], list[list[Cell]]]


def _number(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, (int, float)) and math.isfinite(value) else "n/a"


def run_cell(row: dict[str, Any] | None, metric: str, rank: int | None = None) -> Cell:
    """The cell of one run: its ``metric`` (and rank), or the failure; linked to its record when run now.

    Args:
        row: The run's result row (None: not run).
        metric: The metric column to show.
        rank: Its rank in the cell, shown after the value.
    """
    if row is None:
        return Cell("FAILED (not run)", failure=True)
    href = row.get("record") if row.get("source") == "run" else None
    cached = " (cached)" if row.get("source") == "cached" else ""
    if failed(row):
        at = row.get("t_stop")
        when = f" at {at:.3g} s" if isinstance(at, float) and math.isfinite(at) else ""
        return Cell(f"FAILED ({row.get('status')}{when}){cached}", href, True)
    shown = _number(row.get(metric)) + ("" if rank is None else f" (#{rank})")
    return Cell(shown + cached, href)


def tables(result: BenchmarkResult) -> list[Table]:
    """The leaderboard's tables: the overall one, then three per scenario.

    Args:
        result: A finished benchmark.
    """
    suite = result.suite
    conditions = [c.name for c in suite.conditions]
    labels = {r["controller"]: r["label"] for r in result.rows}
    overall: list[list[Cell]] = []
    for s in result.standings:
        per = []
        for cond in conditions:
            ranks = [r for (_, c), r in s.ranks.items() if c == cond]
            per.append(Cell(f"{sum(ranks) / len(ranks):.2f}" if ranks else "n/a"))
        overall.append([Cell(str(s.place)), Cell(labels.get(s.controller, s.controller)), Cell(f"{s.score:.2f}"),
                        Cell(str(s.failures), failure=s.failures > 0), *per])
    out: list[Table] = [("Overall (mean rank per condition over the scenarios)",
                         ["place", "controller", "score", "failures", *conditions], overall)]
    by_key = {(r["scenario"], r["condition"], r["controller"]): r for r in result.rows}
    for sc in suite.scenarios:
        for metric, title in TABLES:
            rows = []
            for s in result.standings:
                cells = [run_cell(by_key.get((sc.name, cond, s.controller)), metric,
                                  s.ranks.get((sc.name, cond)) if metric == "ISE" else None) for cond in conditions]
                rows.append([Cell(labels.get(s.controller, s.controller)), *cells])
            out.append((f"{sc.name}: {title}", ["controller", *conditions], rows))
    return out


def _preamble(result: BenchmarkResult) -> list[str]:
    """The lines above the tables: suite, conditions, the rule, what ran, what was cached, the cost."""
    suite = result.suite
    lines = [f"Suite `{suite.name}`: {suite.description}", "",
             "Conditions: " + "; ".join(f"`{c.name}`: {c.description}" for c in suite.conditions) + ".", "",
             f"**Ranking rule.** {RULE}", "",
             f"Run now: {', '.join(result.ran) or 'none'}; wall time {result.wall_s:.1f} s."]
    if result.cached is not None:
        made = ", ".join(f"{k} {v}" for k, v in result.cached.items() if k in ("commit", "date", "cooppin"))
        lines.append(f"The baselines' rows are cached ({made}); `--baselines run` runs them here, with records.")
    return lines


def _md_cell(cell: Cell) -> str:
    text = f"**{cell.text}**" if cell.failure else cell.text
    return f"[{text}]({cell.href})" if cell.href else text


def markdown(result: BenchmarkResult, figures: list[str]) -> str:
    """The leaderboard as markdown.

    Args:
        result: A finished benchmark.
        figures: Figure files relative to DIR, shown after the tables.
    """
    lines = [f"# Benchmark leaderboard: suite {result.suite.name}", "", *_preamble(result)]
    for title, header, rows in tables(result):
        lines += ["", f"## {title}", "", "| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
        lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _html_cell(cell: Cell, tag: str = "td") -> str:
    text = html.escape(cell.text)
    if cell.failure:
        text = f'<strong class="failed">{text}</strong>'
    if cell.href:
        text = f'<a href="{html.escape(cell.href)}">{text}</a>'
    return f"<{tag}>{text}</{tag}>"


def html_page(result: BenchmarkResult, figures: list[str]) -> str:
    """The leaderboard as one HTML page (no script, no external file but the figures).

    Args:
        result: A finished benchmark.
        figures: Figure files relative to DIR, shown after the tables.
    """
    title = f"Benchmark leaderboard: suite {result.suite.name}"
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">', f"<title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
             "td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}.failed{color:#b00}</style>",
             "</head><body>", f"<h1>{html.escape(title)}</h1>"]
    for line in _preamble(result):
        if line:
            parts.append(f"<p>{html.escape(line.replace('**', '').replace('`', ''))}</p>")
    for name, header, rows in tables(result):
        parts += [f"<h2>{html.escape(name)}</h2>", "<table>",
                  "<tr>" + "".join(_html_cell(Cell(h), "th") for h in header) + "</tr>"]
        parts += ["<tr>" + "".join(_html_cell(c) for c in row) + "</tr>" for row in rows]
        parts.append("</table>")
    parts += [f'<p><img src="{html.escape(f)}" alt="{html.escape(Path(f).stem)}" style="max-width:100%"></p>'
              for f in figures]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_leaderboard(result: BenchmarkResult) -> dict[str, Path]:
    """Write ``leaderboard.md`` and ``leaderboard.html`` into the benchmark's folder.

    Args:
        result: A finished benchmark (its ``outputs`` may name figures, shown on the page).
    """
    folder = result.folder
    figures = [p.relative_to(folder).as_posix() for k, p in result.outputs.items() if k.startswith("figure")]
    md = folder / "leaderboard.md"
    md.write_text(markdown(result, figures))
    page = folder / "leaderboard.html"
    page.write_text(html_page(result, figures))
    return {"markdown": md, "html": page}
