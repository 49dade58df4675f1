"""The worker side of a study: one point, one run through the public run API, one row.

:func:`run_point` is what an executor calls (a local process pool or a dask
worker); it never raises: a run that stops, diverges or raises is an outcome
with its status. The base scenario is loaded once per worker process
(:func:`~cooppin.study.design.base_scenario` is cached), so a point costs its
own run only. :func:`worker_init` is the local pool's initializer.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.errors import SimulationError
from cooppin.runner import PreparedRun, prepare, run_prepared
from cooppin.scenario import scenario_to_dict
from cooppin.sim.integrators import DEFAULT, solver_class
from cooppin.sim.loop import RunResult
from cooppin.study.design import base_scenario, run_id
from cooppin.study.spec import run_options
from cooppin.study.table import failed_row, one_line

__all__ = ["RUNS_DIR", "failed_row", "one_line", "run_point", "worker_init"]

#: Folder of kept run records, one per point id.
RUNS_DIR = "runs"


def worker_init(scenario: str | None = None, case: str | None = None) -> None:
    """Process-pool initializer: signals are the parent's to handle; import a run's modules, load the base once.

    A worker ignores SIGINT and SIGTERM (the terminal's Ctrl-C reaches the whole process group):
    the study decides, and stops its workers itself (:func:`~cooppin.study.execute.stop_workers`).
    Importing this module imported the run's own modules (``import cooppin`` alone is lazy).

    Args:
        scenario: The study's base scenario, loaded here once (None: none yet).
        case: Its case.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    solver_class(DEFAULT.method)  # the default integrator's package, imported on a run's first use, once per worker
    if scenario is not None:
        base_scenario(scenario, case)


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """Run one point and return its outcome columns (see :mod:`cooppin.study.table`). Never raises.

    A run that Ctrl-C interrupted in the worker has status ``"interrupted"``:
    it is not a result, and the study writes no row for it.

    Args:
        task: ``scenario``, ``case`` (the base), ``controller``, ``overrides``,
            ``truth``, ``settings`` (:meth:`~cooppin.study.spec.StudySpec.run_settings`),
            ``point_id`` and ``record`` (a folder for the run record, or None).
    """
    start = time.perf_counter()
    try:
        return _run(task)
    except Exception as exc:  # noqa: BLE001 - a point that raises is a row, never a crashed study
        return failed_row("error", one_line(f"{type(exc).__name__}: {exc}"), time.perf_counter() - start)


def _run(task: dict[str, Any]) -> dict[str, Any]:
    s = task["settings"]
    base = base_scenario(task["scenario"], task["case"])
    run = prepare(run_options(base, task["controller"], s, task["overrides"], task["truth"]))
    got = run_id(scenario_to_dict(run.scenario), task["controller"], s)
    if got != task["point_id"]:
        raise SimulationError(f"the worker resolved point {task['point_id']} as {got}: it runs another cooppin "
                              "or another base scenario than the study's")
    record = task.get("record")
    out = None if record is None else Path(record).with_name(Path(record).name + ".partial")
    if out is not None and out.exists():
        shutil.rmtree(out)
    _, result, summary = run_prepared(run, out=out, progress=False)
    if out is not None:
        assert record is not None
        if Path(record).exists():
            shutil.rmtree(record)
        os.replace(out, record)
    if result.status == "interrupted":  # Ctrl-C reached the worker: no row, a rerun runs the point again
        return failed_row("interrupted", one_line(result.message))
    return _outcome(run, result, summary, s["diverge_error"], record)


def _outcome(run: PreparedRun, result: RunResult, summary: dict[str, Any], diverge_error: float,
             record: str | None) -> dict[str, Any]:
    """The outcome columns of a finished (or stopped) run."""
    t, e = result.t, result.data["e"]
    enorm = np.linalg.norm(e.reshape(t.size, -1), axis=1) if t.size else np.zeros(0)
    metrics = summary["metrics"]
    max_error = float(enorm.max()) if t.size else math.nan
    t_end = float(t[-1]) if t.size else 0.0
    if not result.ok:
        status, reason = "stopped", one_line(result.message)
    elif not max_error <= diverge_error:
        status, reason = "diverged", f"max ||e_o|| = {max_error:.4g} > diverge_error = {diverge_error:g}"
    else:
        status, reason = "ok", ""
    tau = result.data["tau"]
    force_error = result.data["FI"] - result.data["FId"]
    ise = metrics["ISE"]
    return {
        "status": status, "reason": reason, "t_stop": float(result.t_stop) if not result.ok else float(run.duration),
        "ISE": _num(ise), "IAE": _num(metrics["IAE"]), "ITAE": _num(metrics["ITAE"]),
        "rms_error": math.sqrt(ise / t_end) if ise is not None and t_end > 0 else math.nan,
        "max_error": max_error,
        "peak_tau": float(np.abs(tau).max()) if tau.size else math.nan,
        "peak_force_error": float(np.linalg.norm(force_error, axis=1).max()) if force_error.size else math.nan,
        "closure_gap": _num(summary["max_constraint_violation"]["position"]),
        "wall_time_s": float(summary["wall_time_s"]), "rhs_evaluations": int(summary["rhs_evaluations"]),
        "record": None if record is None else f"{RUNS_DIR}/{Path(record).name}",
    }


def _num(value: float | None) -> float:
    return math.nan if value is None else float(value)
