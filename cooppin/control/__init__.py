"""Controllers: linear PID (28), nonlinear PID (63), and the internal-force law (34)-(35)."""

from cooppin.control.base import ControlLaw, Controller, Kinematics, Reference, tracking_error
from cooppin.control.internal_force import InternalForceLaw
from cooppin.control.npid import NPIDController, NPIDGains, scaled_error
from cooppin.control.pid import PIDController, PIDGains

__all__ = [
    "ControlLaw",
    "Controller",
    "Kinematics",
    "NPIDController",
    "NPIDGains",
    "PIDController",
    "PIDGains",
    "Reference",
    "InternalForceLaw",
    "scaled_error",
    "tracking_error",
]
