"""The control-rate study (``cooppin study rate``): the metrics against the rate of a digital controller.

It runs a study spec (default the shipped ``sweeps/rate.toml``) whose grid
varies ``control.rate_hz`` and ``control.noise``, for each case, with the
sweep machinery (:func:`~cooppin.study.execute.run_study` on one executor: a
local process pool or a dask scheduler), and the continuous reference of each
controller and case. Folders, under ``OUT``:

- ``case{k}/noise-off/``, ``case{k}/noise-on/``: the sampled points of case k,
  one ordinary study each (``cooppin sweep-report`` reads them); a
  (rate, noise) pair that the sensor model refuses (a filter cutoff given at
  or above half a rate of the grid) is not run and is listed as ``refused``
  with the reason;
- ``case{k}/continuous/``: one point per controller, the spec's run without
  its ``control.*`` overrides (``control.torque_limit`` kept: it applies to
  the continuous loop too);
- ``rate.csv``, ``rate.md``: one row per (case, controller, noise, rate), the
  continuous reference beside (and as a row of rate 0); per (case,
  controller, noise) the lowest rate from which every higher rate run is
  ``ok`` ("stable from"), the highest rate that is not, and the lowest stable
  rate of the sampled internal-force loop that
  :mod:`cooppin.theory.sampled` predicts for the study's law, delay and F/T
  filter (``rate_stability.csv`` holds that table alone);
- ``rate.png``: ISE, IAE, ITAE (eqs. (101)-(103)), the peak torque and the peak
  ``|F_I - F_Id|`` against the rate, per case.

A rerun with the same options skips every finished point (each sub-study
resumes) and writes the outputs again.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from cooppin.errors import CoopPinError, OptionError
from cooppin.study.execute import StudyResult
from cooppin.study.spec import StudySpec

#: The shipped spec of the study.
RATE_SPEC = "rate"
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


@dataclass
class RateStudyResult:
    """What :func:`rate_study` did and wrote.

    Attributes:
        folder: The study's folder ``OUT``.
        rows: One dict per (case, controller, noise, rate), the columns of ``rate.csv``.
        stability: One dict per (case, controller, noise), the columns of ``rate_stability.csv``.
        studies: The sub-studies run, by folder relative to ``OUT``.
        interrupted: True after Ctrl-C (nothing written but the finished points).
        wall_s: Wall time of this call [s].
        table, markdown, figure: The files written (None when interrupted; no figure without rows).
    """

    folder: Path
    rows: list[dict] = field(default_factory=list)
    stability: list[dict] = field(default_factory=list)
    studies: dict[str, StudyResult] = field(default_factory=dict)
    interrupted: bool = False
    wall_s: float = 0.0
    table: Path | None = None
    markdown: Path | None = None
    figure: Path | None = None


@dataclass(frozen=True)
class _Plan:
    """The sub-studies of one case: (folder, spec, noise or None for the continuous one) and the refused pairs."""

    case: str
    studies: list[tuple[str, StudySpec, bool | None]]
    refused: dict[tuple[bool, float], str]


def _noise_name(noise: bool) -> str:
    return "on" if noise else "off"


def _factor(spec: StudySpec, key: str):
    found = [f for f in spec.factors if f.expanded == (key,)]
    if not found or found[0].values is None:
        raise OptionError(f"{spec.source}: the rate study needs a grid factor on {key} (values = [...])")
    return found[0]


def _check_spec(spec: StudySpec) -> None:
    other = [f.name for f in spec.factors if f.expanded not in ((RATE_KEY,), (NOISE_KEY,))]
    if other or spec.design != "grid":
        raise OptionError(f"{spec.source}: the rate study varies {RATE_KEY} and {NOISE_KEY} on a grid only"
                          + (f"; drop the factor {other[0]}" if other else f", not design {spec.design!r}"))
    for key in (RATE_KEY, NOISE_KEY):
        _factor(spec, key)


def _rates(values: Iterable[Any], where: str) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise OptionError(f"{where}: a control rate must be a number > 0 Hz, got {v!r}")
        out.append(float(v))
    if len(set(out)) < len(out) or not out:
        raise OptionError(f"{where}: give distinct control rates, got {list(values)!r}")
    return sorted(out)


def _noises(values: Iterable[Any], where: str) -> list[bool]:
    out = list(values)
    if not out or not all(isinstance(v, bool) for v in out) or len(set(out)) < len(out):
        raise OptionError(f"{where}: noise must be distinct true/false values, got {out!r}")
    return sorted(out)


def _continuous_overrides(spec: StudySpec) -> dict:
    """The spec's overrides without its ``control.*`` keys (but the torque limit, which the continuous loop has)."""
    return {k: v for k, v in spec.overrides.items() if not k.startswith("control.") or k == "control.torque_limit"}


