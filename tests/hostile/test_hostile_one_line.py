"""Class 3, one line means one line: numpy and scipy warnings, library log records and what C++
code (Pinocchio, urdfdom, coal) prints never reach the user before or instead of cooppin's line;
output that is not finite is an error, never NaN or Infinity in JSON."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from .conftest import PAPER_URDF, REPO, cli, one_line, refused, write_scenario


def _urdf(tmp_path, old: str, new: str, name: str = "arm.urdf", count: int = 1):
    text = PAPER_URDF.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, count))
    return path


JOINT2_ORIGIN = '<origin xyz="2.05 0 0" rpy="0 0 0"/>'
LIMIT = '<limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>'


@pytest.mark.parametrize("old, new, needle", [
    (JOINT2_ORIGIN, '<origin xyz="nan 0 0" rpy="0 0 0"/>', "<origin xyz='nan 0 0'> is not a finite number"),
    (JOINT2_ORIGIN, '<origin xyz="1e308 0 0" rpy="0 0 0"/>', "is out of range"),
    (JOINT2_ORIGIN, '<origin xyz="2.05 0 0" rpy="0 inf 0"/>', "rpy='0 inf 0'> is not a finite number"),
    (LIMIT, "", "Pinocchio could not build the model"),  # urdfdom prints C++ errors for a missing limit
], ids=["nan-origin", "huge-origin", "inf-rpy", "cpp-refusal"])
@pytest.mark.parametrize("command", ["describe", "simulate"])
def test_a_bad_urdf_is_one_line_and_no_library_output(tmp_path, old, new, needle, command):
    urdf = _urdf(tmp_path, old, new)
    args = ["describe", urdf, "--q", "0", "0", "0"] if command == "describe" else \
        ["simulate", "--urdf", urdf, "--duration", "0.1", "--quiet"]
    refused(cli(*args, cwd=tmp_path), str(urdf), needle)


def test_a_huge_base_placement_is_one_line(tmp_path):
    path = write_scenario(tmp_path, {"arms.1.base_xyz": [1e308, 0.0, 0.0]})
    refused(cli("simulate", "--scenario", path, cwd=tmp_path), "[[arms]] #2.base_xyz")


def test_a_tolerance_no_integrator_meets_is_one_line(tmp_path):
    refused(cli("simulate", "--rtol", "1e-300", "--duration", "0.1", cwd=tmp_path), "rtol = 1e-300")


@pytest.mark.parametrize("q, dq", [(["1e308", "0", "0"], ["1e200", "1", "1"]), (["0", "0", "0"], ["1e300", "0", "0"])],
                         ids=["huge-q", "huge-dq"])
def test_describe_json_is_never_nan(q, dq):
    proc = cli("describe", "planar_3r", "--q", *q, "--dq", *dq, "--json")
    refused(proc, "not finite numbers")


def test_describe_json_at_large_but_finite_state_is_strict_json():
    proc = cli("describe", "planar_3r", "--q", "1e6", "-3", "2", "--dq", "1e3", "0", "0", "--json")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    json.loads(proc.stdout, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))


def test_a_control_character_in_an_input_stays_on_one_line(tmp_path):
    proc = cli("simulate", "--scenario", "bad\nname\x1b[31m.toml", cwd=tmp_path)
    line = refused(proc, "scenario file not found")
    assert "\x1b" not in line and "bad name" in line


LIBRARY_NOISE = textwrap.dedent('''
    import logging, os, sys, warnings
    import numpy as np
    from cooppin.cli import run
    from cooppin.errors import OptionError

    def main(argv):
        np.float64(1e308) * 10                      # numpy: RuntimeWarning overflow
        warnings.warn("scipy says so", UserWarning)  # a library's UserWarning
        logging.getLogger("yourdfpy").warning("a library logs")
        os.write(2, b"Error: C++ code writes to fd 2\\n")  # what urdfdom and coal do
        print("stdout is the command's own")
        if argv == ["bug"]:
            raise RuntimeError("a bug")
        raise OptionError("the one line")

    sys.exit(run(main, sys.argv[1:]))
''')


def test_library_output_is_held_back_and_only_cooppins_line_shows(tmp_path):
    script = tmp_path / "noise.py"
    script.write_text(LIBRARY_NOISE)
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.stderr == "cooppin: error: the one line\n", proc.stderr
    assert proc.returncode == 2 and proc.stdout == "stdout is the command's own\n"


def test_after_a_bug_the_held_back_output_follows_the_traceback(tmp_path):
    script = tmp_path / "noise.py"
    script.write_text(LIBRARY_NOISE)
    proc = subprocess.run([sys.executable, str(script), "bug"], capture_output=True, text=True, cwd=REPO,
                          timeout=60)
    assert proc.returncode == 1
    err = proc.stderr
    assert err.index("Traceback") < err.index("RuntimeError: a bug") < err.index("held back")
    for noise in ("overflow", "scipy says so", "a library logs", "C++ code writes to fd 2"):
        assert noise in err, noise


def test_a_run_that_overflows_stops_in_one_line(tmp_path):
    """A disturbance at the top of its range drives the state out of double precision: exit 3, one
    line, the samples before it kept, no numpy warning printed."""
    path = write_scenario(tmp_path, {"disturbance": {"kind": "sines", "amplitude": 1e6, "omega": 1e6}},
                          duration=0.2)
    proc = cli("simulate", "--scenario", path, "--quiet", "--out", tmp_path / "r", cwd=tmp_path)
    one_line(proc, 3, "run stopped")
    from cooppin.record import load_record

    assert load_record(tmp_path / "r").summary["status"].startswith("stopped")
