"""What held before issue 14, kept: bad options and names are one line and exit 2 in every command."""

from __future__ import annotations

import pytest

from .conftest import cli, refused

CASES = [
    (("simulate", "--duration", "nan"), "not a finite number"),
    (("simulate", "--duration", "1e999"), "not a finite number"),
    (("simulate", "--log-rate", "-1"), "must be > 0"),
    (("simulate", "--case", "7"), "no case '7'"),
    (("simulate", "--controller", "lqr"), "unknown controller 'lqr'"),
    (("simulate", "--plant", "half"), "invalid choice: 'half'"),
    (("describe", "no_such_robot"), "no_such_robot"),
    (("describe", "planar_3r", "--q", "1", "2"), "--q has 2 values"),
    (("check-record", "no_such_record"), "not a run record"),
    (("check-record", "no_such_record", "--tol", "-1"), "must be > 0"),
    (("compare", "no_such_record"), "not a run record"),
    (("check-gains", "--controller", "cnn"), "invalid choice: 'cnn'"),
    (("check-gains", "--position-margin", "-1"), "must be >= 0"),
    (("reproduce",), "the following arguments are required: --out"),
    (("no-such-command",), "invalid choice: 'no-such-command'"),
]


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(a)[:40] for a, _ in CASES])
def test_a_bad_option_is_one_line_exit_2(tmp_path, args, needle):
    refused(cli(*args, cwd=tmp_path), needle)
    assert list(tmp_path.iterdir()) == []
