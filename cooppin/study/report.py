"""The report of a study: ``DIR/report.md`` and PNG figures in ``DIR/figures/``.

Per controller: the median, 90th percentile and worst of each metric over the
runs that finished ``ok``, and the failure rate (every other status). Per
controller and factor, where it breaks: the factor's values are split into
bins (quantile bins, or one per value of a discrete factor); in each bin the
median RMS tracking error counts a failed run as infinite. Going out from the
bin of the nominal value (1 for a scale, else the base scenario's value) in
each direction, the report names the bin from which on the median RMS error
stays above the threshold (default 1 cm), and the one from which on the
failure rate stays at or above the given share (default 25 %). In a Latin
hypercube every other factor varies too, so these are marginal effects,
averaged over the others.

These statistics read the design's rows. The global sensitivity indices
(:mod:`~cooppin.study.sensitivity`, also written to ``DIR/sensitivity.parquet``)
and the one-at-a-time curves (:mod:`~cooppin.study.oat`) are each factor's
own effect; their sections are :mod:`~cooppin.study.sensitivity_report`'s.

Figures: each metric against each factor (points, failures as crosses along
the top, the binned median as a line, the one-at-a-time curve as a dashed line
with diamonds), a heatmap per metric for a two-factor grid, the CDF of each
metric per controller (failed runs count as infinite, so a curve tops out at
1 - failure rate), the indices with their intervals and the one-at-a-time
curves relative to the nominal run.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cooppin.study.oat import oat_curves
from cooppin.study.plotting import axes_grid, controller_colour, fmt_value
from cooppin.study.rows import StudyRows
from cooppin.study.sensitivity import sensitivity_indices, write_indices
from cooppin.study.sensitivity_report import oat_figure, oat_markdown, sensitivity_figure, sensitivity_markdown
from cooppin.study.table import METRICS, factor_cell

#: Units of the metrics (ISE & co. are in the task error's units: m and rad mixed for a planar pose).
UNITS = {"ISE": "m^2 s", "IAE": "m s", "ITAE": "m s^2", "rms_error": "m", "peak_tau": "N m",
         "peak_force_error": "N", "closure_gap": "m"}
#: Quantile bins of a continuous factor.
BINS = 10


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "factor"


def _bins(x: np.ndarray, f: dict[str, Any]) -> list[tuple[float, float]]:
    """(low, high) bins of a numeric factor's values."""
    values = np.unique(x[np.isfinite(x)])
    if f["values"] is not None or values.size <= BINS:
        return [(v, v) for v in values]
    edges = np.unique(np.quantile(values, np.linspace(0.0, 1.0, BINS + 1)))
    return list(zip(edges[:-1], edges[1:]))


def _in_bin(x: np.ndarray, bins: list[tuple[float, float]], k: int) -> np.ndarray:
    lo, hi = bins[k]
    if lo == hi:
        return np.asarray(x == lo)
    return (x >= lo) & ((x < hi) if k < len(bins) - 1 else (x <= hi))


def _label(lo: float, hi: float) -> str:
    return fmt_value(lo) if lo == hi else f"{fmt_value(lo)}-{fmt_value(hi)}"


def bin_table(data: StudyRows, f: dict[str, Any], controller: str) -> list[dict[str, Any]]:
    """Per bin of factor ``f``: the range, runs, median RMS error (failures infinite) and failure share.

    Args:
        data: The study's rows.
        f: A numeric factor (a dict of ``study.json``).
        controller: The controller's name.
    """
    x = data.factor(f)
    assert x is not None  # only numeric factors are binned
    sel = data.rows(controller)
    rms = data.metric("rms_error", failed_as_inf=True)
    bins = _bins(x[sel], f)
    out = []
    for k, (lo, hi) in enumerate(bins):
        m = sel & _in_bin(x, bins, k)
        if not np.any(m):
            continue
        out.append({"low": float(lo), "high": float(hi), "n": int(m.sum()), "median_rms": float(np.median(rms[m])),
                    "failed": float(np.mean(~data.ok[m]))})
    return out


