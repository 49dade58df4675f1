"""The arm layer: URDF intake, robot lookup, task spaces, :class:`Arm` and :class:`ArmStack`."""

from cooppin.model.arm import Arm, ArmTerms, placement
from cooppin.model.arm_stack import ArmStack, StackedTerms
from cooppin.model.robots import ERD_ROBOTS, RobotSource, erd_robots_dir, resolve_robot
from cooppin.model.task_space import PLANAR, SPATIAL, PlanarTaskSpace, SpatialTaskSpace, TaskSpace, task_space
from cooppin.model.urdf_intake import ChainInfo, JointInfo, LinkInfo, read_urdf

__all__ = [
    "Arm",
    "ArmStack",
    "ArmTerms",
    "ChainInfo",
    "ERD_ROBOTS",
    "JointInfo",
    "LinkInfo",
    "PLANAR",
    "PlanarTaskSpace",
    "RobotSource",
    "SPATIAL",
    "StackedTerms",
    "SpatialTaskSpace",
    "TaskSpace",
    "erd_robots_dir",
    "placement",
    "read_urdf",
    "resolve_robot",
    "task_space",
]
