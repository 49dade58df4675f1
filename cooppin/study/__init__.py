"""Studies: many runs over varied parameters (``cooppin sweep``), their results table and report.

- :mod:`.spec`: a study spec TOML file read and validated, and the one mapping of its run settings to
  :class:`~cooppin.runner.RunOptions` (:func:`.spec.run_options`); :mod:`.factors`: its ``[[vary]]`` tables;
- :mod:`.design`: drawing the points (grid, Latin hypercube, Sobol, random, Saltelli, one at a time)
  and their ids;
- :mod:`.execute`: running them on any ``concurrent.futures.Executor``, with resume and Ctrl-C;
  :mod:`.worker`: one point, run in a worker;
- :mod:`.folder`: ``study.json`` and the folder's lock; :mod:`.table`: the parquet results table and its
  columns; :mod:`.rows`: its rows read back by part;
- :mod:`.sensitivity`: global sensitivity indices with intervals (SALib), ``sensitivity.parquet``;
  :mod:`.oat`: the one-at-a-time curves;
- :mod:`.report`: the markdown and PNG report (:mod:`.sensitivity_report`: its sections on both;
  :mod:`.plotting`: what the reports' figures and tables share);
- :mod:`.rate`: the control-rate study (``cooppin study rate``) on the machinery above.

::

    from cooppin.study import run_study, study_table
    run_study("smoke", "studies/smoke", workers=2)
    table = study_table("studies/smoke")   # a pyarrow.Table in point order
"""

from cooppin.study.design import Point, build_points, draw_samples
from cooppin.study.execute import StudyResult, run_study
from cooppin.study.factors import Factor
from cooppin.study.folder import read_study, study_lock
from cooppin.study.oat import OATCurve, oat_curves
from cooppin.study.rate import RateStudyResult, rate_study
from cooppin.study.report import write_report
from cooppin.study.sensitivity import SensitivityIndex, read_indices, sensitivity_indices, write_indices
from cooppin.study.spec import StudySpec, load_spec
from cooppin.study.table import ResultsTable, load_results, study_table
from cooppin.study.worker import run_point

__all__ = [
    "Factor",
    "OATCurve",
    "Point",
    "RateStudyResult",
    "ResultsTable",
    "SensitivityIndex",
    "StudyResult",
    "StudySpec",
    "build_points",
    "draw_samples",
    "load_results",
    "load_spec",
    "oat_curves",
    "rate_study",
    "read_indices",
    "read_study",
    "run_point",
    "run_study",
    "study_lock",
    "sensitivity_indices",
    "study_table",
    "write_indices",
    "write_report",
]
