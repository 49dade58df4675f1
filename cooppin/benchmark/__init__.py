"""The benchmark of cooperative-manipulation controllers (``cooppin benchmark``, docs/benchmark.md).

- :mod:`.suite`: a suite TOML (scenarios x conditions) read, and each pair written as a sweep spec;
- :mod:`.run`: every pair run on the sweep machinery (one executor), the cached baselines;
- :mod:`.metrics`: the metrics of one run from its record; :mod:`.ranking`: the ranking rule;
- :mod:`.table`: ``results.parquet`` and the cached baseline table; :mod:`.leaderboard`: the
  markdown and HTML pages; :mod:`.figures`: the figures.

::

    from cooppin.benchmark import run_benchmark
    result = run_benchmark("b", suite="quick", controllers=["examples/custom_controller.py:ComputedTorque"])
    print([s.controller for s in result.standings])
"""

from cooppin.benchmark.metrics import METRICS, record_metrics
from cooppin.benchmark.ranking import RULE, Standing, rank
from cooppin.benchmark.run import BASELINES, BenchmarkResult, run_benchmark
from cooppin.benchmark.suite import SUITES, Condition, Suite, SuiteScenario, load_suite

__all__ = ["BASELINES", "METRICS", "RULE", "SUITES", "BenchmarkResult", "Condition", "Standing", "Suite",
           "SuiteScenario", "load_suite", "rank", "record_metrics", "run_benchmark"]
