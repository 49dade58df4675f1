"""``cooppin bench``: speed of the default run and of each controller and plant, medians side by side."""

from __future__ import annotations

import sys

from cooppin.cli import ArgumentParser, positive_float


def add_bench_arguments(p: ArgumentParser) -> None:
    """Options of ``bench``."""
    p.add_argument("--duration", type=positive_float, default=6.0, help="simulated seconds per run (default 6)")
    p.add_argument("--repeats", type=int, default=3,
                   help="runs per configuration, interleaved; medians reported (default 3)")
    p.add_argument("--controllers", default="npid,pid,cnn", help="comma-separated (default npid,pid,cnn)")
    p.add_argument("--plants", default="full,reduced", help="comma-separated (default full,reduced)")
    p.add_argument("--sweep", action="store_true",
                   help="time study points instead: --points of the default run on --workers processes, then a "
                        "quarter as many on one, and the throughput ratio")
    p.add_argument("--points", type=int, default=1000, help="with --sweep: points on --workers (default 1000)")
    p.add_argument("--workers", type=int, default=2, help="with --sweep: worker processes (default 2)")
    p.add_argument("--single-points", type=int, default=None,
                   help="with --sweep: points on one worker (default: a quarter of --points, at least 10)")


def bench_command(args) -> int:
    """Print the medians of interleaved repeats (see :mod:`cooppin.bench`)."""
    from cooppin.bench import bench, format_rows, plant_ratios
    from cooppin.cli import CoopPinErrorFromArgs
    from cooppin.control.registry import controller_class
    from cooppin.plants import PLANTS

    if args.sweep:
        return _bench_sweep(args)
    if args.repeats < 1:
        raise CoopPinErrorFromArgs("--repeats must be >= 1")
    configs = []
    for controller in [c for c in args.controllers.split(",") if c]:
        controller_class(controller)  # an unknown name is one line, before anything runs
        for plant in [p for p in args.plants.split(",") if p]:
            if plant not in PLANTS:
                raise CoopPinErrorFromArgs(f"unknown plant {plant!r}; choose one of: {', '.join(PLANTS)}")
            configs.append((controller, plant))
    rows = bench(configs, args.duration, args.repeats,
                 on_round=lambda k: print(f"round {k + 1}/{args.repeats} done", file=sys.stderr, flush=True))
    print(format_rows(rows))
    for line in plant_ratios(rows):
        print(line)
    return 0


def _bench_sweep(args) -> int:
    """``bench --sweep``: study points through the local process pool, on --workers and on one."""
    from cooppin.bench import bench_sweep, format_sweep
    from cooppin.cli import CoopPinErrorFromArgs

    if args.points < 1 or args.workers < 1 or (args.single_points is not None and args.single_points < 1):
        raise CoopPinErrorFromArgs("--points, --workers and --single-points must be >= 1")
    many, one = bench_sweep(args.points, args.workers, args.single_points, duration=args.duration,
                            on_phase=lambda text: print(f"running {text} ...", file=sys.stderr, flush=True))
    for line in format_sweep(many, one, args.duration):
        print(line)
    return 0
