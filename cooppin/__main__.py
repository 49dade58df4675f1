"""``python -m cooppin <command>``: a thin front over the package's layers.

Commands:
    describe URDF   what cooppin reads from a URDF, and D, C, G, J_e at a state.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence

from cooppin.cli import ArgumentParser, float_list, run


def _describe(args) -> int:
    from cooppin.model.arm import Arm
    from cooppin.model.describe import describe_arm, format_description

    arm = Arm(args.urdf, ee_frame=args.frame, task=args.task, name="arm")
    q = float_list(args.q) if args.q else None
    dq = float_list(args.dq) if args.dq else None
    desc = describe_arm(arm, q, dq)
    if args.json:
        print(json.dumps(desc))
    else:
        print(format_description(desc, with_state=q is not None or dq is not None))
    return 0


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(prog="cooppin", description="Cooperative manipulation on Pinocchio.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    d = sub.add_parser("describe", help="what cooppin reads from a URDF")
    d.add_argument("urdf", help="URDF path, shipped URDF name (planar_3r) or example-robot-data robot (ur5)")
    d.add_argument("--frame", default=None, help="end-effector frame (link or fixed joint); default: the robot's")
    d.add_argument("--task", choices=("planar", "spatial"), default="planar", help="task space (default planar)")
    d.add_argument("--q", nargs="+", metavar="RAD", help="joint positions [rad or m], spaces or commas")
    d.add_argument("--dq", nargs="+", metavar="RAD/S", help="joint velocities [rad/s or m/s]")
    d.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    d.set_defaults(func=_describe)
    return parser


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
