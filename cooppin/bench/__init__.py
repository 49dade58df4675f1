"""Speed measurements (``cooppin bench``): wall time, evaluations and the Pinocchio floor, side by side.

One module per measurement: :mod:`~cooppin.bench.runs` (one configuration's medians),
:mod:`~cooppin.bench.scaling` (more arms), :mod:`~cooppin.bench.peer` (MuJoCo) and
:mod:`~cooppin.bench.sweep` (study points).

For each (controller, plant) the run is repeated and the median reported:
wall time of the integration; the closed-loop evaluations, split into the
integrator's one-state calls, the Jacobians it asked for (each one batch of
state_dim + 1 states, :meth:`~cooppin.sim.loop.Simulation.jacobian`) and the
logged samples; the states evaluated in all; microseconds per state; the
real-time factor (simulated / wall seconds); and, measured in the same process
right after, the time the same number of states spends in the Pinocchio calls
alone (those one evaluation of the stacked arm model needs: crba, non-linear
effects, the Jacobians and their time variation, the frame placements). The
ratio of the two says how far the Python layer is from the library's floor.

:func:`bench_sweep` (``cooppin bench --sweep``) times study points instead:
N points of the default run through the study's own path (a local process
pool, :func:`~cooppin.study.worker.run_point`, one parquet row each) on 2
workers and on 1, and the ratio of their throughputs.

:func:`bench_scaling` (``cooppin bench --arms 2,3,4,6``) times the same
configurations on m planar arms around one payload (:func:`ring_scenario`) and
compares the cost per simulated second with the fewest arms' against m / m_min.

:func:`bench_peer` (``cooppin bench --peer mujoco``) times cooppin's default
configuration against the same closed chain and controller in MuJoCo
(:mod:`cooppin.peers.mujoco`, the optional ``[bench]`` extra) at fixed steps.
"""

from cooppin.bench.peer import PeerRow, bench_peer, format_peer, peer_ratios
from cooppin.bench.runs import BenchRow, bench, format_rows, interleaved, pinocchio_floor, plant_ratios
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
    "bench_scaling", "bench_sweep", "format_peer", "format_rows", "format_scaling", "format_sweep", "interleaved",
    "peer_ratios", "pinocchio_floor", "plant_ratios", "ring_scenario", "scaling_rows",
]
