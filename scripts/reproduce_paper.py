#!/usr/bin/env python3
"""Reproduce the paper's Section 5: both cases under the linear PID, nonlinear PID and
Chebyshev NN controllers, Table 1 and Table 2 beside the paper's values (markdown and
CSV) and Figs. 4-19 (PNG). A run that fails is reported in the tables and the others
go on; the exit code is 1 if any run failed or stopped early.

The same as ``cooppin reproduce``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("reproduce", "reproduce_paper.py"))
