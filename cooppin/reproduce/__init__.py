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

import time
from collections.abc import Callable

from cooppin.errors import CoopPinError, InputError
from cooppin.reproduce.figures import draw_figures
from cooppin.reproduce.paper import (
    CASES,
    DEFAULT_DURATION,
    FIRST_FIGURE,
    LABELS,
    METRICS,
    PAPER_CONTROLLERS,
    PAPER_COUNT,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE2_CASE,
)
from cooppin.reproduce.readme import readme_text
from cooppin.reproduce.run import (
    CaseResult,
    ParameterCount,
    ReproduceOptions,
    Reproduction,
    RunOutcome,
    _reason,
    count_parameters,
    parse_choices,
    run_one,
)
from cooppin.reproduce.tables import table1_markdown, table1_rows, table2_markdown, table2_rows, write_tables

__all__ = [
    "CASES",
    "DEFAULT_DURATION",
    "FIRST_FIGURE",
    "LABELS",
    "METRICS",
    "PAPER_CONTROLLERS",
    "PAPER_COUNT",
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "PAPER_TABLE2_CASE",
    "CaseResult",
    "ParameterCount",
    "ReproduceOptions",
    "Reproduction",
    "RunOutcome",
    "count_parameters",
    "draw_figures",
    "parse_choices",
    "readme_text",
    "reproduce",
    "run_one",
    "table1_markdown",
    "table1_rows",
    "table2_markdown",
    "table2_rows",
    "write_tables",
]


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
