"""cooppin: cooperative manipulation on Pinocchio.

Several robot arms rigidly holding one payload (a closed kinematic chain),
simulated and controlled as in Izadbakhsh, Nasiri and Menhaj, "Linear/Nonlinear
PID Control of Cooperative Multiple Robot Manipulators: A Robust Approach",
AUT J. Model. Simul. 55(1), 2023. Equation numbers in docstrings are the paper's.

The names below are the public API; a script needs ``from cooppin import ...`` only:

```python
from cooppin import RunOptions, simulate
run, result, summary = simulate(RunOptions(case="2", controller="pid"), out="runs/pid")
```
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from cooppin.errors import (
    ControllerError,
    CoopPinError,
    InputError,
    KinematicsError,
    OptionError,
    PluginError,
    ScenarioError,
    SimulationError,
    SingularityError,
    URDFError,
)
from cooppin.version import __version__

#: Where each public name is defined. The modules are imported on first access
#: (PEP 562 ``__getattr__``), so ``import cooppin`` stays cheap: a run imports the
#: integrator, scipy.integrate, the study and theory packages only when it uses them.
_LAZY: dict[str, str] = {
    "BonitzHsiaController": "cooppin.control",
    "ComputedTorqueController": "cooppin.control",
    "ImpedanceController": "cooppin.control",
    "Extremes": "cooppin.sim.runlog",
    "check_gains": "cooppin.gain_check",
    "ForceMatrices": "cooppin.system",
    "Pose": "cooppin.model.task_space",
    "ControlLaw": "cooppin.control",
    "Controller": "cooppin.control",
    "InternalForceLaw": "cooppin.control",
    "Kinematics": "cooppin.control",
    "NullSpacePosture": "cooppin.control",
    "NPIDController": "cooppin.control",
    "NPIDGains": "cooppin.control",
    "PIDController": "cooppin.control",
    "PIDGains": "cooppin.control",
    "Reference": "cooppin.control",
    "build_controller": "cooppin.control",
    "controller_class": "cooppin.control",
    "controller_names": "cooppin.control",
    "register_controller": "cooppin.control",
    "Arm": "cooppin.model",
    "placement": "cooppin.model",
    "PLANTS": "cooppin.plants",
    "FullOrderPlant": "cooppin.plants",
    "PinocchioPlant": "cooppin.plants",
    "Plant": "cooppin.plants",
    "PlantAgreement": "cooppin.plant_check",
    "check_plants": "cooppin.plant_check",
    "PlantOutput": "cooppin.plants",
    "ReducedPlant": "cooppin.plants",
    "Record": "cooppin.record",
    "check_record": "cooppin.record",
    "compare_records": "cooppin.record",
    "load_record": "cooppin.record",
    "performance_indices": "cooppin.record",
    "PreparedRun": "cooppin.runner",
    "RunOptions": "cooppin.runner",
    "prepare": "cooppin.runner",
    "run_prepared": "cooppin.runner",
    "simulate": "cooppin.runner",
    "Scenario": "cooppin.scenario",
    "apply_overrides": "cooppin.scenario",
    "load_scenario": "cooppin.scenario",
    "scenario_from_dict": "cooppin.scenario",
    "scenario_to_dict": "cooppin.scenario",
    "Measurement": "cooppin.signals",
    "DigitalControl": "cooppin.sim.digital",
    "Disturbance": "cooppin.sim.disturbances",
    "IntegratorSpec": "cooppin.sim.integrators",
    "Evaluation": "cooppin.sim.loop",
    "RunResult": "cooppin.sim.loop",
    "Simulation": "cooppin.sim.loop",
    "Trajectory": "cooppin.sim.trajectories",
    "StudyResult": "cooppin.study",
    "StudySpec": "cooppin.study",
    "load_spec": "cooppin.study",
    "rate_study": "cooppin.study",
    "run_study": "cooppin.study",
    "study_table": "cooppin.study",
    "ClosedChainModel": "cooppin.system.closed_chain",
    "OATCurve": "cooppin.study",
    "SensitivityIndex": "cooppin.study",
    "oat_curves": "cooppin.study",
    "sensitivity_indices": "cooppin.study",
    "CooperativeSystem": "cooppin.system",
    "Grasp": "cooppin.system",
    "GraspMap": "cooppin.system",
    "Payload": "cooppin.system",
    "force_loop_design": "cooppin.theory.sampled",
    "lowest_stable_rate": "cooppin.theory.sampled",
    "motion_loop_radius": "cooppin.theory.sampled",
}

if TYPE_CHECKING:  # what type checkers and the API page see; at run time, __getattr__ below
    from cooppin.control import (
        BonitzHsiaController,
        ComputedTorqueController,
        ControlLaw,
        Controller,
        ImpedanceController,
        InternalForceLaw,
        Kinematics,
        NPIDController,
        NPIDGains,
        NullSpacePosture,
        PIDController,
        PIDGains,
        Reference,
        build_controller,
        controller_class,
        controller_names,
        register_controller,
    )
    from cooppin.gain_check import check_gains
    from cooppin.model import Arm, placement
    from cooppin.model.task_space import Pose
    from cooppin.plant_check import PlantAgreement, check_plants
    from cooppin.plants import PLANTS, FullOrderPlant, PinocchioPlant, Plant, PlantOutput, ReducedPlant
    from cooppin.record import Record, check_record, compare_records, load_record, performance_indices
    from cooppin.runner import PreparedRun, RunOptions, prepare, run_prepared, simulate
    from cooppin.scenario import Scenario, apply_overrides, load_scenario, scenario_from_dict, scenario_to_dict
    from cooppin.signals import Measurement
    from cooppin.sim.digital import DigitalControl
    from cooppin.sim.disturbances import Disturbance
    from cooppin.sim.integrators import IntegratorSpec
    from cooppin.sim.loop import Evaluation, RunResult, Simulation
    from cooppin.sim.runlog import Extremes
    from cooppin.sim.trajectories import Trajectory
    from cooppin.study import (
        OATCurve,
        SensitivityIndex,
        StudyResult,
        StudySpec,
        load_spec,
        oat_curves,
        rate_study,
        run_study,
        sensitivity_indices,
        study_table,
    )
    from cooppin.system import CooperativeSystem, ForceMatrices, Grasp, GraspMap, Payload
    from cooppin.system.closed_chain import ClosedChainModel
    from cooppin.theory.sampled import force_loop_design, lowest_stable_rate, motion_loop_radius

__all__ = [
    "PLANTS",
    "Arm",
    "BonitzHsiaController",
    "ClosedChainModel",
    "ComputedTorqueController",
    "ControlLaw",
    "Controller",
    "ControllerError",
    "CoopPinError",
    "CooperativeSystem",
    "DigitalControl",
    "Disturbance",
    "Evaluation",
    "Extremes",
    "ForceMatrices",
    "FullOrderPlant",
    "Grasp",
    "GraspMap",
    "ImpedanceController",
    "InputError",
    "IntegratorSpec",
    "InternalForceLaw",
    "Kinematics",
    "KinematicsError",
    "Measurement",
    "NPIDController",
    "NPIDGains",
    "NullSpacePosture",
    "OATCurve",
    "OptionError",
    "PIDController",
    "PIDGains",
    "Payload",
    "PinocchioPlant",
    "Plant",
    "PlantAgreement",
    "PlantOutput",
    "PluginError",
    "Pose",
    "PreparedRun",
    "Record",
    "ReducedPlant",
    "Reference",
    "RunOptions",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SensitivityIndex",
    "Simulation",
    "SimulationError",
    "SingularityError",
    "StudyResult",
    "StudySpec",
    "Trajectory",
    "URDFError",
    "__version__",
    "apply_overrides",
    "build_controller",
    "check_gains",
    "check_plants",
    "check_record",
    "compare_records",
    "controller_class",
    "controller_names",
    "force_loop_design",
    "load_record",
    "load_scenario",
    "load_spec",
    "lowest_stable_rate",
    "motion_loop_radius",
    "oat_curves",
    "performance_indices",
    "placement",
    "prepare",
    "rate_study",
    "register_controller",
    "run_prepared",
    "run_study",
    "scenario_from_dict",
    "scenario_to_dict",
    "sensitivity_indices",
    "simulate",
    "study_table",
]


def __getattr__(name: str) -> Any:
    """Import the module that defines the public ``name`` on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cooppin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later accesses are plain attribute lookups
    return value


def __dir__() -> list[str]:
    """The module's names with every public one, loaded or not."""
    return sorted(set(globals()) | set(__all__))
