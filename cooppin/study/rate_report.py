"""The control-rate study's outputs: the stability table, ``rate.csv``, ``rate.md`` and ``rate.png``.

:mod:`cooppin.study.rate` runs the study and collects its rows; this module
turns them into the table of where each controller becomes stable, the CSV
files, the markdown summary and the figure.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.sim.digital import NOISE_PRESET
from cooppin.study.plotting import axes_grid, controller_colour, fmt_value
from cooppin.study.spec import StudySpec

#: The two keys the spec's grid varies.
RATE_KEY, NOISE_KEY = "control.rate_hz", "control.noise"
#: The metrics of the table and the figure: (column, label with unit).
METRIC_LABELS: tuple[tuple[str, str], ...] = (
    ("ISE", "ISE (101) [m^2 s]"), ("IAE", "IAE (102) [m s]"), ("ITAE", "ITAE (103) [m s^2]"),
    ("peak_tau", "peak |tau| [N m]"), ("peak_force_error", "peak |F_I - F_Id| [N]"))
METRICS = tuple(name for name, _ in METRIC_LABELS)
#: Columns of ``rate.csv``.
CSV_COLUMNS = ("case", "controller", "noise", "rate_hz", "status", "reason", "t_stop", *METRICS,
               *(f"{m}_continuous" for m in METRICS), "wall_time_s", "point_id")
#: Columns of ``rate_stability.csv``.
STABILITY_COLUMNS = ("case", "controller", "noise", "stable_from_hz", "highest_unstable_hz", "lowest_run_hz",
                     "theory_force_loop_hz", "force_loop")


def metric_cells(row: dict[str, Any] | None) -> dict[str, Any]:
    """The metrics of a row as floats (NaN where the row or its value is missing)."""
    return {m: (math.nan if row is None or row.get(m) is None else float(row[m])) for m in METRICS}


def stability(rows: Sequence[dict[str, Any]]) -> tuple[float | None, float | None]:
    """(stable from, highest unstable) [Hz] of one (case, controller, noise) from its sampled rows.

    "Stable from" is the lowest rate at which the run is ``ok`` and every higher
    rate run is ``ok`` too (None when the highest is not); "highest unstable"
    the highest rate whose run is not ``ok`` (None when every run is). Refused
    pairs (not run) are left out.
    """
    run = sorted((r for r in rows if r["status"] != "refused" and r["rate_hz"] > 0), key=lambda r: r["rate_hz"])
    bad = [r["rate_hz"] for r in run if r["status"] != "ok"]
    highest_bad = max(bad) if bad else None
    above = [r["rate_hz"] for r in run if highest_bad is None or r["rate_hz"] > highest_bad]
    return (min(above) if above else None), highest_bad


def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(v) if isinstance(v, float) else v


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> Path:
    """Write ``rows`` as a CSV file of ``columns`` at ``path`` and return the path."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_csv_value(row.get(c)) for c in columns])
    return path


