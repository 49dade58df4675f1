#!/usr/bin/env python3
"""Figures of one or more run records (any scenario: m arms, planar or spatial): the payload
path, the tracking errors, and per arm the joint angles, torques and internal wrench."""

import sys
from pathlib import Path

try:
    import cooppin  # noqa: F401
except ImportError:  # running from a source checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cooppin.cli import ArgumentParser, run
from cooppin.record import load_record
from cooppin.viz.figures import record_figures, require_matplotlib


def main(argv=None) -> int:
    parser = ArgumentParser(prog="plot_record.py", description=__doc__)
    parser.add_argument("records", nargs="+", help="run record folders (overlaid; same layout)")
    parser.add_argument("--out", required=True, help="folder for the PNG files")
    args = parser.parse_args(argv)
    require_matplotlib()
    records = {Path(r).name or str(r): load_record(r) for r in args.records}
    for path in record_figures(records, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
