#!/usr/bin/env python3
"""Figures of one or more run records (any scenario: m arms, planar or spatial): the payload
path, the tracking errors, and per arm the joint angles, torques and internal wrench.

The same as ``cooppin plot``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("plot", "plot_record.py"))
