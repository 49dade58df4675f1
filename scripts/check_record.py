#!/usr/bin/env python3
"""Re-check a run record against eqs. (1), (9), the grasp closure, the force
split (12)-(13) and the metrics, from its summary.json alone (Pinocchio
directly, not the simulator). Prints the largest relative residuals; exits 1
if any exceeds --tol."""

import json
import sys
from pathlib import Path

try:
    import cooppin  # noqa: F401
except ImportError:  # running from a source checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cooppin.cli import ArgumentParser, positive_float, run
from cooppin.record.check import check_record


def main(argv=None) -> int:
    parser = ArgumentParser(prog="check_record.py", description=__doc__)
    parser.add_argument("record", help="folder with timeseries.csv and summary.json")
    parser.add_argument("--tol", type=positive_float, default=1e-6, help="largest accepted residual (default 1e-6)")
    parser.add_argument("--every", type=int, default=1, help="check every k-th sample (default 1: all)")
    args = parser.parse_args(argv)
    worst = check_record(args.record, every=max(1, args.every))
    print(json.dumps(worst, indent=2))
    bad = {k: v for k, v in worst.items() if not v <= args.tol}
    if bad:
        print(f"cooppin: error: residuals above {args.tol:g}: {', '.join(sorted(bad))}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
