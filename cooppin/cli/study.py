"""``cooppin sweep``, ``cooppin sweep-report`` and ``cooppin study``: studies over many runs."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from cooppin.cli import ArgumentParser, positive_float, positive_int

if TYPE_CHECKING:  # the command's modules load when it runs
    from cooppin.study import RateStudyResult, StudyResult


def _share(text: str) -> float:
    import argparse

    value = positive_float(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be in (0, 1]")
    return value


def _add_executor_arguments(p: ArgumentParser) -> None:
    """``--workers N`` or ``--scheduler ADDRESS``: where a study's points run."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="local worker processes (default: every core)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the workers of a running dask.distributed scheduler (e.g. tcp://127.0.0.1:8786)")


def add_sweep_arguments(p: ArgumentParser) -> None:
    """Options of ``sweep``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("spec", metavar="SPEC", help="study spec TOML file, or a shipped study (robustness, smoke)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="study folder: results.parquet, study.json, report.md, figures/ (a rerun resumes)")
    _add_executor_arguments(p)
    p.add_argument("--limit", type=positive_int, default=None, metavar="K", help="only the first K points")
    p.add_argument("--keep-records", action="store_true", help="keep each point's run record under DIR/runs/<id>/")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the study.json of another study in DIR (its rows stay in the table; those of "
                        "the same runs are reused)")


def _stopped(result: StudyResult | RateStudyResult) -> int:
    """After Ctrl-C (exit 130) or SIGTERM (exit 143): one line saying the finished rows are kept."""
    import sys

    from cooppin.errors import Terminated

    how, code = ("terminated", Terminated.exit_code) if result.terminated else ("interrupted", 130)
    print(f"cooppin: {how}; finished rows are kept, rerun the same command to resume", file=sys.stderr)
    return code


def sweep_command(args: argparse.Namespace) -> int:
    """Run or resume a study; print what was run and where the results are. Exit 130 after Ctrl-C, 143 after SIGTERM.

    Args:
        args: The parsed command line.
    """
    from cooppin.study.execute import run_study

    result = run_study(args.spec, args.out, workers=args.workers, scheduler=args.scheduler, limit=args.limit,
                       keep_records=args.keep_records, progress=False if args.no_progress else None,
                       report=not args.no_report, overwrite=args.overwrite)
    print(f"{result.points} points: {result.ran} run now, {result.skipped} already done, "
          f"{result.failed} failed; {result.wall_s:.1f} s")
    print(f"results: {result.folder / 'results.parquet'}")
    if result.report is not None:
        print(f"report: {result.report}")
    return _stopped(result) if result.interrupted else 0


def add_sweep_report_arguments(p: ArgumentParser) -> None:
    """Options of ``sweep-report``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("folder", metavar="DIR", help="a study folder written by cooppin sweep")
    p.add_argument("--rms-threshold", type=positive_float, default=0.01, metavar="M",
                   help="RMS tracking error that counts as broken [m] (default 0.01)")
    p.add_argument("--fail-share", type=_share, default=0.25, metavar="F",
                   help="failure rate of a bin that counts as failing (default 0.25)")
    p.add_argument("--no-figures", action="store_true", help="write report.md only")


def sweep_report_command(args: argparse.Namespace) -> int:
    """Write DIR/report.md, DIR/sensitivity.parquet and DIR/figures/*.png (under the folder's lock).

    Prints the sensitivity indices and the report's path.

    Args:
        args: The parsed command line.
    """
    from cooppin.study.folder import study_lock
    from cooppin.study.report import write_report

    with study_lock(args.folder):
        report = write_report(args.folder, threshold=args.rms_threshold, fail_share=args.fail_share,
                              figures=not args.no_figures)
    text = report.read_text()
    start = text.find("## Global sensitivity")
    if start >= 0:
        end = text.find("\n## ", start + 1)
        print(text[start:] if end < 0 else text[start:end + 1])
    print(report)
    return 0


