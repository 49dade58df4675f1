#!/usr/bin/env python3
"""Regenerate the cached baseline table of a shipped suite (sweeps/benchmark/baselines-SUITE.csv).

Runs the built-in controllers through the suite, checks every run record with
`cooppin check-record`'s checks and writes the table (its commit and date in its
header) only if every record passes:

    python scripts/benchmark_baselines.py --suite quick --out runs/quick --workers 2
    python scripts/benchmark_baselines.py --suite standard --out runs/standard --workers 2

The same as ``cooppin benchmark --baselines write``; ``--help`` lists the options."""

import sys

from cooppin.__main__ import script_main

if __name__ == "__main__":
    sys.exit(script_main("benchmark", "benchmark_baselines.py", ["--baselines", "write", *sys.argv[1:]]))