def breaking_points(bins: list[dict[str, Any]], nominal: float | None, threshold: float,
                    fail_share: float) -> dict[str, Any]:
    """Per side of the nominal bin: where the median RMS error passes ``threshold``, and where runs fail.

    Going outward from the nominal bin, a side's answer is the bin nearest to
    nominal from which *every* further bin meets the criterion (at least two
    bins, unless one is all that side has), so that one noisy bin is no answer.

    Args:
        bins: :func:`bin_table`'s bins.
        nominal: The factor's nominal value (None: start from the first bin).
        threshold: RMS tracking error that counts as broken [m].
        fail_share: Failure rate of a bin that counts as failing (0-1).
    """
    if not bins:
        return {}
    centres = [0.5 * (b["low"] + b["high"]) for b in bins]
    start = 0 if nominal is None else next((k for k, b in enumerate(bins) if b["low"] <= nominal <= b["high"]), None)
    if start is None:
        start = int(np.argmin([abs(c - nominal) for c in centres]))
    out = {"nominal_bin": bins[start]}
    criteria: dict[str, Callable[[dict[str, Any]], bool]] = {"rms": lambda b: b["median_rms"] > threshold,
                                                             "fail": lambda b: b["failed"] >= fail_share}
    for side, order in (("below", list(range(start, -1, -1))), ("above", list(range(start, len(bins))))):
        out[side] = {"tried": len(order) > 1}  # a bin beyond the nominal one on this side
        for what, meets in criteria.items():
            flags = [meets(bins[k]) for k in order]
            j = len(flags)
            while j > 0 and flags[j - 1]:
                j -= 1
            enough = j == 0 or len(flags) - j >= min(2, len(flags) - 1)
            out[side][what] = bins[order[j]] if j < len(flags) and enough else None
    return out


def _where(hit: dict[str, Any] | None, side: str, nominal_bin: dict[str, Any], tried: bool = True) -> str:
    if not tried:
        return f"none tried {side}"  # the nominal bin is the last on this side: nothing to say
    if hit is None:
        return "-"
    if hit is nominal_bin:  # it breaks in the nominal bin already, through the factors varied within it
        return f"already at nominal ({_label(hit['low'], hit['high'])}, others varied)"
    return f"{'<=' if side == 'below' else '>='} {fmt_value(hit['high'] if side == 'below' else hit['low'])}"


# ---------------------------------------------------------------- markdown
def _markdown(data: StudyRows, threshold: float, fail_share: float, figures: list[Path], folder: Path,
              sections: list[str]) -> str:
    lines = _summary_lines(data) + _factor_lines(data) + _controller_lines(data)
    numeric = [f for f in data.factors if f["numeric"]]
    if numeric and np.any(data.design):
        lines += _breaking_lines(data, numeric, threshold, fail_share) + _bin_lines(data, numeric)
    lines += sections
    if figures:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.relative_to(folder).as_posix()})" for p in figures] + [""]
    return "\n".join(lines)


def _summary_lines(data: StudyRows) -> list[str]:
    """The title, the description and the base runs' settings."""
    spec = data.spec
    points = len(data.study["points"])
    lines = [f"# Study `{spec['name']}`", ""]
    if spec.get("description"):
        lines += [spec["description"], ""]
    lines += [f"Base: scenario `{Path(spec['scenario']).name}`, case {spec['case']}, plant `{spec['plant']}`, "
              f"{spec['duration']:g} s per run. Design `{spec['design']}`"
              + (f", {spec['samples']} {'base draws' if spec['design'] == 'saltelli' else 'samples'}, "
                 f"seed {spec['seed']}" if spec["samples"] else "")
              + (f", one-at-a-time curves at {spec['oat']} levels per factor" if spec.get("oat") else "")
              + f"; controllers {', '.join(spec['controllers'])}. Rows: {data.n} of {points} points "
              f"({int(data.design.sum())} of the design). "
              f"A finished run whose max ||e_o|| exceeds {spec['diverge_error']:g} counts as diverged.", ""]
    return lines


def _factor_lines(data: StudyRows) -> list[str]:
    """The table of the factors."""
    lines = ["## Factors", "", "| factor | keys | target | mode | drawn |", "| --- | --- | --- | --- | --- |"]
    for f in data.factors:
        drawn = (f"values {f['values']}" if f["values"] is not None else
                 f"{f['distribution']} " + ", ".join(f"{k} {f[k]:g}" for k in ("low", "high", "mean", "std")
                                                   if f[k] is not None))
        lines.append(f"| {f['name']} | {', '.join(f['expanded'])} | {f['target']} | {f['mode']} | {drawn} |")
    return lines


