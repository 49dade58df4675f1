"""cooppin: cooperative manipulation on Pinocchio.

Several robot arms rigidly holding one payload (a closed kinematic chain),
simulated and controlled as in Izadbakhsh, Nasiri and Menhaj, "Linear/Nonlinear
PID Control of Cooperative Multiple Robot Manipulators: A Robust Approach",
AUT J. Model. Simul. 55(1), 2023. Equation numbers in docstrings are the paper's.

The names below are the public API; a script needs ``from cooppin import ...`` only::

    from cooppin import RunOptions, simulate
    run, result, summary = simulate(RunOptions(case="2", controller="pid"), out="runs/pid")
"""

from cooppin.control import (
    ControlLaw,
    Controller,
    InternalForceLaw,
    Kinematics,
    NPIDController,
    NPIDGains,
    PIDController,
    PIDGains,
    Reference,
    build_controller,
    controller_class,
    controller_names,
    register_controller,
)
from cooppin.errors import (
    CoopPinError,
    InputError,
    KinematicsError,
    OptionError,
    ScenarioError,
    SimulationError,
    SingularityError,
    URDFError,
)
from cooppin.model import Arm, placement
from cooppin.plants import PLANTS, FullOrderPlant, Plant, PlantOutput, ReducedPlant
from cooppin.record import Record, check_record, load_record, performance_indices
from cooppin.runner import PreparedRun, RunOptions, prepare, run_prepared, simulate
from cooppin.scenario import Scenario, apply_overrides, load_scenario, scenario_from_dict, scenario_to_dict
from cooppin.signals import Measurement
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import Disturbance
from cooppin.sim.integrators import IntegratorSpec
from cooppin.sim.loop import RunResult, Simulation
from cooppin.sim.trajectories import Trajectory
from cooppin.study import StudyResult, StudySpec, load_spec, run_study, study_table
from cooppin.system import CooperativeSystem, Grasp, GraspMap, Payload
from cooppin.theory.sampled import force_loop_design, lowest_stable_rate, motion_loop_radius

__version__ = "0.2.0"

__all__ = [
    "PLANTS",
    "Arm",
    "ControlLaw",
    "Controller",
    "CoopPinError",
    "CooperativeSystem",
    "DigitalControl",
    "Disturbance",
    "FullOrderPlant",
    "Grasp",
    "GraspMap",
    "InputError",
    "IntegratorSpec",
    "InternalForceLaw",
    "Kinematics",
    "KinematicsError",
    "Measurement",
    "NPIDController",
    "NPIDGains",
    "OptionError",
    "PIDController",
    "PIDGains",
    "Payload",
    "Plant",
    "PlantOutput",
    "PreparedRun",
    "Record",
    "ReducedPlant",
    "Reference",
    "RunOptions",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "StudyResult",
    "StudySpec",
    "SimulationError",
    "SingularityError",
    "Trajectory",
    "URDFError",
    "__version__",
    "apply_overrides",
    "build_controller",
    "check_record",
    "controller_class",
    "controller_names",
    "force_loop_design",
    "load_record",
    "load_scenario",
    "load_spec",
    "lowest_stable_rate",
    "motion_loop_radius",
    "performance_indices",
    "placement",
    "prepare",
    "register_controller",
    "run_prepared",
    "run_study",
    "scenario_from_dict",
    "scenario_to_dict",
    "simulate",
    "study_table",
]
