"""The report's global-sensitivity and one-at-a-time sections: markdown and figures.

:func:`sensitivity_markdown` gives the table of every factor's first-order
and total index with its interval, beside its one-at-a-time effect and the
noise floor, and the reading of the two together; :func:`oat_markdown` the
curves' values. "Nothing measurable" is written only where the total index's
interval includes 0 *and* the one-at-a-time effect is at or below the noise
floor; an effect is "measurable" where the total index's interval excludes 0
or the one-at-a-time effect is above the noise. Figures:
:func:`sensitivity_figure` (the indices with their intervals) and
:func:`oat_figure` (each curve relative to the nominal run).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cooppin.study.oat import OAT_METRICS, OATCurve, reference_noise
from cooppin.study.plotting import axes_grid, controller_colour
from cooppin.study.rows import StudyRows
from cooppin.study.sensitivity import CONF_LEVEL, RESPONSES, SensitivityIndex

#: Short labels of the one-at-a-time metrics.
_SHORT = {"ISE": "ISE", "peak_force_error": "peak force error"}


def _g(x: float) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.3g}"


def interval(ix: SensitivityIndex | None) -> str:
    """``value [low, high]``, or ``-``.

    Args:
        ix: An index (None: none).
    """
    if ix is None or not math.isfinite(ix.value):
        return "-"
    return f"{ix.value:.3g} [{ix.low:.3g}, {ix.high:.3g}]"


def _oat_effect(curve: OATCurve | None, metric: str | None) -> tuple[str, float | None]:
    """The text and the size of a one-at-a-time effect (spread - 1, or failed levels)."""
    if curve is None:
        return "-", None
    if metric is None:
        n = curve.failed_levels
        return f"{n} of {curve.levels.size} levels fail", float(n)
    spread = curve.spread(metric)
    if not math.isfinite(spread):
        return "-", None
    lo, _, hi = curve.ends(metric)
    return f"x{spread:.3g} ({_g(lo)} to {_g(hi)})", spread - 1.0


def reading(total: SensitivityIndex | None, effect: float | None, noise: float | None) -> str:
    """What the total index and the one-at-a-time effect say together (see the module docstring).

    Args:
        total: The total index (None: none).
        effect: The one-at-a-time effect (None: none).
        noise: The noise floor of one-at-a-time effects (None: zero).
    """
    floor = 0.0 if noise is None else noise
    st_known = total is not None and math.isfinite(total.value)
    st_zero = st_known and total is not None and total.includes_zero
    oat_none = effect is not None and effect <= floor
    if (st_known and not st_zero) or (effect is not None and effect > floor):
        parts = (["ST > 0"] if st_known and not st_zero else []) + (
            ["one-at-a-time effect"] if effect is not None and effect > floor else [])
        return "measurable: " + ", ".join(parts)
    if st_zero and oat_none:
        return "nothing measurable"
    missing = [] if st_known else ["no total index"]
    missing += [] if effect is not None else ["no one-at-a-time curve"]
    return "undetermined: " + ", ".join(missing) if missing else "undetermined"


def sensitivity_markdown(data: StudyRows, indices: list[SensitivityIndex], curves: list[OATCurve]) -> list[str]:
    """The ``## Global sensitivity`` section.

    Args:
        data: The study's rows.
        indices: The sensitivity indices.
        curves: The one-at-a-time curves.
    """
    level = f"{100 * CONF_LEVEL:g} %"
    lines = ["## Global sensitivity", "",
             f"Per controller and response, each factor's first-order index S1 (its share of the response's "
             f"variance alone) and total index ST (with every interaction it is in), with {level} bootstrap "
             "intervals, from the design's rows; beside them the one-at-a-time effect (max / min of the metric "
             "along the factor's curve, every other factor nominal, and its values at the ends of the range) and "
             "what the two say together. 'Nothing measurable' is written only where ST's interval includes 0 and "
             "the one-at-a-time effect is at or below the noise floor. A stopped run takes its controller's "
             "largest finished value.", ""]
    notes = [ix for ix in indices if ix.note]
    numbers = [ix for ix in indices if not ix.note]
    by_curve = {(cv.controller, cv.factor): cv for cv in curves}
    for c in data.controllers:
        noise = {m: reference_noise(data, c, m) for m in OAT_METRICS}
        text = ", ".join(f"{_SHORT[m]} {_g(v) if v is not None else 'not run'}" for m, v in noise.items())
        lines += [f"### {c}", "", f"Noise floor (relative change of the nominal run at tight integrator "
                  f"tolerances): {text}." if data.spec.get("oat") else "No one-at-a-time curves (`oat = K` in "
                  "`[study]` adds them), so no noise floor.", ""]
        own = [ix for ix in numbers if ix.controller == c]
        if own:
            lines += ["| response | factor | S1 | ST | one at a time | reading |",
                      "| --- | --- | --- | --- | --- | --- |"]
        for label, metric in RESPONSES:
            for f in data.factors:
                pick = {ix.kind: ix for ix in own if ix.response == label and ix.factor == f["name"]}
                if not pick:
                    continue
                oat, effect = _oat_effect(by_curve.get((c, f["name"])), metric)
                lines.append(f"| {label} | {f['name']} | {interval(pick.get('first-order'))} | "
                             f"{interval(pick.get('total'))} | {oat} | "
                             f"{reading(pick.get('total'), effect, None if metric is None else noise[metric])} |")
        lines += [""] if own else []
        lines += [f"- {ix.response + ': ' if ix.response else ''}{ix.note}" for ix in notes if ix.controller == c]
        lines.append("")
    return lines


def oat_markdown(data: StudyRows, curves: list[OATCurve]) -> list[str]:
    """The ``## One at a time`` section (empty when the study ran no curves).

    Args:
        data: The study's rows.
        curves: The one-at-a-time curves.
    """
    if not curves:
        return []
    lines = ["## One at a time", "",
             "Each factor alone across its range, every other factor at its nominal value: the metric at the "
             "lowest level, at the nominal run and at the highest level (`-`: the run failed), max / min over "
             "the levels that finished, and how many levels failed.", ""]
    head = " | ".join(f"{_SHORT[m]}: low, nominal, high | max / min" for m in OAT_METRICS)
    for c in data.controllers:
        own = [cv for cv in curves if cv.controller == c]
        lines += [f"**{c}**", "", f"| factor | levels | {head} | failed |",
                  "| --- | --- |" + " --- | --- |" * len(OAT_METRICS) + " --- |"]
        for cv in own:
            cells = " | ".join(", ".join(_g(v) for v in cv.ends(m)) + f" | {_g(cv.spread(m))}" for m in OAT_METRICS)
            lines.append(f"| {cv.factor} | {_g(cv.levels[0])}-{_g(cv.levels[-1])} ({cv.levels.size}) | {cells} | "
                         f"{cv.failed_levels} |")
        lines.append("")
    return lines


def sensitivity_figure(data: StudyRows, indices: list[SensitivityIndex], path: Path) -> Path | None:
    """S1 and ST with their intervals, one panel per response and controller (None if there is no index).

    Args:
        data: The study's rows.
        indices: The sensitivity indices.
        path: The PNG to write.
    """
    from cooppin.viz.figures import save_figure

    numbers = [ix for ix in indices if not ix.note]
    if not numbers:
        return None
    names = [f["name"] for f in data.factors]
    fig, axes = axes_grid(len(RESPONSES), len(data.controllers), width=4.2 * len(data.controllers) + 2,
                      height=2.2 * len(RESPONSES) + 1)
    for i, (label, _) in enumerate(RESPONSES):
        for j, c in enumerate(data.controllers):
            ax = axes[i, j]
            for kind, dy, marker in (("first-order", -0.15, "o"), ("total", 0.15, "s")):
                got = {ix.factor: ix for ix in numbers if ix.controller == c and ix.response == label
                       and ix.kind == kind}
                ys = [k + dy for k, n in enumerate(names) if n in got]
                vals = [got[n] for n in names if n in got]
                if vals:
                    v = np.array([ix.value for ix in vals])
                    err = np.array([[ix.value - ix.low for ix in vals], [ix.high - ix.value for ix in vals]])
                    ax.errorbar(v, ys, xerr=err, fmt=marker, ms=4, capsize=2, label="S1" if kind == "first-order"
                                else "ST")
            if not any(ix.controller == c and ix.response == label for ix in numbers):
                note = next((ix.note for ix in indices if ix.controller == c and ix.response in (label, "")), "")
                ax.text(0.5, 0.5, note, ha="center", va="center", wrap=True, fontsize=7, transform=ax.transAxes)
            ax.axvline(0.0, color="k", lw=0.6)
            ax.set_yticks(range(len(names)), names if j == 0 else [""] * len(names), fontsize=7)
            top = max([ix.high for ix in numbers if ix.controller == c and ix.response == label], default=1.0)
            ax.set_xlim(-0.1, max(1.05, top + 0.03))
            ax.grid(True, axis="x", alpha=0.3)
            ax.set_title(f"{c}: {label}", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"{data.spec['name']}: Sobol' indices with {100 * CONF_LEVEL:g} % bootstrap intervals", fontsize=11)
    return save_figure(fig, path)


def oat_figure(data: StudyRows, curves: list[OATCurve], path: Path) -> Path | None:
    """Each one-at-a-time curve relative to the nominal run: one column per factor, one row per metric.

    Args:
        data: The study's rows.
        curves: The one-at-a-time curves.
        path: The PNG to write.
    """
    from cooppin.viz.figures import save_figure

    if not curves:
        return None
    factors = [f for f in data.factors if any(cv.factor == f["name"] for cv in curves)]
    fig, axes = axes_grid(len(OAT_METRICS), len(factors), width=max(2.6 * len(factors) + 1, 7.0), height=5.5)
    for j, f in enumerate(factors):
        for i, m in enumerate(OAT_METRICS):
            ax = axes[i, j]
            for k, c in enumerate(data.controllers):
                cv = next((cv for cv in curves if cv.controller == c and cv.factor == f["name"]), None)
                if cv is None or cv.nominal is None or not cv.ok[cv.nominal]:
                    continue
                y = cv.metrics[m] / cv.metrics[m][cv.nominal]
                ax.plot(cv.levels[cv.ok], y[cv.ok], "o-", ms=3, color=controller_colour(c, k), label=c)
                if np.any(~cv.ok):
                    ax.plot(cv.levels[~cv.ok], np.ones(int(np.sum(~cv.ok))), "x", color=controller_colour(c, k), ms=6,
                            transform=ax.get_xaxis_transform(), clip_on=False)
            ax.set_yscale("log")
            if f["logarithmic"]:
                ax.set_xscale("log")
            ax.grid(True, alpha=0.3)
            ax.set_title(f"{_SHORT[m]} / nominal", fontsize=8)
            ax.set_xlabel(f["name"], fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{data.spec['name']}: one at a time, the others nominal (x on top: failed)", fontsize=11)
    return save_figure(fig, path)
