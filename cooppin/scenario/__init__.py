"""Scenarios: TOML files read into validated values, and built into live objects."""

from cooppin.scenario.build import (
    CLOSURE_TOL,
    InitialCondition,
    build_arms,
    build_system,
    build_trajectory,
    initial_condition,
)
from cooppin.scenario.load import load_scenario, resolve_scenario_path, scenario_from_dict, scenario_to_dict
from cooppin.scenario.overrides import apply_overrides, flatten, get_path, set_path
from cooppin.scenario.spec import ArmSpec, InitialSpec, PayloadSpec, Scenario, SimulationSpec

__all__ = [
    "ArmSpec",
    "SimulationSpec",
    "CLOSURE_TOL",
    "InitialCondition",
    "InitialSpec",
    "PayloadSpec",
    "Scenario",
    "apply_overrides",
    "build_arms",
    "build_system",
    "build_trajectory",
    "initial_condition",
    "flatten",
    "get_path",
    "load_scenario",
    "resolve_scenario_path",
    "scenario_from_dict",
    "scenario_to_dict",
    "set_path",
]
