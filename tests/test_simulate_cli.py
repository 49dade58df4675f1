"""scripts/simulate.py: defaults, the record it writes, and one-line errors for bad options."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import REPO, assert_one_line_error


def simulate(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, str(REPO / "scripts" / "simulate.py"), *args], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO, env=env)


def test_short_default_run_writes_the_record(tmp_path):
    proc = simulate("--duration", "0.2", "--out", str(tmp_path / "r"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ISE ")
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["controller"]["name"] == "npid" and summary["plant"]["name"] == "pinocchio"
    assert summary["scenario"]["scenario"]["case"] == "2" and summary["duration_s"] == 0.2
    header = (tmp_path / "r" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == ["t", "xd_1", "dxd_1", "ddxd_1", "xo_1", "dxo_1", "ddxo_1", "e_1"]


def test_one_sample_run_has_no_metrics(tmp_path):
    """A run shorter than one log period logs only t = 0: there is no interval to integrate over,
    so (101)-(103) are null (not 0), the command says so, and check-record accepts the record."""
    proc = simulate("--duration", "0.001", "--out", str(tmp_path / "r"))
    assert proc.returncode == 0, proc.stderr
    assert "ISE, IAE, ITAE: none (1 logged sample; the integrals need two)" in proc.stdout
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["samples"] == 1 and summary["status"] == "ok"
    assert summary["metrics"] == {"ISE": None, "IAE": None, "ITAE": None}
    from cooppin import check_record

    residuals = check_record(tmp_path / "r")
    assert residuals["metrics"] == 0.0 and max(residuals.values()) < 1e-6


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--case", "7"], "no case '7'"),
        (["--controller", "lqr"], "unknown controller 'lqr'"),
        (["--plant", "half"], "invalid choice: 'half'"),
        (["--duration", "-1"], "must be > 0"),
        (["--duration", "nan"], "not a finite number"),
        (["--integrator", "euler"], "invalid choice: 'euler'"),
        (["--integrator", "rk4"], "rk4 needs a step"),
        (["--integrator", "rk4", "--step", "0.0007", "--duration", "0.01"], "does not divide"),
        (["--rtol", "0"], "must be > 0"),
        (["--log-rate", "-5"], "must be > 0"),
        (["--scenario", "nowhere.toml"], "scenario file not found"),
        (["--urdf", "nowhere.urdf"], "file not found"),
        (["--initial", "magic"], "invalid choice: 'magic'"),
        (["--hide", "everything", "--html", "x.html"], "invalid choice: 'everything'"),
        (["--replay", "no_such_run"], "not a run record"),
    ],
)
def test_bad_options_one_line_exit_2(args, needle):
    proc = simulate(*args)
    assert_one_line_error(proc, needle)
    assert proc.returncode == 2