def _controller_lines(data: StudyRows) -> list[str]:
    """Per controller: its runs, failure rate and each metric's median, 90th percentile and worst."""
    lines = ["", "## Per controller", "",
             "Statistics over the design's runs that finished `ok`; the failure rate counts every other status.",
             ""]
    for c in (data.controllers if np.any(data.design) else []):
        sel = data.rows(c)
        status = data.columns["status"][sel]
        counts = {s: int(np.sum(status == s)) for s in dict.fromkeys(status) if s != "ok"}
        rate = float(np.mean(status != "ok"))
        detail = ", ".join(f"{s} {n}" for s, n in counts.items())
        lines += [f"### {c}", "", f"Runs: {int(sel.sum())}; failure rate {100 * rate:.1f} %"
                  + (f" ({detail})" if detail else "") + ".", "",
                  "| metric | unit | median | 90th percentile | worst |", "| --- | --- | --- | --- | --- |"]
        ok = sel & data.ok
        for name in METRICS:
            x = data.metric(name)[ok]
            x = x[np.isfinite(x)]
            stats = (np.median(x), np.quantile(x, 0.9), np.max(x)) if x.size else (None, None, None)
            lines.append(f"| {name} | {UNITS[name]} | " + " | ".join(fmt_value(v) for v in stats) + " |")
        lines.append("")
    return lines


