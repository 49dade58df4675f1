"""cooppin: cooperative manipulation on Pinocchio.

Several robot arms rigidly holding one payload (a closed kinematic chain),
simulated and controlled as in Izadbakhsh, Nasiri and Menhaj, "Linear/Nonlinear
PID Control of Cooperative Multiple Robot Manipulators: A Robust Approach",
AUT J. Model. Simul. 55(1), 2023. Equation numbers in docstrings are the paper's.
"""

from cooppin.errors import CoopPinError
from cooppin.model import Arm, placement

__version__ = "0.1.0"

__all__ = ["Arm", "CoopPinError", "__version__", "placement"]
