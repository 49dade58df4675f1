"""Class 4, records are written atomically and never mixed: a new record goes to a scratch folder
beside the target and is renamed into place; an existing record is refused without --overwrite; a
concurrent writer is locked out; every write failure is one line and leaves the old record whole."""

from __future__ import annotations

import json
import resource
import shutil
import signal

import pytest

from .conftest import cli, refused, scratch_left, snapshot

RUN = ("simulate", "--controller", "pid", "--duration", "0.1", "--quiet")


def test_a_second_run_into_a_record_is_refused_and_the_record_kept(record_copy):
    before = snapshot(record_copy)
    proc = cli(*RUN, "--out", record_copy, cwd=record_copy.parent)
    refused(proc, str(record_copy), "already holds a run record", "--overwrite")
    assert snapshot(record_copy) == before
    assert scratch_left(record_copy.parent) == []


def test_overwrite_replaces_the_whole_folder(record_copy):
    from cooppin.record import load_record

    (record_copy / "notes.txt").write_text("mine")
    old = json.loads((record_copy / "summary.json").read_text())
    proc = cli(*RUN, "--out", record_copy, "--overwrite", "--log-rate", "100", cwd=record_copy.parent)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    rec = load_record(record_copy)
    assert rec.summary["log_rate_hz"] == 100 and old["log_rate_hz"] == 200
    assert sorted(p.name for p in record_copy.iterdir()) == ["summary.json", "timeseries.csv", "urdf"]
    assert scratch_left(record_copy.parent) == []


@pytest.mark.parametrize("overwrite", [False, True], ids=["plain", "overwrite"])
def test_a_folder_of_other_files_is_never_a_record_target(tmp_path, overwrite):
    folder = tmp_path / "papers"
    folder.mkdir()
    (folder / "thesis.tex").write_text("years of work")
    before = snapshot(folder)
    proc = cli(*RUN, "--out", folder, *(["--overwrite"] if overwrite else []), cwd=tmp_path)
    refused(proc, "holds other files and no run record")
    assert snapshot(folder) == before and scratch_left(tmp_path) == []


def test_a_file_in_place_of_the_folder(tmp_path):
    target = tmp_path / "rec"
    target.write_text("not a folder")
    refused(cli(*RUN, "--out", target, cwd=tmp_path), "exists and is not a folder")
    assert target.read_text() == "not a folder"


def test_a_folder_that_cannot_be_created(tmp_path):
    (tmp_path / "file").write_text("x")
    refused(cli(*RUN, "--out", tmp_path / "file" / "rec", cwd=tmp_path), "cannot write the run record")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_folder_in_place_of_the_csv(record_copy):
    """A record folder damaged so that timeseries.csv is a folder: refused as it is, replaced whole
    with --overwrite."""
    from cooppin.record import load_record

    (record_copy / "timeseries.csv").unlink()
    (record_copy / "timeseries.csv").mkdir()
    refused(cli(*RUN, "--out", record_copy, cwd=record_copy.parent), "already holds a run record")
    proc = cli(*RUN, "--out", record_copy, "--overwrite", cwd=record_copy.parent)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert load_record(record_copy).t.size == 21


