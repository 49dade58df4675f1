"""Class 6, reading records is as strict as writing them: a summary or CSV that is not UTF-8, an
incomplete summary, a CSV with no rows or with NaN, a URDF copy outside the record or hidden in
UTF-16: one line each, in load_record, check-record, compare and --replay."""

from __future__ import annotations

import hashlib
import json

import pytest

from .conftest import cli, refused


def _summary(rec):
    return json.loads((rec / "summary.json").read_text())


def _write_summary(rec, summary):
    (rec / "summary.json").write_text(json.dumps(summary))


def _rewrite_csv(rec, edit):
    """Change the CSV and keep the summary's hash in step, so that only the damage is tested."""
    path = rec / "timeseries.csv"
    path.write_bytes(edit(path.read_bytes()))
    summary = _summary(rec)
    summary["timeseries_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    _write_summary(rec, summary)


def _edit_summary(key_path, value):
    def edit(rec):
        summary = _summary(rec)
        node = summary
        for part in key_path[:-1]:
            node = node[part]
        if value is KeyError:
            del node[key_path[-1]]
        else:
            node[key_path[-1]] = value
        _write_summary(rec, summary)
    return edit


def _nan_row(data: bytes) -> bytes:
    lines = data.split(b"\n")
    cells = lines[3].split(b",")
    cells[5] = b"nan"
    lines[3] = b",".join(cells)
    return b"\n".join(lines)


def _inf_row(data: bytes) -> bytes:
    return _nan_row(data).replace(b"nan", b"-inf")


def _header_only(data: bytes) -> bytes:
    return data.split(b"\n", 1)[0] + b"\n"


def _cut_mid_row(data: bytes) -> bytes:
    return data[: len(data) - 40]


def _cut_at_row(data: bytes) -> bytes:
    return b"\n".join(data.split(b"\n")[:-3]) + b"\n"


def _times_backwards(data: bytes) -> bytes:
    lines = data.split(b"\n")
    lines[2], lines[3] = lines[3], lines[2]
    return b"\n".join(lines)


DAMAGE = [
    ("summary-not-utf8", lambda rec: (rec / "summary.json").write_bytes(b'{"status": "\xff\xfe"}'), "not UTF-8"),
    ("csv-not-utf8", lambda rec: _rewrite_csv(rec, lambda d: d.replace(b"t,", b"\xff,", 1)), "not UTF-8"),
    ("summary-a-list", lambda rec: (rec / "summary.json").write_text("[1, 2]"), "not a run summary"),
    ("summary-nan", lambda rec: (rec / "summary.json").write_text('{"samples": NaN}'), "NaN is not a number"),
    ("summary-deep", lambda rec: (rec / "summary.json").write_text("[" * 100_000 + "]" * 100_000),
     "nested too deeply"),
    ("no-urdf-key", _edit_summary(["system", "arms", 0, "urdf"], KeyError), "system.arms[0].urdf is missing"),
    ("no-system", _edit_summary(["system"], KeyError), "system is missing"),
    ("bad-layout", _edit_summary(["layout", "n"], 4), "layout.n must be 3 (planar) or 6"),
    ("bad-base", _edit_summary(["system", "arms", 1, "base_xyz"], [0, "x", 0]), "system.arms[1].base_xyz"),
    ("bad-samples", _edit_summary(["samples"], -1), "samples must be a count"),
    ("header-only", lambda rec: _rewrite_csv(rec, _header_only), "0 samples, but summary.json says 21"),
    ("nan-row", lambda rec: _rewrite_csv(rec, _nan_row), "line 4: dxo_1 is not a finite number"),
    ("inf-row", lambda rec: _rewrite_csv(rec, _inf_row), "line 4: dxo_1 is not a finite number"),
    ("cut-mid-row", lambda rec: _rewrite_csv(rec, _cut_mid_row), "values, the header"),
    ("cut-at-row", lambda rec: _rewrite_csv(rec, _cut_at_row), "19 samples, but summary.json says 21"),
    ("times-backwards", lambda rec: _rewrite_csv(rec, _times_backwards), "do not start at >= 0 and increase"),
]


@pytest.mark.parametrize("name, damage, needle", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_load_record_refuses_a_damaged_record(record_copy, name, damage, needle):
    from cooppin.errors import InputError
    from cooppin.record import load_record

    damage(record_copy)
    with pytest.raises(InputError) as info:
        load_record(record_copy)
    assert "\n" not in str(info.value)
    assert needle in str(info.value), str(info.value)


def test_a_changed_csv_no_longer_matches_its_summary(record_copy):
    from cooppin.errors import InputError
    from cooppin.record import load_record

    path = record_copy / "timeseries.csv"
    lines = path.read_text().splitlines()
    cells = lines[5].split(",")
    cells[-1] = repr(float(cells[-1]) + 1.0)  # one value changed, still a finite number
    lines[5] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="differs from the one summary.json was written with"):
        load_record(record_copy)


CHECK_RECORD = [
    ("summary-not-utf8", DAMAGE[0][1], "not UTF-8"),
    ("no-urdf-key", DAMAGE[5][1], "system.arms[0].urdf is missing"),
    ("header-only", DAMAGE[10][1], "0 samples, but summary.json says 21"),
    ("nan-row", DAMAGE[11][1], "is not a finite number"),
    ("urdf-outside", _edit_summary(["system", "arms", 0, "urdf"], "../../../etc/hostname"),
     "not a plain relative name inside the record"),
]


@pytest.mark.parametrize("name, damage, needle", CHECK_RECORD, ids=[c[0] for c in CHECK_RECORD])
def test_check_record_refuses_in_one_line(record_copy, name, damage, needle):
    damage(record_copy)
    refused(cli("check-record", record_copy, cwd=record_copy.parent), needle)


def test_check_record_hands_every_urdf_to_the_intake_utf16_doctype(record_copy):
    """The record's URDF copy is replaced by a UTF-16 file with an entity declaration, its hash
    updated in the summary: the one URDF intake decodes it first and refuses the DOCTYPE."""
    summary = _summary(record_copy)
    rel = summary["system"]["arms"][0]["urdf"]
    evil = ('<?xml version="1.0" encoding="UTF-16"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            '<robot name="r"><link name="ee">&x;</link></robot>').encode("utf-16")
    (record_copy / rel).write_bytes(evil)
    for arm in summary["system"]["arms"]:
        arm["urdf_sha256"] = hashlib.sha256(evil).hexdigest()
    _write_summary(record_copy, summary)
    refused(cli("check-record", record_copy, cwd=record_copy.parent), "DOCTYPE or entity declarations is refused")


def test_check_record_of_a_record_without_samples(record_copy):
    """A run stopped before its first sample writes a record with no rows: nothing to check."""
    summary = _summary(record_copy)
    summary.update(samples=0, metrics={"ISE": None, "IAE": None, "ITAE": None})
    _write_summary(record_copy, summary)
    _rewrite_csv(record_copy, _header_only)
    refused(cli("check-record", record_copy, cwd=record_copy.parent), "holds no samples: there is nothing to check")


def test_compare_refuses_a_damaged_record_in_one_line(record_copy, short_record):
    DAMAGE[11][1](record_copy)
    refused(cli("compare", short_record, record_copy, cwd=record_copy.parent), "is not a finite number")


@pytest.mark.parametrize("name, damage, needle", [DAMAGE[0], DAMAGE[5], DAMAGE[10]], ids=["not-utf8", "no-urdf-key",
                                                                                         "header-only"])
def test_replay_refuses_a_damaged_record_in_one_line(record_copy, tmp_path, name, damage, needle):
    damage(record_copy)
    page = tmp_path / "page.html"
    refused(cli("simulate", "--replay", record_copy, "--html", page, cwd=tmp_path), needle)
    assert not page.exists()


# ------------------------------------------------------------------ one strict reader for every command
def _urdf_outside(rec):
    _edit_summary(["system", "arms", 0, "urdf"], "../../../etc/hostname")(rec)


def _urdf_edited(rec):
    copy = rec / _summary(rec)["system"]["arms"][0]["urdf"]
    copy.write_text(copy.read_text() + "<!-- edited -->\n")


def _urdf_symlinked(rec):
    """The copy replaced by a symbolic link to a file of the same content outside the record."""
    copy = rec / _summary(rec)["system"]["arms"][0]["urdf"]
    outside = rec.parent / "elsewhere.urdf"
    outside.write_bytes(copy.read_bytes())
    copy.unlink()
    copy.symlink_to(outside)


def _robot_outside(rec):
    _edit_summary(["scenario", "arms", 1, "robot"], "/etc/hostname.urdf")(rec)


COPIES = [
    ("urdf-outside", _urdf_outside, "not a plain relative name inside the record"),
    ("urdf-edited", _urdf_edited, "differs from the URDF the run used (sha256 mismatch"),
    ("urdf-symlink", _urdf_symlinked, "is a symbolic link"),
    ("robot-outside", _robot_outside, "not a plain relative name inside the record"),
]
READERS = [
    ("compare", lambda rec, tmp: ("compare", rec)),
    ("replay-html", lambda rec, tmp: ("simulate", "--replay", rec, "--html", tmp / "page.html")),
    ("check-record", lambda rec, tmp: ("check-record", rec)),
    ("plot", lambda rec, tmp: ("plot", rec, "--out", tmp / "figures")),
]


#: check-record refused an outside name and an edited copy before (CHECK_RECORD, the test above it)
CASES = [pytest.param(c, r, id=f"{c[0]}-{r[0]}") for c in COPIES for r in READERS
         if not (r[0] == "check-record" and c[0] in ("urdf-outside", "urdf-edited"))]


@pytest.mark.parametrize("copy, reader", CASES)
def test_every_reader_refuses_a_urdf_that_is_not_the_records_own(record_copy, tmp_path, copy, reader):
    """One reader (load_record) for every command: the copy is checked the same way by each."""
    from .conftest import snapshot

    _, damage, needle = copy
    damage(record_copy)
    before = snapshot(record_copy)
    out = tmp_path / "out"
    out.mkdir()
    refused(cli(*reader[1](record_copy, out), cwd=tmp_path), needle)
    assert snapshot(record_copy) == before and list(out.iterdir()) == []


def test_a_symlinked_summary_is_refused(record_copy, tmp_path):
    real = tmp_path / "summary-elsewhere.json"
    (record_copy / "summary.json").rename(real)
    (record_copy / "summary.json").symlink_to(real)
    refused(cli("compare", record_copy, cwd=tmp_path), "summary.json is a symbolic link")


@pytest.mark.parametrize("every", ["0", "-3"])
def test_check_record_every_must_be_a_positive_count(record_copy, every):
    refused(cli("check-record", record_copy, "--every", every, cwd=record_copy.parent), "--every", repr(every))
