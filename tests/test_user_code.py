"""A bug in the user's own controller is named: its class, the file and line of its law, the shapes, the time.

The controllers below go wrong after 0.05 s of a 0.1 s run, so that the run has samples to keep.
"""

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cooppin import RunOptions, simulate
from cooppin.errors import PluginError

CONTROLLERS = '''
import numpy as np

from cooppin import ControlLaw, Controller

AFTER = 0.05


class Good(Controller):
    def law(self, meas, ref, z):
        e, de = self.tracking_error(meas, ref)
        return self.object_law(meas, ref, 800.0 * e + 200.0 * de, force_ki=100.0)


class BadShape(Good):
    def law(self, meas, ref, z):
        law = super().law(meas, ref, z)
        return law if ref.t < AFTER else law._replace(tau_free=law.tau_free[:4])


class Raises(Good):
    def law(self, meas, ref, z):
        law = super().law(meas, ref, z)
        return law if ref.t < AFTER else helper(law)


def helper(law):
    return law.tau_free / np.zeros(2)[5]  # IndexError, raised here


class BareArray(Good):
    def law(self, meas, ref, z):
        law = super().law(meas, ref, z)
        return law if ref.t < AFTER else law.tau_free


class NotFinite(Good):
    def law(self, meas, ref, z):
        law = super().law(meas, ref, z)
        return law if ref.t < AFTER else law._replace(tau_free=law.tau_free * np.nan)


class WrongRate(Good):
    @property
    def state_dim(self):
        return 3

    def law(self, meas, ref, z):
        return super().law(meas, ref, z)._replace(state_rate=np.zeros(2))


class BadInit(Good):
    def __init__(self, kinematics):
        super().__init__(kinematics)
        self.k = kinematics.no_such_thing
'''


@pytest.fixture(scope="module")
def ctrl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("user") / "my_ctrl.py"
    path.write_text(CONTROLLERS)
    return path


def _line(path, pattern: str) -> int:
    lines = path.read_text().splitlines()
    return next(i for i, line in enumerate(lines, start=1) if re.search(pattern, line))


def _run(ctrl_file, name, **options):
    options.setdefault("duration", 0.1)
    return simulate(RunOptions(controller=f"{ctrl_file}:{name}", **options))


def test_a_good_user_controller_runs_as_before(ctrl_file):
    _, result, info = _run(ctrl_file, "Good")
    assert result.ok and info["metrics"]["ISE"] > 0


def test_a_wrong_shape_names_the_class_the_law_the_shapes_and_the_time(ctrl_file):
    _, result, info = _run(ctrl_file, "BadShape")
    assert result.status == "stopped"
    law_line = _line(ctrl_file, r"class BadShape") + 1
    message = result.message
    assert f"BadShape, law at {ctrl_file}:{law_line}" in message or f"my_ctrl.py:{law_line}" in message
    assert "tau_free has shape (4,), expected (6,)" in message
    t = float(re.findall(r"at t = ([0-9.e-]+) s", message)[-1])  # the law's own time
    assert 0.05 <= t <= 0.1
    assert 0 < result.t.size and result.t[-1] <= t  # the samples before it are kept
    assert "\n" not in message


@pytest.mark.parametrize("name, words", [
    ("BareArray", "returned ndarray, not a ControlLaw"),
    ("NotFinite", "tau_free is not finite (6 of 6 values)"),
    ("WrongRate", "state_rate has shape (2,), expected (3,)"),
])
def test_bad_values_are_one_line(ctrl_file, name, words):
    _, result, _ = _run(ctrl_file, name)
    assert result.status == "stopped" and words in result.message and name in result.message


@pytest.mark.parametrize("integrator", ["cvode", "rk45", "rk4", "sampled"])
def test_an_exception_keeps_the_users_frames_only_under_every_integrator(ctrl_file, integrator):
    options = {"integrator": "rk4", "step": 1e-3} if integrator == "rk4" else {}
    if integrator == "sampled":
        options["overrides"] = {"control.rate_hz": 1000.0, "control.force_law": "integral",
                                "control.force_integral_rate": 1.0}
    elif integrator != "rk4":
        options["integrator"] = integrator
    _, result, _ = _run(ctrl_file, "Raises", **options)
    assert result.status == "stopped"
    assert "Raises, law at" in result.message and "raised IndexError" in result.message
    frames = result.extra["user_traceback"]
    raise_line = _line(ctrl_file, r"IndexError, raised here")
    law_line = _line(ctrl_file, r"else helper\(law\)")
    assert f'my_ctrl.py", line {law_line}, in law' in frames
    assert f'my_ctrl.py", line {raise_line}, in helper' in frames
    assert frames.rstrip().endswith("IndexError: index 5 is out of bounds for axis 0 with size 2")
    files = set(re.findall(r'File "([^"]+)"', frames))
    assert files == {str(ctrl_file)}  # neither cooppin's, numpy's nor the integrator's frames
    assert result.t.size > 0


def test_the_command_line_prints_the_users_frames_then_one_line_and_exits_3(ctrl_file, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "cooppin", "simulate", "--controller", f"{ctrl_file}:Raises",
                           "--duration", "0.1", "--quiet", "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stderr
    err = proc.stderr.strip().splitlines()
    assert err[-1].startswith("cooppin: error: run stopped: ControllerError at t = ")
    assert "Raises, law at" in err[-1]
    assert "sksundae" not in proc.stderr and "_cy_cvode" not in proc.stderr
    assert "cooppin/sim" not in proc.stderr and "in helper" in proc.stderr
    assert (out / "summary.json").exists()


def test_an_init_that_raises_names_its_line(ctrl_file):
    with pytest.raises(PluginError) as info:
        _run(ctrl_file, "BadInit")
    line = _line(ctrl_file, r"no_such_thing")
    assert f"my_ctrl.py:{line}): AttributeError" in str(info.value)
    assert "in __init__" in info.value.user_traceback


def test_a_file_that_raises_at_import_names_its_line(tmp_path):
    path = tmp_path / "broken.py"
    path.write_text(textwrap.dedent("""\
        import math

        VALUE = math.sqrt(-1)
    """))
    with pytest.raises(PluginError, match=r"broken.py:3\): ValueError: math domain error"):
        _run(path, "Anything")


def test_a_batch_controller_that_fails_on_a_batch_says_so(ctrl_file, tmp_path):
    path = tmp_path / "batch_ctrl.py"
    path.write_text(CONTROLLERS + textwrap.dedent('''
        class ScalarOnly(Good):
            supports_batch = True

            def law(self, meas, ref, z):
                float(meas.q[0])  # a batch has a leading axis: this fails on it
                return super().law(meas, ref, z)
    '''))
    _, result, _ = _run(path, "ScalarOnly")
    assert result.status == "stopped" and re.search(r"a batch of \d+ states: supports_batch = True", result.message)
    assert np.isfinite(result.t).all()
