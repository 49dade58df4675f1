"""The benchmark's metrics of one run, computed from its run record (``timeseries.csv``, ``summary.json``).

With T the last logged time, e_o the tracking error (26), F_I - F_Id the internal-force error of
every arm stacked, and tau every joint's torque (docs/run-record.md names the columns):

- tracking: ``ISE``, ``IAE``, ``ITAE`` (eqs. (101)-(103), as the record's summary has them),
  ``rms_error`` = sqrt(ISE / T) and ``peak_error`` = max ||e_o||;
- internal force: ``force_rms`` = sqrt(int ||F_I - F_Id||^2 dt / T) and ``force_peak`` = max ||F_I - F_Id||;
- effort: ``tau_rms`` = sqrt(int mean_j tau_j^2 dt / T) over the N joints, ``tau_peak`` = max |tau_j|,
  and ``tau_peak_ratio`` = max_j (max_t |tau_j| / effort_j), the peak against each joint's URDF
  ``effort`` limit (NaN when a URDF gives none); above 1 a real drive would have saturated
  (under ``control.torque_limit = "urdf"`` the applied torque is clipped, so it reaches 1 at most).

Integrals are trapezoidal over the logged samples (:func:`cooppin.record.trapezoid`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from cooppin.errors import InputError
from cooppin.record import Record, load_record, trapezoid

#: The metric columns, in table order.
METRICS = ("ISE", "IAE", "ITAE", "rms_error", "peak_error", "force_rms", "force_peak", "tau_rms", "tau_peak",
           "tau_peak_ratio")


def effort_limits(record: Record) -> np.ndarray:
    """Every joint's URDF ``effort`` limit [N m or N] in the record's joint order (NaN where none).

    Read from the URDF copies the record holds (``summary.system.arms[i].urdf``).

    Args:
        record: A loaded run record (with its folder).
    """
    limits: list[float] = []
    for arm, dof in zip(record.summary["system"]["arms"], record.dofs):
        efforts: dict[str, float] = {}
        try:
            root = ET.parse(record.file(arm["urdf"])).getroot()
        except (ET.ParseError, OSError, InputError, KeyError):
            root = None
        for joint in [] if root is None else root.iter("joint"):
            limit = joint.find("limit")
            if limit is not None and limit.get("effort") is not None:
                try:
                    efforts[str(joint.get("name"))] = float(limit.get("effort", "nan"))
                except ValueError:
                    continue
        names = [str(j).split(":", 1)[-1] for j in arm.get("joints", [])]
        row = [efforts.get(n, math.nan) for n in names]
        limits += row if len(row) == dof else [math.nan] * dof
    return np.asarray(limits, dtype=float)


def _rms(values: np.ndarray, t: np.ndarray) -> float:
    """sqrt(int values dt / T) of a squared signal ``values``."""
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    return math.sqrt(trapezoid(values, t) / span) if span > 0 else math.nan


def record_metrics(record: str | Path | Record) -> dict[str, float]:
    """The benchmark's metrics of one run (explained at the top of ``cooppin/benchmark/metrics.py``).

    Args:
        record: A run record, or its folder.

    Raises:
        InputError: The record cannot be read (one line).
    """
    rec = record if isinstance(record, Record) else load_record(record)
    t = rec.t
    if t.size == 0:
        return {name: math.nan for name in METRICS}
    metrics = rec.summary.get("metrics") or {}
    e = np.linalg.norm(rec.task("e"), axis=1)
    force = np.linalg.norm(rec.grasp("FI") - rec.grasp("FId"), axis=1)
    tau = rec.joints("tau")
    limits = effort_limits(rec)
    peaks = np.abs(tau).max(axis=0)
    ise = metrics.get("ISE")
    span = float(t[-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = peaks / limits
    return {
        "ISE": math.nan if ise is None else float(ise),
        "IAE": math.nan if metrics.get("IAE") is None else float(metrics["IAE"]),
        "ITAE": math.nan if metrics.get("ITAE") is None else float(metrics["ITAE"]),
        "rms_error": math.sqrt(float(ise) / span) if ise is not None and span > 0 else math.nan,
        "peak_error": float(e.max()),
        "force_rms": _rms(force ** 2, t),
        "force_peak": float(force.max()),
        "tau_rms": _rms(np.mean(tau ** 2, axis=1), t),
        "tau_peak": float(peaks.max()),
        "tau_peak_ratio": float(np.max(ratio)) if np.all(np.isfinite(ratio)) else math.nan,
    }
