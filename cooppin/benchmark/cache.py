"""Writing the cached baseline table of a shipped suite (``--baselines write``, ``scripts/benchmark_baselines.py``).

After a benchmark that ran the baselines, :func:`write_cache` checks every run record with
``cooppin check-record``'s checks (every sample, ``--tol`` 1e-6) and writes
``sweeps/benchmark/baselines-SUITE.csv`` (:func:`~cooppin.benchmark.table.cache_text`) only if
every one passes. Its header gives the suite, the cooppin version, the git commit and the date it
was made from, the wall time and the record checks.
"""

from __future__ import annotations

import datetime
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cooppin.benchmark.suite import SUITES, SUITES_DIR, Suite
from cooppin.benchmark.table import cache_text
from cooppin.errors import InputError, OptionError
from cooppin.record import load_record
from cooppin.record.check import check_record, verdict
from cooppin.resources import resource_dir
from cooppin.version import __version__


def shipped_cache(suite: Suite) -> Path | None:
    """Where the cached baseline table of a shipped suite goes (None for any other suite).

    Args:
        suite: The suite.
    """
    shipped = resource_dir("sweeps") / SUITES_DIR
    if suite.name not in SUITES or suite.source.resolve() != (shipped / f"{suite.name}.toml").resolve():
        return None
    return shipped / f"baselines-{suite.name}.csv"


def cache_target(suite: Suite) -> Path:
    """:func:`shipped_cache`, or a one-line refusal (``--baselines write`` of a suite that is not shipped).

    Args:
        suite: The suite.

    Raises:
        OptionError: Not a shipped suite.
    """
    path = shipped_cache(suite)
    if path is None:
        raise OptionError(f"--baselines write: {suite.source} is not a shipped suite ({', '.join(SUITES)})")
    return path


def source_commit(folder: Path) -> str:
    """The git commit of the checkout holding ``folder`` (and whether it has uncommitted changes).

    Args:
        folder: A folder inside the checkout.
    """
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True,
                             check=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=folder,
                               capture_output=True, text=True, check=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return sha + (" (with uncommitted changes)" if dirty else "")


def failed_checks(folder: Path, rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[str]]:
    """The records that fail ``cooppin check-record`` at ``--tol`` 1e-6: (of ok runs, of failed runs), one line each.

    A failed run (diverged, stopped) may leave a record the checks refuse (a plant thrown far
    from its closure); it is a failure on the board either way. An ok run's record must pass.

    Args:
        folder: The benchmark's folder (the rows' records are relative to it).
        rows: Result rows.
    """
    of_ok: list[str] = []
    of_failed: list[str] = []
    for row in rows:
        where = f"{row['scenario']}/{row['condition']}/{row['controller']}"
        bad = of_ok if row["status"] == "ok" else of_failed
        if row["record"] is None:
            bad.append(f"{where}: no record ({row['status']})")
            continue
        record = load_record(folder / row["record"])
        if record.t.size == 0:
            bad.append(f"{where}: no samples ({row['status']})")
            continue
        passed, line = verdict(check_record(record), 1e-6)
        if not passed:
            bad.append(f"{where} ({row['status']}): {line.removeprefix('check-record: ')}")
    return of_ok, of_failed


def write_cache(suite: Suite, folder: Path, rows: Sequence[dict[str, Any]], wall: str,
                extra: dict[str, str] | None = None) -> Path:
    """Check every record, then write the cached baseline table of a shipped suite.

    Args:
        suite: A shipped suite (its table goes beside it).
        folder: The benchmark's folder.
        rows: The baselines' result rows.
        wall: The wall time and where the runs ran, for the header.
        extra: More header lines (key: value).

    Raises:
        OptionError: Not a shipped suite.
        InputError: The record of an ok run fails its check (nothing is written).
    """
    path = cache_target(suite)
    of_ok, of_failed = failed_checks(folder, rows)
    if of_ok:
        raise InputError(f"--baselines write: {len(of_ok)} record(s) of ok runs fail, no table written: "
                         f"{'; '.join(of_ok)}")
    checks = f"{len(rows) - len(of_failed)} of {len(rows)} records pass cooppin check-record (--tol 1e-6)"
    if of_failed:
        checks += f"; those that do not are failed runs: {'; '.join(of_failed)}"
    header = {"suite": suite.name, "cooppin": __version__, "commit": source_commit(path.parent),
              "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"), "wall_time": wall,
              **(extra or {}), "record_checks": checks}
    path.write_text(cache_text(rows, header))
    return path
