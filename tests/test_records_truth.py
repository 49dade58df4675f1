"""Records tell the truth: what ran, partial metrics marked, the scenario's gain names; compare and check-record."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cooppin import RunOptions, compare_records, load_scenario, prepare, simulate
from cooppin.record.compare import compare, format_comparison


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """A finished continuous run, and a sampled run that stops early (the paper's (35) at 1 kHz diverges)."""
    root = tmp_path_factory.mktemp("records")
    ok = root / "a-finished-run-with-a-rather-long-folder-name"
    stopped = root / "stopped"
    simulate(RunOptions(duration=0.1), out=ok)
    simulate(RunOptions(duration=0.1, log_rate=4000.0, overrides={"control.rate_hz": 1000.0}), out=stopped)
    return ok, stopped


def test_a_sampled_run_records_the_rk4_that_ran_between_samples(records):
    info = json.loads((records[1] / "summary.json").read_text())
    run = prepare(RunOptions(duration=0.1, overrides={"control.rate_hz": 1000.0}))
    assert info["integrator"]["method"] == "rk4" and info["integrator"]["rtol"] is None
    assert info["integrator"]["step"] == run.digital.substep
    assert info["integrator"]["between_samples_of_s"] == pytest.approx(1e-3, rel=1e-12)
    continuous = json.loads((records[0] / "summary.json").read_text())
    assert continuous["integrator"] == prepare(RunOptions(duration=0.1)).integrator.to_dict()


def test_a_stopped_runs_metrics_are_marked_partial(records):
    ok, stopped = (json.loads((r / "summary.json").read_text()) for r in records)
    assert ok["metrics_partial"] is False and ok["metrics_over_s"] == pytest.approx(0.1)
    assert stopped["metrics_partial"] is True and stopped["status"].startswith("stopped")
    assert stopped["metrics_over_s"] < 0.1


def test_compare_marks_partial_metrics_and_never_cuts_a_cell(records):
    text = format_comparison(compare([__import__("cooppin").load_record(r) for r in records],
                                     names=[str(r) for r in records]))
    lines = text.splitlines()
    ise = next(line for line in lines if "metrics.ISE" in line)
    assert ise.rstrip().endswith("(partial)") and ise.count("(partial)") == 1
    status = json.loads((records[1] / "summary.json").read_text())["status"]
    assert len(status) > 40 and status in text  # whole, not cut at the column width
    assert str(records[0]) in lines[0]
    assert lines[-1].startswith("(partial): the run stopped early")


def test_compare_records_is_exported_and_dataframe_ready(records):
    rows = compare_records(records)
    assert all(set(r) == {"entry", "differs", records[0].name, records[1].name} for r in rows)
    by_entry = {r["entry"]: r for r in rows}
    assert by_entry["metrics_partial"][records[1].name] is True and by_entry["metrics_partial"]["differs"]
    assert by_entry["control.rate_hz"][records[1].name] == 1000.0
    same = compare_records([records[0], records[0]])
    assert list(same[0])[2:] == [records[0].name, f"{records[0].name} #2"]  # columns stay distinct


@pytest.mark.parametrize("controller", ["pid", "npid", "cnn"])
def test_recorded_gains_carry_the_scenarios_names(controller):
    table = load_scenario("paper").controllers[controller]
    params = prepare(RunOptions(controller=controller, duration=0.1)).controller.parameters()
    assert set(table) <= set(params)
    for key, value in table.items():
        np.testing.assert_allclose(np.ravel(params[key]), np.ravel(value) if np.size(value) > 1
                                   else np.ravel(params[key]) * 0 + value, rtol=0, atol=0)


def test_check_record_says_pass_with_its_tolerance_then_gives_json(records):
    cmd = [sys.executable, "-m", "cooppin", "check-record", str(records[0]), "--every", "5"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    first, rest = proc.stdout.split("\n", 1)
    assert first.startswith("check-record: pass: all 7 residuals <= --tol 1e-06 (largest: ")
    assert json.loads(rest).keys() == {"eq1", "eq9", "closure", "split", "null_space", "error", "metrics"}
    proc = subprocess.run(cmd + ["--json", "--tol", "1e-300"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and json.loads(proc.stdout)  # the machine form: JSON only
    assert proc.stderr.startswith("cooppin: error: residuals above 1e-300")