def _refusal(base, overrides: dict) -> str | None:
    """Why the sensor model refuses these overrides (one line), or None."""
    from cooppin.scenario import apply_overrides
    from cooppin.sim.digital import DigitalControl

    try:
        scenario = apply_overrides(base, overrides, where="rate study")
        DigitalControl.from_dict(scenario.control)
    except CoopPinError as exc:
        text = " ".join(str(exc).split())
        at = text.find("[control].")
        return text[at:] if at >= 0 else text
    return None


def _plan(spec: StudySpec, case: str, rates: list[float], noises: list[bool]) -> _Plan:
    from cooppin.study.design import base_scenario

    sub = dataclasses.replace(spec, case=case)
    base = base_scenario(spec.scenario, case)
    rate_f, noise_f = _factor(spec, RATE_KEY), _factor(spec, NOISE_KEY)
    studies: list[tuple[str, StudySpec, bool | None]] = []
    refused: dict[tuple[bool, float], str] = {}
    for noise in noises:
        valid = []
        for r in rates:
            why = _refusal(base, {**spec.overrides, RATE_KEY: r, NOISE_KEY: noise})
            if why is None:
                valid.append(r)
            else:
                refused[(noise, r)] = why
        if valid:  # the fastest rates first: the costliest points start first, the pool's tail is short
            factors = (dataclasses.replace(rate_f, values=tuple(sorted(valid, reverse=True))),
                       dataclasses.replace(noise_f, values=(noise,)))
            studies.append((f"case{case}/noise-{_noise_name(noise)}",
                            dataclasses.replace(sub, factors=factors,
                                                name=f"{spec.name} case {case} noise {_noise_name(noise)}"), noise))
    continuous = dataclasses.replace(sub, overrides=_continuous_overrides(spec), factors=(),
                                     name=f"{spec.name} case {case} continuous")
    studies.append((f"case{case}/continuous", continuous, None))
    return _Plan(case, studies, refused)


def _check_continuous(spec: StudySpec) -> None:
    from cooppin.scenario import apply_overrides
    from cooppin.sim.digital import DigitalControl
    from cooppin.study.design import base_scenario

    scenario = apply_overrides(base_scenario(spec.scenario, spec.case), _continuous_overrides(spec),
                               where=str(spec.source))
    if DigitalControl.from_dict(scenario.control).sampled:
        raise OptionError(f"{spec.source}: the base scenario has a sampled [control] table; the continuous "
                          "reference needs a scenario without one")


# ---------------------------------------------------------------- theory
def force_loop_prediction(spec: StudySpec, controller: str, noise: bool, rate_hz: float) -> tuple[float | None, str]:
    """The theory's lowest stable rate [Hz] of the sampled internal-force loop of one controller, and the loop.

    The linear and nonlinear PID close the paper's (35) with their K_I (the
    scenario's ``force_ki``) by the study's ``force_law`` (with ``w_I``); the
    CNN's own internal-force integral (94) is the integral law of gain 1 and
    rate ``force_ki`` [1/s], whatever ``force_law`` says. The delay and the
    F/T filter are the run's (:mod:`cooppin.theory.sampled`). A diagonal K_I
    is taken at its largest entry.

    Args:
        spec: The study (its case and overrides).
        controller: Controller name.
        noise: Whether the run has the noise preset (it may change the filter).
        rate_hz: A rate at which the run is valid (the options are read there).

    Returns:
        (the rate, or None when the loop is not stable up to 1 MHz or the
        controller has no such loop; a short description of the loop).
    """
    import numpy as np

    from cooppin.control.cnn import CNNController
    from cooppin.control.pid import PIDController
    from cooppin.runner import RunOptions, prepare
    from cooppin.study.design import base_scenario
    from cooppin.theory.sampled import Law, force_loop_design, lowest_stable_rate

    run = prepare(RunOptions(scenario=base_scenario(spec.scenario, spec.case), controller=controller,
                             plant=spec.plant, duration=spec.duration,
                             overrides={**spec.overrides, RATE_KEY: rate_hz, NOISE_KEY: noise}))
    ctrl, digital = run.controller, run.digital
    cutoff = digital.ft_cutoff_hz if digital.ft_cutoff_hz > 0 else None
    if isinstance(ctrl, CNNController):
        law: Law = "integral"
        gain, w_i = 1.0, float(np.max(ctrl.params.force_ki))
        what = f"CNN integral, rate {w_i:g} 1/s"
    elif isinstance(ctrl, PIDController) and ctrl.gains.force_ki is not None:
        gain, law = float(np.max(ctrl.gains.force_ki)), cast(Law, digital.force_law)
        w_i = digital.force_integral_rate if law == "integral" else 0.0
        what = f"K_I {gain:g}, {law}" + (f", w_I {w_i:g} 1/s" if law == "integral" else "")
    else:
        return None, "no internal-force loop"
    what += f", delay {digital.delay_samples}" + (f", F/T filter {cutoff:g} Hz" if cutoff else "")

    def radius(f: float) -> float:
        return force_loop_design(gain, f, cutoff_hz=cutoff, delay=digital.delay_samples, law=law,
                                 integral_rate=w_i if law == "integral" else None).radius

    return lowest_stable_rate(radius), what


