#!/usr/bin/env python3
"""Regenerate the cached baseline tables that ship with cooppin (sweeps/benchmark/baselines-SUITE.csv).

Runs the built-in controllers (cooppin.benchmark.BASELINES) through each shipped suite with
`cooppin benchmark --baselines run`, checks every run record with `cooppin check-record`'s checks
(every sample, --tol 1e-6) and writes the table only if every record passes. The table's header
gives the suite, the cooppin version, the git commit and the date it was made from, the wall
time and the record checks.

    python scripts/benchmark_baselines.py --workers 2                 # both suites
    python scripts/benchmark_baselines.py --suite quick --workers 2   # one
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _commit() -> str:
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return sha + (" (with uncommitted changes)" if dirty else "")


def _check_records(folder: Path, rows: list[dict]) -> tuple[int, list[str]]:
    from cooppin.record import load_record
    from cooppin.record.check import check_record, verdict

    bad = []
    checked = 0
    for row in rows:
        if row["record"] is None:
            bad.append(f"{row['scenario']}/{row['condition']}/{row['controller']}: no record ({row['status']})")
            continue
        record = load_record(folder / row["record"])
        if record.t.size == 0:
            bad.append(f"{row['record']}: no samples ({row['status']}: {row['reason']})")
            continue
        passed, line = verdict(check_record(record), 1e-6)
        checked += 1
        if not passed:
            bad.append(f"{row['record']}: {line}")
    return checked, bad


def regenerate(suite: str, out: Path, workers: int | None, scheduler: str | None) -> Path:
    from cooppin import __version__
    from cooppin.benchmark.run import run_benchmark
    from cooppin.benchmark.suite import SUITES_DIR
    from cooppin.benchmark.table import cache_text

    result = run_benchmark(out / suite, suite=suite, baselines="run", workers=workers, scheduler=scheduler)
    if result.interrupted:
        raise SystemExit("interrupted: no table written")
    checked, bad = _check_records(result.folder, result.rows)
    if bad:
        raise SystemExit("record checks failed, no table written:\n" + "\n".join(bad))
    header = {"suite": suite, "cooppin": __version__, "commit": _commit(),
              "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
              "wall_time_s": f"{result.wall_s:.1f} on {scheduler or f'{workers or 0} local workers (0: every core)'}",
              "record_checks": f"{checked} of {len(result.rows)} records pass cooppin check-record (--tol 1e-6)"}
    path = REPO / "sweeps" / SUITES_DIR / f"baselines-{suite}.csv"
    path.write_text(cache_text(result.rows, header))
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="benchmark_baselines.py", description=__doc__.splitlines()[0])
    p.add_argument("--suite", nargs="+", default=["quick", "standard"], choices=["quick", "standard"])
    p.add_argument("--out", type=Path, default=REPO / "benchmark_runs",
                   help="where the runs go (default: ./benchmark_runs)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None)
    where.add_argument("--scheduler", default=None)
    args = p.parse_args(argv)
    for suite in args.suite:
        print(regenerate(suite, args.out, args.workers, args.scheduler))
    return 0


if __name__ == "__main__":
    sys.exit(main())
