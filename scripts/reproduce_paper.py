#!/usr/bin/env python3
"""Reproduce the paper's Section 5: both cases under the linear PID, nonlinear PID and
Chebyshev NN controllers, Table 1 and Table 2 beside the paper's values (markdown and
CSV) and Figs. 4-19 (PNG). A run that fails is reported in the tables and the others
go on; the exit code is 1 if any run failed or stopped early."""

import shlex
import sys
from pathlib import Path

try:
    import cooppin  # noqa: F401
except ImportError:  # running from a source checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cooppin.cli import ArgumentParser, positive_float, run
from cooppin.reproduce import CASES, DEFAULT_DURATION, ReproduceOptions, parse_choices, reproduce
from cooppin.scenario.spec import CONTROLLERS, PLANTS


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="reproduce_paper.py", description=__doc__)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: DIR/case{1,2}/{pid,npid,cnn}/ records, tables, figures/, README.md")
    p.add_argument("--cases", default=",".join(CASES), metavar="LIST",
                   help=f"comma-separated paper cases (default {','.join(CASES)})")
    p.add_argument("--controllers", default=",".join(CONTROLLERS), metavar="LIST",
                   help=f"comma-separated controllers, from {','.join(CONTROLLERS)} (default all)")
    p.add_argument("--duration", type=positive_float, default=DEFAULT_DURATION, metavar="S",
                   help=f"simulated time per run [s] (default {DEFAULT_DURATION:g}; the paper does not state it)")
    p.add_argument("--plant", choices=PLANTS, default="full",
                   help="full (all joints, grasps as constraints, default) or reduced (eq. 25)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (no matplotlib needed)")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    opts = ReproduceOptions(
        out=Path(args.out),
        cases=parse_choices(args.cases, CASES, "case"),
        controllers=parse_choices(args.controllers, CONTROLLERS, "controller"),
        duration=args.duration,
        plant=args.plant,
        figures=not args.no_figures,
    )
    command = shlex.join([Path(sys.argv[0]).name, *(sys.argv[1:] if argv is None else argv)])
    rep = reproduce(opts, log=lambda line: print(line, flush=True), command=command)
    print(f"done in {rep.wall_time_s:.1f} s: {opts.out / 'README.md'}")
    bad = [f"case {r.case} {r.controller}: {r.status}" for r in rep.runs if not r.ok]
    if bad:
        print(f"cooppin: {len(bad)} of {len(rep.runs)} runs did not complete: " + "; ".join(bad), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
