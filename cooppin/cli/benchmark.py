"""``cooppin benchmark``: the built-in controllers and yours through a suite, a leaderboard and figures."""

from __future__ import annotations

import argparse
import sys

from cooppin.cli import ArgumentParser, positive_int


def add_benchmark_arguments(p: ArgumentParser) -> None:
    """Options of ``benchmark``.

    Args:
        p: The command's parser.
    """
    p.add_argument("--controller", action="append", default=[], metavar="FILE.py:CLASS",
                   help="a controller of yours (or a registered name) to rank against the baselines; repeatable")
    p.add_argument("--suite", default="quick", metavar="NAME",
                   help="standard, quick (default), or a suite TOML file")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder: results.parquet, leaderboard.md/.html, figures/, studies/ (a rerun resumes)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="local worker processes (default: every core)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the workers of a running dask.distributed scheduler")
    p.add_argument("--baselines", choices=("cached", "run", "write"), default="cached",
                   help="cached (default): with --controller, the baselines come from the shipped table when it "
                        "matches the suite; run: run them too; write: run them and write the shipped table "
                        "(scripts/benchmark_baselines.py)")
    p.add_argument("--no-figures", action="store_true", help="no figures/")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")


def benchmark_command(args: argparse.Namespace) -> int:
    """Run the benchmark; print the standings and where the outputs are. Exit 130 after Ctrl-C, 143 after SIGTERM.

    Args:
        args: The parsed options of :func:`add_benchmark_arguments`.
    """
    from cooppin.benchmark.run import run_benchmark
    from cooppin.errors import Terminated

    result = run_benchmark(args.out, suite=args.suite, controllers=args.controller, baselines=args.baselines,
                           workers=args.workers, scheduler=args.scheduler,
                           progress=False if args.no_progress else None, figures=not args.no_figures)
    if result.interrupted:
        how, code = ("terminated", Terminated.exit_code) if result.terminated else ("interrupted", 130)
        print(f"cooppin: {how}; finished runs are kept, rerun the same command to resume", file=sys.stderr)
        return code
    labels = {r["controller"]: r["label"] for r in result.rows}
    cached = "" if result.cached is None else " (baselines cached)"
    print(f"suite {result.suite.name}: {len(result.rows)} runs{cached}; {result.wall_s:.1f} s")
    width = max([len(v) for v in labels.values()] + [10])
    for s in result.standings:
        print(f"{s.place:>3}. {labels.get(s.controller, s.controller):<{width}}  score {s.score:.2f}  "
              f"failures {s.failures}")
    for key in ("results", "markdown", "html", "cache"):
        if key not in result.outputs:
            continue
        print(f"{key}: {result.outputs[key]}")
    return 0
