"""Task spaces: which end-effector coordinates the arms control.

Each task space also holds every formula whose form depends on it (see :mod:`.base`).

- :class:`PlanarTaskSpace` (n = 3): x, y [m] and the rotation angle about z [rad].
- :class:`SpatialTaskSpace` (n = 6): position and orientation, a ``pin.SE3``.

Both are stateless; one instance of each is enough (:data:`PLANAR`, :data:`SPATIAL`).
"""

from __future__ import annotations

from cooppin.errors import OptionError
from cooppin.model.task_space.base import GraspSet, Pose, TaskSpace
from cooppin.model.task_space.planar import PlanarGrasps, PlanarTaskSpace
from cooppin.model.task_space.spatial import SpatialGrasps, SpatialTaskSpace, skew

PLANAR = PlanarTaskSpace()
SPATIAL = SpatialTaskSpace()
#: Every task space by name, in the order choices are listed.
TASK_SPACES: dict[str, TaskSpace] = {PLANAR.name: PLANAR, SPATIAL.name: SPATIAL}


def task_space(spec: str | TaskSpace) -> TaskSpace:
    """The task space named ``spec`` (``"planar"`` or ``"spatial"``), or ``spec`` itself."""
    if isinstance(spec, TaskSpace):
        return spec
    try:
        return TASK_SPACES[str(spec)]
    except KeyError:
        raise OptionError(
            f"unknown task space {spec!r}; choose one of: {', '.join(TASK_SPACES)}"
        ) from None


__all__ = ["PLANAR", "SPATIAL", "TASK_SPACES", "GraspSet", "PlanarGrasps", "PlanarTaskSpace", "Pose", "SpatialGrasps",
           "SpatialTaskSpace", "TaskSpace", "skew", "task_space"]
