"""Running a study's points on any :class:`concurrent.futures.Executor`, with resume and Ctrl-C.

Every point is one run through the public run API (:func:`cooppin.prepare`,
:func:`cooppin.run_prepared`) in :func:`~cooppin.study.worker.run_point`, a plain function that an
executor calls: a local :class:`~concurrent.futures.ProcessPoolExecutor`
(:func:`local_executor`; its initializer imports cooppin and loads the base
scenario once per worker), a dask.distributed client's executor
(:func:`dask_executor`), or any other. There is no scheduler, queue or worker
protocol here: at most ``slots`` points are submitted at a time, and each
finished one is appended to the results table.

A point that diverges, stops or raises is a row with its status; only a broken
executor (a dead worker process) ends a study early. Ctrl-C stops new
submissions, stops the local workers (the points they run are not finished:
no rows, a rerun runs them; a dask cluster's running points finish and are
kept, and a second Ctrl-C leaves at once), keeps every finished row and
returns. SIGTERM (which :func:`cooppin.cli.run` turns into
:class:`~cooppin.errors.Terminated`) leaves at once the same way. A rerun
skips the points whose ids are in the table. The study folder is read and
written through :mod:`cooppin.study.folder`, under its lock.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack, contextmanager, suppress
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from cooppin.errors import InputError, MissingOptionalDependency, OptionError, SimulationError, Terminated
from cooppin.study.design import Point, build_points, check_points
from cooppin.study.folder import STUDY_FILE, read_study, study_lock, write_study
from cooppin.study.report import write_report
from cooppin.study.spec import StudySpec, load_spec
from cooppin.study.table import ResultsTable, factor_cell, failed_row, one_line
from cooppin.study.worker import RUNS_DIR, run_point, worker_init

__all__ = ["STUDY_FILE", "StudyResult", "default_workers", "dask_executor", "execute", "local_executor",
           "read_study", "run_study"]


# ---------------------------------------------------------------- executors
def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@contextmanager
def local_executor(workers: int, scenario: str | None = None,
                   case: str | None = None) -> Iterator[ProcessPoolExecutor]:
    """A process pool of ``workers`` fresh (spawned) processes that import cooppin once and keep it.

    Args:
        workers: Worker processes (>= 1).
        scenario: The base scenario each worker loads once (None: none).
        case: Its case.
    """
    if workers < 1:
        raise OptionError(f"--workers must be >= 1, got {workers}")
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=worker_init,
                               initargs=(scenario, case))
    try:
        yield pool
    except BaseException as exc:
        pool.shutdown(wait=False, cancel_futures=True)  # leaving on an error or a second Ctrl-C
        if isinstance(exc, Terminated):
            stop_workers(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)


def stop_workers(pool: Executor) -> bool:
    """Kill the worker processes of a local pool; False when ``pool`` has none (a dask executor).

    After Ctrl-C or SIGTERM the points they run are not waited for: they are not finished,
    so they are not rows, and a rerun runs them. A point whose controller blocks stops too.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        with suppress(OSError, ValueError):
            process.kill()
    return bool(processes)


@contextmanager
def dask_executor(address: str) -> Iterator[tuple[Executor, int]]:
    """The executor of a ``distributed.Client`` connected to the scheduler at ``address``; yields (executor, slots)."""
    try:
        import distributed as dist_module
    except ImportError:
        raise MissingOptionalDependency("--scheduler needs dask.distributed: pip install 'cooppin[cluster]'") from None
    distributed: Any = dist_module  # untyped: its calls are Any
    try:
        client = distributed.Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        raise OptionError(f"--scheduler {address}: cannot connect: {exc}") from None
    except (Exception, MemoryError) as exc:  # noqa: BLE001 - something answers there, not a dask scheduler
        raise OptionError(f"--scheduler {address}: what listens there is not a dask scheduler "
                          f"({type(exc).__name__}{': ' + str(exc) if str(exc) else ''})") from None
    try:
        slots = sum(client.nthreads().values())
        executor = client.get_executor()
        try:
            yield executor, max(slots, 1)
        finally:
            executor.shutdown(wait=False)
    finally:
        client.close()


