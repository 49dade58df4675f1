#!/usr/bin/env python3
"""Speed of cooppin: for the default run and each controller and plant, the
median wall time; the integrator's evaluations, its Jacobians (one batch of
states each) and the logged samples; the states evaluated in all and the
microseconds per state; the real-time factor; and the time the same states
spend inside Pinocchio calls alone, with the ratio of the two.

The same as ``cooppin bench``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("bench", "bench.py"))
