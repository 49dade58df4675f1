"""``cooppin bench``: speed of the default run and of each controller and plant, medians side by side.

``--arms 2,3,4,6`` times the same on m arms around one payload (the cost's growth
with m); ``--peer mujoco`` times cooppin against MuJoCo running the same closed chain
and controller (the optional ``[bench]`` extra).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from cooppin.cli import ArgumentParser, positive_float


def add_bench_arguments(p: ArgumentParser) -> None:
    """Options of ``bench``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("--duration", type=positive_float, default=6.0, help="simulated seconds per run (default 6)")
    p.add_argument("--repeats", type=int, default=3,
                   help="runs per configuration, interleaved; medians reported (default 3); with --sweep: "
                        "rounds, each a share of the points on --workers, then on one")
    p.add_argument("--controllers", default=None,
                   help="comma-separated (default npid,pid,cnn; with --arms or --peer: npid,pid)")
    p.add_argument("--plants", default=None,
                   help="comma-separated (default pinocchio,full,reduced; with --arms or --peer: pinocchio); "
                        "each plant's speed-up over the numpy full-order plant is printed")
    p.add_argument("--scenario", default="paper", metavar="LIST",
                   help="scenario TOML file or shipped name (default: paper, Case 2); several, comma-separated, "
                        "are interleaved and each one's wall time printed over the first's")
    p.add_argument("--case", default=None, help="case of the scenario (paper: 1 or 2; default 2)")
    p.add_argument("--profile", action="store_true",
                   help="profile one run of the first controller and plant instead: where the Python time goes "
                        "per evaluation (cProfile, the functions with the most time of their own)")
    p.add_argument("--arms", default=None, metavar="LIST",
                   help="time the controllers on m planar arms around one payload for each m in LIST "
                        "(e.g. 2,3,4,6): cost per simulated second, states, us/state, and cost(m)/cost(m_min) "
                        "against m/m_min")
    p.add_argument("--peer", choices=("mujoco",), default=None,
                   help="time cooppin's full-order plant against MuJoCo (weld constraints, the same Python "
                        "controller) on the paper's system; needs the [bench] extra")
    p.add_argument("--peer-dt", default="1e-4,5e-4,1e-3", metavar="LIST",
                   help="with --peer: MuJoCo's time steps [s] (default 1e-4,5e-4,1e-3)")
    p.add_argument("--sweep", action="store_true",
                   help="time study points instead: --points of the default run on --workers processes and a "
                        "quarter as many on one, in --repeats interleaved rounds, and the throughput ratio")
    p.add_argument("--points", type=int, default=1000, help="with --sweep: points on --workers (default 1000)")
    p.add_argument("--workers", type=int, default=2, help="with --sweep: worker processes (default 2)")
    p.add_argument("--single-points", type=int, default=None,
                   help="with --sweep: points on one worker (default: a quarter of --points, at least 10)")


def bench_command(args: argparse.Namespace) -> int:
    """Print the medians of interleaved repeats (see :mod:`cooppin.bench`).

    Args:
        args: The parsed command line.
    """
    from cooppin.bench import bench, format_rows, plant_ratios
    from cooppin.cli import CoopPinErrorFromArgs
    from cooppin.control.registry import controller_class
    from cooppin.plants import DEFAULT_PLANT, PLANTS

    if args.sweep:
        return _bench_sweep(args)
    if args.repeats < 1:
        raise CoopPinErrorFromArgs("--repeats must be >= 1")
    if args.arms is not None and args.peer is not None:
        raise CoopPinErrorFromArgs("--arms and --peer are separate benches; give one")
    focused = args.arms is not None or args.peer is not None
    controllers = [c for c in (args.controllers or ("npid,pid" if focused else "npid,pid,cnn")).split(",") if c]
    plants = [p for p in (args.plants or (DEFAULT_PLANT if focused or args.profile else
                                          f"{DEFAULT_PLANT},full,reduced")).split(",") if p]
    configs = []
    for controller in controllers:
        controller_class(controller)  # an unknown name is one line, before anything runs
        for plant in plants:
            if plant not in PLANTS:
                raise CoopPinErrorFromArgs(f"unknown plant {plant!r}; choose one of: {', '.join(PLANTS)}")
            configs.append((controller, plant))
    if args.profile:
        return _bench_profile(args, configs[0])
    if args.peer is not None:
        if len(plants) != 1:
            raise CoopPinErrorFromArgs("--peer compares one cooppin plant with MuJoCo; give one in --plants")
        return _bench_peer(args, controllers, plants[0])
    if args.arms is not None:
        return _bench_scaling(args, configs)
    scenarios = [s for s in args.scenario.split(",") if s]
    if len(scenarios) > 1:
        return _bench_scenarios(args, scenarios, configs)
    rows = bench(configs, args.duration, args.repeats, scenario=scenarios[0], case=args.case,
                 on_round=_round_printer(args.repeats))
    print(format_rows(rows))
    for line in plant_ratios(rows):
        print(line)
    return 0


