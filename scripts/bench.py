#!/usr/bin/env python3
"""Speed of cooppin: for the default run and each controller and plant, the
median wall time; the integrator's evaluations, its Jacobians (one batch of
states each) and the logged samples; the states evaluated in all and the
microseconds per state; the real-time factor; and the time the same states
spend inside Pinocchio calls alone, with the ratio of the two."""

import sys
from pathlib import Path

try:
    import cooppin  # noqa: F401
except ImportError:  # running from a source checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cooppin.bench import bench, format_rows, plant_ratios
from cooppin.cli import ArgumentParser, positive_float, run


def main(argv=None) -> int:
    parser = ArgumentParser(prog="bench.py", description=__doc__)
    parser.add_argument("--duration", type=positive_float, default=6.0, help="simulated seconds per run (default 6)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="runs per configuration, interleaved; medians reported (default 3)")
    parser.add_argument("--controllers", default="npid,pid,cnn", help="comma-separated (default npid,pid,cnn)")
    parser.add_argument("--plants", default="full,reduced", help="comma-separated (default full,reduced)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    configs = []
    for controller in [c for c in args.controllers.split(",") if c]:
        for plant in [p for p in args.plants.split(",") if p]:
            if controller not in ("pid", "npid", "cnn") or plant not in ("full", "reduced"):
                parser.error(f"unknown controller or plant: {controller}, {plant}")
            configs.append((controller, plant))
    rows = bench(configs, args.duration, args.repeats,
                 on_round=lambda k: print(f"round {k + 1}/{args.repeats} done", file=sys.stderr, flush=True))
    print(format_rows(rows))
    for line in plant_ratios(rows):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
