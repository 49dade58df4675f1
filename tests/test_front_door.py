"""The ``cooppin`` command, the thin scripts, portable records, compare, and the shipped examples."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from cooppin import load_record
from cooppin.__main__ import COMMANDS
from tests.conftest import REPO, assert_one_line_error, run_cli


def test_help_lists_every_subcommand_and_each_has_its_own_help():
    proc = run_cli("--help")
    assert proc.returncode == 0
    for name in COMMANDS:
        assert f"    {name}" in proc.stdout
    for name in ("simulate", "reproduce", "check-record", "compare", "plot", "bench"):
        sub = run_cli(name, "--help")
        assert sub.returncode == 0 and "usage: cooppin " + name in sub.stdout, sub.stderr


def test_scripts_are_thin_wrappers_without_path_edits():
    for script in (REPO / "scripts").glob("*.py"):
        text = script.read_text()
        assert "sys.path" not in text and "script_main(" in text, script.name


def _copy_clone(tmp_path: Path) -> Path:
    """A throwaway 'clone': a scenario file and its URDF in their own folders."""
    clone = tmp_path / "clone"
    (clone / "scenarios").mkdir(parents=True)
    (clone / "urdf").mkdir()
    shutil.copy(REPO / "urdf" / "planar_3r_short.urdf", clone / "urdf")
    shutil.copy(REPO / "scenarios" / "short_arms.toml", clone / "scenarios")
    return clone


def test_a_record_checks_and_replays_after_its_clone_is_gone(tmp_path):
    clone = _copy_clone(tmp_path)
    record = tmp_path / "elsewhere" / "run"
    proc = run_cli("simulate", "--scenario", str(clone / "scenarios" / "short_arms.toml"), "--duration", "0.3",
                   "--out", str(record), "--quiet")
    assert proc.returncode == 0, proc.stderr
    shutil.rmtree(clone)
    summary = json.loads((record / "summary.json").read_text())
    assert str(tmp_path) not in json.dumps(summary["scenario"]) + json.dumps(summary["system"])
    moved = tmp_path / "moved"
    shutil.move(record, moved)  # and the record itself moves to another folder
    check = run_cli("check-record", str(moved), "--every", "5", "--json")
    assert check.returncode == 0, check.stderr
    assert max(json.loads(check.stdout).values()) < 1e-6
    page = tmp_path / "page.html"
    replay = run_cli("simulate", "--replay", str(moved), "--html", str(page), timeout=300)
    assert replay.returncode == 0, replay.stderr
    assert page.stat().st_size > 10_000 and "planar_3r_short" not in str(moved)


def test_a_record_missing_its_urdf_copy_is_one_line(tmp_path):
    record = tmp_path / "run"
    assert run_cli("simulate", "--duration", "0.1", "--out", str(record), "--quiet").returncode == 0
    shutil.rmtree(record / "urdf")
    assert_one_line_error(run_cli("check-record", str(record)), "is missing (copy the whole record folder)")


def test_compare_marks_what_differs(tmp_path):
    for controller in ("pid", "npid"):
        assert run_cli("simulate", "--controller", controller, "--duration", "0.2", "--out",
                       str(tmp_path / controller), "--quiet").returncode == 0
    proc = run_cli("compare", str(tmp_path / "pid"), str(tmp_path / "npid"))
    assert proc.returncode == 0, proc.stderr
    lines = {line[2:].split()[0]: line for line in proc.stdout.splitlines()[2:] if line[2:].strip()}
    assert lines["controller.name"].startswith("* ") and lines["plant.name"].startswith("  ")
    assert lines["metrics.ISE"].startswith("* ") and "controller.parameters.k1" in lines
    data = json.loads(run_cli("compare", str(tmp_path / "pid"), str(tmp_path / "npid"), "--json").stdout)
    rows = {r["key"]: r for r in data["rows"]}
    ise = [load_record(tmp_path / c).summary["metrics"]["ISE"] for c in ("pid", "npid")]
    assert rows["metrics.ISE"]["values"] == ise and rows["duration_s"]["differs"] is False


def test_record_to_frame_and_repr(tmp_path):
    import pandas as pd  # the test extra installs it
    assert run_cli("simulate", "--duration", "0.2", "--out", str(tmp_path / "r"), "--quiet").returncode == 0
    rec = load_record(tmp_path / "r")
    frame = rec.to_frame()
    assert isinstance(frame, pd.DataFrame) and frame.index.name == "t" and len(frame) == rec.t.size == 41
    np.testing.assert_array_equal(frame["e_1"].to_numpy(), rec.task("e")[:, 0])
    text = repr(rec)
    assert "\n" not in text and "npid" in text and "41 samples" in text


def _run_example(name: str, out: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, str(REPO / "examples" / name), *args], capture_output=True, text=True,
                          timeout=300, cwd=out, env=env)


def test_examples_run(tmp_path):
    proc = _run_example("custom_controller.py", tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("truth nominal: ok") and lines[1].startswith("truth {'payload.mass': 2.0}: ok")
    proc = _run_example("programmatic_run.py", tmp_path, str(tmp_path / "prog"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "prog" / "case2_error.png").stat().st_size > 5000
    assert load_record(tmp_path / "prog" / "npid").summary["status"] == "ok"
    proc = _run_example("other_arm.py", tmp_path, str(tmp_path / "arm"))
    assert proc.returncode == 0, proc.stderr
    assert load_record(tmp_path / "arm" / "my_3r_run").summary["status"] == "ok"


def test_the_custom_controller_example_is_short_and_runs_from_the_cli(tmp_path):
    source = (REPO / "examples" / "custom_controller.py").read_text()
    code = source.split('"""', 2)[2]
    lines = [line for line in code.splitlines() if line.strip() and not line.strip().startswith("#")]
    assert len(lines) <= 25, len(lines)
    proc = run_cli("simulate", "--controller", "examples/custom_controller.py:ComputedTorque", "--duration", "0.5",
                   "--out", str(tmp_path / "ct"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = load_record(tmp_path / "ct").summary
    assert summary["controller"]["name"] == "ct" and summary["controller"]["needs_model"] is True