def _hz(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _status(row: dict[str, Any]) -> str:
    if row["status"] in ("stopped", "diverged") and math.isfinite(row["t_stop"]):
        return f"{row['status']} at {row['t_stop']:.3g} s"
    return str(row["status"])


def markdown_summary(spec: StudySpec, rows: list[dict[str, Any]], stab: list[dict[str, Any]], cases: Sequence[str],
                     figure: Path | None, wall_s: float) -> str:
    """``rate.md``: the settings, where each controller becomes stable, and every run.

    Args:
        spec: The study spec (its settings).
        rows: The rows of ``rate.csv``.
        stab: The rows of ``rate_stability.csv``.
        cases: The cases run.
        figure: ``rate.png`` (None: not drawn).
        wall_s: The study's wall time [s].
    """
    control = {k.removeprefix("control."): v for k, v in spec.overrides.items()
               if k.startswith("control.") and k not in (RATE_KEY, NOISE_KEY)}
    lines = ["# The control-rate study", "",
             f"Scenario `{Path(spec.scenario).name}`, cases {', '.join(cases)}, plant `{spec.plant}`, "
             f"{spec.duration:g} s per run; controllers {', '.join(spec.controllers)}. Every sampled run: "
             + ", ".join(f"`{k} = {v!r}`" for k, v in control.items())
             + ". Noise on: the preset " + ", ".join(f"`{k} = {v!r}`" for k, v in NOISE_PRESET.items())
             + ". The continuous reference is the same run without the `control` options. "
             f"A finished run whose max ||e_o|| exceeds {spec.diverge_error:g} counts as diverged. "
             f"Wall time {wall_s:.0f} s.", "",
             "## Where each controller goes unstable", "",
             "Stable from: the lowest rate whose run is `ok` with every faster one `ok` too; highest unstable: "
             "the fastest rate whose run is not. Theory: the lowest stable rate of the sampled internal-force "
             "loop alone (`cooppin.theory.sampled`, the loop in the last column); the motion loop may need more.",
             "", "| case | controller | noise | stable from [Hz] | highest unstable [Hz] | lowest rate run [Hz] "
             "| force loop, theory [Hz] | force loop |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in stab:
        lines.append(f"| {s['case']} | {s['controller']} | {s['noise']} | {_hz(s['stable_from_hz'])} | "
                     f"{_hz(s['highest_unstable_hz'])} | {_hz(s['lowest_run_hz'])} | "
                     f"{_hz(s['theory_force_loop_hz'])} | {s['force_loop']} |")
    refused = sorted({r["reason"] for r in rows if r["status"] == "refused"})
    if refused:
        lines += ["", "Refused (not run): " + "; ".join(refused) + "."]
    lines += ["", "## Every run", "", "Rate 0 is the continuous reference.", "",
              "| case | controller | noise | rate [Hz] | status | ISE | IAE | ITAE | peak tau [N m] "
              "| peak F_I error [N] |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        rate = "continuous" if r["rate_hz"] == 0 else _hz(r["rate_hz"])
        partial = r["status"] == "stopped"  # its integrals cover its start only
        lines.append(f"| {r['case']} | {r['controller']} | {r['noise']} | {rate} | {_status(r)} | "
                     + " | ".join(fmt_value(r[m]) + (" (partial)" if partial and m in ("ISE", "IAE", "ITAE")
                                                and isinstance(r[m], float) and math.isfinite(r[m]) else "")
                                  for m in METRICS) + " |")
    if figure is not None:
        lines += ["", f"![metrics against the control rate]({figure.name})"]
    return "\n".join(lines) + "\n"


def rate_figure(rows: list[dict[str, Any]], stab: list[dict[str, Any]], cases: Sequence[str],
                controllers: Sequence[str], path: Path) -> Path:
    """Each metric against the rate (log-log), one column per case; see :mod:`cooppin.study.rate`.

    One colour per controller, solid without noise and dashed with; a failed
    run is an x near the top of the panel at its rate; the continuous value a
    thin horizontal line; each controller's "stable from" rate a dotted
    vertical line.

    Args:
        rows: The rows of ``rate.csv``.
        stab: The rows of ``rate_stability.csv``.
        cases: The cases, one column each.
        controllers: The controllers, one colour each.
        path: The PNG to write.
    """
    from cooppin.viz.figures import require_matplotlib, save_figure

    require_matplotlib()
    fig, axes = axes_grid(len(METRIC_LABELS), len(cases), width=5.2 * len(cases) + 1.0, height=13.0)
    rates = sorted({r["rate_hz"] for r in rows if r["rate_hz"] > 0})
    noises = sorted({r["noise"] for r in rows if r["rate_hz"] > 0}, key=lambda n: n == "on")
    for j, case in enumerate(cases):
        for i, (metric, label) in enumerate(METRIC_LABELS):
            ax = axes[i, j]
            for k, c in enumerate(controllers):
                _draw_controller(ax, rows, stab, case, metric, c, k, noises)
            _style_panel(ax, rows, case, metric, rates)
            ax.set_ylabel(label, fontsize=8)
            if i == 0:
                ax.set_title(f"case {case}", fontsize=10)
            if i == len(METRIC_LABELS) - 1:
                ax.set_xlabel("control rate [Hz]", fontsize=8)
    fig.legend(handles=_legend_handles(controllers), loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle("Metrics against the control rate (delay and force law as in rate.md)", fontsize=11)
    return save_figure(fig, path)


def _draw_controller(ax: Any, rows: list[dict[str, Any]], stab: list[dict[str, Any]], case: str, metric: str,
                     c: str, k: int, noises: list[str]) -> None:
    """One controller's curves in one panel: the continuous line, each noise's curve, failures, "stable from"."""
    colour = controller_colour(c, k)
    mine = [r for r in rows if r["case"] == case and r["controller"] == c]
    ref = next((r for r in mine if r["rate_hz"] == 0), None)
    if ref is not None and ref["status"] == "ok" and ref[metric] > 0:
        ax.axhline(ref[metric], color=colour, lw=0.7, alpha=0.8)
    for n, noise in enumerate(noises):
        pts = sorted((r for r in mine if r["noise"] == noise and r["rate_hz"] > 0
                      and r["status"] != "refused"), key=lambda r: r["rate_hz"])
        x = np.array([r["rate_hz"] for r in pts])
        y = np.array([r[metric] if r["status"] == "ok" and r[metric] > 0 else np.nan for r in pts])
        style = "-" if noise == "off" else "--"
        ax.plot(x, y, style, marker="o", ms=3, color=colour, lw=1.3)
        bad = x[[r["status"] != "ok" for r in pts]] if pts else x
        if bad.size:
            level = 0.96 - 0.05 * (k * len(noises) + n)  # one height per (controller, noise)
            ax.plot(bad, np.full(bad.size, level), "x", color=colour, ms=6 if noise == "off" else 4,
                    mew=1.5 if noise == "off" else 1.0, transform=ax.get_xaxis_transform(), clip_on=False)
        s = next((s for s in stab if s["case"] == case and s["controller"] == c and s["noise"] == noise), None)
        if s is not None and s["stable_from_hz"] is not None:
            ax.axvline(s["stable_from_hz"], color=colour, ls=":", lw=1.2 if noise == "off" else 0.8,
                       alpha=0.9 if noise == "off" else 0.6)


def _style_panel(ax: Any, rows: list[dict[str, Any]], case: str, metric: str, rates: list[float]) -> None:
    """A panel's scales, ticks and grid."""
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    finite = [r[metric] for r in rows if r["case"] == case and r["status"] == "ok" and r[metric] > 0]
    if finite:
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(NullFormatter())
    if rates:
        ax.set_xticks(rates, [f"{r / 1000:g}k" if r >= 1000 else f"{r:g}" for r in rates], fontsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlim(rates[0] / 1.25, rates[-1] * 1.25)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(True, alpha=0.3, which="major")


def _legend_handles(controllers: Sequence[str]) -> list[Any]:
    """The figure's legend: a colour per controller, then what the line styles and marks mean."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=controller_colour(c, k), lw=1.5, label=c) for k, c in enumerate(controllers)]
    handles += [Line2D([], [], color="k", ls="-", lw=1.3, label="exact sensors"),
                Line2D([], [], color="k", ls="--", lw=1.3, label="noise preset"),
                Line2D([], [], color="k", ls="none", marker="x", label="stopped or diverged"),
                Line2D([], [], color="k", lw=0.7, label="continuous"),
                Line2D([], [], color="k", ls=":", lw=1.2, label="stable from")]
    return handles


# ---------------------------------------------------------------- the study
