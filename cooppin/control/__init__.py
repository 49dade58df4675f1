"""Controllers: the base class, the registry and the paper's control laws.

Linear PID (28), nonlinear PID (63), the internal-force law (34)-(35), the null-space
posture term of redundant arms; the Chebyshev NN (94) loads from :mod:`cooppin.control.cnn`.
The classic baselines: object-space computed torque (:mod:`cooppin.control.ct`), impedance after
Caccavale et al. 2008 (:mod:`cooppin.control.impedance`) and internal force-based impedance after
Bonitz and Hsia 1996 (:mod:`cooppin.control.bonitz_hsia`).
"""

from cooppin.control.base import Controller, diagonal, tracking_error
from cooppin.control.bonitz_hsia import BonitzHsiaController
from cooppin.control.ct import ComputedTorqueController
from cooppin.control.impedance import ImpedanceController
from cooppin.control.internal_force import InternalForceLaw
from cooppin.control.kinematics import Kinematics
from cooppin.control.npid import NPIDController, NPIDGains, scaled_error
from cooppin.control.null_space import NullSpacePosture
from cooppin.control.pid import PIDController, PIDGains
from cooppin.control.registry import (
    ENTRY_POINT_GROUP,
    build_controller,
    controller_class,
    controller_names,
    register_controller,
)
from cooppin.signals import ControlLaw, Reference

__all__ = [
    "ENTRY_POINT_GROUP",
    "BonitzHsiaController",
    "ComputedTorqueController",
    "ControlLaw",
    "Controller",
    "ImpedanceController",
    "InternalForceLaw",
    "Kinematics",
    "NPIDController",
    "NPIDGains",
    "NullSpacePosture",
    "PIDController",
    "PIDGains",
    "Reference",
    "build_controller",
    "controller_class",
    "controller_names",
    "diagonal",
    "register_controller",
    "scaled_error",
    "tracking_error",
]
