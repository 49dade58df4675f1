"""The reproduction's ``README.md``: what ran, how, and the tables."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from cooppin.reproduce.run import Reproduction
from cooppin.reproduce.tables import fmt, md_table, table1_markdown, table2_markdown


def _integrator_text(summary: Mapping[str, Any]) -> str:
    integ = summary.get("integrator") or {}
    if not integ:
        return "-"
    method = integ.get("method", "?")
    if method == "rk4":
        return f"rk4, step {integ.get('step'):g} s"
    step = integ.get("step") or 0.0
    cap = f", max step {step:g} s" if step else ""
    return f"{method}, rtol {integ.get('rtol'):g}, atol {integ.get('atol'):g}{cap}"


def readme_text(rep: Reproduction, command: str | None = None) -> str:
    """The ``README.md`` of a reproduction: what ran, how, and the tables.

    Args:
        rep: The reproduction.
        command: The command line that made it (None: not stated).
    """
    o = rep.options
    lines = [
        "# Reproduction of Izadbakhsh, Nasiri, Menhaj (2023), Section 5",
        "",
        "\"Linear/Nonlinear PID Control of Cooperative Multiple Robot Manipulators: A Robust Approach\", "
        "AUT J. Model. Simul. 55(1), 2023: two planar 3R arms carrying a bar, Tables 1-2 and Figs. 4-19.",
        "",
        f"- scenario: `{o.scenario}`; cases: {', '.join(o.cases)}; controllers: {', '.join(o.controllers)}",
        f"- simulated duration: {o.duration:g} s per run (the project's choice; the paper does not state it)",
        f"- plant: {o.plant}",
        f"- total wall time: {rep.wall_time_s:.1f} s",
    ]
    if command:
        lines.append(f"- command: `{command}`")
    lines += ["", "Initial joint angles: `ik` means solved by inverse kinematics from x_od(0) with the "
              "scenario's elbow branches (for the paper's Case 2 this is the paper's q(0); the paper's Case 1 "
              "q(0) holds the bar at -x_od(0), see docs/design.md), `paper` the paper's vector.",
              "", "## Runs", ""]
    header = ["Case", "Controller", "Status", "Integrator", "Initial q", "Samples", "Sim wall time [s]",
              "Max closure violation [m]", "Record"]
    body = []
    for run in rep.runs:
        s = run.summary
        viol = (s.get("max_constraint_violation") or {}).get("position")
        initial = (s.get("initial") or {}).get("mode", "-")
        body.append([run.case, run.controller, run.status, _integrator_text(s), initial, s.get("samples", "-"),
                     fmt(s.get("wall_time_s"), 3), fmt(viol, 3),
                     f"`{run.directory.relative_to(o.out)}/`" if run.record is not None
                     else f"`{run.directory.relative_to(o.out)}/error.txt`"])
    lines += [md_table(header, body), ""]
    for case in rep.cases:
        lines += [f"## Case {case.case}", "", table1_markdown(case), table2_markdown(case),
                  f"Figures ({case.figure_status}):", ""]
        lines += [f"- `{p.relative_to(o.out)}`" for p in case.figures]
        lines.append("")
    return "\n".join(lines)