def executor_slots(executor: Executor) -> int:
    """How many points to keep submitted on ``executor``: its workers plus a few queued."""
    workers = getattr(executor, "_max_workers", None) or default_workers()
    return workers + 2


def open_executor(stack: ExitStack, executor: Executor | None, scheduler: str | None, workers: int | None,
                  scenario: str | None = None, case: str | None = None) -> tuple[Executor, int]:
    """The executor a study runs on, entered on ``stack``, and how many points to keep submitted on it.

    Args:
        stack: Where a pool or a dask client is entered (closed with it).
        executor: An executor of the caller's (used as it is), or None.
        scheduler: Address of a dask.distributed scheduler (used when ``executor`` is None), or None.
        workers: Local worker processes otherwise (None: :func:`default_workers`).
        scenario: The base scenario the local workers load once (None: none).
        case: Its case.
    """
    if executor is not None:
        return executor, executor_slots(executor)
    if scheduler is not None:
        ex, n = stack.enter_context(dask_executor(scheduler))
        return ex, 2 * n
    n = workers or default_workers()
    return stack.enter_context(local_executor(n, scenario, case)), n + 2


# ---------------------------------------------------------------- the loop
@dataclass
class Progress:
    """Counts of one execution."""

    submitted: int = 0
    finished: int = 0
    failed: int = 0
    interrupted: bool = False
    terminated: bool = False


def execute(tasks: Iterable[dict[str, Any]], executor: Executor,
            on_row: Callable[[dict[str, Any], dict[str, Any]], None], slots: int, total: int | None = None,
            initial: int = 0, initial_failed: int = 0, progress: bool | None = None) -> Progress:
    """Run ``tasks`` with :func:`run_point` on ``executor``, at most ``slots`` at a time.

    Args:
        tasks: Task dicts (see :func:`run_point`), in the order to submit them.
        executor: Any :class:`concurrent.futures.Executor`.
        on_row: Called in this process as ``on_row(task, outcome)`` for each finished task.
        slots: Tasks submitted and not yet finished, at most.
        total: For the progress bar: the points in the study.
        initial: For the progress bar: the points already done.
        initial_failed: For the progress bar: the points already failed.
        progress: Show a tqdm bar (None: when stderr is a terminal).

    Returns:
        The counts; ``interrupted`` is True after Ctrl-C or SIGTERM, ``terminated`` after SIGTERM
        (the points still running are then cancelled, not waited for).

    Raises:
        SimulationError: The executor broke (a worker process died); the rows so far are kept.
    """
    from tqdm.auto import tqdm

    state = Progress(failed=initial_failed)
    todo = iter(tasks)
    bar = tqdm(total=total, initial=initial, unit="pt", desc="sweep", dynamic_ncols=True,
               disable=None if progress is None else not progress)
    bar.set_postfix(failed=state.failed)
    flight = _InFlight(executor, on_row, state, bar)
    try:
        try:
            while True:
                while len(flight.running) < slots:
                    task = next(todo, None)
                    if task is None:
                        break
                    flight.submit(task)
                if not flight.running:
                    break
                flight.collect_some()
        except KeyboardInterrupt as exc:
            flight.interrupt(isinstance(exc, Terminated))
    finally:
        bar.close()
    return state


