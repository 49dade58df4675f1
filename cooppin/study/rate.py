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

import dataclasses
import math
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from cooppin.control.cnn import CNNController
from cooppin.control.pid import PIDController
from cooppin.control.registry import controller_class
from cooppin.errors import CoopPinError, OptionError
from cooppin.runner import prepare
from cooppin.scenario import Scenario, apply_overrides
from cooppin.sim.digital import DigitalControl
from cooppin.study.design import base_scenario
from cooppin.study.execute import (
    StudyResult,
    open_executor,
    run_study,
)
from cooppin.study.factors import Factor
from cooppin.study.rate_report import (
    CSV_COLUMNS,
    NOISE_KEY,
    RATE_KEY,
    STABILITY_COLUMNS,
    markdown_summary,
    metric_cells,
    rate_figure,
    stability,
    write_csv,
)
from cooppin.study.spec import StudySpec, load_spec
from cooppin.study.table import study_table

#: The shipped spec of the study.
RATE_SPEC = "rate"

@dataclass
class RateStudyResult:
    """What :func:`rate_study` did and wrote.

    Attributes:
        folder: The study's folder ``OUT``.
        rows: One dict per (case, controller, noise, rate), the columns of ``rate.csv``.
        stability: One dict per (case, controller, noise), the columns of ``rate_stability.csv``.
        studies: The sub-studies run, by folder relative to ``OUT``.
        interrupted: True after Ctrl-C or SIGTERM (nothing written but the finished points).
        terminated: True after SIGTERM.
        wall_s: Wall time of this call [s].
        table, markdown, figure: The files written (None when interrupted; no figure without rows).
    """

    folder: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    stability: list[dict[str, Any]] = field(default_factory=list)
    studies: dict[str, StudyResult] = field(default_factory=dict)
    interrupted: bool = False
    terminated: bool = False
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


def _factor(spec: StudySpec, key: str) -> Factor:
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


def _continuous_overrides(spec: StudySpec) -> dict[str, Any]:
    """The spec's overrides without its ``control.*`` keys (but the torque limit, which the continuous loop has)."""
    return {k: v for k, v in spec.overrides.items() if not k.startswith("control.") or k == "control.torque_limit"}


def _refusal(base: Scenario, overrides: dict[str, Any]) -> str | None:
    """Why the sensor model refuses these overrides (one line), or None."""
    try:
        scenario = apply_overrides(base, overrides, where="rate study")
        DigitalControl.from_dict(scenario.control)
    except CoopPinError as exc:
        text = " ".join(str(exc).split())
        at = text.find("[control].")
        return text[at:] if at >= 0 else text
    return None


