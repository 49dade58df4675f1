#!/usr/bin/env python3
"""Run one cooppin simulation; with no arguments, the paper's Case 2 under the
nonlinear PID on the full-order plant for 6 s. ``--help`` lists the options."""

import sys
from pathlib import Path

try:
    import cooppin  # noqa: F401
except ImportError:  # running from a source checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cooppin.__main__ import add_simulate_arguments, simulate_command
from cooppin.cli import ArgumentParser, run


def main(argv=None) -> int:
    parser = ArgumentParser(prog="simulate.py", description=__doc__)
    add_simulate_arguments(parser)
    return simulate_command(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(run(main))
