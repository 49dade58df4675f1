"""``cooppin sweep`` and ``cooppin sweep-report``: robustness studies over many runs."""

from __future__ import annotations

from cooppin.cli import ArgumentParser, positive_float


def _positive_int(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def _share(text: str) -> float:
    import argparse

    value = positive_float(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be in (0, 1]")
    return value


def add_sweep_arguments(p: ArgumentParser) -> None:
    """Options of ``sweep``."""
    p.add_argument("spec", metavar="SPEC", help="study spec TOML file, or a shipped study (robustness, smoke)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="study folder: results.parquet, study.json, report.md, figures/ (a rerun resumes)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                       help="local worker processes (default: every core)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the workers of a running dask.distributed scheduler (e.g. tcp://127.0.0.1:8786)")
    p.add_argument("--limit", type=_positive_int, default=None, metavar="K", help="only the first K points")
    p.add_argument("--keep-records", action="store_true", help="keep each point's run record under DIR/runs/<id>/")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="do not write the report at the end")


def sweep_command(args) -> int:
    """Run or resume a study; print what was run and where the results are. Exit 130 after Ctrl-C."""
    import sys

    from cooppin.study.execute import run_study

    result = run_study(args.spec, args.out, workers=args.workers, scheduler=args.scheduler, limit=args.limit,
                       keep_records=args.keep_records, progress=False if args.no_progress else None,
                       report=not args.no_report)
    print(f"{result.points} points: {result.ran} run now, {result.skipped} already done, "
          f"{result.failed} failed; {result.wall_s:.1f} s")
    print(f"results: {result.folder / 'results.parquet'}")
    if result.report is not None:
        print(f"report: {result.report}")
    if result.interrupted:
        print("cooppin: interrupted; finished rows are kept, rerun the same command to resume", file=sys.stderr)
        return 130
    return 0


def add_sweep_report_arguments(p: ArgumentParser) -> None:
    """Options of ``sweep-report``."""
    p.add_argument("folder", metavar="DIR", help="a study folder written by cooppin sweep")
    p.add_argument("--rms-threshold", type=positive_float, default=0.01, metavar="M",
                   help="RMS tracking error that counts as broken [m] (default 0.01)")
    p.add_argument("--fail-share", type=_share, default=0.25, metavar="F",
                   help="failure rate of a bin that counts as failing (default 0.25)")
    p.add_argument("--no-figures", action="store_true", help="write report.md only")


def sweep_report_command(args) -> int:
    """Write DIR/report.md and DIR/figures/*.png; print the report's path."""
    from cooppin.study.report import write_report

    print(write_report(args.folder, threshold=args.rms_threshold, fail_share=args.fail_share,
                       figures=not args.no_figures))
    return 0
