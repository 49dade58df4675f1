"""Reproduce the paper's Section 5: both cases, three controllers, Tables 1-2, Figs. 4-19.

:func:`reproduce` runs every (case, controller) pair through
:func:`cooppin.runner.simulate`, each into its own run record, and then builds
everything else from those records and from the controller objects:

``OUT/case{k}/{controller}/``
    the run record (``timeseries.csv``, ``summary.json``), or ``error.txt``
    if the run could not be made;
``OUT/case{k}/table1.md``, ``table1.csv``
    Table 1: each controller's adjustable parameters, the paper's list beside
    ours as counted by ``Controller.parameters()``;
``OUT/case{k}/table2.md``, ``table2.csv``
    Table 2: ISE, IAE, ITAE (101)-(103) recomputed from the record's ``e``
    columns, the paper's values beside, and the ratios ours/paper;
``OUT/case{k}/figures/figNN_*.png``
    Figs. 4-11 (Case 1) or 12-19 (Case 2), overlaying the controllers that ran;
``OUT/README.md``
    what was run (duration, plant, integrator, status per run) with the tables.

A run that fails (a controller that cannot be built, an error in the loop) is
reported as ``failed: <reason>`` in the tables and the README; the other runs
go on. The paper's Table 2 follows its Case 2; it gives no numbers for Case 1.
"""

from __future__ import annotations

import csv
import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cooppin.errors import CoopPinError, InputError, OptionError
from cooppin.plants import PLANTS
from cooppin.record.metrics import performance_indices
from cooppin.record.record import SUMMARY, TIMESERIES, Record, load_record
from cooppin.runner import RunOptions, prepare, simulate

#: The paper's two cases and the first figure number of each.
CASES = ("1", "2")
#: The paper's three controllers, in its legend order: linear PID (28), nonlinear PID (63), Chebyshev NN (94).
PAPER_CONTROLLERS = ("pid", "npid", "cnn")
FIRST_FIGURE = {"1": 4, "2": 12}
#: The project's duration [s]; the paper does not state one (docs/design.md).
DEFAULT_DURATION = 6.0
METRICS = ("ISE", "IAE", "ITAE")

#: Display names, with the equation of each control law.
LABELS = {"pid": "linear PID (28)", "npid": "nonlinear PID (63)", "cnn": "Chebyshev NN (94)"}

#: Table 2 of the paper (it follows the Case 2 text).
PAPER_TABLE2: dict[str, dict[str, float]] = {
    "pid": {"ISE": 0.006854, "IAE": 0.1952, "ITAE": 0.5843},
    "npid": {"ISE": 1.654e-5, "IAE": 0.009621, "ITAE": 0.0187},
    "cnn": {"ISE": 7.68e-7, "IAE": 0.001887, "ITAE": 0.005779},
}
#: The case whose numbers the paper's Table 2 gives.
PAPER_TABLE2_CASE = "2"

#: Table 1 of the paper: adjustable parameters, with the shapes the paper gives (None: not given).
PAPER_TABLE1: dict[str, tuple[tuple[str, str | None], ...]] = {
    "pid": (("kappa_p", "diag 3"), ("kappa_I", "diag 3"), ("kappa_d", "diag 3"), ("K_I", "diag 6")),
    "npid": (("kbar_p", "diag 3"), ("kbar_I", "diag 3"), ("kbar_d", "diag 3"), ("K_I", "diag 6"),
             ("k_0", "diag 3"), ("k_1", "diag 3")),
    "cnn": (("Lambda", None), ("K_D", None), ("K_I", None), ("Q_M", "126x126"), ("Q_C", "234x234"),
            ("Q_G", "42x42"), ("Q_tau", "42x42")),
}
#: Scalars the paper's values fix: Section 5 gives every PID/NPID gain as a diagonal; for the
#: CNN it gives the Q shapes only (full or diagonal is not said) and no size for Lambda, K_D, K_I.
PAPER_COUNT = {
    "pid": "15 (diagonals of Sec. 5)",
    "npid": "21 (diagonals of Sec. 5)",
    "cnn": "not stated (Q_M..Q_tau: 74,160 entries as full matrices, 444 as diagonals; "
           "Lambda, K_D, K_I sizes not given)",
}