class _InFlight:
    """The tasks submitted to one executor and not yet collected, and what a finished one does."""

    def __init__(self, executor: Executor, on_row: Callable[[dict[str, Any], dict[str, Any]], None],
                 state: Progress, bar: Any) -> None:
        self.executor, self.on_row, self.state, self.bar = executor, on_row, state, bar
        self.running: dict[Future[dict[str, Any]], dict[str, Any]] = {}

    def submit(self, task: dict[str, Any]) -> None:
        self.running[self.executor.submit(run_point, task)] = task
        self.state.submitted += 1

    def collect_some(self) -> None:
        """Wait for at least one running task and collect every finished one."""
        done, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
        for fut in done:
            self.collect(fut)

    def collect(self, fut: Future[dict[str, Any]]) -> None:
        task = self.running.pop(fut)
        try:
            outcome = fut.result()
        except CancelledError:
            return
        except BrokenProcessPool as exc:
            raise SimulationError(f"the worker pool broke ({exc}); finished rows are kept, rerun to resume") from None
        except Exception as exc:  # noqa: BLE001 - e.g. a dask worker lost mid-run: this point's row says so
            outcome = failed_row("error", one_line(f"{type(exc).__name__}: {exc}"))
        if outcome["status"] == "interrupted":  # Ctrl-C in the worker: not a result, left for a rerun
            self.state.interrupted = True
            return
        self.on_row(task, outcome)
        self.state.finished += 1
        self.state.failed += outcome["status"] != "ok"
        self.bar.update(1)
        self.bar.set_postfix(failed=self.state.failed)

    def interrupt(self, terminated: bool) -> None:
        """After Ctrl-C (or SIGTERM, ``terminated``): cancel what has not started, stop or wait for the rest."""
        state = self.state
        state.interrupted = True
        for fut in list(self.running):
            if fut.cancel():
                self.running.pop(fut)
        state.terminated = terminated
        if stop_workers(self.executor) or state.terminated:  # leave now, even from a controller that blocks
            return
        self.bar.write("interrupted: no new points; waiting for the running ones (Ctrl-C again to leave now)")
        while self.running:  # a second Ctrl-C propagates: the rows so far are kept by the caller
            self.collect_some()


# ---------------------------------------------------------------- the study
@dataclass
class StudyResult:
    """What :func:`run_study` did.

    Attributes:
        folder: The study's folder.
        points: Points in the study (after ``limit``).
        skipped: Already in the table before this call.
        ran: Run by this call.
        failed: Points of the study whose row is not ``ok`` (old and new).
        interrupted: True after Ctrl-C or SIGTERM.
        wall_s: Wall time of this call [s].
        report: The report written, or None.
    """

    folder: Path
    points: int
    skipped: int
    ran: int
    failed: int
    interrupted: bool
    wall_s: float
    report: Path | None = None
    terminated: bool = False


@contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait while the results are written (they are delivered after)."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, OSError, ValueError):  # not POSIX
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def run_study(spec: StudySpec | str | Path, out: str | Path, workers: int | None = None, scheduler: str | None = None,
              executor: Executor | None = None, slots: int | None = None, limit: int | None = None,
              keep_records: bool = False, progress: bool | None = None, report: bool = True,
              overwrite: bool = False) -> StudyResult:
    """Run (or resume) a study into ``out``: ``out/results.parquet``, ``out/study.json``, ``out/report.md``.

    Args:
        spec: A :class:`~cooppin.study.spec.StudySpec`, a spec file or a shipped study name.
        out: The study's folder.
        workers: Local worker processes (default: every core).
        scheduler: Address of a dask.distributed scheduler to run on instead.
        executor: Any executor to run on instead.
        slots: How many points to keep submitted at once (default: the workers plus 2 locally,
            twice the workers on a cluster).
        limit: Only the first ``limit`` points.
        keep_records: Keep each point's run record under ``out/runs/<id>/``.
        progress: Show a progress bar (None: when stderr is a terminal).
        report: Write the report when the study is complete up to ``limit``.
        overwrite: Replace the ``study.json`` of another study in ``out`` (else refused).

    The local pool spawns fresh processes, so a script that calls this needs
    the usual ``if __name__ == "__main__":`` guard around it. The folder is
    locked while the study runs: a second study into it is refused at once.

    Raises:
        ScenarioError, OptionError: A bad spec, before anything runs.
        InputError: The folder holds what cooppin did not write (a ``study.json``
            that is not one, a results table that is not a folder of parquet parts),
            or another study (without ``overwrite``), or another sweep holds its lock;
            before anything runs.
    """
    start = time.perf_counter()
    spec = spec if isinstance(spec, StudySpec) else load_spec(spec)
    if limit is not None and limit < 0:
        raise OptionError(f"--limit must be >= 0, got {limit}")
    folder = Path(out)
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise InputError(f"{folder}: exists and is not a study folder")
    with study_lock(folder):
        factors = [(f.name, f.numeric) for f in spec.factors]
        table = ResultsTable(folder, factors)
        table.rows()  # every part readable, before anything is built or written
        if (folder / STUDY_FILE).exists() or (folder / STUDY_FILE).is_symlink():
            read_study(folder)
        points = build_points(spec)
        check_points(spec, points)
        folder.mkdir(parents=True, exist_ok=True)
        write_study(folder, spec, points, overwrite=overwrite)
        return _run(spec, points, folder, table, start, workers, scheduler, executor, slots, limit, keep_records,
                    progress, report)