def _plan(spec: StudySpec, case: str, rates: list[float], noises: list[bool]) -> _Plan:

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
    from cooppin.theory.sampled import Law, force_loop_design, lowest_stable_rate

    run = prepare(spec.run_options(base_scenario(spec.scenario, spec.case), controller,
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
def _collect(folder: Path, plans: list[_Plan], controllers: Sequence[str], rates: list[float],
             noises: list[bool]) -> list[dict[str, Any]]:
    """The rows of ``rate.csv`` from the sub-studies' tables (points not run yet, e.g. past --limit, left out)."""
    rows: list[dict[str, Any]] = []
    for plan in plans:
        tables: dict[bool | None, list[dict[str, Any]]] = {}
        for sub, _, noise in plan.studies:
            tables[noise] = study_table(folder / sub).to_pylist() if (folder / sub / "study.json").is_file() else []
        for c in controllers:
            ref = next((r for r in tables.get(None, []) if r["controller"] == c), None)
            ref_cells = {f"{m}_continuous": v for m, v in metric_cells(ref).items()}
            if ref is not None:
                rows.append({"case": plan.case, "controller": c, "noise": "off", "rate_hz": 0.0,
                             "status": ref["status"], "reason": ref["reason"] or "", "t_stop": ref["t_stop"],
                             **metric_cells(ref), **ref_cells, "wall_time_s": ref["wall_time_s"],
                             "point_id": ref["point_id"]})
            for noise in noises:
                got = {float(r[RATE_KEY]): r for r in tables.get(noise, []) if r["controller"] == c}
                for rate in rates:
                    key = {"case": plan.case, "controller": c, "noise": _noise_name(noise), "rate_hz": rate}
                    if (noise, rate) in plan.refused:
                        rows.append({**key, "status": "refused", "reason": plan.refused[(noise, rate)],
                                     "t_stop": math.nan, **metric_cells(None), **ref_cells, "wall_time_s": math.nan,
                                     "point_id": ""})
                    elif rate in got:
                        r = got[rate]
                        rows.append({**key, "status": r["status"], "reason": r["reason"] or "", "t_stop": r["t_stop"],
                                     **metric_cells(r), **ref_cells, "wall_time_s": r["wall_time_s"],
                                     "point_id": r["point_id"]})
    return rows


def _stability_rows(rows: list[dict[str, Any]], plans: list[_Plan], specs: dict[str, StudySpec],
                    controllers: Sequence[str], noises: list[bool]) -> list[dict[str, Any]]:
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
def _options(spec: StudySpec, cases: Sequence[str] | None, controllers: Sequence[str] | None,
             rates: Sequence[float] | None, noise: Sequence[bool] | None,
             duration: float | None) -> tuple[StudySpec, list[str], list[float], list[bool]]:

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
    rate_list = _rates((_factor(spec, RATE_KEY).values or ()) if rates is None else rates, "--rates")
    noise_list = _noises((_factor(spec, NOISE_KEY).values or ()) if noise is None else noise, "--noise")
    _check_continuous(spec)
    return spec, case_list, rate_list, noise_list


def rate_study(out: str | Path = "studies/rate", spec: str | Path | StudySpec = RATE_SPEC,
               cases: Sequence[str] | None = None, controllers: Sequence[str] | None = None,
               rates: Sequence[float] | None = None, noise: Sequence[bool] | None = None,
               duration: float | None = None, limit: int | None = None, workers: int | None = None,
               scheduler: str | None = None, executor: Executor | None = None, progress: bool | None = None,
               figure: bool = True, overwrite: bool = False) -> RateStudyResult:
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
        overwrite: Replace the ``study.json`` of a sub-study run with other options (else refused).

    The local pool spawns fresh processes: a script that calls this needs the
    ``if __name__ == "__main__":`` guard.

    Raises:
        OptionError, ScenarioError: A bad spec or option, before anything runs.
    """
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
        ex, slots = open_executor(stack, executor, scheduler, workers, spec.scenario, case_list[0])
        for plan in plans:
            for sub, sub_spec, _ in plan.studies:
                res = run_study(sub_spec, folder / sub, executor=ex, slots=slots, limit=limit, progress=progress,
                                report=False, overwrite=overwrite)
                result.studies[sub] = res
                if res.interrupted:
                    result.interrupted, result.terminated = True, res.terminated
                    result.wall_s = time.perf_counter() - start
                    return result
    _write(result, spec, plans, case_list, rate_list, noise_list, figure, start)
    return result


def _write(result: RateStudyResult, spec: StudySpec, plans: list[_Plan], case_list: list[str],
           rate_list: list[float], noise_list: list[bool], figure: bool, start: float) -> None:
    """The sub-studies' rows into ``result``; then ``rate.csv``, ``rate_stability.csv``, the figure, ``rate.md``."""
    folder = result.folder
    controllers_run = list(spec.controllers)
    result.rows = _collect(folder, plans, controllers_run, rate_list, noise_list)
    specs = {p.case: dataclasses.replace(spec, case=p.case) for p in plans}
    result.stability = _stability_rows(result.rows, plans, specs, controllers_run, noise_list)
    result.table = write_csv(folder / "rate.csv", CSV_COLUMNS, result.rows)
    write_csv(folder / "rate_stability.csv", STABILITY_COLUMNS, result.stability)
    if figure and result.rows:
        result.figure = rate_figure(result.rows, result.stability, case_list, controllers_run, folder / "rate.png")
    result.wall_s = time.perf_counter() - start
    result.markdown = folder / "rate.md"
    result.markdown.write_text(markdown_summary(spec, result.rows, result.stability, case_list, result.figure,
                                                result.wall_s))