@dataclass(frozen=True)
class ReproduceOptions:
    """What to reproduce.

    Attributes:
        out: Output folder (created).
        cases: Paper cases, from ``"1"``, ``"2"``.
        controllers: From :data:`PAPER_CONTROLLERS`, in legend order.
        duration: Simulated time per run [s].
        plant: ``"full"`` or ``"reduced"``.
        scenario: Scenario file or shipped name (default the paper's).
        figures: Draw the figures (needs matplotlib).
    """

    out: Path
    cases: tuple[str, ...] = CASES
    controllers: tuple[str, ...] = PAPER_CONTROLLERS
    duration: float = DEFAULT_DURATION
    plant: str = "full"
    scenario: str | Path = "paper"
    figures: bool = True

    def __post_init__(self):
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "cases", tuple(str(c) for c in self.cases))
        object.__setattr__(self, "controllers", tuple(self.controllers))
        _check_choices("case", self.cases, CASES)
        _check_choices("controller", self.controllers, PAPER_CONTROLLERS)
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
            raise OptionError(f"duration must be a finite number > 0 s, got {self.duration!r}")
        if self.plant not in PLANTS:
            raise OptionError(f"unknown plant {self.plant!r}; choose one of: {', '.join(PLANTS)}")


def _check_choices(what: str, values: Sequence[str], allowed: Sequence[str]) -> None:
    if not values:
        raise OptionError(f"no {what} given; choose from: {', '.join(allowed)}")
    for v in values:
        if v not in allowed:
            raise OptionError(f"unknown {what} {v!r}; choose from: {', '.join(allowed)}")
    if len(set(values)) != len(values):
        raise OptionError(f"{what} listed twice in {','.join(values)}")


def parse_choices(text: str, allowed: Sequence[str], what: str) -> tuple[str, ...]:
    """``"pid,npid"`` -> ``("pid", "npid")``, each checked against ``allowed`` (OptionError if not)."""
    values = tuple(part.strip() for part in str(text).split(",") if part.strip())
    _check_choices(what, values, allowed)
    return values


@dataclass
class RunOutcome:
    """One (case, controller) run.

    Attributes:
        status: ``"ok"``, ``"stopped: ..."`` (record of the part that ran) or ``"failed: ..."`` (no record).
        record: The record read back from ``directory`` (None if failed).
        metrics: ISE, IAE, ITAE recomputed from the record's ``e`` columns.
        wall_time_s: Wall time of the whole call (prepare, simulate, write).
    """

    case: str
    controller: str
    directory: Path
    status: str
    record: Record | None = None
    metrics: dict[str, float] | None = None
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        """True if the run completed (status ``"ok"``)."""
        return self.status == "ok"

    @property
    def summary(self) -> dict:
        """The record's ``summary.json`` (empty if the run failed and left no record)."""
        return {} if self.record is None else self.record.summary


@dataclass
class ParameterCount:
    """A controller's adjustable parameters (Table 1), from the controller object."""

    controller: str
    status: str
    shapes: dict[str, tuple[int, ...]] = field(default_factory=dict)
    count: int | None = None


@dataclass
class CaseResult:
    """Everything produced for one case."""

    case: str
    folder: Path
    runs: list[RunOutcome]
    parameters: list[ParameterCount]
    figures: list[Path] = field(default_factory=list)
    figure_status: str = "not drawn"


@dataclass
class Reproduction:
    """The outcome of :func:`reproduce`."""

    options: ReproduceOptions
    cases: list[CaseResult]
    wall_time_s: float

    @property
    def runs(self) -> list[RunOutcome]:
        """Every (case, controller) run, case by case."""
        return [r for c in self.cases for r in c.runs]

    @property
    def all_ok(self) -> bool:
        """True if every run completed."""
        return all(r.ok for r in self.runs)