def _breaking_lines(data: StudyRows, numeric: list[dict[str, Any]], threshold: float,
                    fail_share: float) -> list[str]:
    """The "Where it breaks" table: per controller and numeric factor, each side's breaking points."""
    lines = ["## Where it breaks", "",
             f"From the nominal value outward, on each side: where the median RMS tracking error "
             f"(sqrt(ISE / T), failed runs infinite) passes {threshold:g} m, and where the failure rate "
             f"reaches {100 * fail_share:g} %, for good (every bin further out too). The bins are marginal: "
             "every other factor varies within each.", "",
             "| controller | factor | nominal bin: median RMS, failed | RMS > threshold below | above "
             "| failing below | above |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for c in data.controllers:
        for f in numeric:
            bins = bin_table(data, f, c)
            br = breaking_points(bins, f["nominal_value"], threshold, fail_share)
            if not br:
                continue
            nb = br["nominal_bin"]
            lines.append(f"| {c} | {f['name']} | {_label(nb['low'], nb['high'])}: {fmt_value(nb['median_rms'])}, "
                         f"{100 * nb['failed']:.0f} % | "
                         + " | ".join(_where(br[side][what], side, nb, br[side]["tried"])
                                      for what in ("rms", "fail") for side in ("below", "above")) + " |")
    return lines


def _bin_lines(data: StudyRows, numeric: list[dict[str, Any]]) -> list[str]:
    """Per numeric factor: each bin's median RMS error and failure share, per controller."""
    lines = ["", "### Median RMS error and failure share per bin", ""]
    for f in numeric:
        lines += [f"**{f['name']}**", "", "| bin | " + " | ".join(data.controllers) + " |",
                  "| --- |" + " --- |" * len(data.controllers)]
        tables = {c: {(b["low"], b["high"]): b for b in bin_table(data, f, c)} for c in data.controllers}
        keys = sorted({k for t in tables.values() for k in t})
        for key in keys:
            cells = [(f"{fmt_value(t[key]['median_rms'])} / {100 * t[key]['failed']:.0f} %" if key in t else "-")
                     for t in tables.values()]
            lines.append(f"| {_label(*key)} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


# ---------------------------------------------------------------- figures
def _log_worthy(x: np.ndarray) -> bool:
    """True when the finite values of ``x`` are positive and span more than two decades."""
    x = x[np.isfinite(x)]
    return bool(x.size > 1 and np.all(x > 0) and x.max() / x.min() > 100)


def factor_figure(data: StudyRows, f: dict[str, Any], path: Path, curves: list[Any] | None = None) -> Path:
    """Each metric against factor ``f``: points, failed runs, the binned median and one-at-a-time curves.

    Failed runs are crosses along the top; ``curves`` (:class:`~cooppin.study.oat.OATCurve`) that vary ``f``
    are dashed lines with diamonds (every other factor nominal).

    Args:
        data: The study's rows.
        f: A numeric factor (a dict of ``study.json``).
        path: The PNG to write.
        curves: The study's one-at-a-time curves (None: none).
    """
    from cooppin.viz.figures import save_figure

    x = data.factor(f)
    assert x is not None  # only numeric factors are drawn against
    fig, axes = axes_grid(2, 4)
    panels = [*METRICS, "failure rate"]
    for ax, name in zip(axes.flat, panels):
        for k, c in enumerate(data.controllers):
            sel = data.rows(c)
            bins = _bins(x[sel], f)
            mids = [math.sqrt(lo * hi) if f["logarithmic"] and lo > 0 else 0.5 * (lo + hi) for lo, hi in bins]
            curve = next((cv for cv in curves or () if cv.controller == c and cv.factor == f["name"]), None)
            if name == "failure rate":
                share = [np.mean(~data.ok[sel & _in_bin(x, bins, j)]) for j in range(len(bins))]
                ax.plot(mids, share, "o-", color=controller_colour(c, k), lw=1.2, ms=3, label=c)
                if curve is not None:
                    ax.plot(curve.levels, (~curve.ok).astype(float), "D--", color=controller_colour(c, k), lw=1.0,
                            ms=3)
                continue
            y = data.metric(name)
            ok = sel & data.ok & np.isfinite(y)
            ax.scatter(x[ok], y[ok], s=6, alpha=0.35, color=controller_colour(c, k), label=c)
            ys = data.metric(name, failed_as_inf=True)
            med = [np.median(ys[sel & _in_bin(x, bins, j)]) for j in range(len(bins))]
            ax.plot(mids, np.where(np.isfinite(med), med, np.nan), "-", color=controller_colour(c, k), lw=1.6)
            if curve is not None and name in curve.metrics:
                good = curve.ok
                ax.plot(curve.levels[good], curve.metrics[name][good], "D--", color=controller_colour(c, k), lw=1.0,
                        ms=3, mec="k", mew=0.4)
            bad = sel & ~data.ok
            if np.any(bad):
                ax.plot(x[bad], np.zeros(int(bad.sum())), "x", color=controller_colour(c, k), ms=4, alpha=0.7,
                        transform=ax.get_xaxis_transform(), clip_on=False)
        _factor_axes(ax, data, f, x, name)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{data.spec['name']}: metrics against {f['name']} (solid: binned median of the design; dashed "
                 "diamonds: one at a time, the others nominal; crosses on the axis: failed runs)", fontsize=10)
    return save_figure(fig, path)


def _factor_axes(ax: Any, data: StudyRows, f: dict[str, Any], x: NDArray[np.float64], name: str) -> None:
    """One panel of :func:`factor_figure`: its scales, the factor's whole range, title, grid and label."""
    if name != "failure rate" and _log_worthy(data.metric(name)[data.ok]):
        ax.set_yscale("log")
    if f["logarithmic"]:
        from matplotlib.ticker import NullFormatter

        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    finite = x[np.isfinite(x)]
    if finite.size and finite.max() > finite.min():  # every panel over the factor's whole range
        lo, hi = finite.min(), finite.max()
        pad = (hi / lo) ** 0.03 if f["logarithmic"] and lo > 0 else None
        ax.set_xlim((lo / pad, hi * pad) if pad else (lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo)))
    ax.set_title(name if name == "failure rate" else f"{name} [{UNITS[name]}]", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(f["name"], fontsize=8)


def cdf_figure(data: StudyRows, path: Path) -> Path:
    """The CDF of each metric per controller (failed runs infinite).

    Args:
        data: The study's rows.
        path: The PNG to write.
    """
    from cooppin.viz.figures import save_figure

    fig, axes = axes_grid(2, 4)
    for ax, name in zip(axes.flat, METRICS):
        for k, c in enumerate(data.controllers):
            y = np.sort(data.metric(name, failed_as_inf=True)[data.rows(c)])
            p = np.arange(1, y.size + 1) / y.size
            fin = np.isfinite(y)
            ax.step(y[fin], p[fin], where="post", color=controller_colour(c, k), label=c)
        if _log_worthy(data.metric(name)[data.ok]):
            ax.set_xscale("log")
        ax.set_title(f"{name} [{UNITS[name]}]", fontsize=9)
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
    axes.flat[-1].axis("off")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{data.spec['name']}: CDF per controller (failed runs never reach a value)", fontsize=11)
    return save_figure(fig, path)


def heatmap_figure(data: StudyRows, name: str, path: Path) -> Path:
    """Median ``name`` over a two-factor grid, one panel per controller (failed cells marked).

    Args:
        data: The study's rows (a two-factor grid).
        name: The metric.
        path: The PNG to write.
    """
    from cooppin.viz.figures import save_figure

    fa, fb = data.factors
    va, vb = list(fa["values"]), list(fb["values"])
    ca, cb = data.columns[fa["name"]], data.columns[fb["name"]]
    cells_a = [_cell(v, fa) for v in va]
    cells_b = [_cell(v, fb) for v in vb]
    fig, axes = axes_grid(1, len(data.controllers), width=4.5 * len(data.controllers) + 1, height=4.0)
    y = data.metric(name, failed_as_inf=True)
    for ax, c in zip(axes.flat, data.controllers):
        grid = np.full((len(vb), len(va)), np.nan)
        for i, a in enumerate(cells_a):
            for j, b in enumerate(cells_b):
                m = data.rows(c) & (ca == a) & (cb == b)
                if np.any(m):
                    grid[j, i] = np.median(y[m])
        shown = np.where(np.isfinite(grid), grid, np.nan)
        logged = _log_worthy(shown.ravel())
        im = ax.imshow(np.log10(shown) if logged else shown, origin="lower", aspect="auto", cmap="viridis")
        for (j, i), v in np.ndenumerate(grid):
            ax.text(i, j, fmt_value(float(v)), ha="center", va="center", fontsize=7,
                    color="k" if np.isfinite(v) else "r",
                    bbox={"facecolor": "w", "alpha": 0.6, "lw": 0, "pad": 1})
        ax.set_xticks(range(len(va)), [str(v) for v in va], fontsize=7)
        ax.set_yticks(range(len(vb)), [str(v) for v in vb], fontsize=7)
        ax.set_xlabel(fa["name"], fontsize=8)
        ax.set_ylabel(fb["name"], fontsize=8)
        ax.set_title(c, fontsize=9)
        fig.colorbar(im, ax=ax, label=("log10 " if logged else "") + f"{name} [{UNITS[name]}]")
    fig.suptitle(f"{data.spec['name']}: median {name} over the grid", fontsize=11)
    return save_figure(fig, path)


def _cell(value: Any, f: dict[str, Any]) -> Any:
    return factor_cell(value, f["numeric"])


def write_report(folder: str | Path, threshold: float = 0.01, fail_share: float = 0.25,
                 figures: bool = True) -> Path:
    """Write ``folder/report.md`` and ``folder/figures/*.png`` from the study's results. Returns the report.

    Args:
        folder: The study's folder (with ``study.json`` and ``results.parquet``).
        threshold: RMS tracking error that counts as broken [m].
        fail_share: Failure rate of a bin that counts as failing (0-1).
        figures: Draw the PNG figures.
    """
    folder = Path(folder)
    data = StudyRows(folder)
    indices = sensitivity_indices(data) if data.n else []
    write_indices(folder, indices)
    curves = oat_curves(data) if data.n else []
    paths: list[Path] = []
    if figures and data.n:
        from cooppin.viz.figures import require_matplotlib

        require_matplotlib()
        out = folder / "figures"
        for f in data.factors:
            if f["numeric"] and np.any(data.design):
                paths.append(factor_figure(data, f, out / f"metrics-vs-{_slug(f['name'])}.png", curves))
        if data.spec["design"] == "grid" and len(data.factors) == 2:
            for name in METRICS:
                paths.append(heatmap_figure(data, name, out / f"heatmap-{name}.png"))
        if np.any(data.design):
            paths.append(cdf_figure(data, out / "cdf.png"))
        paths += [p for p in (sensitivity_figure(data, indices, out / "sensitivity.png"),
                              oat_figure(data, curves, out / "one-at-a-time.png")) if p is not None]
    report = folder / "report.md"
    sections = sensitivity_markdown(data, indices, curves) + oat_markdown(data, curves)
    report.write_text(_markdown(data, threshold, fail_share, paths, folder, sections))
    return report
