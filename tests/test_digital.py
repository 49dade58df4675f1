"""Digital control: the sampled loop against the continuous one, its predicted instabilities, sensors, limits."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from cooppin.errors import OptionError, ScenarioError
from cooppin.record import load_record, performance_indices
from cooppin.runner import RunOptions, prepare, simulate
from cooppin.sim.digital import NOISE_PRESET, DigitalControl, Sensors, lowpass_coefficient, payload_motion


def _run(controller="pid", duration=0.3, case=None, **control):
    overrides = {f"control.{k}": v for k, v in control.items()}
    run = prepare(RunOptions(controller=controller, case=case, duration=duration, overrides=overrides))
    return run, run.run(progress=False)


def _metrics(result):
    return performance_indices(result.t, result.data["e"])


# ------------------------------------------------------------------ the sampled loop converges to the continuous one
@pytest.mark.parametrize("controller", ["pid", "npid"])
def test_10khz_matches_continuous_within_one_percent(controller):
    # Case 2, no delay, no noise; the internal-force loop sampled in its stable integral form (the direct
    # law diverges when sampled, below). Internal wrenches do not move the payload, so the motion metrics
    # are those of the continuous loop up to the sampling of the motion loop itself.
    duration = 1.0
    _, continuous = _run(controller, duration)
    _, sampled = _run(controller, duration, rate_hz=10000.0, force_law="integral", force_integral_rate=20.0)
    assert continuous.ok and sampled.ok
    ref, got = _metrics(continuous), _metrics(sampled)
    for key in ("ISE", "IAE", "ITAE"):
        assert got[key] == pytest.approx(ref[key], rel=0.01), key
    # and it is a different computation: not bit-identical
    assert got["ISE"] != ref["ISE"]


def test_substep_converged():
    # RK4 between samples: halving the largest step changes the metrics by far less than they differ by rate
    _, a = _run("pid", 0.3, rate_hz=500.0, force_law="integral", force_integral_rate=2.0, substep=5e-4)
    _, b = _run("pid", 0.3, rate_hz=500.0, force_law="integral", force_integral_rate=2.0, substep=2.5e-4)
    for key in ("ISE", "IAE", "ITAE"):
        assert _metrics(a)[key] == pytest.approx(_metrics(b)[key], rel=1e-6)


# ------------------------------------------------------------------ predicted instabilities
def test_direct_force_law_diverges_as_the_loop_gain_says():
    # Sampled with no filter, (35) is the discrete loop F_I,k+1 = -K_I F_I,k (+ const): stable for K_I < 1,
    # divergent above. The motion loop (the PID at 1 kHz) is stable either way.
    _, paper = _run("pid", 0.3, rate_hz=1000.0)  # the paper's K_I = 100
    assert not paper.ok and "sampled control loop diverged" in paper.message
    for k_i, ok in ((0.5, True), (1.5, False)):
        run = prepare(RunOptions(controller="pid", duration=0.3,
                                 overrides={"control.rate_hz": 1000.0, "controllers.pid.force_ki": k_i}))
        result = run.run(progress=False)
        assert result.ok is ok, (k_i, result.message)
        if not ok:
            assert "sampled control loop diverged" in result.message


def test_filtered_reading_stabilises_the_direct_law_at_the_predicted_cutoff():
    # d = 0: |1 - alpha (1 + K_I)| < 1, alpha = 1 - exp(-2 pi f_c / f_s), with K_I = 100 at 2 kHz
    rate, k_i = 2000.0, 100.0
    bound = -math.log(1 - 2 / (1 + k_i)) * rate / (2 * math.pi)  # the cutoff where alpha (1 + K_I) = 2
    for cutoff, ok in ((0.8 * bound, True), (1.25 * bound, False)):
        _, result = _run("pid", 0.4, rate_hz=rate, ft_cutoff_hz=cutoff)
        assert result.ok is ok, (cutoff, bound, result.message)


def test_integral_law_with_delay_stable_below_predicted_rate():
    # d = 1, integral law, no filter: z^2 - z + g = 0 with g = w_I K_I h; stable iff g < 1
    rate, k_i = 1000.0, 100.0
    for g, ok in ((0.8, True), (1.25, False)):
        _, result = _run("pid", 0.4, rate_hz=rate, delay_samples=1, force_law="integral",
                         force_integral_rate=g * rate / k_i)
        assert result.ok is ok, (g, result.message)


def test_npid_at_100hz_stops_with_exit_3_and_a_reason(tmp_path):
    proc = run_cli("simulate", "--controller", "npid", "--duration", "0.5", "--control-rate", "100",
                   "--force-law", "integral", "--force-integral-rate", "0.5", "--out", str(tmp_path / "r"), "--quiet")
    assert proc.returncode == 3
    assert_one_line_error(proc, "stopped")
    assert "diverged" in proc.stderr or "non-finite" in proc.stderr
    rec = load_record(tmp_path / "r")  # what was simulated before is kept, finite
    assert rec.t.size >= 1 and rec.summary["status"].startswith("stopped")


# ------------------------------------------------------------------ torque limits, delay, seeds
@pytest.mark.parametrize("rate", [0.0, 1000.0])
def test_torques_never_exceed_the_limits(rate):
    limit = 200.0  # the PID asks for about 355 N m at the start of Case 2
    control = {"torque_limit": limit}
    if rate:
        control.update(rate_hz=rate, force_law="integral", force_integral_rate=2.0)
    _, result = _run("pid", 0.2, **control)
    assert result.t.size > 10
    tau = result.data["tau"]
    assert np.abs(tau).max() <= limit
    assert np.isclose(np.abs(tau).max(), limit)  # the limit was reached: the test tests something
    if rate:
        assert np.abs(result.data["taucmd"]).max() > limit


def test_urdf_effort_limits():
    run = prepare(RunOptions(duration=0.1, overrides={"control.torque_limit": "urdf"}))
    np.testing.assert_array_equal(run.simulation.torque_limits, np.full(6, 1000.0))  # urdf/planar_3r.urdf effort


def test_delay_shifts_the_applied_torque_by_whole_samples():
    # logged at the control rate: the torque applied at sample k is the command of sample k - d
    rate, d = 200.0, 2
    run = prepare(RunOptions(controller="pid", duration=0.2, log_rate=rate,
                             overrides={"control.rate_hz": rate, "control.delay_samples": d,
                                        "control.force_law": "integral", "control.force_integral_rate": 0.5}))
    result = run.run(progress=False)
    assert result.ok
    np.testing.assert_array_equal(result.data["tau"][d:], result.data["taucmd"][:-d])
    assert not np.allclose(result.data["tau"][d:], result.data["taucmd"][d:])


def _noisy(tmp_path: Path, name: str, seed: int) -> Path:
    opts = RunOptions(controller="pid", duration=0.2, overrides={
        "control.rate_hz": 1000.0, "control.noise": True, "control.seed": seed,
        "control.force_law": "integral", "control.force_integral_rate": 2.0})
    simulate(opts, out=tmp_path / name, progress=False)
    return tmp_path / name / "timeseries.csv"


def test_same_seed_same_record_other_seed_other_record(tmp_path):
    a, b, c = _noisy(tmp_path, "a", 7), _noisy(tmp_path, "b", 7), _noisy(tmp_path, "c", 8)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    rec = load_record(tmp_path / "a")
    assert rec.summary["control"]["encoder_counts_per_rev"] == NOISE_PRESET["encoder_counts_per_rev"]
    assert rec.summary["layout"]["measured"] is True
    # the controller saw quantised angles: within half a count of the truth at the sample instants
    step = 2 * math.pi / NOISE_PRESET["encoder_counts_per_rev"]
    gap = np.abs(rec.joints("qm") - rec.joints("q"))
    assert gap.max() <= step / 2 + 1e-12 and gap.max() > 0


def test_noise_preset_velocity_filter_follows_slow_rates():
    # 200 Hz, or 0.4 x the rate below 500 Hz (a cutoff must be below half the rate)
    for rate, cutoff in ((100.0, 40.0), (200.0, 80.0), (500.0, 200.0), (10000.0, 200.0)):
        spec = DigitalControl.from_dict({"rate_hz": rate, "noise": True})
        assert spec.velocity_cutoff_hz == pytest.approx(cutoff) and spec.velocity == "filter"
    explicit = DigitalControl.from_dict({"rate_hz": 1000.0, "noise": True, "velocity": "difference"})
    assert explicit.velocity == "difference"  # what a scenario sets is kept


# ------------------------------------------------------------------ sensors against closed forms
@pytest.fixture(scope="module")
def system():
    return prepare(RunOptions(duration=0.1)).system


def test_encoder_rounds_to_the_nearest_count(system):
    sensors = Sensors(DigitalControl(rate_hz=1000.0, encoder_counts_per_rev=1000), system, np.random.default_rng(0))
    q = np.array([0.0031, -0.0031, 1.0, 2.5, -3.0, 0.00314])
    step = 2 * math.pi / 1000
    np.testing.assert_allclose(sensors.quantise(q), np.round(q / step) * step, rtol=0, atol=0)
    assert np.all(np.abs(sensors.quantise(q) - q) <= step / 2)


def test_filtered_wrench_step_response_and_noise(system):
    rate, cutoff = 1000.0, 50.0
    alpha = lowpass_coefficient(cutoff, rate)
    assert alpha == pytest.approx(1 - math.exp(-2 * math.pi * cutoff / rate))
    sensors = Sensors(DigitalControl(rate_hz=rate, ft_cutoff_hz=cutoff), system, np.random.default_rng(0))
    run = prepare(RunOptions(duration=0.1))
    ic = run.initial
    meas = run.plant.measure(run.plant.initial_state(ic.q0, ic.pose0, ic.velocity0))
    sensors.read(meas, np.zeros(6))
    readings = [sensors.read(meas, np.ones(6))[1][0] for _ in range(20)]
    np.testing.assert_allclose(readings, 1 - (1 - alpha) ** np.arange(1, 21), rtol=1e-12)
    noisy = Sensors(DigitalControl(rate_hz=rate, ft_force_std=2.0, ft_torque_std=0.1), system,
                    np.random.default_rng(1))
    samples = np.array([noisy.read(meas, np.zeros(6))[1] for _ in range(4000)])
    np.testing.assert_allclose(samples.std(axis=0), [2.0, 2.0, 0.1, 2.0, 2.0, 0.1], rtol=0.05)


def test_payload_motion_from_arm_one_matches_the_plant(system):
    run = prepare(RunOptions(duration=0.3))
    result = run.run(progress=False)
    k = -1
    q, dq = result.data["q"][k], result.data["dq"][k]
    pose, velocity = payload_motion(system, q, dq)
    np.testing.assert_allclose(system.task.to_vector(pose), result.data["xo"][k], atol=1e-6)
    np.testing.assert_allclose(velocity, result.data["dxo"][k], atol=1e-5)
    assert np.abs(result.data["dxo"][k]).max() > 0.1  # a moving payload


def test_difference_velocity_estimate():
    # with exact angles, the backward difference lags the true velocity by about h/2 times the acceleration
    _, result = _run("pid", 0.2, rate_hz=1000.0, velocity="difference", force_law="integral",
                     force_integral_rate=2.0)
    assert result.ok
    err = np.abs(result.data["dqm"][5:] - result.data["dq"][5:]).max()
    acc = np.abs(result.data["ddq"][5:]).max()
    assert 0 < err <= acc * 1e-3


# ------------------------------------------------------------------ bad options
@pytest.mark.parametrize("options, needle", [
    ({"rate_hz": -1.0}, "[control].rate_hz must be a finite number >= 0"),
    ({"rate_hz": math.nan}, "control.rate_hz"),
    ({"delay_samples": 1}, "[control].delay_samples needs [control].rate_hz > 0"),
    ({"rate_hz": 100.0, "ft_cutoff_hz": 60.0}, "below half the control rate"),
    ({"rate_hz": 100.0, "velocity": "kalman"}, "[control].velocity must be one of"),
    ({"rate_hz": 100.0, "force_law": "integral"}, "force_integral_rate > 0"),
    ({"torque_limit": -3.0}, "control.torque_limit"),
    ({"torque_limit": [1.0, 2.0]}, "1 or 6 values"),
    ({"rate": 100.0}, "[control].rate is not an option"),
])
def test_bad_options_are_one_line_naming_the_key(options, needle):
    with pytest.raises((OptionError, ScenarioError)) as info:
        prepare(RunOptions(duration=0.1, overrides={f"control.{k}": v for k, v in options.items()}))
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_bad_control_table_in_a_file_names_file_and_key(tmp_path):
    text = (Path(__file__).parents[1] / "scenarios" / "paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "\n[control]\nrate_hz = 1000.0\ndelay_samples = -2\n")
    proc = run_cli("simulate", "--scenario", str(bad), "--duration", "0.1")
    assert proc.returncode == 2
    assert_one_line_error(proc, "bad.toml", "[control].delay_samples")