def _run(spec: StudySpec, points: list[Point], folder: Path, table: ResultsTable, start: float,
         workers: int | None, scheduler: str | None, executor: Executor | None, slots: int | None,
         limit: int | None, keep_records: bool, progress: bool | None, report: bool) -> StudyResult:
    """:func:`run_study` once its folder is locked, checked and its ``study.json`` written."""
    factors = [(f.name, f.numeric) for f in spec.factors]
    todo_points = points if limit is None else points[:limit]
    table.compact()
    stored = table.rows()
    done = [p for p in todo_points if p.point_id in stored]
    failed_before = sum(stored[p.point_id]["status"] != "ok" for p in done)
    pending = _pending(todo_points, {p.point_id for p in done})
    runs_dir = folder / RUNS_DIR
    if keep_records:
        runs_dir.mkdir(exist_ok=True)
    settings = spec.run_settings()

    def task(p: Point) -> dict[str, Any]:
        return {"index": p.index, "scenario": spec.scenario, "case": spec.case, "controller": p.controller,
                "overrides": p.overrides, "truth": p.truth, "settings": settings, "point_id": p.point_id,
                "record": str((runs_dir / p.point_id).resolve()) if keep_records else None}

    by_index = {p.index: p for p in pending}

    def on_row(t: dict[str, Any], outcome: dict[str, Any]) -> None:
        p = by_index[t["index"]]
        row = {"point": p.index, "sample": p.sample, "point_id": p.point_id, "controller": p.controller}
        row.update({name: factor_cell(p.values[name], numeric) for name, numeric in factors})
        row.update(outcome)
        table.append(row)

    run = partial(execute, (task(p) for p in pending), on_row=on_row, total=len(todo_points),
                  initial=len(todo_points) - len(pending), initial_failed=failed_before, progress=progress)
    try:
        state = _dispatch(run, bool(pending), spec, workers, scheduler, executor, slots, len(pending))
    finally:
        with _signals_held():
            table.flush()
    with _signals_held():
        table.compact()
    stored = table.rows()
    failed = sum(stored[p.point_id]["status"] != "ok" for p in todo_points if p.point_id in stored)
    result = StudyResult(folder, len(todo_points), len(todo_points) - len(pending), state.finished, failed,
                         state.interrupted, time.perf_counter() - start, terminated=state.terminated)
    if report and not state.interrupted:
        result.report = write_report(folder)
        result.wall_s = time.perf_counter() - start
    return result


def _pending(points: list[Point], done_ids: set[str]) -> list[Point]:
    """The points still to run, each run once (a point whose run an earlier point shares is not run again)."""
    pending, seen = [], set(done_ids)
    for p in points:
        if p.point_id in seen:
            continue  # done, or the same run earlier in this study
        seen.add(p.point_id)
        pending.append(p)
    return pending


def _dispatch(run: Callable[..., Progress], any_pending: bool, spec: StudySpec, workers: int | None,
              scheduler: str | None, executor: Executor | None, slots: int | None, pending: int) -> Progress:
    """``run(executor, slots)`` on the executor given, a dask scheduler's, or a local pool."""
    if not any_pending:
        return Progress()
    with ExitStack() as stack:  # no more local workers than points
        ex, n = open_executor(stack, executor, scheduler, min(workers or default_workers(), pending), spec.scenario,
                              spec.case)
        return run(executor=ex, slots=slots or n)
