#!/usr/bin/env python3
"""Re-check a run record against eqs. (1), (9), the grasp closure, the force
split (12)-(13) and the metrics, from its summary.json alone (Pinocchio
directly, not the simulator). Prints the largest relative residuals; exits 1
if any exceeds --tol.

The same as ``cooppin check-record``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("check-record", "check_record.py"))