# ---------------------------------------------------------------- the rows
def _cells(row: dict | None) -> dict:
    return {m: (math.nan if row is None or row.get(m) is None else float(row[m])) for m in METRICS}


def stability(rows: Sequence[dict]) -> tuple[float | None, float | None]:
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


def _collect(folder: Path, plans: list[_Plan], controllers: Sequence[str], rates: list[float],
             noises: list[bool]) -> list[dict]:
    """The rows of ``rate.csv`` from the sub-studies' tables (points not run yet, e.g. past --limit, left out)."""
    from cooppin.study.table import study_table

    rows: list[dict] = []
    for plan in plans:
        tables: dict[bool | None, list[dict]] = {}
        for sub, _, noise in plan.studies:
            tables[noise] = study_table(folder / sub).to_pylist() if (folder / sub / "study.json").is_file() else []
        for c in controllers:
            ref = next((r for r in tables.get(None, []) if r["controller"] == c), None)
            ref_cells = {f"{m}_continuous": v for m, v in _cells(ref).items()}
            if ref is not None:
                rows.append({"case": plan.case, "controller": c, "noise": "off", "rate_hz": 0.0,
                             "status": ref["status"], "reason": ref["reason"] or "", "t_stop": ref["t_stop"],
                             **_cells(ref), **ref_cells, "wall_time_s": ref["wall_time_s"],
                             "point_id": ref["point_id"]})
            for noise in noises:
                got = {float(r[RATE_KEY]): r for r in tables.get(noise, []) if r["controller"] == c}
                for rate in rates:
                    key = {"case": plan.case, "controller": c, "noise": _noise_name(noise), "rate_hz": rate}
                    if (noise, rate) in plan.refused:
                        rows.append({**key, "status": "refused", "reason": plan.refused[(noise, rate)],
                                     "t_stop": math.nan, **_cells(None), **ref_cells, "wall_time_s": math.nan,
                                     "point_id": ""})
                    elif rate in got:
                        r = got[rate]
                        rows.append({**key, "status": r["status"], "reason": r["reason"] or "", "t_stop": r["t_stop"],
                                     **_cells(r), **ref_cells, "wall_time_s": r["wall_time_s"],
                                     "point_id": r["point_id"]})
    return rows


def _stability_rows(rows: list[dict], plans: list[_Plan], specs: dict[str, StudySpec],
                    controllers: Sequence[str], noises: list[bool]) -> list[dict]:
    out = []
    for plan in plans:
        for c in controllers:
            for noise in noises:
                mine = [r for r in rows if r["case"] == plan.case and r["controller"] == c
                        and r["noise"] == _noise_name(noise) and r["rate_hz"] > 0]
                ran = [r["rate_hz"] for r in mine if r["status"] != "refused"]
                if not ran:
                    continue
                stable_from, highest_bad = stability(mine)
                predicted, what = force_loop_prediction(specs[plan.case], c, noise, max(ran))
                out.append({"case": plan.case, "controller": c, "noise": _noise_name(noise),
                            "stable_from_hz": stable_from, "highest_unstable_hz": highest_bad,
                            "lowest_run_hz": min(ran), "theory_force_loop_hz": predicted, "force_loop": what})
    return out


# ---------------------------------------------------------------- writing
def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(v) if isinstance(v, float) else v


def _write_csv(path: Path, columns: Sequence[str], rows: Iterable[dict]) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_csv_value(row.get(c)) for c in columns])
    return path


