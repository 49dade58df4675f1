"""``cooppin check-gains``: the paper's stability conditions for a scenario's system and gains.

The options become a :class:`~cooppin.theory.check.GainCheckOptions`;
:func:`~cooppin.gain_check.check_gains` computes, and
:func:`~cooppin.theory.report.format_report` prints (or ``--json``).
"""

from __future__ import annotations

import argparse
import json

from cooppin.cli import ArgumentParser, add_scenario_arguments, finite_float, positive_float
from cooppin.theory.check import CHECKED_CONTROLLERS, DEFAULT_TRANSIENT


def add_check_gains_arguments(p: ArgumentParser) -> None:
    """Options of ``check-gains``.

    Args:
        p: The command's parser, to which its options are added.
    """
    from cooppin.scenario.spec import INITIAL_MODES

    add_scenario_arguments(p)
    p.add_argument("--controller", choices=CHECKED_CONTROLLERS, default=None,
                   help="pid (28), Theorem 1, or npid (63), Theorem 2; default: the scenario's")
    p.add_argument("--initial", choices=INITIAL_MODES, default=None,
                   help="initial q (sets ||y0|| of (60)): ik (default), paper, q")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="horizon of the bounds and of the simulation [s] (paper scenario: 6)")
    p.add_argument("--position-margin", type=_nonnegative, default=0.02, metavar="M",
                   help="half-width of the sampled box of payload positions about x_od(t) [m] (default 0.02)")
    p.add_argument("--angle-margin", type=_nonnegative, default=0.05, metavar="RAD",
                   help="half-width of the sampled box of payload orientations [rad] (default 0.05)")
    p.add_argument("--region-from-run", action="store_true",
                   help="simulate first and widen the box to 1.1 x the largest tracking error of the run")
    p.add_argument("--transient", type=_nonnegative, default=DEFAULT_TRANSIENT, metavar="S",
                   help="measure sup ||y(t)|| for t >= S [s] (default 1)")
    p.add_argument("--no-simulate", action="store_true", help="skip the simulations (no measured sup ||y||)")
    p.add_argument("--no-simulate-selected", action="store_true",
                   help="do not simulate the gains found by the gain selection (common factor)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _nonnegative(text: str) -> float:
    """Argparse type: a finite float >= 0."""
    value = finite_float(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value



def check_gains_command(args: argparse.Namespace) -> int:
    """Run ``check-gains`` from parsed arguments; print the report (or JSON).

    Args:
        args: The parsed command line.

    Returns:
        0: the conditions' verdict is in the report, not in the exit code.
    """
    from cooppin.gain_check import check_gains
    from cooppin.theory.check import GainCheckOptions
    from cooppin.theory.report import finite, format_report

    opts = GainCheckOptions(
        scenario=args.scenario, case=args.case, initial=args.initial, controller=args.controller,
        duration=args.duration, position_margin=args.position_margin, angle_margin=args.angle_margin,
        region_from_run=args.region_from_run, transient=args.transient, simulate=not args.no_simulate,
        simulate_selected=not args.no_simulate_selected,
    )
    report = finite(check_gains(opts, progress=None))  # bars on stderr when it is a terminal
    if args.json:
        print(json.dumps(report, allow_nan=False))
    else:
        print(format_report(report))
    return 0
