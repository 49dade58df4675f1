"""A study's run settings map to RunOptions in one place: the validation, the worker and the rate theory agree."""

from __future__ import annotations

import dataclasses

from cooppin.runner import RunOptions
from cooppin.study.design import base_scenario
from cooppin.study.spec import load_spec, run_options


def test_spec_and_worker_build_the_same_run_options():
    spec = dataclasses.replace(load_spec("smoke"), log_rate=200.0, rtol=1e-7, atol=1e-9,
                               overrides={"payload.mass": 2.0}, truth={"payload.inertia": 0.3})
    base = base_scenario(spec.scenario, spec.case)
    controller = spec.controllers[0]
    from_spec = spec.run_options(base, controller)
    from_task = run_options(base, controller, spec.run_settings(), spec.overrides, spec.truth)  # what a worker does
    assert from_spec == from_task
    assert from_spec == RunOptions(scenario=base, controller=controller, plant=spec.plant, duration=spec.duration,
                                   overrides=spec.overrides, truth=spec.truth, log_rate=200.0, integrator=None,
                                   rtol=1e-7, atol=1e-9, step=None)


def test_a_point_overrides_the_spec_s_own_keys():
    spec = load_spec("smoke")
    base = base_scenario(spec.scenario, spec.case)
    opts = spec.run_options(base, spec.controllers[0], overrides={"control.rate_hz": 500.0}, truth={})
    assert opts.overrides == {"control.rate_hz": 500.0} and opts.truth == {}