def _hz(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _status(row: dict) -> str:
    if row["status"] in ("stopped", "diverged") and math.isfinite(row["t_stop"]):
        return f"{row['status']} at {row['t_stop']:.3g} s"
    return row["status"]


def _markdown(spec: StudySpec, rows: list[dict], stab: list[dict], cases: Sequence[str], figure: Path | None,
              wall_s: float) -> str:
    from cooppin.sim.digital import NOISE_PRESET
    from cooppin.study.report import _fmt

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
        lines.append(f"| {r['case']} | {r['controller']} | {r['noise']} | {rate} | {_status(r)} | "
                     + " | ".join(_fmt(r[m]) for m in METRICS) + " |")
    if figure is not None:
        lines += ["", f"![metrics against the control rate]({figure.name})"]
    return "\n".join(lines) + "\n"


def rate_figure(rows: list[dict], stab: list[dict], cases: Sequence[str], controllers: Sequence[str],
                path: Path) -> Path:
    """Each metric against the rate (log-log), one column per case; see :mod:`cooppin.study.rate`.

    One colour per controller, solid without noise and dashed with; a failed
    run is an x near the top of the panel at its rate; the continuous value a
    thin horizontal line; each controller's "stable from" rate a dotted
    vertical line.
    """
    import numpy as np
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullFormatter

    from cooppin.study.report import _axes, _colour
    from cooppin.viz.figures import require_matplotlib, save_figure

    require_matplotlib()
    fig, axes = _axes(len(METRIC_LABELS), len(cases), width=5.2 * len(cases) + 1.0, height=13.0)
    rates = sorted({r["rate_hz"] for r in rows if r["rate_hz"] > 0})
    noises = sorted({r["noise"] for r in rows if r["rate_hz"] > 0}, key=lambda n: n == "on")
    for j, case in enumerate(cases):
        for i, (metric, label) in enumerate(METRIC_LABELS):
            ax = axes[i, j]
            for k, c in enumerate(controllers):
                colour = _colour(c, k)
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
                                mew=1.5 if noise == "off" else 1.0, transform=ax.get_xaxis_transform(),
                                clip_on=False)
                    s = next((s for s in stab if s["case"] == case and s["controller"] == c
                              and s["noise"] == noise), None)
                    if s is not None and s["stable_from_hz"] is not None:
                        ax.axvline(s["stable_from_hz"], color=colour, ls=":", lw=1.2 if noise == "off" else 0.8,
                                   alpha=0.9 if noise == "off" else 0.6)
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
            ax.set_ylabel(label, fontsize=8)
            if i == 0:
                ax.set_title(f"case {case}", fontsize=10)
            if i == len(METRIC_LABELS) - 1:
                ax.set_xlabel("control rate [Hz]", fontsize=8)
    handles = [Line2D([], [], color=_colour(c, k), lw=1.5, label=c) for k, c in enumerate(controllers)]
    handles += [Line2D([], [], color="k", ls="-", lw=1.3, label="exact sensors"),
                Line2D([], [], color="k", ls="--", lw=1.3, label="noise preset"),
                Line2D([], [], color="k", ls="none", marker="x", label="stopped or diverged"),
                Line2D([], [], color="k", lw=0.7, label="continuous"),
                Line2D([], [], color="k", ls=":", lw=1.2, label="stable from")]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle("Metrics against the control rate (delay and force law as in rate.md)", fontsize=11)
    return save_figure(fig, path)


# ---------------------------------------------------------------- the study
def _options(spec: StudySpec, cases: Sequence[str] | None, controllers: Sequence[str] | None,
             rates: Sequence[float] | None, noise: Sequence[bool] | None,
             duration: float | None) -> tuple[StudySpec, list[str], list[float], list[bool]]:
    from cooppin.control.registry import controller_class
    from cooppin.study.design import base_scenario

    _check_spec(spec)
    case_list = [str(c) for c in (cases if cases is not None else ("1", "2"))]
    if not case_list or len(set(case_list)) < len(case_list):
        raise OptionError(f"--cases: give distinct cases, got {case_list!r}")
    for c in case_list:
        base_scenario(spec.scenario, c)  # an unknown case is refused here, named
    changes: dict[str, Any] = {}
    if controllers is not None:
        names = list(controllers)
        if not names or len(set(names)) < len(names):
            raise OptionError(f"--controllers: give distinct controller names, got {names!r}")
        for name in names:
            controller_class(name)
        changes["controllers"] = tuple(names)
    if duration is not None:
        if not (math.isfinite(duration) and duration > 0):
            raise OptionError(f"--duration must be > 0 s, got {duration!r}")
        changes["duration"] = float(duration)
    spec = dataclasses.replace(spec, **changes)
    rate_list = _rates(_factor(spec, RATE_KEY).values if rates is None else rates, "--rates")
    noise_list = _noises(_factor(spec, NOISE_KEY).values if noise is None else noise, "--noise")
    _check_continuous(spec)
    return spec, case_list, rate_list, noise_list


