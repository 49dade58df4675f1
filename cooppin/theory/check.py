"""``check-gains`` computed: the paper's stability conditions for a real system and real gains.

Steps (each reported by :func:`cooppin.theory.report.format_report`, or as one JSON object):

1. Estimate the bounds of Section 2 / Appendix II over the tube the run visits
   (:mod:`cooppin.theory.bounds`), with the sampling refined until doubling
   its density moves no bound by more than 1 %.
2. Evaluate Lemma 1 and Theorem 1 (linear PID) or their Section 4.2 versions
   (nonlinear PID) over mu in (0, 1/2) and pick mu
   (:func:`~cooppin.theory.conditions.choose_mu`).
3. Check P (37) / (70) directly: its eigenvalues at every sampled M_c, beside
   the Gershgorin bounds (43)-(44) / (78)-(79).
4. Gain selection: the smallest common factor of the PID gains, and the
   smallest kappa_p (kbar_p) alone, for which every condition holds.
5. Simulate the same case with the same gains and compare varpi with the
   measured sup ||y(t)|| after the transient, y = [int e, e, de] of (30).

This module is the theory of each step, pure (no runner); :func:`cooppin.gain_check.check_gains`
runs them on a prepared run and its simulations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cooppin.errors import OptionError
from cooppin.theory.conditions import (
    Evaluation,
    Gains,
    LinearGains,
    NonlinearGains,
    P_matrix,
    choose_mu,
    evaluate,
    mu_grid,
    psi1_growth,
    smallest_feasible,
)

if TYPE_CHECKING:  # the bounds layer imports Pinocchio: loaded when the check runs
    from cooppin.theory.bounds import Region

#: Controllers whose conditions the paper states.
CHECKED_CONTROLLERS = ("pid", "npid")
#: Range of factors searched in the gain selection, and grid points a decade.
SEARCH_LO, SEARCH_HI, SEARCH_PER_DECADE, SEARCH_RTOL = 1e-3, 1e6, 8, 1e-3
#: Default start [s] of the window in which sup ||y(t)|| is measured.
DEFAULT_TRANSIENT = 1.0
#: Longest horizon [s] check-gains samples: the tube is sampled over the whole horizon (about
#: 0.6 s of computing per simulated second on the paper scenario, several times that for spatial
#: arms), and the paper's paths repeat every 2 pi s, so a few periods bound them.
MAX_HORIZON = 120.0

#: How the printed formulas are read where the paper is ambiguous (also in the JSON).
READINGS = (
    "J_M in (85), (87) and (B5) is read as V_M (eq. (53), from which they follow, has V_M; J_M is never defined).",
    "kappa_l / kappa_f (printed in (49), Appendix I, Section 5) is kappa_I, the integral gain.",
    "xi_Je_min is the smallest singular value of J_ei (the paper says eigenvalue): that is what "
    "||J_e^-1|| <= 1/xi_Je_min in (B1)-(B3) needs; (55) prints xi_Jo,min, read as xi_Je,min.",
    "Gamma_x = kbar_x (k_0 + k_1), per task coordinate (k_0, k_1 diagonal); Kbar_p, Kbar_I, Kbar_d in (85), "
    "(87) are the kbar gains of (63) and lambda_max(k_1) the largest entry of k_1.",
    "xi_M, xi_m are the extreme eigenvalues of M_c sampled on the tube (Property 1), not the (B1) formula "
    "(reported as xi_M_B1); L0 is max ||C_c(x, u)|| over the tube and unit u (C_c is linear in dx_o), not "
    "the (B3) formula (reported as L0_B3).",
    "lambda_min(P), lambda_max(P) in (59)-(61) / (89)-(91) are the Gershgorin values (44)/(43) "
    "((79)/(78)), as in the paper; P_check compares them with P's eigenvalues at the sampled M_c.",
    "||y0|| in (60)/(90): y(0) = [0, e(0), de(0)] with e(0) = x_od(0) - x_o(0), de(0) = dx_od(0) - dx_o(0).",
    "The bounds hold over the sampled tube only (t in [0, horizon], the pose box, all velocity directions); "
    "'simulation.inside_region' says whether the simulated run stayed in it.",
    "The A matrix of (67) prints Gamma_p on the integral state and Gamma_I on e, swapped against (32); the "
    "Lyapunov matrix (70) and the conditions follow (37), which is what is evaluated.",
)


@dataclass(frozen=True)
class GainCheckOptions:
    """What ``check-gains`` checks, and how (None: the scenario's value).

    Attributes:
        scenario: Scenario file or shipped name.
        case: Its case.
        initial: Initial-state mode (sets ||y0|| of (60)).
        controller: ``"pid"`` (Theorem 1) or ``"npid"`` (Theorem 2).
        duration: Horizon of the bounds and of the simulation [s].
        position_margin: Half-width of the sampled box of payload positions about x_od(t) [m].
        angle_margin: Half-width of the sampled box of payload orientations [rad].
        region_from_run: Simulate first and widen the box to cover the run's tracking error.
        transient: sup ||y(t)|| is measured for t >= this [s].
        simulate: Simulate the case (the measured sup ||y||).
        simulate_selected: Also simulate the gains the gain selection finds.
    """

    scenario: str | Path = "paper"
    case: str | None = None
    initial: str | None = None
    controller: str | None = None
    duration: float | None = None
    position_margin: float = 0.02
    angle_margin: float = 0.05
    region_from_run: bool = False
    transient: float = DEFAULT_TRANSIENT
    simulate: bool = True
    simulate_selected: bool = True


def theory_gains(controller: Any) -> Gains:
    """The gains of a built PID / NPID controller (the types the conditions take).

    Args:
        controller: The built controller (its ``gains``).
    """
    gains = getattr(controller, "gains", None)
    if isinstance(gains, (LinearGains, NonlinearGains)):
        return gains
    raise OptionError(f"check-gains covers the paper's pid and npid controllers, not {controller.name!r}")


def initial_y(system: Any, trajectory: Any, initial: Any) -> np.ndarray:
    """y(0) of (30): [0, e(0), de(0)], e(0) = x_od(0) - x_o(0), de(0) = dx_od(0) - dx_o(0).

    Args:
        system: The system (its task space and n).
        trajectory: x_od(t).
        initial: The run's start (pose0, velocity0).
    """
    x, dx, _ = trajectory.sample(0.0)
    task = system.task
    e0 = task.difference(task.from_vector(x), initial.pose0)
    de0 = dx - np.asarray(initial.velocity0, dtype=float)
    return np.concatenate([np.zeros(system.n), e0, de0])


def measured_y(t: np.ndarray, e: np.ndarray, dxd: np.ndarray, dxo: np.ndarray) -> np.ndarray:
    """y(t) = [int_0^t e, e, dx_od - dx_o] of (30) from logged samples (cumulative trapezoid), T x 3n.

    Args:
        t: Sample times [s].
        e: Tracking error e, T x n.
        dxd: Desired velocity dx_od, T x n.
        dxo: Payload velocity dx_o, T x n.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    integral = np.zeros_like(e)
    if t.size > 1:
        integral[1:] = np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(t)[:, None], axis=0)
    return np.hstack([integral, e, np.asarray(dxd, dtype=float) - np.asarray(dxo, dtype=float)])


