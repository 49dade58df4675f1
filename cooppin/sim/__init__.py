"""Simulation: trajectories, disturbances, integrators and the loop."""

from cooppin.sim.trajectories import (
    Constant,
    PaperCase1,
    PaperCase2,
    SumOfSines,
    Trajectory,
    circle,
    ellipse,
    trajectory_from_dict,
)

__all__ = [
    "Constant",
    "PaperCase1",
    "PaperCase2",
    "SumOfSines",
    "Trajectory",
    "circle",
    "ellipse",
    "trajectory_from_dict",
]
