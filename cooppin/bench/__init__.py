"""Speed measurements (``cooppin bench``): medians of interleaved runs, side by side.

One module per measurement, each saying what it times:

- :mod:`~cooppin.bench.runs`: each (controller, plant) on the scenario, beside the
  Pinocchio floor (:func:`bench`, ``cooppin bench``);
- :mod:`~cooppin.bench.scaling`: the same on m planar arms around one payload
  (:func:`bench_scaling`, ``cooppin bench --arms 2,3,4,6``);
- :mod:`~cooppin.bench.peer`: against MuJoCo (:func:`bench_peer`, ``cooppin bench --peer mujoco``);
- :mod:`~cooppin.bench.sweep`: study points on a process pool (:func:`bench_sweep`,
  ``cooppin bench --sweep``).
"""

from cooppin.bench.peer import PeerRow, bench_peer, format_peer, peer_ratios
from cooppin.bench.runs import (
    BenchRow,
    bench,
    bench_scenarios,
    format_rows,
    interleaved,
    pinocchio_floor,
    plant_ratios,
    scenario_ratios,
)
from cooppin.bench.scaling import (
    DEFAULT_CONFIGS,
    SCALING_ARMS,
    ScalingRow,
    bench_scaling,
    format_scaling,
    ring_scenario,
    scaling_rows,
)
from cooppin.bench.sweep import SweepTiming, bench_sweep, format_sweep

__all__ = [
    "DEFAULT_CONFIGS", "SCALING_ARMS", "BenchRow", "PeerRow", "ScalingRow", "SweepTiming", "bench", "bench_peer",
    "bench_scaling", "bench_scenarios", "bench_sweep", "format_peer", "format_rows", "format_scaling", "format_sweep",
    "interleaved", "peer_ratios", "pinocchio_floor", "plant_ratios", "ring_scenario", "scaling_rows", "scenario_ratios",
]
