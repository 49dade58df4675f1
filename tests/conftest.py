"""Shared fixtures and helpers for cooppin's tests."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]

DATA = Path(__file__).resolve().parent / "data"
PAPER_URDF = REPO / "urdf" / "planar_3r.urdf"

# The paper's arm (Section 5), written here independently of the URDF.
PAPER_LENGTHS = (2.05, 2.05, 0.5)  # [m]
PAPER_MASSES = (1.0, 1.0, 0.3)  # [kg]
PAPER_INERTIAS = (0.7, 0.5, 0.3)  # [kg m^2] about each centre of mass (link midpoint)
G = 9.81  # [m/s^2], along -y


@pytest.fixture(autouse=True)
def _interruptible_children():
    """Start every test with SIGINT handled, not ignored.

    An ignored signal stays ignored across exec, so commands a test starts from a process that ignores
    SIGINT (a shell without job control starts background jobs so) would never see the Ctrl-C the test
    sends them. A handler of our own is not inherited: they get the default disposition.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh generator with a fixed seed per test, so results do not depend on test order."""
    return np.random.default_rng(20231010)


@pytest.fixture(scope="session")
def paper_arms():
    """The paper's two arms, bases at (-1, 0) and (+1, 0) (docs/design.md)."""
    from cooppin.model import Arm, placement

    arm1 = Arm(PAPER_URDF, base=placement((-1.0, 0.0, 0.0)), name="arm1")
    arm2 = Arm(PAPER_URDF, base=placement((1.0, 0.0, 0.0)), name="arm2")
    return arm1, arm2


def run_cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run ``python -m cooppin ARGS`` in a subprocess, as a user would."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "cooppin", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env=env,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    """A failed command printed one error line naming the cause, and no traceback."""
    assert proc.returncode != 0, proc.stdout
    err = proc.stderr.strip()
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("cooppin: error:") or ": error:" in err, err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.fixture(scope="session")
def paper_setup():
    """Per case: (scenario, system, trajectory, initial condition) of the paper scenario."""
    from cooppin.scenario import build_system, build_trajectory, initial_condition, load_scenario

    out = {}
    for case in ("1", "2"):
        sc = load_scenario("paper", case=case)
        system = build_system(sc)
        traj = build_trajectory(sc)
        out[case] = (sc, system, traj, initial_condition(sc, system, traj))
    return out


@pytest.fixture(scope="module")
def kin(paper_setup):
    """The paper's Case 2 kinematics, as a controller knows them (tests/test_cnn*.py)."""
    from cooppin.control.kinematics import Kinematics

    return Kinematics(paper_setup["2"][1])


@pytest.fixture(scope="module")
def nondefault(kin):
    """CNN parameters with per-component Q's and nonzero sigmas, so every term of (94)-(97) is exercised."""
    from cooppin.control.cnn import CNNParameters

    rng = np.random.default_rng(7)
    return CNNParameters.make(
        kin, lam=[20.0, 30.0, 40.0], kd=[400.0, 500.0, 600.0], force_ki=rng.uniform(50, 150, 6),
        q_m=rng.uniform(0.5, 2.0, 126), q_c=rng.uniform(0.01, 0.03, 234), q_g=rng.uniform(1e-4, 3e-4, 42),
        q_tau=rng.uniform(1e-4, 3e-4, 42), sigma_m=0.3, sigma_c=0.02, sigma_g=1e-3, sigma_tau=2e-3,
        angle_scale=3.0, velocity_scale=[1.5, 2.0, 2.5, 1.5, 2.0, 2.5])


def states_along(system, traj, times, seeds=None, branches=None):
    """(t, q per arm, x_o, dx_o, ddx_o) on the desired path, q by continuous IK."""
    out = []
    for t in times:
        x, dx, ddx = traj.sample(t)
        seeds = system.joint_positions(x, seeds=seeds, branches=branches)
        out.append((t, seeds, x, dx, ddx))
    return out
