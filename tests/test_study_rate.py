"""The control-rate study (``cooppin study rate``): a tiny grid through the CLI, checked against direct runs.

The grid: the linear and nonlinear PID on Case 2, 0.3 s, exact sensors, at 200, 2000 and 5000 Hz with
the shipped spec's settings (one sample of delay, the integral internal-force law at w_I = 1 1/s).
The nonlinear PID diverges at 200 and 2000 Hz and tracks at 5000 Hz; the linear PID tracks at all three.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import matplotlib  # noqa: F401  (the test extras install both: a missing one is a failure, not a skip)
import numpy as np
import pyarrow  # noqa: F401
import pytest
from conftest import REPO

RATES = (200.0, 2000.0, 5000.0)
DURATION = 0.3
METRICS = ("ISE", "IAE", "ITAE", "peak_tau", "peak_force_error")


def cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """``cooppin ARGS`` in a subprocess, as a user would run it."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "cooppin", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, env=env)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """The tiny grid, run once through the CLI on two workers."""
    out = tmp_path_factory.mktemp("rate")
    proc = cli("study", "rate", "--out", str(out), "--workers", "2", "--cases", "2", "--controllers", "pid,npid",
               "--rates", ",".join(f"{r:g}" for r in RATES), "--noise", "off", "--duration", str(DURATION),
               "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "stable from" in proc.stdout
    return out


def read_csv(path: Path) -> list[dict]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def number(text: str) -> float:
    return math.nan if text == "" else float(text)


def direct(controller: str, rate: float | None) -> dict:
    """The metrics of one point run with :func:`cooppin.runner.simulate` (rate None: continuous)."""
    from cooppin.runner import RunOptions, simulate
    from cooppin.study import load_spec

    overrides = {}
    if rate is not None:
        overrides = {**load_spec("rate").overrides, "control.rate_hz": rate, "control.noise": False}
    _, result, summary = simulate(RunOptions(scenario="paper", case="2", controller=controller, plant="full",
                                             duration=DURATION, overrides=overrides), progress=False)
    tau, force_error = result.data["tau"], result.data["FI"] - result.data["FId"]
    return {"ok": result.ok, "ISE": summary["metrics"]["ISE"], "IAE": summary["metrics"]["IAE"],
            "ITAE": summary["metrics"]["ITAE"], "peak_tau": float(np.abs(tau).max()),
            "peak_force_error": float(np.linalg.norm(force_error, axis=1).max())}


def test_table_rows_equal_direct_runs(tiny):
    rows = read_csv(tiny / "rate.csv")
    keys = [(r["controller"], float(r["rate_hz"])) for r in rows]
    assert keys == [(c, r) for c in ("pid", "npid") for r in (0.0, *RATES)]
    assert {r["case"] for r in rows} == {"2"} and {r["noise"] for r in rows} == {"off"}
    for c in ("pid", "npid"):
        ref = direct(c, None)
        mine = [r for r in rows if r["controller"] == c]
        for row in mine:
            rate = float(row["rate_hz"])
            want = ref if rate == 0 else direct(c, rate)
            assert (row["status"] == "ok") == want["ok"], row
            for m in METRICS:
                assert number(row[m]) == pytest.approx(want[m], rel=1e-12), (c, rate, m)
                assert number(row[f"{m}_continuous"]) == pytest.approx(ref[m], rel=1e-12), (c, rate, m)


def test_stability_marks_the_nonlinear_pid(tiny):
    rows = {(r["controller"], float(r["rate_hz"])): r for r in read_csv(tiny / "rate.csv")}
    assert [rows[("npid", r)]["status"] for r in RATES] == ["stopped", "stopped", "ok"]
    assert all(rows[("pid", r)]["status"] == "ok" for r in RATES)
    assert "diverged" in rows[("npid", 2000.0)]["reason"]
    stab = {r["controller"]: r for r in read_csv(tiny / "rate_stability.csv")}
    assert number(stab["npid"]["stable_from_hz"]) == 5000.0
    assert number(stab["npid"]["highest_unstable_hz"]) == 2000.0
    assert number(stab["pid"]["stable_from_hz"]) == 200.0 and stab["pid"]["highest_unstable_hz"] == ""
    # One sample of delay, the integral law: stable iff w_I K_I / f_s < 1, i.e. above 100 Hz.
    assert number(stab["pid"]["theory_force_loop_hz"]) == pytest.approx(100.0, rel=1e-5)
    md = (tiny / "rate.md").read_text()
    assert "| 2 | npid | off | 5000 | 2000 | 200 | 100 |" in md


def test_figure_is_a_png(tiny):
    data = (tiny / "rate.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_rerun_resumes(tiny):
    from cooppin.study import rate_study

    before = (tiny / "rate.csv").read_text()
    result = rate_study(tiny, cases=["2"], controllers=["pid", "npid"], rates=RATES, noise=[False],
                        duration=DURATION, workers=1, progress=False, figure=False)
    assert sum(r.ran for r in result.studies.values()) == 0
    assert sum(r.skipped for r in result.studies.values()) == 8
    assert (tiny / "rate.csv").read_text() == before


@pytest.mark.parametrize("args, needle", [
    (("--rates", "0"), "must be > 0"),
    (("--noise", "maybe"), "not off or on"),
    (("--cases", "3"), "3"),
    (("--controllers", "pidd"), "pidd"),
])
def test_bad_option_is_one_line_exit_2(tmp_path, args, needle):
    proc = cli("study", "rate", "--out", str(tmp_path / "out"), *args)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert needle in lines[0], lines[0]
    assert not (tmp_path / "out" / "rate.csv").exists()


def test_a_pair_the_sensor_model_refuses_is_listed_not_run():
    """A filter cutoff at or above half a rate of the grid: those pairs are listed with the reason, not run."""
    import dataclasses

    from cooppin.study import load_spec
    from cooppin.study.rate import _plan

    spec = load_spec("rate")
    spec = dataclasses.replace(spec, overrides={**spec.overrides, "control.ft_cutoff_hz": 150.0})
    plan = _plan(spec, "2", [200.0, 500.0], [False, True])
    assert set(plan.refused) == {(False, 200.0), (True, 200.0)}
    assert "ft_cutoff_hz" in plan.refused[(True, 200.0)]
    folders = {sub: s for sub, s, _ in plan.studies}
    assert set(folders) == {"case2/noise-off", "case2/noise-on", "case2/continuous"}
    on = {f.name: f.values for f in folders["case2/noise-on"].factors}
    assert on == {"control.rate_hz": (500.0,), "control.noise": (True,)}
    assert not any(k.startswith("control.") for k in folders["case2/continuous"].overrides)


def test_stability_needs_every_faster_rate_ok():
    from cooppin.study.rate import stability

    def rows(statuses):
        return [{"rate_hz": r, "status": s} for r, s in statuses]

    assert stability(rows([(100, "ok"), (200, "stopped"), (500, "ok"), (1000, "ok")])) == (500, 200)
    assert stability(rows([(100, "ok"), (200, "ok")])) == (100, None)
    assert stability(rows([(100, "ok"), (200, "diverged")])) == (None, 200)
    assert stability(rows([(100, "refused"), (200, "ok")])) == (200, None)
