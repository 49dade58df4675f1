"""The closed-chain layer of m arms holding one payload.

Payload (9), grasp map (10)-(14), and the object-space model (25).
"""

from cooppin.system.conditioning import JE_COND_MAX, JOJ_COND_MAX, condition_numbers
from cooppin.system.cooperative import (
    ClosedChainResponse,
    ClosedChainTerms,
    CooperativeSystem,
)
from cooppin.system.grasp import ForceMatrices, Grasp, GraspMap
from cooppin.system.payload import Payload, skew

__all__ = [
    "ClosedChainResponse",
    "ClosedChainTerms",
    "CooperativeSystem",
    "Grasp",
    "ForceMatrices",
    "GraspMap",
    "JE_COND_MAX",
    "JOJ_COND_MAX",
    "Payload",
    "condition_numbers",
    "skew",
]
