"""Running a suite: every (scenario, condition) pair as one sweep on one executor, then the table and the board.

:func:`run_benchmark` writes, under ``DIR``:

- ``specs/SCENARIO--CONDITION.toml``: the sweep spec of each pair (:func:`~cooppin.benchmark.suite.spec_text`);
- ``studies/SCENARIO/CONDITION/``: its study folder (``cooppin sweep``'s), every run record kept under
  ``runs/<point id>/``; a rerun into ``DIR`` skips the finished runs;
- ``results.parquet`` (:mod:`cooppin.benchmark.table`), ``leaderboard.md``, ``leaderboard.html``
  (:mod:`cooppin.benchmark.leaderboard`) and ``figures/*.png`` (:mod:`cooppin.benchmark.figures`).

The built-in baselines (:data:`BASELINES`) run unless user controllers are given and the cached
table of a shipped suite matches it (the same point ids: the same resolved runs); then only the
user's controllers run and are ranked against the cached rows.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cooppin.benchmark.cache import cache_target, shipped_cache
from cooppin.benchmark.metrics import METRICS, record_metrics
from cooppin.benchmark.ranking import Standing, rank
from cooppin.benchmark.suite import Condition, Suite, SuiteScenario, load_suite, spec_text
from cooppin.control.registry import controller_class
from cooppin.errors import CoopPinError, OptionError, ScenarioError, Terminated
from cooppin.scenario import apply_overrides, flatten, scenario_to_dict

if TYPE_CHECKING:
    from cooppin.study.spec import StudySpec

#: The built-in controllers every suite runs (the registered names). The baselines of
#: cooppin/control/baselines (``ct``, ``impedance``, ``bonitz_hsia``) join this list once registered.
BASELINES: tuple[str, ...] = ("pid", "npid", "cnn", "ct", "impedance", "bonitz_hsia")
#: How the baselines are had: ``cached`` (from the shipped table, with user controllers), ``run``, or
#: ``write`` (run, then write the shipped table: :mod:`cooppin.benchmark.cache`).
BASELINE_MODES = ("cached", "run", "write")


@dataclass(frozen=True)
class Pair:
    """One (scenario, condition) pair of a suite, as a sweep.

    Attributes:
        scenario: The suite's scenario.
        condition: The suite's condition.
        spec: Its sweep spec, loaded.
        folder: Its study folder, relative to the benchmark's folder.
    """

    scenario: SuiteScenario
    condition: Condition
    spec: StudySpec
    folder: str


@dataclass
class BenchmarkResult:
    """What :func:`run_benchmark` did.

    Attributes:
        folder: The benchmark's folder.
        suite: The suite run.
        controllers: Every controller on the board, baselines first.
        rows: The results table's rows.
        standings: The leaderboard's order.
        ran: Controllers run now (the others came from the cached table).
        cached: The cached table's header when its rows were used, else None.
        interrupted: True after Ctrl-C or SIGTERM (no table then).
        terminated: True after SIGTERM.
        wall_s: Wall time [s].
        outputs: What was written: ``results``, ``markdown``, ``html`` and the figures.
    """

    folder: Path
    suite: Suite
    controllers: list[str]
    rows: list[dict[str, Any]] = field(default_factory=list)
    standings: list[Standing] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    cached: dict[str, str] | None = None
    interrupted: bool = False
    terminated: bool = False
    wall_s: float = 0.0
    outputs: dict[str, Path] = field(default_factory=dict)


def controller_label(name: str) -> str:
    """How the leaderboard names a controller: a registered name as is, ``FILE.py:CLASS`` as ``CLASS (FILE.py)``.

    Args:
        name: The controller's name as the sweep runs it.
    """
    if ".py:" in name:
        file, _, cls = name.rpartition(":")
        return f"{cls} ({Path(file).name})"
    return name


def resolve_controllers(names: list[str]) -> list[str]:
    """User controllers checked and named as sweeps run them: ``FILE.py:CLASS`` with an absolute path.

    Args:
        names: Registered names or ``FILE.py:CLASS`` (relative to the working folder).

    Raises:
        OptionError: A controller cannot be loaded, or one is named twice (one line).
    """
    out = []
    for name in names:
        resolved = name
        if ".py:" in name:
            file, _, cls = name.rpartition(":")
            resolved = f"{Path(file).expanduser().resolve()}:{cls}"
        try:
            controller_class(resolved)
        except CoopPinError as exc:
            raise OptionError(f"--controller {name}: {' '.join(str(exc).split())}") from None
        except Exception as exc:  # noqa: BLE001 - the user's file may raise anything on import
            raise OptionError(f"--controller {name}: {type(exc).__name__}: {exc}") from None
        out.append(resolved)
    if len(set(out)) < len(out):
        raise OptionError(f"--controller names a controller twice: {names}")
    return out


def plan(suite: Suite, controllers: list[str], folder: Path) -> list[Pair]:
    """Write and load the sweep spec of every (scenario, condition) pair under ``controllers``.

    Args:
        suite: The suite.
        controllers: The controllers to run.
        folder: The benchmark's folder (the specs go to ``folder/specs/``).

    Raises:
        ScenarioError, OptionError: A pair the sweep machinery refuses, naming its spec file.
    """
    from cooppin.study.design import base_scenario
    from cooppin.study.spec import load_spec

    specs = folder / "specs"
    specs.mkdir(parents=True, exist_ok=True)
    pairs = []
    for sc in suite.scenarios:
        try:
            base = apply_overrides(base_scenario(sc.scenario, sc.case), flatten(sc.overrides),
                                   where=f"{suite.source}: [[scenario]] {sc.name}")
        except ScenarioError as exc:
            raise ScenarioError(f"{suite.source}: [[scenario]] {sc.name}: {' '.join(str(exc).split())}") from None
        raw = scenario_to_dict(base)
        for cond in suite.conditions:
            path = specs / f"{sc.name}--{cond.name}.toml"
            path.write_text(spec_text(suite, sc, cond, controllers, raw))
            pairs.append(Pair(sc, cond, load_spec(path), f"studies/{sc.name}/{cond.name}"))
    return pairs


def cache_path(suite: Suite) -> Path | None:
    """The cached baseline table of a shipped suite (None for any other suite, or when none is shipped).

    Args:
        suite: The suite.
    """
    path = shipped_cache(suite)
    return path if path is not None and path.is_file() else None


def _expected_ids(pairs: list[Pair]) -> dict[tuple[str, str, str], str]:
    """(scenario, condition, baseline) -> the point id the baselines' runs have in this suite now."""
    import dataclasses

    from cooppin.study.design import build_points

    out = {}
    for pair in pairs:
        for p in build_points(dataclasses.replace(pair.spec, controllers=BASELINES)):
            out[(pair.scenario.name, pair.condition.name, p.controller)] = p.point_id
    return out


