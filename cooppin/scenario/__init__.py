"""Scenarios: TOML files read into validated values, and built into live objects."""

from cooppin.scenario.build import (
    CLOSURE_TOL,
    InitialCondition,
    build_arms,
    build_system,
    build_trajectory,
    initial_condition,
)
from cooppin.scenario.load import load_scenario, resolve_scenario_path
from cooppin.scenario.spec import CONTROLLERS, PLANTS, ArmSpec, InitialSpec, PayloadSpec, Scenario, SimulationSpec

__all__ = [
    "ArmSpec",
    "CONTROLLERS",
    "PLANTS",
    "SimulationSpec",
    "CLOSURE_TOL",
    "InitialCondition",
    "InitialSpec",
    "PayloadSpec",
    "Scenario",
    "build_arms",
    "build_system",
    "build_trajectory",
    "initial_condition",
    "load_scenario",
    "resolve_scenario_path",
]
