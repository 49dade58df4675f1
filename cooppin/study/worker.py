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

from cooppin.errors import SimulationError

#: Folder of kept run records, one per point id.
RUNS_DIR = "runs"


def worker_init(scenario: str | None = None, case: str | None = None) -> None:
    """Process-pool initializer: signals are the parent's to handle; import a run's modules, load the base once.

    A worker ignores SIGINT and SIGTERM (the terminal's Ctrl-C reaches the whole process group):
    the study decides, and stops its workers itself (:func:`~cooppin.study.execute.stop_workers`).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    import cooppin.runner  # noqa: F401 - the import is the point (``import cooppin`` alone is lazy)
    from cooppin.sim.integrators import DEFAULT, solver_class

    solver_class(DEFAULT.method)  # the default integrator's package, imported on a run's first use, once per worker

    if scenario is not None:
        from cooppin.study.design import base_scenario

        base_scenario(scenario, case)


def run_point(task: dict) -> dict:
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


def _run(task: dict) -> dict:
    import numpy as np

    from cooppin.runner import RunOptions, prepare, run_prepared
    from cooppin.scenario import scenario_to_dict
    from cooppin.study.design import base_scenario, run_id

    s = task["settings"]
    base = base_scenario(task["scenario"], task["case"])
    opts = RunOptions(scenario=base, controller=task["controller"], plant=s["plant"], duration=s["duration"],
                      overrides=task["overrides"], truth=task["truth"], log_rate=s["log_rate"],
                      integrator=s["integrator"], rtol=s["rtol"], atol=s["atol"], step=s["step"])
    run = prepare(opts)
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
    t, e = result.t, result.data["e"]
    enorm = np.linalg.norm(e.reshape(t.size, -1), axis=1) if t.size else np.zeros(0)
    metrics = summary["metrics"]
    max_error = float(enorm.max()) if t.size else math.nan
    t_end = float(t[-1]) if t.size else 0.0
    if result.status == "interrupted":  # Ctrl-C reached the worker: no row, a rerun runs the point again
        return failed_row("interrupted", one_line(result.message))
    if not result.ok:
        status, reason = "stopped", one_line(result.message)
    elif not max_error <= s["diverge_error"]:
        status, reason = "diverged", f"max ||e_o|| = {max_error:.4g} > diverge_error = {s['diverge_error']:g}"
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


def _num(value) -> float:
    return math.nan if value is None else float(value)


def one_line(text: str, limit: int = 500) -> str:
    """``text`` on one line, cut to ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def failed_row(status: str, reason: str, wall: float = math.nan) -> dict:
    """The outcome columns of a point that has no run to measure (NaN metrics), with its status and reason."""
    row: dict[str, Any] = {name: math.nan for name in ("t_stop", "ISE", "IAE", "ITAE", "rms_error", "max_error",
                                                       "peak_tau", "peak_force_error", "closure_gap")}
    row.update(status=status, reason=reason, wall_time_s=wall, rhs_evaluations=0, record=None)
    return row