def cached_rows(suite: Suite, pairs: list[Pair]) -> tuple[dict[str, str], list[dict[str, Any]]] | None:
    """The cached table's header and the rows of each baseline it holds for every pair of this suite as it is now.

    A baseline's rows are used only when the table has its run of every pair with the point id the
    suite gives it now (the same fully resolved run); a baseline it lacks (one added since) or whose
    runs changed is left out, and runs. None when no table is shipped or none of it is usable.

    Args:
        suite: The suite.
        pairs: Its pairs (:func:`plan`).
    """
    from cooppin.benchmark.table import read_cache

    path = cache_path(suite)
    if path is None:
        return None
    header, rows = read_cache(path)
    expected = _expected_ids(pairs)
    got = {(r["scenario"], r["condition"], r["controller"]): r["point_id"] for r in rows}
    usable = [b for b in BASELINES if all(got.get(k) == v for k, v in expected.items() if k[2] == b)]
    kept = [r for r in rows if r["controller"] in usable]
    return (header, kept) if kept else None


def study_rows(pair: Pair, folder: Path, suite: Suite) -> list[dict[str, Any]]:
    """The benchmark rows of one pair's study: its sweep rows, with the metrics of each run record.

    Args:
        pair: The pair.
        folder: The benchmark's folder.
        suite: The suite.
    """
    import math

    from cooppin.study.table import study_table

    out = []
    for row in study_table(folder / pair.folder).to_pylist():
        record = None if row["record"] is None else f"{pair.folder}/{row['record']}"
        metrics = record_metrics(folder / record) if record is not None else dict.fromkeys(METRICS, math.nan)
        out.append({"suite": suite.name, "scenario": pair.scenario.name, "condition": pair.condition.name,
                    "controller": row["controller"], "label": controller_label(row["controller"]),
                    "source": "run", "point_id": row["point_id"], "status": row["status"],
                    "reason": row["reason"], "t_stop": row["t_stop"], **metrics,
                    "wall_time_s": row["wall_time_s"], "record": record})
    return out


