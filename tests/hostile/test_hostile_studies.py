"""Class 7, study folders: one strict reader (study.json must be cooppin's JSON, results.parquet a
folder of parquet parts), one locked writer that refuses another study's folder without
--overwrite, a size counted before anything is built, signals that stop a sweep at once, and a
--scheduler that is not dask named. One line each, the right exit code, no finished row lost."""

from __future__ import annotations

import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from .conftest import REPO, cli, one_line, refused, snapshot

TINY = """
[study]
controllers = ["pid"]
duration = 0.05

[[vary]]
key = "disturbance.scale"
values = {values}
"""


def spec(folder, values="[1.0, 2.0]", name="tiny.toml"):
    path = folder / name
    path.write_text(TINY.format(values=values))
    return path


@pytest.fixture(scope="session")
def finished_study(tmp_path_factory):
    """A finished two-point study (0.05 s runs), made once; copy it to damage it."""
    from cooppin.study import run_study

    folder = tmp_path_factory.mktemp("hostile-study")
    run_study(spec(folder), folder / "study", workers=1, progress=False, report=False)
    return folder / "study"


@pytest.fixture
def study_copy(finished_study, tmp_path):
    target = tmp_path / "study"
    shutil.copytree(finished_study, target)
    spec(tmp_path)
    return target


def _part(folder):
    return next((folder / "results.parquet").glob("*.parquet"))


def _memory_cap():
    """In the child: at most 3 GB of address space (a study built in memory fails fast, not the machine)."""
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))


def test_a_billion_point_grid_is_refused_before_anything_is_built(tmp_path):
    values = "[" + ", ".join(str(float(v)) for v in range(1, 11)) + "]"
    factors = "".join(f'\n[[vary]]\nname = "f{k}"\nkey = "disturbance.scale"\nvalues = {values}\n' for k in range(9))
    path = tmp_path / "huge.toml"
    path.write_text('[study]\ncontrollers = ["pid"]\nduration = 0.05\n' + factors)
    proc = cli("sweep", path, "--out", tmp_path / "out", "--limit", "1", cwd=tmp_path, preexec_fn=_memory_cap)
    refused(proc, "1,000,000,000 points", "10 x 10 x 10", "at most 100,000")
    assert not (tmp_path / "out").exists()


def test_a_garbage_part_is_named_when_resuming(study_copy):
    (study_copy / "results.parquet" / "part-00000000000000000001-deadbeef.parquet").write_bytes(b"not parquet")
    before = snapshot(study_copy)
    proc = cli("sweep", study_copy.parent / "tiny.toml", "--out", study_copy, "--workers", "1", cwd=study_copy.parent)
    refused(proc, "part-00000000000000000001-deadbeef.parquet: not a parquet part written by cooppin")
    assert snapshot(study_copy) == before


def test_a_results_file_in_place_of_the_folder_is_refused_before_any_point_runs(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.parquet").write_text("my own notes")
    proc = cli("sweep", spec(tmp_path), "--out", out, "--workers", "1", cwd=tmp_path)
    refused(proc, "results.parquet: not the folder of parquet parts")
    assert sorted(p.name for p in out.iterdir()) == ["results.parquet"]
    assert (out / "results.parquet").read_text() == "my own notes"


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", '{"spec": {"factors": 3}, "points": []}'],
                         ids=["not-json", "a-list", "wrong-types"])
def test_sweep_report_of_a_study_json_cooppin_did_not_write(study_copy, text):
    (study_copy / "study.json").write_text(text)
    before = snapshot(study_copy)
    refused(cli("sweep-report", study_copy, "--no-figures", cwd=study_copy.parent), "study.json")
    assert snapshot(study_copy) == before


def test_another_spec_into_a_finished_study_is_refused_unless_overwrite(study_copy):
    from cooppin.study import ResultsTable, study_table

    other = spec(study_copy.parent, "[3.0]", "other.toml")
    before = snapshot(study_copy)
    proc = cli("sweep", other, "--out", study_copy, "--workers", "1", cwd=study_copy.parent)
    refused(proc, "holds another study (2 points, 0 of them in this spec's 1)", "--overwrite")
    assert snapshot(study_copy) == before
    proc = cli("sweep", other, "--out", study_copy, "--workers", "1", "--overwrite", "--no-report",
               cwd=study_copy.parent)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert [r["disturbance.scale"] for r in study_table(study_copy).to_pylist()] == [3.0]
    assert len(ResultsTable(study_copy).rows()) == 3  # the old study's rows are kept in the table


def test_a_second_sweep_into_a_locked_folder_is_refused_at_once(study_copy):
    from cooppin.study import study_lock

    before = snapshot(study_copy)
    with study_lock(study_copy):
        proc = cli("sweep", study_copy.parent / "tiny.toml", "--out", study_copy, "--workers", "1",
                   cwd=study_copy.parent)
    refused(proc, "another cooppin sweep is writing this study folder")
    assert snapshot(study_copy) == before


def test_a_scheduler_that_is_not_dask_is_named(tmp_path):
    """A TCP listener on 127.0.0.1 that answers like a web server, not like dask."""
    server = socket.create_server(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                conn.settimeout(5)
                try:
                    conn.recv(65536)
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    try:
        proc = cli("sweep", spec(tmp_path), "--out", tmp_path / "out", "--scheduler", address, cwd=tmp_path)
    finally:
        server.close()
    refused(proc, f"--scheduler {address}: what listens there is not a dask scheduler")


# ------------------------------------------------------------------ signals
BLOCKING = '''
import time
from pathlib import Path

from cooppin import PIDController


class BlockAt801(PIDController):
    """The linear PID; at kp = 801 it marks a file and blocks (until the marker says it ran once)."""

    name = "pid"

    def law(self, meas, ref, z):
        marker = Path(__file__).with_name("blocked")
        if float(self.gains.kp[0]) == 801.0 and not marker.exists():
            time.sleep(0.3)  # the points before are collected by the study meanwhile
            marker.write_text("blocked")
            time.sleep(600)
        return super().law(meas, ref, z)
'''


@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")],
                         ids=["SIGTERM", "SIGINT"])
def test_a_signal_stops_a_sweep_whose_law_blocks_and_keeps_the_finished_rows(tmp_path, sig, code, word):
    from cooppin.study import study_table

    (tmp_path / "block.py").write_text(BLOCKING)
    path = tmp_path / "block.toml"
    path.write_text(textwrap.dedent('''
        [study]
        controllers = ["block.py:BlockAt801"]
        duration = 0.05

        [[vary]]
        key = "controllers.pid.kp"
        values = [800.0, 800.5, 801.0]
    '''))
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    args = [sys.executable, "-m", "cooppin", "sweep", str(path), "--out", str(out), "--workers", "1", "--no-report"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                            start_new_session=True)
    try:
        while not (tmp_path / "blocked").exists() and proc.poll() is None:
            time.sleep(0.05)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)  # the blocked point is not waited for
    finally:
        with __import__("contextlib").suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    done = subprocess.CompletedProcess(args, proc.returncode, stdout, stderr)
    one_line(done, code, "finished rows are kept, rerun the same command to resume", prefix=f"cooppin: {word};")
    rows = study_table(out).to_pylist()
    assert [(r["controllers.pid.kp"], r["status"]) for r in rows] == [(800.0, "ok"), (800.5, "ok")]
    again = cli("sweep", path, "--out", out, "--workers", "1", "--no-report", cwd=tmp_path)
    assert again.returncode == 0 and "3 points: 1 run now, 2 already done" in again.stdout, again.stderr
