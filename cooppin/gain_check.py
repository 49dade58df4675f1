"""``check-gains`` run end to end: the paper's stability conditions for a real system, beside its simulation.

The theory is :mod:`cooppin.theory.check` (bounds, Lemma 1 and Theorems 1-2, the gain
selection, the measured sup ||y(t)||); this module loads the scenario once, prepares the run
(:func:`cooppin.runner.prepare`), estimates the bounds over its tube, and simulates the case
(and the selected gains) with :func:`cooppin.runner.simulate`. It sits beside
:mod:`cooppin.plant_check`, above the runner, so that :mod:`cooppin.theory` needs no runner.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from cooppin.errors import OptionError
from cooppin.model.urdf_intake import require_square
from cooppin.runner import PreparedRun, RunOptions, prepare, simulate
from cooppin.scenario import Scenario, load_scenario
from cooppin.sim.loop import RunResult
from cooppin.theory.check import (
    CHECKED_CONTROLLERS,
    MAX_HORIZON,
    READINGS,
    GainCheckOptions,
    check_P,
    gain_selection,
    initial_y,
    region_covering,
    simulation_check,
    theory_gains,
)
from cooppin.theory.conditions import MU_MAX, Gains, choose_mu, evaluate, mu_grid

__all__ = ["check_gains", "simulate_case"]

#: The keys of the evaluation (:meth:`~cooppin.theory.conditions.Evaluation.to_dict`) the report holds, in order.
_EVALUATION_KEYS = ("s1", "s2", "s3", "s4", "lambda_min_P", "lambda_max_P", "psi0", "psi1", "psi2",
                    "lambda_min_H", "lambda_max_Q1", "lambda_max_Q2", "conditions", "all_hold", "varpi")


def simulate_case(scenario: Scenario, controller: str, duration: float, gains: Gains | None = None,
                  progress: bool | None = False) -> tuple[PreparedRun, RunResult, dict[str, Any]]:
    """A run of step 5: the same scenario (case and initial state chosen), and controller.

    With ``gains``, the controller's kp, ki, kd are replaced by theirs (the rest of its gain
    table kept as the scenario has it).

    Args:
        scenario: The loaded scenario.
        controller: The controller's name.
        duration: Simulated time [s].
        gains: Gains whose kp, ki, kd replace the controller's (None: its own).
        progress: Show the run's tqdm bar (None: when stderr is a terminal).

    Returns:
        (prepared run, result, summary) like :func:`cooppin.runner.simulate`.
    """
    overrides = {}
    if gains is not None:
        overrides = {f"controllers.{controller}.{key}": getattr(gains, key).tolist() for key in ("kp", "ki", "kd")}
    opts = RunOptions(scenario=scenario, controller=controller, duration=duration, overrides=overrides)
    return simulate(opts, progress=progress)


def _scenario(args: GainCheckOptions) -> tuple[Scenario, str]:
    """The scenario (loaded once) and the controller checked, refused when the paper has no theorem for it."""
    sc = load_scenario(args.scenario, case=args.case, initial=args.initial)
    name = args.controller or sc.simulation.controller
    if name not in CHECKED_CONTROLLERS:
        raise OptionError(f"the scenario's controller is {name!r}; check-gains covers pid and npid: give --controller")
    horizon = sc.simulation.duration if args.duration is None else args.duration
    if horizon > MAX_HORIZON:
        raise OptionError(f"horizon {horizon:g} s: check-gains samples the bounds over the whole horizon and takes "
                          f"horizons up to {MAX_HORIZON:g} s (the paper's paths repeat every 2 pi s); give a shorter "
                          "--duration")
    return sc, name


def _conditions(run: PreparedRun, gains: Gains, est: Any) -> dict[str, Any]:
    """Steps 2-4 on the estimated bounds: mu, the evaluation, P at the sampled M_c, the gain selection."""
    y0 = initial_y(run.system, run.trajectory, run.initial)
    y0_norm = float(np.linalg.norm(y0))
    choice = choose_mu(est.bounds, gains, y0_norm)
    ev = evaluate(est.bounds, gains, choice.mu, y0_norm)
    return {"y0": y0, "y0_norm": y0_norm, "choice": choice, "ev": ev, "P_check": check_P(est.M_c_samples, gains, ev),
            "selection": gain_selection(est.bounds, gains, y0_norm)}


def _report(sc: Scenario, name: str, run: PreparedRun, gains: Gains, region: Any, est: Any,
            theory: dict[str, Any], sim: dict[str, Any] | None) -> dict[str, Any]:
    """The JSON-ready report of :func:`check_gains` (its wall times aside)."""
    ev = theory["ev"]
    out = {
        "scenario": sc.name,
        "case": sc.case,
        "controller": name,
        "theorem": "Lemma 1, Theorem 1 (linear PID (28))" if name == "pid" else
                   "Lemma 1 as (72)-(79), Theorem 2 (nonlinear PID (63), (65))",
        "initial_mode": run.initial.mode,
        "duration_s": run.duration,
        "bounds": est.bounds.to_dict(),
        "bounds_extras": est.extras,
        "bounds_where": est.where,
        "sampling": est.sampling,
        "region": region.to_dict(),
        "gains": gains.to_dict(),
        "y0": theory["y0"].tolist(),
        "y0_norm": theory["y0_norm"],
        "mu": ev.mu,
        "mu_search": {"range": [0.0, MU_MAX], "grid_points": int(mu_grid().size), "feasible": theory["choice"].feasible,
                      "rule": "smallest varpi where every condition holds; otherwise most conditions holding, "
                              "then largest psi1 / (2 sqrt(psi0 psi2))"},
    }
    ev_dict = ev.to_dict()
    out.update({key: ev_dict[key] for key in _EVALUATION_KEYS})
    out["P_check"] = theory["P_check"]
    out["gain_selection"] = theory["selection"]
    out["simulation"] = sim
    out["measured_sup_y"] = None if sim is None else sim["sup_y"]
    out["ratio_varpi_to_measured"] = None if sim is None else sim.get("ratio_varpi_to_sup_y")
    out["readings"] = list(READINGS)
    return out


def check_gains(args: GainCheckOptions, progress: bool | None = False) -> dict[str, Any]:
    """Everything the command reports, as one JSON-ready dict.

    Args:
        args: What to check, and how.
        progress: Show tqdm bars on stderr while the bounds are sampled and the runs
            simulated (each after 1 s of wall time); None: when stderr is a terminal.
    """
    from cooppin.theory.bounds import DEFAULT_TOLERANCE, Region, estimate_bounds

    clock = {"start": time.perf_counter()}
    sc, name = _scenario(args)
    run = prepare(RunOptions(scenario=sc, controller=name, duration=args.duration))
    require_square(run.system.arms, "the theorems of check-gains (Lemma 1, Theorems 1-2, on eq. (25))")
    gains = theory_gains(run.controller)
    region = Region(horizon=run.duration, position_margin=args.position_margin, angle_margin=args.angle_margin)
    simulated = None
    if args.region_from_run and args.simulate:
        simulated = simulate_case(sc, name, run.duration, progress=progress)
        region = region_covering(simulated, region)
    clock["first_run"] = time.perf_counter()
    est = estimate_bounds(run.system, run.trajectory, run.disturbance, region, run.initial.q0, run.initial.branches,
                          tolerance=DEFAULT_TOLERANCE, progress=progress)
    clock["bounds"] = time.perf_counter()
    theory = _conditions(run, gains, est)
    clock["conditions"] = time.perf_counter()
    if simulated is None and args.simulate:
        simulated = simulate_case(sc, name, run.duration, progress=progress)
    sim = None if simulated is None else simulation_check(simulated, region, theory["ev"].varpi, args.transient)
    common = theory["selection"]["common_scale"]
    if sim is not None and args.simulate_selected and common["factor"] is not None:
        scaled = gains.scaled(common["factor"])
        common["simulation"] = simulation_check(simulate_case(sc, name, run.duration, scaled, progress=progress),
                                                region, common["varpi"], args.transient)
    clock["simulation"] = time.perf_counter()
    out = _report(sc, name, run, gains, region, est, theory, sim)
    out["region_from_run"] = bool(args.region_from_run and args.simulate)
    out["wall_time_s"] = {"bounds": clock["bounds"] - clock["first_run"],
                          "conditions": clock["conditions"] - clock["bounds"],
                          "simulation": clock["simulation"] - clock["conditions"] + clock["first_run"] - clock["start"],
                          "total": clock["simulation"] - clock["start"]}
    return out