def _sampled_first(pairs: list[Pair]) -> list[Pair]:
    """The pairs of a sampled (digital) condition first: they cost the most, so the pool's tail is short."""
    return sorted(pairs, key=lambda p: not p.spec.overrides.get("control.rate_hz"))


def _run_concurrently(pairs: list[Pair], folder: Path, ex: Executor, slots: int,
                      progress: bool) -> tuple[bool, bool]:
    """Every pair's :func:`~cooppin.study.execute.run_study` at once (a thread each) on the one executor.

    Returns (interrupted, terminated). Ctrl-C or SIGTERM stops a local pool's workers at once (their
    points are not finished: no rows, a rerun runs them); a dask cluster's running points finish.
    With ``progress``, a line on stderr per finished pair.
    """
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from cooppin.study.execute import run_study, stop_workers

    with ThreadPoolExecutor(len(pairs), thread_name_prefix="benchmark") as threads:
        futures = {threads.submit(run_study, p.spec, folder / p.folder, executor=ex, slots=slots,
                                  keep_records=True, progress=False, report=False, overwrite=True): p
                   for p in _sampled_first(pairs)}
        results = []
        try:
            for done, fut in enumerate(as_completed(futures), 1):
                res = fut.result()
                results.append(res)
                if progress:
                    print(f"[{done}/{len(futures)}] {futures[fut].folder}: {res.points} runs ({res.skipped} done "
                          f"before), {res.failed} failed", file=sys.stderr)
        except KeyboardInterrupt as exc:
            stop_workers(ex)
            for f in futures:
                f.cancel()
            return True, isinstance(exc, Terminated)
    return any(r.interrupted for r in results), any(r.terminated for r in results)


def _run_pairs(pairs: list[Pair], folder: Path, result: BenchmarkResult, workers: int | None, scheduler: str | None,
               executor: Executor | None, progress: bool) -> None:
    """Run every pair's sweep on one executor (a local pool, a dask scheduler's, or ``executor``)."""
    from cooppin.study.execute import open_executor

    with ExitStack() as stack:
        first = pairs[0].spec
        ex, slots = open_executor(stack, executor, scheduler, workers, first.scenario, first.case)
        result.interrupted, result.terminated = _run_concurrently(pairs, folder, ex, slots, progress)


def _check_baselines(baselines: str, user: list[str], suite: Suite) -> None:
    """Refuse a ``baselines`` mode that is unknown, or ``write`` with user controllers or of an unshipped suite."""
    if baselines not in BASELINE_MODES:
        raise OptionError(f"--baselines {baselines!r}: choose one of {', '.join(BASELINE_MODES)}")
    if user and baselines == "write":
        raise OptionError("--baselines write runs the baselines alone: drop --controller")
    if baselines == "write":
        cache_target(suite)  # a suite that is not shipped is refused before anything runs