def _reason(exc: BaseException) -> str:
    """One line saying why something failed."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, CoopPinError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _run_options(opts: ReproduceOptions, case: str, controller: str) -> RunOptions:
    return RunOptions(scenario=opts.scenario, case=case, controller=controller, duration=float(opts.duration),
                      plant=opts.plant)


def _clear(folder: Path) -> None:
    """Remove what an earlier reproduction left in a run folder (so no stale record is read)."""
    for name in (TIMESERIES, SUMMARY, "error.txt"):
        p = folder / name
        if p.is_file():
            p.unlink()


def run_one(opts: ReproduceOptions, case: str, controller: str) -> RunOutcome:
    """Simulate one (case, controller) into ``OUT/case{k}/{controller}`` and read the record back.

    Any failure is caught and returned as a ``failed: ...`` outcome (with the traceback in
    ``error.txt`` when it is not a cooppin error), so that the other runs go on.
    """
    folder = opts.out / f"case{case}" / controller
    start = time.perf_counter()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _clear(folder)
    except OSError as exc:
        raise InputError(f"cannot write to {folder}: {exc.strerror}") from None
    try:
        simulate(_run_options(opts, case, controller), out=folder, progress=False, overwrite=True)
        record = load_record(folder)
    except Exception as exc:  # noqa: BLE001 - any failure of one run is reported, the others go on
        detail = "" if isinstance(exc, CoopPinError) else "\n" + traceback.format_exc()
        (folder / "error.txt").write_text(f"failed: {_reason(exc)}\n{detail}")
        return RunOutcome(case, controller, folder, f"failed: {_reason(exc)}",
                          wall_time_s=time.perf_counter() - start)
    status = str(record.summary.get("status", "unknown"))
    metrics = performance_indices(record.t, record.task("e")) if record.t.size else None
    return RunOutcome(case, controller, folder, status, record, metrics, time.perf_counter() - start)


def count_parameters(opts: ReproduceOptions, case: str, controller: str) -> ParameterCount:
    """Table 1 row: build the controller exactly as the run does and count ``parameters()``."""
    try:
        ctrl = prepare(_run_options(opts, case, controller)).controller
        shapes = {name: tuple(int(s) for s in np.shape(v)) for name, v in ctrl.parameters().items()}
        return ParameterCount(controller, "ok", shapes, int(ctrl.parameter_count()))
    except Exception as exc:  # noqa: BLE001 - reported in the table
        return ParameterCount(controller, f"failed: {_reason(exc)}")


# ---------------------------------------------------------------- tables


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def _md_cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _shape(shape: tuple[int, ...]) -> str:
    return "x".join(map(str, shape)) if shape else "scalar"


def table1_rows(result: CaseResult) -> list[dict]:
    """Table 1 as rows (one per controller): the paper's parameters beside ours."""
    rows = []
    for pc in result.parameters:
        paper = PAPER_TABLE1.get(pc.controller, ())
        paper_names = [name for name, _ in paper]
        ours = list(pc.shapes)
        rows.append({
            "case": result.case,
            "controller": pc.controller,
            "status": pc.status,
            "paper_parameters": "; ".join(name if s is None else f"{name} [{s}]" for name, s in paper),
            "paper_count": PAPER_COUNT.get(pc.controller, ""),
            "our_parameters": "; ".join(f"{name} [{_shape(s)}]" for name, s in pc.shapes.items()),
            "our_count": "" if pc.count is None else pc.count,
            "our_count_paper_names": "" if pc.count is None else sum(
                int(np.prod(s)) for name, s in pc.shapes.items() if name in paper_names),
            "missing_from_ours": "" if pc.count is None else "; ".join(n for n in paper_names if n not in ours),
            "extra_in_ours": "" if pc.count is None else "; ".join(n for n in ours if n not in paper_names),
        })
    return rows


def table2_rows(result: CaseResult) -> list[dict]:
    """Table 2 as rows: our ISE, IAE, ITAE, the paper's (Case 2 only) and the ratios ours/paper."""
    rows = []
    with_paper = result.case == PAPER_TABLE2_CASE
    for run in result.runs:
        row: dict = {"case": result.case, "controller": run.controller, "status": run.status,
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


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})


