"""Figures of any record (three arms here): one set per arm, non-blank, from the CLI too."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from conftest import REPO

from cooppin.runner import RunOptions, simulate


def test_three_arm_record_figures(tmp_path):
    simulate(RunOptions(scenario=REPO / "scenarios" / "three_arms.toml", duration=0.1), out=tmp_path / "r",
             progress=False)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "plot_record.py"), str(tmp_path / "r"), "--out",
                           str(tmp_path / "figs")], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in (tmp_path / "figs").glob("*.png"))
    expected = ["tracking_errors.png", "xy_path.png"] + [f"{kind}_arm{i}.png" for i in (1, 2, 3)
                                                        for kind in ("internal_force", "joint_angles", "torques")]
    assert names == sorted(expected)
    import matplotlib.image as mpimg

    for name in names:
        pixels = mpimg.imread(tmp_path / "figs" / name)
        assert np.std(pixels) > 0.01, name  # not a blank canvas