def rate_study(out: str | Path = "studies/rate", spec: str | Path | StudySpec = RATE_SPEC,
               cases: Sequence[str] | None = None, controllers: Sequence[str] | None = None,
               rates: Sequence[float] | None = None, noise: Sequence[bool] | None = None,
               duration: float | None = None, limit: int | None = None, workers: int | None = None,
               scheduler: str | None = None, executor: Executor | None = None, progress: bool | None = None,
               figure: bool = True) -> RateStudyResult:
    """Run (or resume) the control-rate study into ``out`` and write its table, summary and figure.

    Args:
        out: The study's folder (see :mod:`cooppin.study.rate` for what goes in it).
        spec: A spec with a grid on ``control.rate_hz`` and ``control.noise`` and no other
            factor (default: the shipped ``rate``), a file or a :class:`~cooppin.study.spec.StudySpec`.
        cases: The cases to run, each replacing the spec's (default ``("1", "2")``).
        controllers: Instead of the spec's controllers.
        rates: Control rates [Hz] instead of the spec's grid.
        noise: Noise settings (False, True) instead of the spec's grid.
        duration: Simulated time per run [s] instead of the spec's.
        limit: Only the first ``limit`` points of each sub-study (the fastest rates come first).
        workers: Local worker processes (default: every core).
        scheduler: Address of a dask.distributed scheduler to run on instead.
        executor: Any executor to run on instead.
        progress: Show progress bars (None: when stderr is a terminal).
        figure: Draw ``rate.png``.

    The local pool spawns fresh processes: a script that calls this needs the
    ``if __name__ == "__main__":`` guard.

    Raises:
        OptionError, ScenarioError: A bad spec or option, before anything runs.
    """
    from cooppin.study.execute import dask_executor, default_workers, executor_slots, local_executor, run_study
    from cooppin.study.spec import load_spec

    start = time.perf_counter()
    spec = spec if isinstance(spec, StudySpec) else load_spec(spec)
    spec, case_list, rate_list, noise_list = _options(spec, cases, controllers, rates, noise, duration)
    if limit is not None and limit < 0:
        raise OptionError(f"--limit must be >= 0, got {limit}")
    plans = [_plan(spec, c, rate_list, noise_list) for c in case_list]
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    result = RateStudyResult(folder)
    with ExitStack() as stack:
        if executor is not None:
            ex, slots = executor, executor_slots(executor)
        elif scheduler is not None:
            ex, n = stack.enter_context(dask_executor(scheduler))
            slots = 2 * n
        else:
            n = workers or default_workers()
            ex = stack.enter_context(local_executor(n, spec.scenario, case_list[0]))
            slots = n + 2
        for plan in plans:
            for sub, sub_spec, _ in plan.studies:
                res = run_study(sub_spec, folder / sub, executor=ex, slots=slots, limit=limit, progress=progress,
                                report=False)
                result.studies[sub] = res
                if res.interrupted:
                    result.interrupted = True
                    result.wall_s = time.perf_counter() - start
                    return result
    controllers_run = list(spec.controllers)
    result.rows = _collect(folder, plans, controllers_run, rate_list, noise_list)
    specs = {p.case: dataclasses.replace(spec, case=p.case) for p in plans}
    result.stability = _stability_rows(result.rows, plans, specs, controllers_run, noise_list)
    result.table = _write_csv(folder / "rate.csv", CSV_COLUMNS, result.rows)
    _write_csv(folder / "rate_stability.csv", STABILITY_COLUMNS, result.stability)
    if figure and result.rows:
        result.figure = rate_figure(result.rows, result.stability, case_list, controllers_run, folder / "rate.png")
    result.wall_s = time.perf_counter() - start
    result.markdown = folder / "rate.md"
    result.markdown.write_text(_markdown(spec, result.rows, result.stability, case_list, result.figure,
                                         result.wall_s))
    return result
