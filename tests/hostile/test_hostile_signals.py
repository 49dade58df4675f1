"""Class 5, interrupted runs keep what they did: SIGTERM stops a run like Ctrl-C (samples kept,
record written, status interrupted) and exits 143; Ctrl-C exits 130; a viewing run's scratch
record goes either way."""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import DATA, cli, one_line, scratch_left

CONTROLLERS = DATA / "hostile_signals.py"


@pytest.mark.parametrize("controller, code", [("TermAtPointTwo", 143), ("IntAtPointTwo", 130)],
                         ids=["SIGTERM", "SIGINT"])
def test_a_signalled_run_keeps_its_samples_and_writes_its_record(tmp_path, controller, code):
    from cooppin.record import load_record

    out = tmp_path / "rec"
    proc = cli("simulate", "--controller", f"{CONTROLLERS}:{controller}", "--duration", "2", "--quiet",
               "--out", out, cwd=tmp_path)
    line = one_line(proc, code, "interrupted at t = ", f"the record in {out} keeps", prefix="cooppin: interrupted")
    rec = load_record(out)
    assert rec.summary["status"] == "interrupted" and rec.summary["stop_reason"].startswith("interrupted at t")
    assert 0.15 <= rec.t[-1] <= 0.25 and rec.t.size == int(round(rec.t[-1] * 200)) + 1
    assert np.all(np.isfinite(rec.task("e")))
    assert f"keeps the {rec.t.size} samples" in line
    assert scratch_left(tmp_path) == []


def test_sigterm_while_preparing_exits_143_and_writes_nothing(tmp_path):
    proc = cli("simulate", "--controller", f"{CONTROLLERS}:TermWhenBuilt", "--duration", "1", "--quiet",
               "--out", tmp_path / "rec", cwd=tmp_path)
    one_line(proc, 143, prefix="cooppin: terminated")
    assert list(tmp_path.iterdir()) == []


def test_sigterm_without_a_record_still_exits_143(tmp_path):
    proc = cli("simulate", "--controller", f"{CONTROLLERS}:TermAtPointTwo", "--duration", "2", "--quiet",
               cwd=tmp_path)
    one_line(proc, 143, "interrupted at t = ", prefix="cooppin: interrupted")


def test_a_viewing_run_removes_its_scratch_record_on_sigterm(tmp_path):
    """--html without --out simulates into a scratch folder; SIGTERM during the run: exit 143, no
    page written, no scratch folder left in the temporary directory."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    page = tmp_path / "page.html"
    proc = cli("simulate", "--controller", f"{CONTROLLERS}:TermAtPointTwo", "--duration", "2", "--quiet",
               "--html", page, cwd=tmp_path, env={"TMPDIR": str(tmp)})
    one_line(proc, 143, "interrupted at t = ", prefix="cooppin: interrupted")
    assert not page.exists()
    assert list(tmp.iterdir()) == []


def test_sigterm_while_meshcat_serves_removes_the_scratch_record(tmp_path):
    """--meshcat without --out: the run is simulated into a scratch folder and served until
    stopped; SIGTERM while it serves shuts the viewer down, removes the folder, exits 143."""
    import os
    import signal
    import subprocess
    import sys

    import meshcat  # noqa: F401  (a dependency of cooppin)

    from .conftest import REPO

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "cooppin", "simulate", "--duration", "0.1", "--quiet", "--meshcat"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        for line in proc.stdout:
            if "meshcat viewer at" in line:
                break
        assert [p.name.startswith("cooppin-run-") for p in tmp.iterdir()] == [True]  # the scratch record
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143 and err == "cooppin: terminated\n", err
    assert list(tmp.iterdir()) == []
