"""``check-gains`` printed: the report of :func:`cooppin.gain_check.check_gains` as text."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _f(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "undefined"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_f(v, digits) for v in x) + "]"
    return f"{x:.{digits}g}"


_BOUND_TEXT = {
    "xi_m": "min eigenvalue of M_c (Property 1)",
    "xi_M": "max eigenvalue of M_c (Property 1)",
    "sigma_min_Jo": "min singular value of J_o (18)",
    "sigma_max_Jo": "max singular value of J_o (18)",
    "xi_Je_min": "min singular value of the J_ei (7)",
    "xi_D": "max eigenvalue of the D_i (4)",
    "xi_C": "max ||C_i(q, u)||, |u| = 1 (5)",
    "xi_G": "max ||G(q)|| (6)",
    "xi_tau": "sup ||tau_d(t)|| (8)",
    "xi_Do": "max eigenvalue of D_o (15)",
    "xi_Co": "max ||C_o(x, u)||, |u| = 1 (16)",
    "xi_Go": "max ||G_o|| (17)",
    "L0": "max ||C_c(x, u)||, |u| = 1 (B3)",
    "V_M": "sup ||dx_od(t)|| (27)",
    "A_M": "sup ||ddx_od(t)|| (27)",
    "beta0": "(B5), J_M read as V_M",
}

_COND_TEXT = {
    "(39)": "0 < mu < 1/2", "(72)": "0 < mu < 1/2",
    "(40)": "s1 > 0", "(73)": "s1 > 0",
    "(41)": "s2 > 0", "(74)": "s2 > 0",
    "(58)": "psi1 > 2 sqrt(psi0 psi2)", "(88)": "psi1 > 2 sqrt(psi0 psi2)",
    "(59)": "psi1^2 + psi1 sqrt(D) > 2 psi0 psi2 (1 + r)", "(89)": "psi1^2 + psi1 sqrt(D) > 2 psi0 psi2 (1 + r)",
    "(60)": "psi1 + sqrt(D) > 2 psi2 ||y0|| r", "(90)": "psi1 + sqrt(D) > 2 psi2 ||y0|| r",
}


#: A ``check_gains`` report (:func:`cooppin.theory.check.check_gains`), JSON-ready.
Report = dict[str, Any]


def format_report(r: Report) -> str:
    """The plain-text report.

    Args:
        r: What :func:`cooppin.theory.check.check_gains` returned.
    """
    sections = (_bounds_section(r), _gains_section(r), _lemma_section(r), _theorem_section(r),
                _selection_section(r), _simulation_section(r), _readings_section(r))
    return "\n".join(line for section in sections for line in section)


def _bounds_section(r: Report) -> list[str]:
    """The heading, then the bounds, how they were sampled, the paper's formulas and the diagnostics."""
    reg, smp = r["region"], r["sampling"]
    lines = [f"check-gains: scenario {r['scenario']}, case {r['case']}, controller {r['controller']} "
             f"({r['theorem']}), initial {r['initial_mode']}, horizon {r['duration_s']:g} s", ""]
    add = lines.append
    add(f"Bounds over the tube x_od(t) (+) box (position +-{reg['position_margin_m']:.4g} m, angle "
        f"+-{reg['angle_margin_rad']:.4g} rad), t in [0, {reg['horizon_s']:g}] s, all velocity directions"
        + (" (box widened to cover the simulated run)" if r.get("region_from_run") else ""))
    add(f"  sampling level {smp['level']}: {smp['time_intervals'][-1]} time intervals "
        f"(dt = {smp['time_step_s']:.4g} s) "
        f"x {smp['box_offsets']} box points = {smp['pose_samples'][-1]} poses; V_M, A_M, xi_tau on "
        f"{smp['dense_time_samples'][-1]} times")
    if smp["max_change"] is not None:
        worst = max(smp["changes"], key=smp["changes"].get)
        verdict = "converged" if smp["converged"] else "NOT converged"
        add(f"  halving the spacing changed no bound by more than {100 * smp['max_change']:.3g} % ({worst}); "
            f"tolerance {100 * smp['tolerance']:g} %: {verdict}")
    for key, text in _BOUND_TEXT.items():
        add(f"  {key:<13} {_f(r['bounds'][key], 6):>12}   {text}")
    ex = r["bounds_extras"]
    add(f"  paper's formulas: xi_M (B1) = {_f(ex['xi_M_B1'])}, ||G_c|| (B2) <= {_f(ex['Gc_B2'])}, "
        f"L0 (B3) = {_f(ex['L0_B3'])} (xi_dJe = {_f(ex['xi_dJe'])}, xi_dJo = {_f(ex['xi_dJo'])})")
    add(f"  diagnostics: L0 over the velocity box = {_f(ex['L0_box'])}; sup ||Delta(t)|| (33) on x_od = "
        f"{_f(ex['Delta_path_sup'])} (beta0 = {_f(r['bounds']['beta0'])})")
    add("")
    return lines


