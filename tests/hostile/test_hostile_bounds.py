"""Class 2, memory and time: a run whose log cannot fit, or settings that would run for hours,
are refused up front with one line, before anything is allocated or simulated."""

from __future__ import annotations

import pytest

from .conftest import cli, refused, write_scenario


@pytest.mark.parametrize("args, needles", [
    (["--duration", "1e9"], ("duration 1e+09 s", "GiB", "--log-rate")),
    (["--log-rate", "1e12"], ("log rate 1e+12 Hz", "GiB")),
    (["--duration", "1e6", "--log-rate", "1e3"], ("1e+09 samples",)),
    (["--integrator", "rk4", "--step", "1e-9"], ("step 1e-09 s", "runaway guard")),
    (["--step", "1e-300"], ("step 1e-300 s", "runaway guard")),
    (["--rtol", "1e-300"], ("rtol = 1e-300",)),
    (["--atol", "1e-300"], ("atol = 1e-300",)),
], ids=["duration", "log-rate", "both", "rk4-step", "max-step", "rtol", "atol"])
def test_simulate_refuses_what_cannot_fit_or_finish(tmp_path, args, needles):
    out = tmp_path / "run"
    proc = cli("simulate", *args, "--out", out, cwd=tmp_path, timeout=120)
    refused(proc, *needles)  # refused before anything is simulated: no metrics, and nothing written
    assert list(tmp_path.iterdir()) == []  # no record folder, no lock, no scratch


def test_a_scenario_file_asking_for_too_long_a_log(tmp_path):
    path = write_scenario(tmp_path, {"simulation.duration": 1e7, "simulation.log_rate": 1e3}, duration=None)
    refused(cli("simulate", "--scenario", path, cwd=tmp_path, timeout=30), "1e+10 samples", "GiB")


def test_check_gains_refuses_a_horizon_it_cannot_sample(tmp_path):
    proc = cli("check-gains", "--no-simulate", "--duration", "1e6", cwd=tmp_path, timeout=120)
    refused(proc, "horizon 1e+06 s", "--duration")


def test_the_bound_is_checked_before_anything_is_allocated(monkeypatch):
    """Pure Python: prepare refuses before building the system (no Pinocchio model, no buffer)."""
    from cooppin import runner
    from cooppin.errors import OptionError

    def no_build(*args, **kwargs):
        raise AssertionError("the system was built before the bound was checked")

    monkeypatch.setattr(runner, "build_system", no_build)
    with pytest.raises(OptionError, match="GiB"):
        runner.prepare(duration=1e8, log_rate=1e3)


def test_the_bound_follows_the_memory_available(monkeypatch):
    """With little memory available, a run that fits the fixed cap is still refused."""
    from cooppin import runner
    from cooppin.errors import OptionError
    from cooppin.sim import budget

    monkeypatch.setattr(budget, "available_memory", lambda: 10 * 1024**2)  # 10 MiB
    with pytest.raises(OptionError, match="the memory available now"):
        runner.prepare(duration=600.0)  # 120001 samples x 69 values: 63 MiB
    assert runner.prepare(duration=0.5).duration == 0.5  # a short one still fits