def table1_markdown(result: CaseResult) -> str:
    """Table 1 for one case, as markdown."""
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
            + _md_table(header, body) + "\n\n"
            "Ours are counted from each controller object's `parameters()`: a shape [k] is k values (a "
            "diagonal gain counts its diagonal entries). The paper's Section 5 writes the integral gains as "
            "kappa_f and K_f; its Table 1 calls them kappa_I and K_I, as we do. In the PID laws K_I is the "
            "gain of the internal-force error (35); in the CNN law (94) K_I multiplies the integral of that "
            "error.\n")


def table2_markdown(result: CaseResult) -> str:
    """Table 2 for one case, as markdown (paper's values and ratios only for Case 2)."""
    with_paper = result.case == PAPER_TABLE2_CASE
    header = ["Controller", "Status"] + [f"{k}" for k in METRICS]
    if with_paper:
        header += [f"paper {k}" for k in METRICS] + [f"{k} ours/paper" for k in METRICS]
    body = []
    for row in table2_rows(result):
        line = [LABELS.get(row["controller"], row["controller"]), row["status"]]
        line += [_fmt(row[k] if row[k] != "" else None) for k in METRICS]
        if with_paper:
            line += [_fmt(row[f"paper_{k}"] if row[f"paper_{k}"] != "" else None) for k in METRICS]
            line += [_fmt(row[f"ratio_{k}"] if row[f"ratio_{k}"] != "" else None, 3) for k in METRICS]
        body.append(line)
    if with_paper:
        note = ("The paper's values are its Table 2, which follows the Case 2 text; it does not state the "
                "simulated duration.")
    else:
        note = ("The paper gives no performance indices for Case 1 (its Table 2 follows Case 2), so there is "
                "nothing to compare with here. For reference, its Table 2 (Case 2) reads: "
                + "; ".join(f"{LABELS[c]} ISE {_fmt(v['ISE'])}, IAE {_fmt(v['IAE'])}, ITAE {_fmt(v['ITAE'])}"
                            for c, v in PAPER_TABLE2.items()) + ".")
    return (f"### Table 2 (Case {result.case}): performance indices (101)-(103)\n\n"
            + _md_table(header, body) + "\n\n"
            "ISE = int ||e_o||^2 dt [m^2 s], IAE = int ||e_o|| dt [m s], ITAE = int t ||e_o|| dt [m s^2] "
            "(the norm mixes metres and radians, as in the paper), recomputed from each record's `e` columns "
            "by trapezoids over the logged samples. A stopped run's indices cover only the part that ran. "
            + note + "\n")


def write_tables(result: CaseResult) -> list[Path]:
    """Write ``table1`` and ``table2`` (.md and .csv) into the case folder."""
    folder = result.folder
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "table1.md", folder / "table1.csv", folder / "table2.md", folder / "table2.csv"]
    paths[0].write_text(table1_markdown(result))
    _write_csv(paths[1], table1_rows(result))
    paths[2].write_text(table2_markdown(result))
    _write_csv(paths[3], table2_rows(result))
    return paths


# ---------------------------------------------------------------- figures and README


def draw_figures(result: CaseResult, duration: float) -> None:
    """The case's eight figures from the records that exist (sets ``figures`` and ``figure_status``)."""
    from cooppin.viz.figures import paper_figures

    records = {r.controller: r.record for r in result.runs if r.record is not None and r.record.t.size}
    if not records:
        result.figure_status = "not drawn: no run produced a record"
        return
    names = {r.controller: LABELS.get(r.controller, r.controller) + ("" if r.ok else " (stopped)")
             for r in result.runs}
    folder = result.folder / "figures"
    result.figures = paper_figures(records, folder, FIRST_FIGURE[result.case],
                                   context=f"Case {result.case}, {duration:g} s", names=names)
    result.figure_status = "ok"


def _integrator_text(summary: Mapping) -> str:
    integ = summary.get("integrator") or {}
    if not integ:
        return "-"
    method = integ.get("method", "?")
    if method == "rk4":
        return f"rk4, step {integ.get('step'):g} s"
    step = integ.get("step") or 0.0
    cap = f", max step {step:g} s" if step else ""
    return f"{method}, rtol {integ.get('rtol'):g}, atol {integ.get('atol'):g}{cap}"


