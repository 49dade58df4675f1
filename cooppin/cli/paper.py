"""``cooppin reproduce``: the paper's Section 5, both cases and three controllers, with tables and figures."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from cooppin.cli import ArgumentParser, positive_float


def add_reproduce_arguments(p: ArgumentParser) -> None:
    """Options of ``reproduce``.

    Args:
        p: The command's parser, to which its options are added.
    """
    from cooppin.plants import DEFAULT_PLANT, PLANTS
    from cooppin.reproduce import CASES, DEFAULT_DURATION, PAPER_CONTROLLERS

    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: DIR/case{1,2}/{pid,npid,cnn}/ records, tables, figures/, README.md")
    p.add_argument("--cases", default=",".join(CASES), metavar="LIST",
                   help=f"comma-separated paper cases (default {','.join(CASES)})")
    p.add_argument("--controllers", default=",".join(PAPER_CONTROLLERS), metavar="LIST",
                   help=f"comma-separated controllers, from {','.join(PAPER_CONTROLLERS)} (default all)")
    p.add_argument("--duration", type=positive_float, default=DEFAULT_DURATION, metavar="S",
                   help=f"simulated time per run [s] (default {DEFAULT_DURATION:g}; the paper does not state it)")
    p.add_argument("--plant", choices=tuple(PLANTS), default=DEFAULT_PLANT,
                   help=f"the plant (default {DEFAULT_PLANT}): pinocchio (Pinocchio's constrained dynamics), "
                        "full (the same in numpy) or reduced (eq. 25)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")


def reproduce_command(args: argparse.Namespace) -> int:
    """Run the reproduction; exit 1 if any run failed or stopped early.

    Args:
        args: The parsed command line.
    """
    from cooppin.reproduce import CASES, PAPER_CONTROLLERS, ReproduceOptions, parse_choices, reproduce

    opts = ReproduceOptions(
        out=Path(args.out),
        cases=parse_choices(args.cases, CASES, "case"),
        controllers=parse_choices(args.controllers, PAPER_CONTROLLERS, "controller"),
        duration=args.duration,
        plant=args.plant,
        figures=not args.no_figures,
    )
    command = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])
    rep = reproduce(opts, log=lambda line: print(line, flush=True), command=command)
    print(f"done in {rep.wall_time_s:.1f} s: {opts.out / 'README.md'}")
    bad = [f"case {r.case} {r.controller}: {r.status}" for r in rep.runs if not r.ok]
    if bad:
        print(f"cooppin: {len(bad)} of {len(rep.runs)} runs did not complete: " + "; ".join(bad), file=sys.stderr)
        return 1
    return 0