def check_P(M_samples: np.ndarray, gains: Gains, ev: Evaluation) -> dict[str, Any]:
    """Eigenvalues of P (37) / (70) at every sampled M_c, beside the Gershgorin bounds (44), (43).

    Args:
        M_samples: The sampled M_c, S x n x n.
        gains: The controller's gains.
        ev: The evaluation at the chosen mu (its Gershgorin values).
    """
    eig = np.linalg.eigvalsh(P_matrix(M_samples, *gains.effective(), ev.mu))
    lo, hi = float(eig[:, 0].min()), float(eig[:, -1].max())
    return {
        "samples": int(M_samples.shape[0]),
        "mu": ev.mu,
        "min_eigenvalue": lo,
        "max_eigenvalue": hi,
        "lambda_min_P_bound": ev.lambda_min_P,
        "lambda_max_P_bound": ev.lambda_max_P,
        "positive_definite": bool(lo > 0.0),
        "within_bounds": bool(ev.lambda_min_P <= lo * (1 + 1e-12) + 1e-12 and hi <= ev.lambda_max_P * (1 + 1e-12)),
    }


def _selection(bounds: Any, gains: Gains, y0_norm: float, make: Callable[[float], Gains],
               what: str) -> dict[str, Any]:
    """Smallest factor c with make(c) satisfying every condition, its gains, mu and varpi."""
    c = smallest_feasible(make, bounds, y0_norm, SEARCH_LO, SEARCH_HI, SEARCH_PER_DECADE, SEARCH_RTOL)
    out: dict[str, Any] = {"scales": what, "search": {"lo": SEARCH_LO, "hi": SEARCH_HI,
                                                      "per_decade": SEARCH_PER_DECADE, "rtol": SEARCH_RTOL}}
    if c is None:
        out.update({"factor": None, "none_up_to": SEARCH_HI})
        return out
    g = make(c)
    choice = choose_mu(bounds, g, y0_norm)
    ev = evaluate(bounds, g, choice.mu, y0_norm)
    out.update({"factor": c, "at_lower_end": c <= SEARCH_LO, "gains": g.to_dict(), "mu": ev.mu, "varpi": ev.varpi,
                "all_hold": ev.all_hold})
    return out


