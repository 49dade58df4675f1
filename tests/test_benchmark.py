"""``cooppin benchmark``: the ranking rule, the leaderboard's rule and links, one-line errors, the cached
baselines, and the same table on a local pool and on a dask cluster.

The end-to-end tests run a tiny suite (Case 2, 0.05 s runs, two conditions) with the built-in baselines
and a deliberately bad controller (NaN torques), written here.
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path

import pytest
from conftest import REPO, assert_one_line_error, run_cli

TINY_SUITE = """
[suite]
name = "tiny"
description = "Case 2, 0.05 s, nominal and a heavier payload"

[[scenario]]
name = "case2"
scenario = "paper"
case = "2"
duration = 0.05

[[condition]]
name = "nominal"

[[condition]]
name = "payload_x10"
description = "the payload x10, plant only"
[[condition.vary]]
keys = ["payload.mass", "payload.inertia"]
mode = "scale"
values = [10.0]
target = "plant"
"""

BAD_CONTROLLER = '''
import numpy as np
from cooppin import Controller


class NaNTorque(Controller):
    """A deliberately bad law: its object-space command is NaN."""

    name = "nan_torque"

    def law(self, meas, ref, z):
        e, _ = self.tracking_error(meas, ref)
        return self.object_law(meas, ref, np.full_like(e, np.nan))
'''


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("bench-files")
    (folder / "tiny.toml").write_text(TINY_SUITE)
    (folder / "bad.py").write_text(BAD_CONTROLLER)
    return {"suite": folder / "tiny.toml", "bad": folder / "bad.py", "folder": folder}


@pytest.fixture(scope="module")
def local_run(files) -> Path:
    out = files["folder"] / "local"
    proc = run_cli("benchmark", "--suite", str(files["suite"]), "--controller", f"{files['bad']}:NaNTorque",
                   "--out", str(out), "--workers", "2", "--no-progress", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def _rows(out: Path) -> list[dict]:
    from cooppin.benchmark.table import read_results

    return read_results(out / "results.parquet")


# ---------------------------------------------------------------- the rule, without runs
def test_a_failure_ranks_last_even_with_a_perfect_looking_number():
    from cooppin.benchmark import rank

    rows = []
    for cond in ("a", "b"):
        rows += [{"controller": "good", "scenario": "s", "condition": cond, "status": "ok", "ISE": 1e-3,
                  "force_rms": 1.0},
                 {"controller": "better", "scenario": "s", "condition": cond, "status": "ok", "ISE": 1e-4,
                  "force_rms": 2.0},
                 {"controller": "bad", "scenario": "s", "condition": cond, "status": "stopped", "ISE": 0.0,
                  "force_rms": 0.0}]
    order = rank(rows)
    assert [s.controller for s in order] == ["better", "good", "bad"]
    assert order[-1].failures == 2 and order[-1].score == 3.0
    assert order[0].ranks == {("s", "a"): 1, ("s", "b"): 1}


def test_ties_go_to_fewer_failures_then_to_the_internal_force():
    from cooppin.benchmark import rank

    rows = [{"controller": n, "scenario": "s", "condition": "a", "status": "ok", "ISE": 1.0, "force_rms": f}
            for n, f in (("x", 2.0), ("y", 1.0))]
    assert [s.controller for s in rank(rows)] == ["y", "x"]
    rows.append({"controller": "z", "scenario": "s", "condition": "a", "status": "ok", "ISE": math.nan})
    assert rank(rows)[-1].controller == "z"  # no finite ISE: a failure


def test_round_off_between_equal_laws_ranks_nobody():
    """ISEs within 0.1 % tie (the board prints four digits); a 1 % gap does not."""
    from cooppin.benchmark import rank

    rows = [{"controller": n, "scenario": "s", "condition": "a", "status": "ok", "ISE": v, "force_rms": 1.0}
            for n, v in (("ct", 1.0350e-5), ("impedance", 1.03501e-5), ("bonitz", 1.0352e-5), ("pid", 1.046e-5))]
    ranks = {s.controller: s.ranks[("s", "a")] for s in rank(rows)}
    assert ranks == {"ct": 1, "impedance": 1, "bonitz": 1, "pid": 4}


def test_cache_table_reads_back_bit_for_bit():
    from cooppin.benchmark.table import COLUMNS, NUMBER_COLUMNS, cache_text, read_cache

    row = {c: None for c in COLUMNS}
    row.update({"suite": "s", "scenario": "a", "condition": "b", "controller": "pid", "label": "pid",
                "point_id": "0" * 16, "status": "ok", "reason": "", "record": "studies/a/b/runs/x"})
    row.update({c: 1.0 / 3.0 + k for k, c in enumerate(NUMBER_COLUMNS)})
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"cooppin-cache-{os.getpid()}.csv"
    try:
        path.write_text(cache_text([row], {"commit": "abc", "date": "today"}))
        header, rows = read_cache(path)
    finally:
        path.unlink(missing_ok=True)
    assert header["commit"] == "abc" and header["date"] == "today"
    assert all(rows[0][c] == row[c] for c in NUMBER_COLUMNS) and rows[0]["source"] == "cached"


def test_shipped_suites_build_valid_sweep_specs(tmp_path):
    from cooppin.benchmark import BASELINES, load_suite
    from cooppin.benchmark.run import plan

    for name, pairs in (("quick", 8), ("standard", 30)):
        suite = load_suite(name)
        built = plan(suite, list(BASELINES), tmp_path / name)
        assert len(built) == pairs
        assert all(p.spec.controllers == BASELINES for p in built)
    lab = next(p for p in built if p.condition.name == "lab" and p.scenario.name == "two_panda")
    assert lab.spec.overrides["control.rate_hz"] == 1000.0 and lab.spec.overrides["control.torque_limit"] == "urdf"
    dist = next(p for p in built if p.condition.name == "disturbance_x50" and p.scenario.name == "two_ur5")
    assert dist.spec.factors[0].keys == ("disturbance.amplitude",)


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize("args, needle", [
    (["--suite", "nosuch"], "nosuch"),
    (["--controller", "nosuch_controller"], "nosuch_controller"),
    (["--controller", "no_such_file.py:Law"], "no_such_file.py"),
])
def test_spec_errors_are_one_line(tmp_path, args, needle):
    proc = run_cli("benchmark", *args, "--out", str(tmp_path / "b"))
    assert_one_line_error(proc, needle)


def test_writing_the_cache_of_a_suite_that_is_not_shipped_is_refused_before_any_run(files, tmp_path):
    proc = run_cli("benchmark", "--suite", str(files["suite"]), "--baselines", "write", "--out", str(tmp_path / "b"))
    assert_one_line_error(proc, "not a shipped suite")
    assert not (tmp_path / "b" / "studies").exists()


def test_bad_suite_toml_is_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[suite\nname = 1\n")
    assert_one_line_error(run_cli("benchmark", "--suite", str(bad), "--out", str(tmp_path / "b")), "invalid TOML")
    bad.write_text(TINY_SUITE.replace('name = "nominal"', 'name = "nominal"\nsurprise = 1'))
    assert_one_line_error(run_cli("benchmark", "--suite", str(bad), "--out", str(tmp_path / "b")), "surprise")


# ---------------------------------------------------------------- a tiny suite through the command
def test_the_bad_controller_ranks_last_with_its_failures_shown(local_run):
    from cooppin.benchmark import BASELINES

    rows = _rows(local_run)
    assert len(rows) == 2 * (len(BASELINES) + 1)
    bad = [r for r in rows if r["label"] == "NaNTorque (bad.py)"]
    assert len(bad) == 2 and all(r["status"] != "ok" for r in bad)
    assert all(r["status"] == "ok" for r in rows if r["controller"] in BASELINES)
    board = (local_run / "leaderboard.md").read_text()
    overall = board.split("## Overall", 1)[1].split("\n## ", 1)[0]
    places = [line.split("|")[2].strip() for line in overall.splitlines() if re.match(r"\| \d+ \|", line)]
    assert places[-1] == "NaNTorque (bad.py)" and len(places) == len(BASELINES) + 1
    ise = board.split("## case2: ISE", 1)[1].split("\n## ", 1)[0]
    bad_line = next(line for line in ise.splitlines() if line.startswith("| NaNTorque"))
    assert bad_line.count("FAILED (stopped") == 2, bad_line
    assert not re.search(r"\d\.\d+e-\d+ \(#", bad_line)  # no number shown for a failed run


def test_the_leaderboard_states_its_rule_and_links_every_cell_to_its_record(local_run):
    from cooppin.benchmark import RULE
    from cooppin.record import load_record
    from cooppin.record.check import check_record, verdict

    board = (local_run / "leaderboard.md").read_text()
    page = (local_run / "leaderboard.html").read_text()
    assert RULE in board and RULE.replace("|", "&#x27;|") not in page and "Ranking rule" in page
    rows = _rows(local_run)
    for r in rows:
        assert r["record"] is not None and f"({r['record']})" in board and f'href="{r["record"]}"' in page
        assert (local_run / r["record"] / "summary.json").is_file()
        if r["status"] == "ok" or load_record(local_run / r["record"]).t.size:  # a run stopped at t = 0 has no samples
            passed, line = verdict(check_record(local_run / r["record"]), 1e-6)
            assert passed, (r["record"], line)
    for name in ("ISE", "force_rms", "tau_rms"):
        assert (local_run / "figures" / f"{name}.png").stat().st_size > 1000
        assert f"figures/{name}.png" in board


def test_a_user_controller_is_ranked_against_cached_baselines(local_run, files, monkeypatch, tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    import cooppin.benchmark.run as bench_run
    from cooppin.benchmark import BASELINES, run_benchmark
    from cooppin.benchmark.table import cache_text

    cache = tmp_path / "baselines-tiny.csv"
    cache.write_text(cache_text([r for r in _rows(local_run) if r["controller"] in BASELINES],
                                {"commit": "test", "date": "now"}))
    monkeypatch.setattr(bench_run, "cache_path", lambda suite: cache)
    with ThreadPoolExecutor(1) as pool:
        result = run_benchmark(tmp_path / "b2", suite=files["suite"], controllers=[f"{files['bad']}:NaNTorque"],
                               executor=pool, progress=False, figures=False)
    assert result.ran == [str(files["bad"].resolve()) + ":NaNTorque"] and result.cached is not None
    assert {r["source"] for r in result.rows if r["controller"] in BASELINES} == {"cached"}
    assert result.standings[-1].controller == result.ran[0]
    board = (tmp_path / "b2" / "leaderboard.md").read_text()
    assert "(cached)" in board and "commit test" in board


def _comparable(out: Path) -> list[dict]:
    """The rows without their wall times, NaN as text (NaN equals nothing, itself included)."""
    return [{k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items() if k != "wall_time_s"}
            for r in _rows(out)]


def test_a_dask_cluster_gives_the_local_pool_s_table(local_run, files, monkeypatch):
    import distributed

    monkeypatch.setenv("PYTHONPATH", str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = files["folder"] / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cl:
        proc = run_cli("benchmark", "--suite", str(files["suite"]), "--controller", f"{files['bad']}:NaNTorque",
                       "--out", str(out), "--scheduler", cl.scheduler_address, "--no-progress", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert _comparable(out) == _comparable(local_run)


def test_the_command_is_listed(tmp_path):
    proc = run_cli("benchmark", "--help")
    assert proc.returncode == 0 and "--controller" in proc.stdout and "--baselines" in proc.stdout
    assert sys.executable


# ---------------------------------------------------------------- the shipped cached tables
@pytest.mark.parametrize("suite", ["quick", "standard"])
def test_the_shipped_cached_tables_are_this_suite_s_runs(suite, tmp_path):
    from cooppin.benchmark import BASELINES, load_suite
    from cooppin.benchmark.run import cache_path, cached_rows, plan

    the_suite = load_suite(suite)
    path = cache_path(the_suite)
    assert path is not None, f"cooppin ships no cached table of the {suite} suite"
    cached = cached_rows(the_suite, plan(the_suite, list(BASELINES), tmp_path))
    assert cached is not None, f"{path} no longer matches the suite: rerun scripts/benchmark_baselines.py"
    header, rows = cached
    assert {"commit", "date", "cooppin"} <= set(header) and "pass" in header["record_checks"]
    assert {r["controller"] for r in rows} == set(BASELINES)  # every built-in controller, none missing
    cells = {(r["scenario"], r["condition"], r["controller"]) for r in rows}
    assert len(cells) == len(rows) == len(the_suite.scenarios) * len(the_suite.conditions) * len(BASELINES)


def test_the_cached_standard_suite_s_nominal_case_2_rows_are_table_2():
    from cooppin.benchmark.run import cache_path
    from cooppin.benchmark.suite import load_suite
    from cooppin.benchmark.table import read_cache

    path = cache_path(load_suite("standard"))
    assert path is not None, "cooppin ships no cached table of the standard suite"
    _, rows = read_cache(path)
    got = {r["controller"]: r for r in rows if (r["scenario"], r["condition"]) == ("case2", "nominal")}
    table2 = {"pid": (0.006899, 0.1916, 0.5466), "npid": (1.652e-05, 0.009377, 0.02667)}  # docs/reproduce.md
    for controller, expected in table2.items():
        measured = tuple(float(f"{got[controller][k]:.4g}") for k in ("ISE", "IAE", "ITAE"))
        assert measured == expected, (controller, measured)