def _small_file_limit():
    """In the child: files may not grow past 20 kB (a full disk, for the record's CSV)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


@pytest.mark.parametrize("existing", [False, True], ids=["new", "over-existing"])
def test_a_full_disk_is_one_line_and_leaves_the_old_record(record_copy, existing):
    parent = record_copy.parent
    if not existing:
        shutil.rmtree(record_copy)
    before = snapshot(record_copy) if existing else None
    proc = cli(*RUN, "--out", record_copy, "--overwrite", cwd=parent, preexec_fn=_small_file_limit)
    refused(proc, "cannot write the run record", "File too large")
    if existing:
        assert snapshot(record_copy) == before
    else:
        assert not record_copy.exists()
    assert scratch_left(parent) == []


def test_a_concurrent_writer_is_locked_out(record_copy):
    """While this process holds the record's lock (a run writing it), a second run is refused at
    once, before it simulates, and the record is untouched."""
    from cooppin.record.record import record_lock

    before = snapshot(record_copy)
    with record_lock(record_copy):
        proc = cli(*RUN, "--out", record_copy, "--overwrite", cwd=record_copy.parent)
    refused(proc, "another cooppin run is writing this record folder")
    assert snapshot(record_copy) == before
    assert scratch_left(record_copy.parent) == []


def test_ctrl_c_during_the_csv_write_leaves_the_old_record(record_copy, monkeypatch):
    """Pure Python: an interrupt in the middle of writing rows; the old record stays as it was,
    its summary beside its own CSV, and no scratch folder is left."""
    from cooppin.record import load_record
    from cooppin.record import record as record_module
    from cooppin.runner import RunOptions, simulate

    before = snapshot(record_copy)
    real_writer = record_module.csv.writer

    class Interrupting:
        def __init__(self, fh):
            self.inner, self.rows = real_writer(fh), 0

        def writerow(self, row):
            self.rows += 1
            if self.rows == 5:
                raise KeyboardInterrupt
            return self.inner.writerow(row)

    monkeypatch.setattr(record_module.csv, "writer", Interrupting)
    with pytest.raises(KeyboardInterrupt):
        simulate(RunOptions(controller="npid", duration=0.1), out=record_copy, overwrite=True, progress=False)
    assert snapshot(record_copy) == before
    assert scratch_left(record_copy.parent) == []
    assert load_record(record_copy).summary["controller"]["name"] == "pid"


def test_a_failing_copy_is_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    """Pure Python: the URDF copy fails (a permission, a vanished file): InputError, no folder."""
    from cooppin.errors import InputError
    from cooppin.record import record as record_module
    from cooppin.runner import RunOptions, simulate

    def no_copy(src, dst):
        raise PermissionError(13, "Permission denied", str(dst))

    monkeypatch.setattr(record_module.shutil, "copyfile", no_copy)
    with pytest.raises(InputError, match="cannot write the run record .*: Permission denied") as info:
        simulate(RunOptions(controller="pid", duration=0.05), out=tmp_path / "rec", progress=False)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_scratch_a_killed_writer_left_is_cleared_by_the_next(tmp_path):
    from cooppin.record import load_record
    from cooppin.runner import RunOptions, simulate

    stale = tmp_path / ".rec.tmp-99999-deadbeef"
    stale.mkdir()
    (stale / "timeseries.csv").write_text("t\n0.0\n")
    simulate(RunOptions(controller="pid", duration=0.05), out=tmp_path / "rec", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]
    assert load_record(tmp_path / "rec").t.size == 11


def test_a_csv_and_a_summary_of_two_runs_are_not_one_record(record_copy, tmp_path):
    """Pure Python: a summary beside a CSV from another run of the same layout and length."""
    from cooppin.errors import InputError
    from cooppin.record import load_record
    from cooppin.runner import RunOptions, simulate

    simulate(RunOptions(controller="npid", duration=0.1), out=tmp_path / "other", progress=False)
    shutil.copyfile(tmp_path / "other" / "timeseries.csv", record_copy / "timeseries.csv")
    with pytest.raises(InputError, match="not of one run"):
        load_record(record_copy)


def test_a_symlinked_target_is_refused(record_copy, tmp_path):
    link = tmp_path / "link"
    link.symlink_to(record_copy, target_is_directory=True)
    before = snapshot(record_copy)
    refused(cli(*RUN, "--out", link, "--overwrite", cwd=tmp_path), "is a symbolic link")
    assert snapshot(record_copy) == before and link.is_symlink()


def test_overwrite_needs_out():
    refused(cli(*RUN, "--overwrite"), "--overwrite replaces the record in --out")
