"""Studies (``cooppin sweep``): spec validation, designs, execution on local pools and on a real
dask cluster, resume, Ctrl-C, failed points, the results table and the report.

The shipped smoke study (2 controllers x a 2 x 2 grid, 1 s runs) is run once per executor and
the tables are compared row for row. The dask cluster is real: a ``dask scheduler`` and two
``dask worker`` processes on 127.0.0.1, started and always stopped by a fixture.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from conftest import REPO

# Runs ``cooppin ARGS`` as ``python -m cooppin`` does; registers the two study commands first if this
# checkout's cooppin/__main__.py does not list them yet.
_MAIN = """
import sys
from cooppin import __main__ as m
m.COMMANDS.setdefault("sweep", ("cooppin.cli.study", "add_sweep_arguments", "sweep_command", "a study"))
m.COMMANDS.setdefault("sweep-report", ("cooppin.cli.study", "add_sweep_report_arguments", "sweep_report_command",
                                       "a study's report"))
sys.exit(m.main(sys.argv[1:]))
"""

VOLATILE = ["wall_time_s"]  # the only column that may differ between two executions of one point


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def cli(*args: str, timeout: float = 120.0, **kw) -> subprocess.CompletedProcess:
    """``cooppin ARGS`` in a subprocess, as a user would run it."""
    return subprocess.run([sys.executable, "-c", _MAIN, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, env=_env(), **kw)


def write_spec(folder: Path, body: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(body))
    return path


def stable(folder) -> pa.Table:
    """A study's table without the columns that measure time."""
    from cooppin.study import study_table

    return study_table(folder).drop_columns(VOLATILE + ["record"])


