"""``cooppin bench --arms 2,3,4,6``: the same configurations on m planar arms around one payload.

:func:`ring_scenario` places them; the cost per simulated second is compared with the
fewest arms' against m / m_min.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial

from cooppin.bench.runs import BenchRow, interleaved, median_row, run_once
from cooppin.plants import DEFAULT_PLANT
from cooppin.scenario import Scenario, load_scenario, scenario_from_dict, scenario_to_dict

#: Numbers of arms ``cooppin bench --arms`` times by default.
SCALING_ARMS = (2, 3, 4, 6)
#: Configurations of the scaling bench: the default controller and the linear PID, on the default plant.
DEFAULT_CONFIGS = (("npid", DEFAULT_PLANT), ("pid", DEFAULT_PLANT))


def ring_scenario(m: int, base_radius: float = 3.25, rim: float = 0.5,
                  centre: tuple[float, float] = (0.0, 2.0)) -> Scenario:
    """The paper's scenario with ``m`` of its planar 3R arms evenly around the payload.

    Arm k's base sits at angle ``phi_k = -pi/2 + pi/m + 2 pi k/m`` on a circle of
    ``base_radius`` about ``centre`` (the mean of the Case 2 path x_od(t), which
    the payload follows as in the paper); its grasp is on the payload's rim, at
    ``rim`` from the payload's centre towards the base, the gripper's x axis
    pointing at the centre (as in ``scenarios/three_arms.toml``). Each wrist is
    then ``base_radius - rim - 0.5`` = 2.25 m from its base, as arm 1's is in the
    paper at the start, and the elbows start outward. For m = 2 the bases are
    level with the payload, at (-3.25, 2) and (3.25, 2); m = 3 is close to
    ``three_arms.toml``. The payload, gains, disturbance (98) on every arm and
    F_Id = 0 are the paper's (K_I one value for all 3m grasp wrench components).

    Args:
        m: Number of arms (1 to the scenario limit).
        base_radius: Distance of each base from ``centre`` [m].
        rim: Distance of each grasp from the payload's centre [m].
        centre: Centre of the ring of bases [m].

    Returns:
        A scenario built in code (``source`` None), Case 2's trajectory, initial state by IK.
    """
    raw = scenario_to_dict(load_scenario("paper", case=2))
    arms = []
    for k in range(int(m)):
        phi = -math.pi / 2 + math.pi / m + 2 * math.pi * k / m
        c, s = math.cos(phi), math.sin(phi)
        arms.append({"name": f"arm{k + 1}", "robot": "planar_3r", "ee_frame": "ee",
                     "base_xyz": [centre[0] + base_radius * c, centre[1] + base_radius * s, 0.0],
                     "base_rpy": [0.0, 0.0, 0.0], "grasp_xyz": [rim * c, rim * s, 0.0],
                     "grasp_rpy": [0.0, 0.0, math.atan2(-s, -c)], "elbow": "outward"})
    raw["arms"] = arms
    raw["scenario"] = {**raw["scenario"], "name": f"ring{m}"}
    raw["scenario"].pop("case", None)
    raw["initial"] = {"mode": "ik"}
    raw["internal_force"] = {"F_Id": [0.0] * (3 * m)}
    raw["controllers"] = {name: {**table, "force_ki": 100.0} for name, table in raw["controllers"].items()}
    raw["payload"] = {**raw["payload"], "size": [2 * rim, 2 * rim, 0.06]}
    return scenario_from_dict(raw)


@dataclass(frozen=True)
class ScalingRow:
    """One configuration on m arms, against the same configuration on the fewest arms timed.

    Attributes:
        arms: m.
        row: The bench row on m arms.
        base_arms: The fewest arms timed (2 by default).
        base: The same configuration's row on ``base_arms``.
    """

    arms: int
    row: BenchRow
    base_arms: int
    base: BenchRow

    @property
    def wall_per_s(self) -> float:
        """Wall time per simulated second [s/s]: the cost."""
        return self.row.wall_s / self.row.duration

    @property
    def cost_ratio(self) -> float:
        """cost(m) / cost(m_min)."""
        return self.wall_per_s / (self.base.wall_s / self.base.duration)

    @property
    def linear_ratio(self) -> float:
        """The cost ratio of linear growth, m / m_min."""
        return self.arms / self.base_arms

    @property
    def states_ratio(self) -> float:
        """States evaluated per simulated second, m arms over m_min arms."""
        return (self.row.states / self.row.duration) / (self.base.states / self.base.duration)

    @property
    def us_ratio(self) -> float:
        """Microseconds per state, m arms over m_min arms."""
        return self.row.us_per_state / self.base.us_per_state

    @property
    def linear(self) -> bool:
        """True when the cost grew at most linearly (within 5 % for timing noise)."""
        return self.cost_ratio <= 1.05 * self.linear_ratio


def scaling_rows(rows: Mapping[int, Sequence[BenchRow]]) -> list[ScalingRow]:
    """Rows per number of arms, each compared with its configuration on the fewest arms.

    Args:
        rows: m -> bench rows (one per (controller, plant)).

    Returns:
        One row per (configuration, m), grouped by configuration, m ascending.
    """
    base_arms = min(rows)
    base = {(r.controller, r.plant): r for r in rows[base_arms]}
    out = []
    for config, first in base.items():
        for m in sorted(rows):
            for r in rows[m]:
                if (r.controller, r.plant) == config:
                    out.append(ScalingRow(m, r, base_arms, first))
    return out


def bench_scaling(arms: Sequence[int] = SCALING_ARMS, configs: Sequence[tuple[str, str]] = DEFAULT_CONFIGS,
                  duration: float = 6.0, repeats: int = 3,
                  on_round: Callable[[int], None] | None = None) -> list[ScalingRow]:
    """Medians of interleaved repeats of each configuration on :func:`ring_scenario` of each m.

    Every round runs every (m, controller, plant) once; the rows compare each m
    with the fewest arms (:func:`scaling_rows`).

    Args:
        arms: The arm counts m.
        configs: (controller, plant) pairs.
        duration: Simulated time per run [s].
        repeats: Rounds.
        on_round: Called with k after round k.
    """
    scenarios = {m: ring_scenario(m) for m in arms}
    jobs = {(m, config): partial(run_once, *config, duration, scenarios[m], None, None)
            for m in arms for config in configs}
    runs = interleaved(jobs, repeats, on_round)
    by_m: dict[int, list[BenchRow]] = {m: [] for m in arms}
    for (m, config), repeats_of in runs.items():
        by_m[m].append(median_row(config, duration, repeats_of))
    return scaling_rows(by_m)


def format_scaling(rows: Sequence[ScalingRow]) -> str:
    """A plain-text table of :func:`bench_scaling`'s rows."""
    head = (f"{'arms':>4} {'controller':<10} {'plant':<7} {'wall s':>7} {'wall/sim s':>10} {'states':>7} "
            f"{'us/state':>8} {'wall/pin':>8} {'cost/cost0':>10} {'m/m0':>5} {'states/s0':>9} {'us/us0':>6} "
            f"{'linear':>6}  status")
    lines = [head, "-" * len(head)]
    for s in rows:
        r = s.row
        lines.append(f"{s.arms:>4d} {r.controller:<10} {r.plant:<7} {r.wall_s:>7.3f} {s.wall_per_s:>10.3f} "
                     f"{r.states:>7d} {r.us_per_state:>8.1f} {r.ratio:>8.1f} {s.cost_ratio:>10.2f} "
                     f"{s.linear_ratio:>5.2f} {s.states_ratio:>9.2f} {s.us_ratio:>6.2f} "
                     f"{'yes' if s.linear else 'NO':>6}  {r.status}")
    return "\n".join(lines)