def _gains_section(r: Report) -> list[str]:
    """The gains, ||y0|| and the mu chosen."""
    lines = ["Gains: " + ", ".join(f"{k} = {_f(v)}" for k, v in r["gains"].items()),
             f"||y0|| = {_f(r['y0_norm'])}  (y(0) = [0, e(0), de(0)])"]
    if r["mu_search"]["feasible"]:
        lines.append(f"mu = {_f(r['mu'], 6)}: every condition holds; the smallest varpi over mu in (0, 1/2)")
    else:
        lines.append(f"mu = {_f(r['mu'], 6)}: NO mu in (0, 1/2) satisfies every condition; best anyway "
                     "(most conditions hold, then largest psi1 / (2 sqrt(psi0 psi2)))")
    lines.append("")
    return lines


def _holds(c: dict[str, Any]) -> str:
    return "holds" if c["holds"] else "FAILS"


def _lemma_section(r: Report) -> list[str]:
    """Lemma 1's three conditions, s3, s4, the Gershgorin bounds of P and P at the sampled M_c."""
    lem = "Lemma 1" if r["controller"] == "pid" else "Lemma 1, nonlinear form (72)-(79)"
    lines = [f"{lem}:"]
    for eq in list(r["conditions"])[:3]:
        c = r["conditions"][eq]
        lines.append(f"  {eq} {_COND_TEXT[eq]:<46} value {_f(c['value']):>12}   {_holds(c)}")
    lines.append(f"  s3 = {_f(r['s3'])}, s4 = {_f(r['s4'])}; Gershgorin: lambda_min(P) >= {_f(r['lambda_min_P'])}, "
                 f"lambda_max(P) <= {_f(r['lambda_max_P'])}")
    pc = r["P_check"]
    lines.append(f"  P at {pc['samples']} sampled M_c: eigenvalues in [{_f(pc['min_eigenvalue'])}, "
                 f"{_f(pc['max_eigenvalue'])}]; positive definite: {'yes' if pc['positive_definite'] else 'NO'}; "
                 f"inside the Gershgorin bounds: {'yes' if pc['within_bounds'] else 'NO'}")
    lines.append("")
    return lines


def _theorem_section(r: Report) -> list[str]:
    """The theorem's psi's, its three conditions and varpi."""
    lines = ["Theorem 1:" if r["controller"] == "pid" else "Theorem 2:",
             f"  lambda_min(H) = {_f(r['lambda_min_H'])}, lambda_max(Q1) = {_f(r['lambda_max_Q1'])}, "
             f"lambda_max(Q2) = {_f(r['lambda_max_Q2'])}",
             f"  psi0 = {_f(r['psi0'])}, psi1 = {_f(r['psi1'])}, psi2 = {_f(r['psi2'])}   "
             "(D = psi1^2 - 4 psi0 psi2, r = sqrt(lambda_max(P) / lambda_min(P)))"]
    for eq in list(r["conditions"])[3:]:
        c = r["conditions"][eq]
        sides = f"{_f(c['lhs'])} vs {_f(c['rhs'])}"
        lines.append(f"  {eq} {_COND_TEXT[eq]:<46} {sides:>24}   {_holds(c)}")
    eq_varpi = "(61)" if r["controller"] == "pid" else "(91)"
    note = "" if r["all_hold"] else "   (not a guaranteed bound: some condition fails)"
    lines += [f"  varpi {eq_varpi} = {_f(r['varpi'])}{note}", ""]
    return lines