def gain_selection(bounds: Any, gains: Gains, y0_norm: float) -> dict[str, Any]:
    """Step 4: the common factor of (kappa_p, kappa_I, kappa_d) (or the kbar's), and kappa_p (kbar_p) alone.

    Args:
        bounds: The estimated bounds (:class:`~cooppin.theory.conditions.Bounds`).
        gains: The controller's gains.
        y0_norm: ||y(0)|| of (60) / (90).
    """
    common, alone = (("kappa_p, kappa_I, kappa_d", "kappa_p") if gains.kind == "pid"
                     else ("kbar_p, kbar_I, kbar_d", "kbar_p"))
    growth = psi1_growth(gains, mu_grid())
    return {
        "common_scale": _selection(bounds, gains, y0_norm, gains.scaled, common),
        f"{alone}_alone": _selection(bounds, gains, y0_norm, lambda c: gains.with_kp(c * gains.kp), alone),
        # lim psi1(c gains) / c, maximised over mu: <= 0 means no common scaling can satisfy (58)/(88)
        "psi1_growth_per_unit_scale": float(growth.max()),
    }


#: Factor on the largest simulated tracking error when ``--region-from-run`` widens the box.
REGION_FROM_RUN_FACTOR = 1.1


def simulation_check(simulated: Any, region: Region, varpi: float | None, transient: float) -> dict[str, Any]:
    """Step 5: sup ||y(t)|| for t >= ``transient`` in the run, whether it stayed in ``region``, the ratio.

    Args:
        simulated: (prepared run, result, summary) of the run (:func:`cooppin.gain_check.simulate_case`).
        region: The region the bounds hold over.
        varpi: The ultimate bound of the theorem (None: none).
        transient: Start of the window [s].
    """
    run, result, info = simulated
    t = result.t
    out = {"status": info["status"], "plant": run.plant.name, "integrator": run.integrator.to_dict(),
           "duration_s": run.duration, "metrics": info["metrics"], "wall_time_s": result.wall_time_s}
    if t.size < 2:
        out.update({"sup_y": None, "window_s": None, "inside_region": None, "ratio_varpi_to_sup_y": None})
        return out
    d = result.data
    y = measured_y(t, d["e"], d["dxd"], d["dxo"])
    norm = np.linalg.norm(y, axis=1)
    start = transient if transient < t[-1] else 0.5 * t[-1]
    mask = t >= start - 1e-12
    i = int(np.argmax(np.where(mask, norm, -np.inf)))
    e = np.asarray(d["e"])
    de = np.asarray(d["dxd"]) - np.asarray(d["dxo"])
    margins = region.margins(run.system.task)
    half = region.velocity_half_widths(np.asarray(d["dxd"]))
    max_e = np.max(np.abs(e), axis=0)
    out.update({
        "window_s": [float(start), float(t[-1])],
        "sup_y": float(norm[i]),
        "sup_y_at_s": float(t[i]),
        "sup_y_whole_run": float(norm.max()),
        "max_abs_e": max_e.tolist(),
        "max_abs_de": np.max(np.abs(de), axis=0).tolist(),
        "pose_margins": margins.tolist(),
        "inside_pose_box": bool(np.all(max_e <= margins * (1.0 + 1e-9))),
        # diagnostic only (the bounds hold for every velocity direction): the arms start at rest, so
        # de(0) = dx_od(0) is usually outside the box; this is the fraction of samples inside it
        "fraction_in_velocity_box": float(np.mean(np.all(np.abs(de) <= half, axis=1))),
    })
    out["inside_region"] = out["inside_pose_box"]
    out["ratio_varpi_to_sup_y"] = None if varpi is None or norm[i] == 0 else float(varpi / norm[i])
    return out


def region_covering(simulated: Any, region: Region, factor: float = REGION_FROM_RUN_FACTOR) -> Region:
    """``region`` widened so that its pose box holds ``factor`` x the run's largest |e_k|.

    Args:
        simulated: (prepared run, result, summary) of the run.
        region: The region to widen.
        factor: Margin on the largest |e_k|.
    """
    from cooppin.theory.bounds import Region

    run, result, _ = simulated
    e = np.abs(np.asarray(result.data["e"]))
    if e.size == 0:
        return region
    peak = e.max(axis=0)
    split = run.system.task.position_dims  # positions first, then angles
    pos, ang = float(peak[:split].max()), float(peak[split:].max())
    return Region(horizon=region.horizon, position_margin=max(region.position_margin, factor * pos),
                  angle_margin=max(region.angle_margin, factor * ang),
                  velocity_fraction=region.velocity_fraction, velocity_offset=region.velocity_offset)
