"""One-at-a-time curves of a study: each factor across its range, every other factor nominal.

The points are drawn by :mod:`~cooppin.study.design` (``oat = K`` in a spec,
or ``design = "oat"``) and run like any other; here they are read back from
the rows (:class:`~cooppin.study.rows.StudyRows`) as one :class:`OATCurve`
per controller and factor, the nominal run included as the curve's point at
the factor's nominal value.

The noise floor (:func:`reference_noise`) is the relative difference of a
metric between the nominal run and its twin at tight integrator tolerances
(:data:`~cooppin.study.design.REFERENCE_TOLERANCES`): the runs are
deterministic (the same point gives the same row, bit for bit), so the
integration error is all that separates two runs beyond their parameters. A
one-at-a-time effect at or below it is not measurable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cooppin.study.rows import StudyRows

#: The metrics whose one-at-a-time effect the report states (the sensitivity responses' metrics).
OAT_METRICS = ("ISE", "peak_force_error")


@dataclass(frozen=True)
class OATCurve:
    """One factor's one-at-a-time curve under one controller.

    Attributes:
        controller: Controller name.
        factor: Factor name.
        levels: The factor's values, ascending (the nominal value among them when it was run).
        ok: Per level, whether the run finished ``ok``.
        metrics: Metric name -> its value per level (NaN where it has none).
        nominal: Index of the nominal run in ``levels`` (None if it was not run).
    """

    controller: str
    factor: str
    levels: np.ndarray
    ok: np.ndarray
    metrics: dict[str, np.ndarray]
    nominal: int | None

    def spread(self, metric: str) -> float:
        """The max / min of ``metric`` over the levels that finished ``ok`` (NaN with fewer than two)."""
        y = self.metrics[metric][self.ok]
        y = y[np.isfinite(y) & (y > 0)]
        return float(y.max() / y.min()) if y.size >= 2 else math.nan

    def ends(self, metric: str) -> tuple[float, float, float]:
        """``metric`` at the lowest level, at the nominal run and at the highest level (NaN if failed)."""
        y = np.where(self.ok, self.metrics[metric], math.nan)
        mid = math.nan if self.nominal is None else float(y[self.nominal])
        return float(y[0]), mid, float(y[-1])

    @property
    def failed_levels(self) -> int:
        """Levels whose run did not finish ``ok``."""
        return int(np.sum(~self.ok))


def oat_curves(folder: str | Path | StudyRows) -> list[OATCurve]:
    """Every controller's curve of every numeric factor that has one-at-a-time rows (``folder``: a study's)."""
    data = folder if isinstance(folder, StudyRows) else StudyRows(folder)
    out = []
    for c in data.controllers:
        nominal = data.nominal_row(c)
        for f in data.factors:
            if not f["numeric"]:
                continue
            rows = data.oat_rows(c, f["name"])
            if rows.size == 0:
                continue
            x = np.asarray(data.columns[f["name"]], dtype=float)[rows]
            metrics = {m: data.metric(m)[rows] for m in (*OAT_METRICS, "rms_error")}
            at = None if nominal is None else int(np.flatnonzero(rows == nominal)[0])
            out.append(OATCurve(c, f["name"], x, data.ok[rows], metrics, at))
    return out


def reference_noise(data: StudyRows, controller: str, metric: str) -> float | None:
    """|metric(nominal) - metric(tight tolerances)| / |metric(tight tolerances)|, or None without both runs.

    Args:
        data: The study's rows.
        controller: The controller's name.
        metric: A metric column.
    """
    a, b = data.nominal_row(controller), data.nominal_row(controller, part="reference")
    if a is None or b is None or not (data.ok[a] and data.ok[b]):
        return None
    y = data.metric(metric)
    return float(abs(y[a] - y[b]) / abs(y[b])) if y[b] != 0 else None
