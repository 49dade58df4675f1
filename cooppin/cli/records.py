"""``cooppin plot``, ``cooppin check-record`` and ``cooppin compare``: what can be done with run records."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cooppin.cli import ArgumentParser, positive_float, positive_int


def add_plot_arguments(p: ArgumentParser) -> None:
    """Options of ``plot``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("records", nargs="+", help="run record folders (overlaid; same layout)")
    p.add_argument("--out", required=True, help="folder for the PNG files")


def plot_command(args: argparse.Namespace) -> int:
    """Figures of one or more run records.

    The payload path, the tracking errors, and per arm the joint angles, torques and internal wrench.

    Args:
        args: The parsed command line.
    """
    from cooppin.record import load_record
    from cooppin.viz.figures import record_figures, require_matplotlib

    require_matplotlib()
    records = {Path(r).name or str(r): load_record(r) for r in args.records}
    for path in record_figures(records, args.out):
        print(path)
    return 0


def add_check_record_arguments(p: ArgumentParser) -> None:
    """Options of ``check-record``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("record", help="folder with timeseries.csv and summary.json")
    p.add_argument("--tol", type=positive_float, default=1e-6, help="largest accepted residual (default 1e-6)")
    p.add_argument("--every", type=positive_int, default=1, help="check every k-th sample (default 1: all)")
    p.add_argument("--json", action="store_true", help="print only the residuals as JSON (the machine form)")


def check_record_command(args: argparse.Namespace) -> int:
    """Re-derive eqs. (1), (9), the closure, the split (12)-(13) and the metrics; exit 1 above --tol.

    Args:
        args: The parsed command line.
    """
    from cooppin.record.check import check_record, verdict

    worst = check_record(args.record, every=args.every)
    passed, line = verdict(worst, args.tol)
    if args.json:
        print(json.dumps(worst, indent=2))
    else:
        print(line)
        print(json.dumps(worst, indent=2))
    if not passed:
        bad = sorted(k for k, v in worst.items() if not v <= args.tol)
        print(f"cooppin: error: residuals above {args.tol:g}: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


def add_compare_arguments(p: ArgumentParser) -> None:
    """Options of ``compare``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("records", nargs="+", help="run record folders, side by side")
    p.add_argument("--all", action="store_true", help="list every compared entry, not only the main ones and "
                                                      "those that differ")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")


def compare_command(args: argparse.Namespace) -> int:
    """Print the runs' metrics, controller, gains, plant, integrator and scenario side by side.

    Args:
        args: The parsed command line.
    """
    from cooppin.record import load_record
    from cooppin.record.compare import compare, format_comparison

    records = [load_record(r) for r in args.records]
    table = compare(records, names=[str(r) for r in args.records], everything=args.all)
    print(json.dumps(table, indent=2) if args.json else format_comparison(table))
    return 0