def readme_text(rep: Reproduction, command: str | None = None) -> str:
    """The ``README.md`` of a reproduction: what ran, how, and the tables."""
    o = rep.options
    lines = [
        "# Reproduction of Izadbakhsh, Nasiri, Menhaj (2023), Section 5",
        "",
        "\"Linear/Nonlinear PID Control of Cooperative Multiple Robot Manipulators: A Robust Approach\", "
        "AUT J. Model. Simul. 55(1), 2023: two planar 3R arms carrying a bar, Tables 1-2 and Figs. 4-19.",
        "",
        f"- scenario: `{o.scenario}`; cases: {', '.join(o.cases)}; controllers: {', '.join(o.controllers)}",
        f"- simulated duration: {o.duration:g} s per run (the project's choice; the paper does not state it)",
        f"- plant: {o.plant}",
        f"- total wall time: {rep.wall_time_s:.1f} s",
    ]
    if command:
        lines.append(f"- command: `{command}`")
    lines += ["", "Initial joint angles: `ik` means solved by inverse kinematics from x_od(0) with the "
              "scenario's elbow branches (for the paper's Case 2 this is the paper's q(0); the paper's Case 1 "
              "q(0) holds the bar at -x_od(0), see docs/design.md), `paper` the paper's vector.",
              "", "## Runs", ""]
    header = ["Case", "Controller", "Status", "Integrator", "Initial q", "Samples", "Sim wall time [s]",
              "Max closure violation [m]", "Record"]
    body = []
    for run in rep.runs:
        s = run.summary
        viol = (s.get("max_constraint_violation") or {}).get("position")
        initial = (s.get("initial") or {}).get("mode", "-")
        body.append([run.case, run.controller, run.status, _integrator_text(s), initial, s.get("samples", "-"),
                     _fmt(s.get("wall_time_s"), 3), _fmt(viol, 3),
                     f"`{run.directory.relative_to(o.out)}/`" if run.record is not None
                     else f"`{run.directory.relative_to(o.out)}/error.txt`"])
    lines += [_md_table(header, body), ""]
    for case in rep.cases:
        lines += [f"## Case {case.case}", "", table1_markdown(case), table2_markdown(case),
                  f"Figures ({case.figure_status}):", ""]
        lines += [f"- `{p.relative_to(o.out)}`" for p in case.figures]
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------- orchestration


def reproduce(opts: ReproduceOptions, log: Callable[[str], None] | None = None,
              command: str | None = None) -> Reproduction:
    """Run every requested (case, controller), then write the tables, figures and README.

    Args:
        opts: What to run and where to write it.
        log: Called with one progress line per run (e.g. ``print``); None for silence.
        command: The command line, quoted in the README.

    Returns:
        The :class:`Reproduction`; ``all_ok`` is False if any run failed or stopped.
    """
    say = log or (lambda _line: None)
    if opts.figures:
        from cooppin.viz.figures import require_matplotlib

        require_matplotlib()
    try:
        opts.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output folder {opts.out}: {exc.strerror}") from None
    start = time.perf_counter()
    total = len(opts.cases) * len(opts.controllers)
    k = 0
    cases = []
    for case in opts.cases:
        runs, params = [], []
        for controller in opts.controllers:
            k += 1
            say(f"[{k}/{total}] case {case} {controller}: simulating {opts.duration:g} s on the {opts.plant} plant ...")
            run = run_one(opts, case, controller)
            done = f"[{k}/{total}] case {case} {controller}: {run.status} ({run.wall_time_s:.1f} s wall)"
            if run.metrics is not None:
                done += "  " + "  ".join(f"{m} {run.metrics[m]:.4g}" for m in METRICS)
            say(done)
            runs.append(run)
            params.append(count_parameters(opts, case, controller))
        result = CaseResult(case, opts.out / f"case{case}", runs, params)
        write_tables(result)
        if opts.figures:
            try:
                draw_figures(result, opts.duration)
            except CoopPinError as exc:
                result.figure_status = f"failed: {_reason(exc)}"
            say(f"case {case}: tables written, figures {result.figure_status} ({len(result.figures)} PNG)")
        cases.append(result)
    rep = Reproduction(opts, cases, time.perf_counter() - start)
    (opts.out / "README.md").write_text(readme_text(rep, command))
    return rep