# ---------------------------------------------------------------- cooppin study
#: The studies ``cooppin study`` runs.
STUDIES = ("rate",)


def _names(text: str) -> list[str]:
    import argparse

    names = [part for part in text.replace(",", " ").split() if part]
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names nothing")
    if len(set(names)) < len(names):
        raise argparse.ArgumentTypeError(f"{text!r} repeats a name")
    return names


def _rates(text: str) -> list[float]:
    import argparse

    values = [positive_float(part) for part in _names(text)]
    if len(set(values)) < len(values):
        raise argparse.ArgumentTypeError(f"{text!r} repeats a rate")
    return values


def _noise(text: str) -> list[bool]:
    import argparse

    names = _names(text)
    bad = [n for n in names if n not in ("off", "on")]
    if bad:
        raise argparse.ArgumentTypeError(f"{bad[0]!r} is not off or on")
    return [n == "on" for n in names]


def add_study_arguments(p: ArgumentParser) -> None:
    """Options of ``study``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("study", choices=STUDIES,
                   help="rate: the metrics (101)-(103), the peak torque and internal-force error against the "
                        "control rate, and where each controller goes unstable (docs/studies.md)")
    p.add_argument("--out", default="studies/rate", metavar="DIR",
                   help="study folder: rate.csv, rate.md, rate.png and one sub-study per case and noise "
                        "(a rerun resumes; default studies/rate)")
    p.add_argument("--spec", default="rate", metavar="SPEC",
                   help="study spec with a grid on control.rate_hz and control.noise (default: the shipped rate)")
    _add_executor_arguments(p)
    p.add_argument("--cases", type=_names, default=None, metavar="1,2", help="cases to run (default 1,2)")
    p.add_argument("--controllers", type=_names, default=None, metavar="pid,npid,cnn",
                   help="controllers (default: the spec's)")
    p.add_argument("--rates", type=_rates, default=None, metavar="HZ,...",
                   help="control rates [Hz] (default: the spec's, 100 to 10000)")
    p.add_argument("--noise", type=_noise, default=None, metavar="off,on",
                   help="off, on or off,on: without and/or with the lab sensor preset (default: the spec's, both)")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated time per run [s] (default: the spec's, 6)")
    p.add_argument("--limit", type=positive_int, default=None, metavar="K",
                   help="only the first K points of each sub-study (the fastest rates come first)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--no-figure", action="store_true", help="do not draw rate.png")
    p.add_argument("--overwrite", action="store_true", help="replace the study.json of other sub-studies in DIR")


def study_command(args: argparse.Namespace) -> int:
    """Run or resume a study; print where each controller goes unstable and where the outputs are.

    Args:
        args: The parsed command line.
    """
    from cooppin.study.rate import rate_study

    result = rate_study(args.out, spec=args.spec, cases=args.cases, controllers=args.controllers, rates=args.rates,
                        noise=args.noise, duration=args.duration, limit=args.limit, workers=args.workers,
                        scheduler=args.scheduler, progress=False if args.no_progress else None,
                        figure=not args.no_figure, overwrite=args.overwrite)
    ran = sum(r.ran for r in result.studies.values())
    skipped = sum(r.skipped for r in result.studies.values())
    print(f"{ran + skipped} points: {ran} run now, {skipped} already done; {result.wall_s:.1f} s")
    if result.interrupted:
        return _stopped(result)

    def hz(v: float | None) -> str:
        return "-" if v is None else f"{v:.4g}"

    print(f"{'case':<5}{'controller':<11}{'noise':<6}{'stable from':>12}{'unstable at':>12}{'theory':>10}  [Hz]")
    for s in result.stability:
        print(f"{s['case']:<5}{s['controller']:<11}{s['noise']:<6}{hz(s['stable_from_hz']):>12}"
              f"{hz(s['highest_unstable_hz']):>12}{hz(s['theory_force_loop_hz']):>10}")
    for path in (result.table, result.markdown, result.figure):
        if path is not None:
            print(path)
    return 0
