"""A study's rows as numpy columns, split by part: the design's draws, the one-at-a-time curves.

:class:`StudyRows` is what the report, the sensitivity indices and the
one-at-a-time curves read (:func:`~cooppin.study.table.study_table` and
``study.json``, nothing else). A point's part (``design``, ``oat`` or
``reference``, see :mod:`~cooppin.study.design`) comes from ``study.json``; a
study written before there were parts is all design.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cooppin.study.folder import read_study
from cooppin.study.table import study_table


class StudyRows:
    """The rows of the study in ``folder``, in point order.

    Args:
        folder: The study's folder.

    Attributes:
        study: ``study.json``.
        spec: Its spec (a dict).
        factors: The spec's factors (dicts, :meth:`~cooppin.study.factors.Factor.to_dict`).
        columns: Column name -> numpy array over the rows.
        n: Rows.
        controllers: The spec's controllers that have rows.
        ok: Rows whose status is ``ok``.
        part: Each row's part; ``oat_factor``: the factor a one-at-a-time row varies ("" if none).
        design: Rows of the design's draws.
    """

    def __init__(self, folder: str | Path) -> None:
        self.study = read_study(folder)
        self.spec = self.study["spec"]
        table = study_table(folder)
        self.columns = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
        self.n = table.num_rows
        self.factors = self.spec["factors"]
        self.controllers = [c for c in self.spec["controllers"] if np.any(self.columns["controller"] == c)]
        self.ok = self.columns["status"] == "ok" if self.n else np.zeros(0, bool)
        by_index = {p["index"]: p for p in self.study["points"]}
        points = [by_index[int(i)] for i in self.columns["point"]] if self.n else []
        self.part = np.array([p.get("part", "design") for p in points], dtype=object)
        self.oat_factor = np.array([p.get("oat_factor") or "" for p in points], dtype=object)
        self.design = self.part == "design"

    def rows(self, controller: str) -> NDArray[np.bool_]:
        """The design rows of ``controller``.

        Args:
            controller: The controller's name.
        """
        rows: NDArray[np.bool_] = (self.columns["controller"] == controller) & self.design
        return rows

    def metric(self, name: str, failed_as_inf: bool = False) -> NDArray[np.float64]:
        """A metric column as floats (a failed run infinite when asked).

        Args:
            name: The metric's column (:data:`~cooppin.study.table.METRICS`).
            failed_as_inf: Give a failed run's value as infinity.
        """
        x: NDArray[np.float64] = np.asarray(self.columns[name], dtype=float)
        return np.where(self.ok, x, np.inf) if failed_as_inf else x

    def factor(self, f: dict[str, Any]) -> NDArray[np.float64] | None:
        """The factor's values as floats (None for a non-numeric factor).

        Args:
            f: The factor (a dict of ``study.json``'s spec).
        """
        return np.asarray(self.columns[f["name"]], dtype=float) if f["numeric"] else None

    def nominal_row(self, controller: str, part: str = "oat") -> int | None:
        """The row of ``controller``'s nominal run (``part="reference"``: its tight-tolerance twin), if run.

        Args:
            controller: The controller's name.
            part: ``"oat"`` (the nominal run) or ``"reference"``.
        """
        hit = np.flatnonzero((self.columns["controller"] == controller) & (self.part == part)
                             & (self.oat_factor == ""))
        return int(hit[0]) if hit.size else None

    def oat_rows(self, controller: str, factor: str) -> NDArray[np.intp]:
        """Row numbers of ``factor``'s one-at-a-time curve for ``controller``, the nominal run included, by level.

        Args:
            controller: The controller's name.
            factor: The factor's name.
        """
        c = self.columns["controller"] == controller
        rows = np.flatnonzero(c & (self.part == "oat") & (self.oat_factor == factor))
        nominal = self.nominal_row(controller)
        if rows.size == 0:
            return rows
        if nominal is not None:
            rows = np.append(rows, nominal)
        x = np.asarray(self.columns[factor], dtype=float)[rows]
        return rows[np.argsort(x, kind="stable")]
