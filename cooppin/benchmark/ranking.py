"""The ranking rule of the leaderboard: per cell by ISE with failures last, overall by the mean rank.

A *cell* is one (scenario, condition) pair. In each cell:

1. the controllers whose run is ``ok`` are ranked by ISE (101), the smallest first; equal ISEs
   share the better rank;
2. every controller whose run failed (``diverged``, ``stopped``, ``error``, or no finite ISE) is
   ranked last: rank = the number of controllers in the cell, shared by all that failed. A failure
   is never a good score.

Overall, the controllers are ordered by their *score*, the mean of their cell ranks (smaller is
better); ties are broken by fewer failures, then by the mean rank of the internal-force RMS
(``force_rms``, ranked in each cell the same way: ok runs by it, failures last), then by name.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

#: The rule, as the leaderboard states it.
RULE = ("In each (scenario, condition) cell the controllers whose run is ok are ranked by ISE, the smallest "
        "first (values within 0.1 % of each other tie); every controller whose run failed (diverged, "
        "stopped, error) ranks last in that cell. A "
        "controller's score is its mean rank over all cells (smaller is better); ties are broken by fewer "
        "failures, then by the mean rank of the internal-force RMS |F_I - F_Id|, then by name.")

Cell = tuple[str, str]
#: Relative difference under which two values tie in a cell.
TIE = 1e-3


def failed(row: dict[str, Any]) -> bool:
    """Whether a result row is a failure: its status is not ``ok``, or it has no finite ISE.

    Args:
        row: A row of the benchmark's results (``status``, ``ISE``).
    """
    ise = row.get("ISE")
    return row.get("status") != "ok" or not isinstance(ise, (int, float)) or not math.isfinite(ise)


@dataclass
class Standing:
    """One controller's place on the leaderboard.

    Attributes:
        controller: Its name.
        place: 1 for the best.
        score: Mean rank over the cells.
        failures: Cells whose run failed.
        force_score: Mean rank of the internal-force RMS over the cells.
        ranks: Cell -> rank by ISE.
    """

    controller: str
    place: int = 0
    score: float = math.nan
    failures: int = 0
    force_score: float = math.nan
    ranks: dict[Cell, int] = field(default_factory=dict)


def _value(row: dict[str, Any], metric: str) -> float:
    """``row[metric]`` as a float; +inf when missing or not finite (it sorts last among the ok runs)."""
    value = row.get(metric)
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else math.inf


def _cell_ranks(rows: Sequence[dict[str, Any]], metric: str, size: int) -> dict[str, int]:
    """Controller -> rank in one cell by ``metric`` (ok runs by value, failures at ``size``)."""
    good = sorted((_value(r, metric), r["controller"]) for r in rows if not failed(r))
    ranks: dict[str, int] = {}
    leader, leader_rank = math.nan, 0
    for k, (value, name) in enumerate(good):
        if not (math.isfinite(value) and value <= leader * (1.0 + TIE)):  # a new group: not a tie with its leader
            leader, leader_rank = value, k + 1
        ranks[name] = leader_rank
    for r in rows:
        if failed(r):
            ranks[r["controller"]] = size
    return ranks


def rank(rows: Iterable[dict[str, Any]], controllers: Sequence[str] | None = None) -> list[Standing]:
    """The leaderboard's order of the controllers (the rule is explained at the top of this module).

    A controller with no row in a cell (it was not run there) counts as failed there.

    Args:
        rows: Result rows: ``controller``, ``scenario``, ``condition``, ``status``, ``ISE``, ``force_rms``.
        controllers: Every controller to place (default: those of ``rows``, in first-seen order).
    """
    rows = list(rows)
    names = list(controllers) if controllers is not None else list(dict.fromkeys(r["controller"] for r in rows))
    cells: dict[Cell, list[dict[str, Any]]] = {}
    for r in rows:
        if r["controller"] in names:
            cells.setdefault((r["scenario"], r["condition"]), []).append(r)
    standings = {n: Standing(n) for n in names}
    force: dict[str, list[int]] = {n: [] for n in names}
    for cell, members in cells.items():
        seen = {r["controller"] for r in members}
        members = members + [{"controller": n, "status": "error"} for n in names if n not in seen]
        by_ise = _cell_ranks(members, "ISE", len(names))
        by_force = _cell_ranks(members, "force_rms", len(names))
        for n in names:
            standings[n].ranks[cell] = by_ise[n]
            force[n].append(by_force[n])
            standings[n].failures += any(failed(r) for r in members if r["controller"] == n)
    for n, s in standings.items():
        if s.ranks:
            s.score = sum(s.ranks.values()) / len(s.ranks)
            s.force_score = sum(force[n]) / len(force[n])
    order = sorted(standings.values(), key=lambda s: (s.score, s.failures, s.force_score, s.controller))
    for place, s in enumerate(order, 1):
        s.place = place
    return order
