#!/usr/bin/env python3
"""Run one cooppin simulation; with no arguments, the paper's Case 2 under the
nonlinear PID on the full-order plant for 6 s.

The same as ``cooppin simulate``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("simulate", "simulate.py"))
