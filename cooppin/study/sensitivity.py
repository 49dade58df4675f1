"""Global sensitivity indices of a study (SALib), each with its bootstrap confidence interval.

Per controller and response, each factor's first-order index S1 (the share of
the response's variance that the factor explains alone) and total index ST
(its share with every interaction it takes part in), estimated from the
design's rows only (never from the one-at-a-time curves):

- ``saltelli`` design: S1 (Saltelli 2010) and ST (Jansen) by
  ``SALib.analyze.sobol``, from the ``samples * (d + 2)`` rows in their drawn
  order; every row of the design is needed;
- ``lhs``, ``sobol``, ``random``, ``grid``: S1 by RBD-FAST
  (``SALib.analyze.rbd_fast``) from the factors' values (log10 of a
  log-uniform factor's), at least :data:`MIN_RBD_ROWS` rows; a total index
  needs the Saltelli design, and the report says so in one line;
- ``oat``: no global design, one line.

The intervals are SALib's: ``value -+ z * std`` of the estimate over
:data:`RESAMPLES` bootstrap resamples of the rows, at :data:`CONF_LEVEL`.
Where an index cannot be estimated the result is a note (one line), never a
number without its interval.

Responses (:data:`RESPONSES`): log10 ISE (101), log10 of the peak internal-force
error max ||F_I - F_Id|| ("peak force error"), and
failure (1 for any status but ``ok``). A run that stopped or raised has no
full-length metric: it takes the largest value of its controller's finished
runs (a failure is at least as bad as the worst finished run). A response that
does not vary (a controller that never fails) has no indices, one line.

The indices are one parquet file beside the results, ``DIR/sensitivity.parquet``
(:func:`write_indices`, :func:`read_indices`); ``cooppin sweep-report``
computes them again from the rows.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.study.rows import StudyRows

#: The responses: (label, metric column, or None for failure as 0/1).
RESPONSES: tuple[tuple[str, str | None], ...] = (
    ("log10 ISE", "ISE"), ("log10 peak force error", "peak_force_error"), ("failed", None))
#: Confidence level of the intervals.
CONF_LEVEL = 0.95
#: Bootstrap resamples of each estimate.
RESAMPLES = 500
#: Fewest design rows per controller for RBD-FAST (SALib's default M = 10 harmonics needs well above 2M + 1).
MIN_RBD_ROWS = 64
#: The file of the indices in a study's folder.
SENSITIVITY_NAME = "sensitivity.parquet"


@dataclass(frozen=True)
class SensitivityIndex:
    """One index of one factor, or a note where there is none.

    Attributes:
        controller: Controller name.
        response: A label of :data:`RESPONSES`.
        factor: Factor name ("" for a note about the whole response).
        kind: ``"first-order"`` or ``"total"`` ("" for a note).
        estimator: ``"sobol"`` (Saltelli design) or ``"rbd_fast"`` ("" for a note).
        value: The estimate (NaN for a note).
        low, high: Its bootstrap confidence interval at :data:`CONF_LEVEL` (NaN for a note).
        rows: Design rows it was estimated from.
        note: Why there is no number ("" when there is).
    """

    controller: str
    response: str
    factor: str
    kind: str
    estimator: str
    value: float
    low: float
    high: float
    rows: int
    note: str = ""

    @property
    def includes_zero(self) -> bool:
        """True when the interval includes 0."""
        return bool(self.low <= 0.0 <= self.high)


def response_values(data: StudyRows, rows: np.ndarray, metric: str | None) -> np.ndarray | None:
    """The response over ``rows`` (see the module docstring); None when no run finished.

    Args:
        data: The study's rows.
        rows: Row numbers.
        metric: A metric column (None: failed or not, as 0 or 1).
    """
    failed = ~data.ok[rows]
    if metric is None:
        return np.asarray(failed, dtype=float)
    status = data.columns["status"][rows]
    x = data.metric(metric)[rows]
    finished = np.isin(status, ("ok", "diverged")) & np.isfinite(x) & (x > 0)
    if not np.any(finished):
        return None
    y = np.full(x.shape, np.log10(x[finished].max()))
    y[finished] = np.log10(x[finished])
    return y


def _note(controller: str, response: str, text: str, rows: int) -> SensitivityIndex:
    nan = math.nan
    return SensitivityIndex(controller, response, "", "", "", nan, nan, nan, rows, text)


def _problem(names: list[str]) -> dict[str, Any]:
    return {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}


def _pairs(controller: str, response: str, names: list[str], kind: str, estimator: str, value: Any, conf: Any,
           rows: int) -> list[SensitivityIndex]:
    out = []
    for name, v, c in zip(names, np.asarray(value, float), np.asarray(conf, float)):
        out.append(SensitivityIndex(controller, response, name, kind, estimator, float(v), float(v - c),
                                    float(v + c), rows))
    return out


def controller_indices(data: StudyRows, controller: str, seed: int = 0) -> list[SensitivityIndex]:
    """Every index (or note) of one controller, per response of :data:`RESPONSES`.

    Args:
        data: The study's rows.
        controller: The controller's name.
        seed: Seed of the bootstrap.
    """
    design = data.spec["design"]
    rows = np.flatnonzero(data.rows(controller))
    rows = rows[np.argsort(data.columns["sample"][rows], kind="stable")]
    factors = data.factors
    out: list[SensitivityIndex] = []
    if design == "oat":
        return [_note(controller, "", "design 'oat' draws no global sample: one-at-a-time curves only, "
                      "no global indices", 0)]
    if design == "saltelli":
        d = len(factors)
        expected = data.spec["samples"] * (d + 2)
        samples = data.columns["sample"][rows]
        if rows.size != expected or not np.array_equal(samples, np.arange(expected)):
            return [_note(controller, "", f"the Saltelli design has {rows.size} of its {expected} rows: "
                          "Sobol' indices need every one (finish the study)", int(rows.size))]
    elif rows.size < MIN_RBD_ROWS:
        return [_note(controller, "", f"{rows.size} design rows: too few for RBD-FAST first-order indices "
                      f"(needs >= {MIN_RBD_ROWS}); total indices need design = 'saltelli'", int(rows.size))]
    for label, metric in RESPONSES:
        y = response_values(data, rows, metric)
        if y is None:
            out.append(_note(controller, label, "no run finished: no indices", int(rows.size)))
            continue
        if np.ptp(y) == 0.0:
            what = ("never fails" if y[0] == 0 else "always fails") if metric is None else "does not vary"
            out.append(_note(controller, label, f"{what} over the design: no variance to apportion",
                             int(rows.size)))
            continue
        out += (_sobol if design == "saltelli" else _rbd_fast)(data, controller, label, rows, y, seed)
    return out


def _sobol(data: StudyRows, controller: str, label: str, rows: np.ndarray, y: np.ndarray,
           seed: int) -> list[SensitivityIndex]:
    from SALib.analyze import sobol

    names = [f["name"] for f in data.factors]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        si = sobol.analyze(_problem(names), y, calc_second_order=False, num_resamples=RESAMPLES,
                           conf_level=CONF_LEVEL, seed=seed)
    n = int(rows.size)
    return (_pairs(controller, label, names, "first-order", "sobol", si["S1"], si["S1_conf"], n)
            + _pairs(controller, label, names, "total", "sobol", si["ST"], si["ST_conf"], n))


def _rbd_fast(data: StudyRows, controller: str, label: str, rows: np.ndarray, y: np.ndarray,
              seed: int) -> list[SensitivityIndex]:
    from SALib.analyze import rbd_fast

    numeric = [f for f in data.factors if f["numeric"]]
    out = [_note(controller, label, f"{f['name']}: not numeric, no RBD-FAST index", int(rows.size))
           for f in data.factors if not f["numeric"]]
    if numeric:
        columns = []
        for f in numeric:
            x = data.factor(f)
            assert x is not None
            columns.append(np.log10(x[rows]) if f["logarithmic"] else x[rows])
        names = [f["name"] for f in numeric]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            si = rbd_fast.analyze(_problem(names), np.column_stack(columns), y, num_resamples=RESAMPLES,
                                  conf_level=CONF_LEVEL, seed=seed)
        out += _pairs(controller, label, names, "first-order", "rbd_fast", si["S1"], si["S1_conf"],
                      int(rows.size))
    out.append(_note(controller, label, "total indices need design = 'saltelli' (Sobol' estimators); "
                     "this design gives first-order indices only", int(rows.size)))
    return out


def sensitivity_indices(folder: str | Path | StudyRows) -> list[SensitivityIndex]:
    """Every controller's indices and notes, from the study's rows (``folder`` or its :class:`StudyRows`)."""
    data = folder if isinstance(folder, StudyRows) else StudyRows(folder)
    seed = int(data.spec.get("seed") or 0)
    return [ix for c in data.controllers for ix in controller_indices(data, c, seed)]


def write_indices(folder: str | Path, indices: list[SensitivityIndex]) -> Path:
    """Write ``folder/sensitivity.parquet`` (one row per index or note; written, then renamed).

    Args:
        folder: The study's folder.
        indices: The indices and notes to write.
    """
    import os

    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = pa.schema([("controller", pa.string()), ("response", pa.string()), ("factor", pa.string()),
                        ("kind", pa.string()), ("estimator", pa.string()), ("value", pa.float64()),
                        ("low", pa.float64()), ("high", pa.float64()), ("rows", pa.int64()), ("note", pa.string())])
    path = Path(folder) / SENSITIVITY_NAME
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(pa.Table.from_pylist([asdict(ix) for ix in indices], schema=schema), tmp)
    os.replace(tmp, path)
    return path


def read_indices(folder: str | Path) -> list[SensitivityIndex]:
    """The indices :func:`write_indices` wrote in ``folder``."""
    import pyarrow.parquet as pq

    return [SensitivityIndex(**row) for row in pq.read_table(Path(folder) / SENSITIVITY_NAME).to_pylist()]
