"""``cooppin check-plants``: the three plants side by side on a scenario (:mod:`cooppin.plant_check`)."""

from __future__ import annotations

import argparse
import json

from cooppin.cli import ArgumentParser, positive_float, positive_int


def add_check_plants_arguments(p: ArgumentParser) -> None:
    """Options of ``check-plants``.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("scenario", nargs="?", default="paper",
                   help="scenario TOML file or shipped name (default: paper), your own arms included")
    p.add_argument("--case", default=None, help="case of the scenario (paper: 1 or 2; default 2)")
    p.add_argument("--states", type=positive_int, default=50, metavar="K",
                   help="consistent states compared at an instant (default 50)")
    p.add_argument("--controllers", default=None, metavar="LIST",
                   help="comma-separated controllers of the whole runs (default: the scenario's); "
                        "'none' for no runs")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated time of each run [s] (default: the scenario's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled states and torques (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def check_plants_command(args: argparse.Namespace) -> int:
    """Run ``check-plants``: print the comparison (or JSON). Returns 0.

    Args:
        args: The parsed command line.
    """
    from cooppin.plant_check import check_plants

    controllers = None
    if args.controllers is not None:
        controllers = [] if args.controllers == "none" else [c for c in args.controllers.split(",") if c]
    agreement = check_plants(args.scenario, case=args.case, states=args.states, controllers=controllers,
                             duration=args.duration, seed=args.seed)
    print(json.dumps(agreement.to_dict(), indent=1) if args.json else agreement.format())
    return 0