def run_benchmark(out: str | Path, suite: str | Path = "quick", controllers: list[str] | None = None,
                  baselines: str = "cached", workers: int | None = None, scheduler: str | None = None,
                  executor: Executor | None = None, progress: bool | None = None,
                  figures: bool = True) -> BenchmarkResult:
    """Run a suite (explained at the top of ``cooppin/benchmark/run.py``) and write its table, board and figures.

    Args:
        out: The benchmark's folder.
        suite: A suite file or a shipped suite (``standard``, ``quick``).
        controllers: User controllers (registered names or ``FILE.py:CLASS``), ranked with the baselines.
        baselines: ``cached``: with user controllers, the baselines' rows come from the shipped table
            when it matches the suite (else they run); ``run``: the baselines always run; ``write``:
            they run alone, and their rows become the shipped table (:func:`~cooppin.benchmark.cache.write_cache`).
        workers: Local worker processes (default: every core).
        scheduler: Address of a dask.distributed scheduler to run on instead.
        executor: Any executor to run on instead.
        progress: A line on stderr per finished pair (None: when stderr is a terminal).
        figures: Draw ``figures/*.png``.

    The local pool spawns fresh processes: a script that calls this needs the
    ``if __name__ == "__main__":`` guard.

    Raises:
        OptionError, ScenarioError: A bad suite, controller or option, before anything runs.
    """
    from cooppin.benchmark.table import write_results

    start = time.perf_counter()
    the_suite = load_suite(suite)
    user = [c for c in resolve_controllers(list(controllers or [])) if c not in BASELINES]
    _check_baselines(baselines, user, the_suite)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    everyone = [*BASELINES, *user]
    result = BenchmarkResult(folder, the_suite, everyone)
    cached = None
    if user and baselines == "cached":
        cached = cached_rows(the_suite, plan(the_suite, everyone, folder))
    from_cache = set() if cached is None else {r["controller"] for r in cached[1]}
    result.ran = [c for c in everyone if c not in from_cache]
    pairs = plan(the_suite, result.ran, folder)
    _run_pairs(pairs, folder, result, workers, scheduler, executor,
               sys.stderr.isatty() if progress is None else progress)
    if result.interrupted:
        result.wall_s = time.perf_counter() - start
        return result
    result.cached = None if cached is None else cached[0]
    result.rows = rows = _collect(pairs, folder, the_suite, [] if cached is None else cached[1], everyone)
    result.standings = rank(rows, everyone)
    result.outputs["results"] = write_results(rows, folder / "results.parquet")
    _write_outputs(result, figures, start)
    if baselines == "write":
        from cooppin.benchmark.cache import write_cache

        where = scheduler or f"{workers or 'all'} local workers"
        result.outputs["cache"] = write_cache(the_suite, folder, rows, f"{result.wall_s:.1f} s on {where}")
    return result


def _collect(pairs: list[Pair], folder: Path, suite: Suite, cached: list[dict[str, Any]],
             everyone: list[str]) -> list[dict[str, Any]]:
    """The cached rows and those of every pair's study, in suite order (scenario, condition, controller)."""
    rows = list(cached)
    for pair in pairs:
        rows += study_rows(pair, folder, suite)
    order = {(s.name, c.name): k for k, (s, c) in enumerate((s, c) for s in suite.scenarios for c in suite.conditions)}
    rows.sort(key=lambda r: (order[(r["scenario"], r["condition"])], everyone.index(r["controller"])))
    return rows


def _write_outputs(result: BenchmarkResult, figures: bool, start: float) -> None:
    """The figures, then the leaderboard (which shows them and the wall time)."""
    from cooppin.benchmark.leaderboard import write_leaderboard

    if figures:
        from cooppin.benchmark.figures import write_figures

        result.outputs.update(write_figures(result.rows, result.suite, result.controllers,
                                            result.folder / "figures"))
    result.wall_s = time.perf_counter() - start
    result.outputs.update(write_leaderboard(result))
