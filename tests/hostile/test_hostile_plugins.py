"""Class 8, plug-ins: a controller file that fails at import is named with the line that failed.

The error is one line ``cooppin: error: ...`` naming the file and line; above it the user's own
traceback frames are printed (only theirs: not cooppin's nor the importer's), so that a bug in a
user's file reads like one in a script of theirs.
"""

from __future__ import annotations

import pytest

from .conftest import cli

HELPER_RAISES = "import numpy\n\n\ndef helper():\n    return 1 / 0\n\n\nVALUE = helper()\n"
TOP_RAISES = "from cooppin import PIDController\n\nraise RuntimeError('not configured')\n"


@pytest.mark.parametrize("text, line, what", [(HELPER_RAISES, 5, "ZeroDivisionError: division by zero"),
                                              (TOP_RAISES, 3, "RuntimeError: not configured")],
                         ids=["in-a-function", "at-top-level"])
def test_a_controller_file_that_raises_at_import_is_named_with_its_line(tmp_path, text, line, what):
    path = tmp_path / "mine.py"
    path.write_text(text)
    proc = cli("simulate", "--controller", f"{path}:Mine", "--duration", "0.05", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == "", (proc.returncode, proc.stdout)
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("cooppin: error: ") and f"importing {path} failed (mine.py:{line}): {what}" in lines[-1]
    frames = [x for x in lines[:-1] if x.strip().startswith("File ")]
    assert frames and all("mine.py" in f for f in frames), lines  # the user's frames only