def _bench_profile(args: argparse.Namespace, config: tuple[str, str]) -> int:
    """``bench --profile``: one run of ``config`` (controller, plant) under cProfile, after a warm-up run."""
    import cProfile
    import io
    import pstats

    from cooppin.bench.runs import run_once

    run_once(*config, args.duration, args.scenario, args.case, None)  # imports and first-call costs out
    profiler = cProfile.Profile()
    profiler.enable()
    _, result, counts = run_once(*config, args.duration, args.scenario, args.case, None)
    profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(25)
    print(f"{config[0]} on the {config[1]} plant, {args.duration:g} s: {counts[3]} states evaluated "
          f"({result.nfev} one-state, {counts[1]} Jacobians, {counts[2]} samples); status {result.status}")
    print("The profiler's own overhead inflates every time below; the proportions are what counts.")
    print(text.getvalue().rstrip())
    return 0


def _bench_scenarios(args: argparse.Namespace, scenarios: list[str], configs: list[tuple[str, str]]) -> int:
    """``bench --scenario A,B``: the configurations on each scenario, interleaved, and B's cost over A's."""
    from cooppin.bench import bench_scenarios, format_rows, scenario_ratios

    rows = bench_scenarios(scenarios, configs, args.duration, args.repeats, case=args.case,
                           on_round=_round_printer(args.repeats))
    for sc, table in rows.items():
        print(f"{sc}:")
        print(format_rows(table))
    for line in scenario_ratios(rows):
        print(line)
    return 0


def _round_printer(repeats: int) -> Callable[[int], None]:
    return lambda k: print(f"round {k + 1}/{repeats} done", file=sys.stderr, flush=True)


def _bench_scaling(args: argparse.Namespace, configs: list[tuple[str, str]]) -> int:
    """``bench --arms LIST``: the configurations on m arms for each m (see :func:`cooppin.bench.bench_scaling`)."""
    from cooppin.bench import bench_scaling, format_scaling
    from cooppin.cli import CoopPinErrorFromArgs

    try:
        arms = [int(a) for a in args.arms.replace(",", " ").split()]
    except ValueError:
        raise CoopPinErrorFromArgs(f"--arms takes whole numbers of arms, got {args.arms!r}") from None
    if not arms or min(arms) < 1:
        raise CoopPinErrorFromArgs(f"--arms takes numbers of arms >= 1, got {args.arms!r}")
    arms = sorted(set(arms))
    rows = bench_scaling(arms, configs, args.duration, args.repeats, on_round=_round_printer(args.repeats))
    print(format_scaling(rows))
    return 0


def _bench_peer(args: argparse.Namespace, controllers: list[str], plant: str) -> int:
    """``bench --peer mujoco``: cooppin and MuJoCo, interleaved (see :func:`cooppin.bench.bench_peer`)."""
    from cooppin.bench import bench_peer, format_peer
    from cooppin.cli import CoopPinErrorFromArgs, float_list

    steps = float_list([args.peer_dt])
    if not steps or min(steps) <= 0:
        raise CoopPinErrorFromArgs(f"--peer-dt takes time steps > 0 s, got {args.peer_dt!r}")
    rows = bench_peer(args.duration, args.repeats, steps, controllers, on_round=_round_printer(args.repeats),
                      plant=plant)
    print(format_peer(rows))
    return 0


def _bench_sweep(args: argparse.Namespace) -> int:
    """``bench --sweep``: study points through the local process pool, on --workers and on one."""
    from cooppin.bench import bench_sweep, format_sweep
    from cooppin.cli import CoopPinErrorFromArgs

    if args.points < 1 or args.workers < 1 or (args.single_points is not None and args.single_points < 1):
        raise CoopPinErrorFromArgs("--points, --workers and --single-points must be >= 1")
    many, one = bench_sweep(args.points, args.workers, args.single_points, duration=args.duration,
                            rounds=args.repeats,
                            on_phase=lambda text: print(f"running {text} ...", file=sys.stderr, flush=True))
    for line in format_sweep(many, one, args.duration):
        print(line)
    return 0