# ---------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def smoke_local1(tmp_path_factory) -> Path:
    """The smoke study on a local pool of one worker, every run record kept."""
    from cooppin.study import run_study

    out = tmp_path_factory.mktemp("smoke1")
    result = run_study("smoke", out, workers=1, keep_records=True, progress=False)
    assert (result.points, result.ran, result.skipped) == (8, 8, 0)
    return out


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A real dask.distributed scheduler and two single-threaded workers on 127.0.0.1; its address."""
    import distributed  # noqa: F401  (the test extras install it)

    folder = tmp_path_factory.mktemp("dask")
    sched_file = folder / "scheduler.json"
    procs: list[subprocess.Popen] = []
    logs = []

    def start(module: str, *args: str) -> None:
        log = open(folder / f"{module.rsplit('.', 1)[-1]}-{len(procs)}.log", "w")  # noqa: SIM115 - closed below
        logs.append(log)
        procs.append(subprocess.Popen([sys.executable, "-m", module, *args], stdout=log, stderr=subprocess.STDOUT,
                                      cwd=folder, env=_env()))

    try:
        start("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(sched_file))
        deadline = time.monotonic() + 300  # a guard against a hang, generous for a busy machine
        while not sched_file.is_file():
            assert procs[0].poll() is None, "the dask scheduler exited"
            assert time.monotonic() < deadline, "the dask scheduler did not start"
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            start("distributed.cli.dask_worker", address, "--nworkers", "1", "--nthreads", "1", "--no-nanny",
                  "--no-dashboard", "--host", "127.0.0.1")
        import distributed

        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in reversed(procs):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        for log in logs:
            log.close()


# ---------------------------------------------------------------- the spec
def test_shipped_studies_load_and_draw_distinct_points():
    from cooppin.study import build_points, load_spec

    spec = load_spec("robustness")
    assert spec.controllers == ("pid", "npid", "cnn") and spec.design == "saltelli" and spec.samples == 32
    assert spec.duration == 6.0 and spec.case == "2" and spec.plant == "full"
    factors = {f.name: f for f in spec.factors}
    gains = factors["gain_scale"]
    assert set(gains.expanded) == {f"controllers.{c}.{k}" for c in ("pid", "npid") for k in ("kp", "ki", "kd")} | {
        "controllers.cnn.kd"}  # the * skips the CNN, which has no kp or ki
    assert gains.target == "both" and gains.mode == "scale"
    payload = factors["payload_scale"]
    assert payload.target == "plant" and payload.nominal == {"payload.mass": 0.2, "payload.inertia": 0.1}
    assert {f.target for n, f in factors.items() if n.startswith("arm")} == {"plant"}
    points = build_points(spec)
    # 32 x (7 + 2) Saltelli samples, then the nominal run, its tight-tolerance twin and 30 one-at-a-time levels
    assert len(points) == 3 * (32 * 9 + 2 + 30) == 960 and len({p.point_id for p in points}) == 960
    assert [p.part for p in points[3 * 288 - 1:3 * 288 + 4]] == ["design", "oat", "oat", "oat", "reference"]
    oat = [p for p in points if p.oat_factor == "arm1_link_mass" and p.controller == "pid"]
    assert [p.values["arm1_link_mass"] for p in oat] == [0.5, 0.75, 1.25, 1.5]
    assert all(p.truth == {"arms.1.link_mass_scale": p.values["arm1_link_mass"]} for p in oat)  # the others nominal
    points = [p for p in points if p.part == "design"]
    masses = np.array([p.truth["payload.mass"] for p in points])
    assert 0.1 <= masses.min() < 0.2 and 30 < masses.max() <= 50.0
    inertia_ratio = np.array([p.truth["payload.inertia"] for p in points]) / masses
    np.testing.assert_allclose(inertia_ratio, 0.5)  # scaled alike: 0.1 / 0.2
    assert all("payload.mass" not in p.overrides for p in points)  # the controllers keep the nominal payload
    assert build_points(load_spec("robustness"))[17] == points[17]  # same spec and seed: same points
    smoke = build_points(load_spec("smoke"))
    assert len(smoke) == 8 and [p.controller for p in smoke[:2]] == ["pid", "npid"]


def test_designs(tmp_path):
    from cooppin.study import build_points, draw_samples, load_spec

    base = """
        [study]
        controllers = ["pid"]
        design = "{design}"
        samples = 64
        seed = 5

        [[vary]]
        key = "disturbance.scale"
        distribution = "loguniform"
        low = 0.01
        high = 100.0

        [[vary]]
        key = "payload.mass"
        distribution = "normal"
        mean = 0.2
        std = 0.1
        low = 0.05

        [[vary]]
        key = "arms.*.link_com_scale"
        values = [0.9, 1.1]
    """
    for design in ("lhs", "sobol", "random"):
        spec = load_spec(write_spec(tmp_path, base.format(design=design), f"{design}.toml"))
        samples = np.array(draw_samples(spec))
        assert samples.shape == (64, 3)
        assert np.all((samples[:, 0] >= 0.01) & (samples[:, 0] <= 100.0))
        assert samples[:, 1].min() >= 0.05 and abs(np.median(samples[:, 1]) - 0.21) < 0.05
        assert set(samples[:, 2]) == {0.9, 1.1}
        np.testing.assert_array_equal(samples, np.array(draw_samples(spec)))
        if design == "lhs":  # one sample in each of the 64 strata of every coordinate
            strata = np.floor(64 * np.log(samples[:, 0] / 0.01) / np.log(1e4)).astype(int)
            assert sorted(strata) == list(range(64))
        point = build_points(spec)[0]
        assert set(point.truth) == {"payload.mass", "arms.1.link_com_scale", "arms.2.link_com_scale"}
        assert set(point.overrides) == {"disturbance.scale"}
    grid = write_spec(tmp_path, """
        [study]
        controllers = ["pid", "npid"]

        [[vary]]
        key = "disturbance.scale"
        values = [1.0, 2.0, 3.0]

        [[vary]]
        key = "controllers.npid.k1"
        mode = "scale"
        values = [0.5, 1.0]
    """, "grid.toml")
    points = build_points(load_spec(grid))
    assert len(points) == 12
    assert [p.values["disturbance.scale"] for p in points[::4]] == [1.0, 2.0, 3.0]
    assert points[0].overrides["controllers.npid.k1"] == [100.0, 100.0, 100.0]


BAD_SPECS = {
    "unknown key": ('key = "payload.mas"\nvalues = [1.0]', ["payload.mas", "mas"]),
    "unknown wildcard key": ('key = "controllers.*.kq"\nvalues = [1.0]', ["controllers.*.kq"]),
    "refused value": ('key = "payload.mass"\nvalues = [0.2, -1.0]', ["payload.mass", "-1.0"]),
    "plant-only gain": ('key = "controllers.pid.kp"\ntarget = "plant"\nvalues = [1.0]', ["controllers.pid.kp"]),
    "refused gain": ('key = "controllers.pid.kd"\nvalues = [[200.0, 200.0, -1.0]]', ["controllers.pid.kd"]),
    "bad distribution": ('key = "disturbance.scale"\ndistribution = "loguniform"\nlow = 0.0\nhigh = 1.0',
                         ["disturbance.scale", "low"]),
}


@pytest.mark.parametrize("case", list(BAD_SPECS))
def test_bad_specs_are_refused_before_anything_runs(tmp_path, case):
    from cooppin import CoopPinError
    from cooppin.study import run_study

    vary, needles = BAD_SPECS[case]
    design = 'design = "lhs"\nsamples = 4' if "distribution" in vary else 'design = "grid"'
    path = write_spec(tmp_path, f'[study]\ncontrollers = ["pid"]\n{design}\n\n[[vary]]\n{vary}\n')
    with pytest.raises(CoopPinError) as info:
        run_study(path, tmp_path / "out", workers=1, progress=False)
    msg = str(info.value)
    assert info.value.exit_code == 2 and "\n" not in msg and str(path) in msg, msg
    for needle in needles:
        assert needle in msg, msg
    assert not (tmp_path / "out").exists()


def test_cli_unknown_key_is_one_line_exit_2(tmp_path):
    path = write_spec(tmp_path, """
        [study]
        controllers = ["npid"]

        [[vary]]
        key = "payload.mas"
        values = [1.0, 2.0]
    """, "bad_study.toml")
    proc = cli("sweep", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("cooppin: error:") and "bad_study.toml" in lines[0] and "payload.mas" in lines[0]
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- execution
def test_same_table_on_pools_of_one_and_two_and_on_dask(smoke_local1, dask_cluster, tmp_path):
    from cooppin.study import run_study

    run_study("smoke", tmp_path / "two", workers=2, progress=False, report=False)
    result = run_study("smoke", tmp_path / "dask", scheduler=dask_cluster, progress=False, report=False)
    assert result.ran == 8
    one = stable(smoke_local1)
    assert one.num_rows == 8 and one.column("point").to_pylist() == list(range(8))
    assert one.equals(stable(tmp_path / "two"))
    assert one.equals(stable(tmp_path / "dask"))


def test_failed_points_are_rows_and_the_study_goes_on(smoke_local1):
    from cooppin.study import study_table

    rows = study_table(smoke_local1).to_pylist()
    status = {(r["controller"], r["disturbance.scale"]): r["status"] for r in rows}
    assert status[("pid", 300.0)] == "diverged" and status[("npid", 300.0)] == "ok"  # built to diverge: x300
    assert sum(r["status"] == "ok" for r in rows) == 6
    for r in rows:
        assert r["status"] == "ok" or "max ||e_o||" in r["reason"]
        assert r["t_stop"] == 1.0 and r["rhs_evaluations"] > 0 and r["peak_tau"] > 0
        assert 0 < r["closure_gap"] < 1e-4


def test_a_run_that_raises_is_an_error_row(tmp_path):
    from cooppin.study import run_study, study_table

    (tmp_path / "boom.py").write_text(textwrap.dedent("""
        import numpy as np

        from cooppin import PIDController

        class Boom(PIDController):
            name = "boom"

            def law(self, meas, ref, z):
                if np.any(np.asarray(ref.t) > 0.1):  # ref.t is an array for a batch (PIDController batches)
                    raise RuntimeError("boom at t > 0.1 s")
                return super().law(meas, ref, z)
    """))
    path = write_spec(tmp_path, """
        [study]
        controllers = ["boom.py:Boom", "pid"]
        duration = 0.3

        [[vary]]
        key = "disturbance.scale"
        values = [1.0]
    """)
    result = run_study(path, tmp_path / "out", workers=1, progress=False, report=False)
    assert (result.ran, result.failed) == (2, 1)
    boom, pid = study_table(tmp_path / "out").to_pylist()
    # the user's law raised: the run stopped there (ControllerError), its samples measured, the class named
    assert boom["status"] == "stopped" and "controller Boom ('boom'), law at " in boom["reason"]
    assert "raised RuntimeError" in boom["reason"] and "boom at t > 0.1 s" in boom["reason"]
    assert 0.09 <= boom["t_stop"] < 0.3 and pid["status"] == "ok"  # the last sample kept before it


def test_resume_runs_only_the_missing_points(smoke_local1, tmp_path):
    from cooppin.study import ResultsTable, run_study, study_table

    out = tmp_path / "resume"
    first = run_study("smoke", out, workers=2, limit=3, progress=False, report=False)
    assert (first.points, first.ran, first.skipped) == (3, 3, 0)
    kept = study_table(out).to_pylist()
    assert [r["point"] for r in kept] == [0, 1, 2]
    second = run_study("smoke", out, workers=2, progress=False, report=False)
    assert (second.points, second.ran, second.skipped) == (8, 5, 3)
    again = study_table(out).to_pylist()
    assert again[:3] == kept  # not run again: the same rows, wall times included
    assert stable(out).equals(stable(smoke_local1))
    assert len(ResultsTable(out).parts()) == 1  # compacted
    third = run_study("smoke", out, workers=2, progress=False, report=False)
    assert (third.ran, third.skipped) == (0, 8)


def test_ctrl_c_keeps_finished_rows_and_a_rerun_completes(tmp_path):
    from cooppin.study import ResultsTable, study_table

    path = write_spec(tmp_path, """
        [study]
        controllers = ["npid", "pid"]
        duration = 1.5

        [[vary]]
        key = "disturbance.scale"
        values = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2, 2.3, 2.4]
    """)
    out = tmp_path / "out"
    args = [sys.executable, "-c", _MAIN, "sweep", str(path), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=_env(),
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 300  # a guard against a hang, generous for a busy machine
        while not ResultsTable(out).parts():  # the first rows are on disk
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr, stderr
    kept = study_table(out).to_pylist()
    assert 0 < len(kept) < 40 and all(r["status"] == "ok" for r in kept)
    rerun = cli("sweep", str(path), "--out", str(out), "--no-report")
    assert rerun.returncode == 0, rerun.stderr
    assert f"40 points: {40 - len(kept)} run now, {len(kept)} already done, 0 failed" in rerun.stdout
    rows = study_table(out).to_pylist()
    assert [r["point"] for r in rows] == list(range(40)) and rows[: len(kept)] == kept


# ---------------------------------------------------------------- against independent results
def test_a_row_equals_a_direct_simulation_of_its_point(smoke_local1):
    from cooppin import RunOptions, load_record, simulate
    from cooppin.study import study_table

    rows = study_table(smoke_local1).to_pylist()
    row = next(r for r in rows if r["controller"] == "npid" and r["payload_scale"] == 4.0
               and r["disturbance.scale"] == 1.0)
    # the same point written out by hand: payload 4 x (0.2 kg, 0.1 kg m^2) in the plant only
    _, result, summary = simulate(RunOptions(scenario="paper", case="2", controller="npid", plant="full",
                                             duration=1.0, truth={"payload.mass": 0.8, "payload.inertia": 0.4},
                                             overrides={"disturbance.scale": 1.0}))
    for key in ("ISE", "IAE", "ITAE"):
        assert row[key] == summary["metrics"][key]
    assert row["rms_error"] == pytest.approx(math.sqrt(summary["metrics"]["ISE"] / 1.0), rel=1e-12)
    assert row["peak_tau"] == np.abs(result.data["tau"]).max()
    assert row["peak_force_error"] == np.linalg.norm(result.data["FI"] - result.data["FId"], axis=1).max()
    assert row["closure_gap"] == summary["max_constraint_violation"]["position"]
    assert row["rhs_evaluations"] == summary["rhs_evaluations"]
    # the kept record states the nominal model and the plant's truth
    rec = load_record(smoke_local1 / row["record"])
    assert rec.summary["scenario"]["payload"]["mass"] == 0.2
    assert rec.summary["scenario"]["truth"] == {"payload.mass": 0.8, "payload.inertia": 0.4}
    assert rec.summary["system"]["payload"]["mass"] == 0.8 and rec.summary["system"]["differs_from_nominal"]
    assert rec.summary["metrics"] == summary["metrics"]
    assert Path(smoke_local1 / "runs").is_dir() and len(list((smoke_local1 / "runs").iterdir())) == 8


# ---------------------------------------------------------------- the report
def test_report(smoke_local1):
    proc = cli("sweep-report", str(smoke_local1))
    assert proc.returncode == 0, proc.stderr
    report = (smoke_local1 / "report.md").read_text()
    for needle in ("### pid", "### npid", "failure rate 50.0 % (diverged 2)", "failure rate 0.0 %", "| rms_error |",
                   "90th percentile", "## Where it breaks", "| npid | disturbance.scale |"):
        assert needle in report, needle
    # 8 points are too few for global indices, and the report says so in one line per controller
    too_few = ("- 4 design rows: too few for RBD-FAST first-order indices (needs >= 64); total indices need "
               "design = 'saltelli'")
    assert report.count(too_few) == 2 and too_few in proc.stdout
    figures = {p.name for p in (smoke_local1 / "figures").glob("*.png")}
    assert {"cdf.png", "heatmap-rms_error.png", "metrics-vs-payload_scale.png",
            "metrics-vs-disturbance.scale.png"} <= figures
    for name in figures:
        assert (smoke_local1 / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_breaking_points_from_the_nominal_bin_outward():
    from cooppin.study.report import breaking_points

    bins = [{"low": lo, "high": lo, "median_rms": rms, "failed": fail}
            for lo, rms, fail in ((0.1, 0.5, 0.5), (0.3, 0.02, 0.0), (1.0, 0.002, 0.0), (3.0, 0.004, 0.0),
                                  (10.0, 0.03, 0.2), (30.0, 0.05, 0.5), (100.0, 0.08, 0.6))]
    br = breaking_points(bins, 1.0, threshold=0.01, fail_share=0.1)
    assert br["nominal_bin"]["low"] == 1.0
    assert br["below"]["rms"]["low"] == 0.3  # 0.3 and 0.1 both above 1 cm
    assert br["below"]["fail"] is None  # one failing bin at the edge is no answer
    assert br["above"]["rms"]["low"] == 10.0 and br["above"]["fail"]["low"] == 10.0
    noisy = [dict(b) for b in bins]
    noisy[5]["median_rms"] = 0.001  # back under the threshold further out: only 100 stays
    assert breaking_points(noisy, 1.0, 0.01, 0.1)["above"]["rms"] is None


def test_bench_sweep_small():
    from cooppin.bench import bench_sweep, format_sweep

    phases: list[str] = []
    many, one = bench_sweep(points=7, workers=2, single_points=4, duration=0.5, rounds=2, on_phase=phases.append)
    # 7 and 4 points spread over two interleaved rounds: 4 + 3 on two workers, 2 + 2 on one
    assert phases == ["4 points on 2 workers (round 1/2)", "2 points on 1 worker (round 1/2)",
                      "3 points on 2 workers (round 2/2)", "2 points on 1 worker (round 2/2)"]
    assert (many.points, many.failed, one.points, one.failed) == (7, 0, 4, 0)
    assert len(many.round_throughputs) == len(one.round_throughputs) == 2
    # the summed timing's throughput is the points over the summed steady time, not a mean of the rounds'
    assert many.throughput == pytest.approx(many.steady_points / many.steady_s)
    assert many.steady_points == 7 - 2 * 2 and one.steady_points == 4 - 2  # each round's first per worker is start-up
    lines = format_sweep(many, one, 0.5)
    assert any("throughput 2 workers / 1 worker" in line and "rounds:" in line for line in lines)
