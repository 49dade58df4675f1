"""The paper's figures of a case, drawn from its run records."""

from __future__ import annotations

from cooppin.reproduce.paper import FIRST_FIGURE, LABELS
from cooppin.reproduce.run import CaseResult


def draw_figures(result: CaseResult, duration: float) -> None:
    """The case's eight figures from the records that exist (sets ``figures`` and ``figure_status``).

    Args:
        result: The case's runs (changed in place).
        duration: Simulated time of the runs [s].
    """
    from cooppin.viz.figures import paper_figures

    records = {r.controller: r.record for r in result.runs if r.record is not None and r.record.t.size}
    if not records:
        result.figure_status = "not drawn: no run produced a record"
        return
    names = {r.controller: LABELS.get(r.controller, r.controller) + ("" if r.ok else " (stopped)")
             for r in result.runs}
    folder = result.folder / "figures"
    result.figures = paper_figures(records, folder, FIRST_FIGURE[result.case],
                                   context=f"Case {result.case}, {duration:g} s", names=names)
    result.figure_status = "ok"