def _selection_section(r: Report) -> list[str]:
    """The gain selection: the smallest common factor of each family of gains, and psi1's growth."""
    lines = ["Gain selection (smallest factor for which every condition holds; log grid, then bisection):"]
    add = lines.append
    for sel in r["gain_selection"].values():
        if not isinstance(sel, dict):
            continue
        if sel["factor"] is None:
            add(f"  {sel['scales']} x c: none up to c = {sel['none_up_to']:g}")
            continue
        shown = ", ".join(f"{k} = {_f(v)}" for k, v in sel["gains"].items() if not k.startswith("Gamma"))
        add(f"  {sel['scales']} x c: c = {_f(sel['factor'])} -> {shown}; mu = {_f(sel['mu'])}, "
            f"varpi = {_f(sel['varpi'])}")
        ss = sel.get("simulation")
        if ss is not None and ss.get("sup_y") is not None:
            w = ss["window_s"]
            add(f"    simulated with these gains: {ss['status']}; sup ||y(t)|| for t in [{w[0]:g}, {w[1]:g}] s = "
                f"{_f(ss['sup_y'])}; varpi / sup ||y|| = {_f(ss['ratio_varpi_to_sup_y'])}")
    growth = r["gain_selection"]["psi1_growth_per_unit_scale"]
    if growth <= 0.0:
        add(f"  psi1 cannot be made positive by scaling the gains together: lim psi1(c gains) / c = "
            f"{_f(growth)} < 0 at every mu (the k_1 terms of (87) grow as fast as lambda_min(H))")
    add("")
    return lines


def _simulation_section(r: Report) -> list[str]:
    """The simulation with the given gains: its status, sup ||y|| and whether it stayed in the region."""
    sim = r["simulation"]
    if sim is None:
        return ["Simulation: skipped (--no-simulate)"]
    lines = [f"Simulation, the given gains ({sim['plant']} plant, {sim['integrator']['method']}, "
             f"{sim['duration_s']:g} s): {sim['status']}"]
    if sim["sup_y"] is not None:
        w = sim["window_s"]
        lines.append(f"  sup ||y(t)|| for t in [{w[0]:g}, {w[1]:g}] s = {_f(sim['sup_y'])} "
                     f"(at t = {sim['sup_y_at_s']:.3f} s); over the whole run {_f(sim['sup_y_whole_run'])}")
        lines.append(f"  max |e_k| = {_f(sim['max_abs_e'])} against the box {_f(sim['pose_margins'])}: the run "
                     f"stayed {'inside' if sim['inside_region'] else 'OUTSIDE'} the sampled region"
                     + ("" if sim["inside_region"] else " (the bounds do not cover the whole run)"))
        lines.append(f"  varpi / sup ||y|| = {_f(sim.get('ratio_varpi_to_sup_y'))}")
    return lines


def _readings_section(r: Report) -> list[str]:
    """The readings of the printed formulas and the wall times."""
    wt = r["wall_time_s"]
    return (["", "Readings of the printed formulas:"] + [f"  - {text}" for text in r["readings"]]
            + [f"(wall time: bounds {wt['bounds']:.1f} s, conditions {wt['conditions']:.1f} s, "
               f"simulation {wt['simulation']:.1f} s)"])


def finite(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (strict JSON has no NaN).

    Args:
        obj: A float, dict, list, tuple, numpy scalar or any other value (returned as is).
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, np.generic):
        return finite(obj.item())
    return obj
