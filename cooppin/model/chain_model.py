"""The Pinocchio model of one arm's chain: built from the URDF, reduced to the chain, scaled, prefixed, placed.

:class:`~cooppin.model.arm.Arm` builds its model with these functions, in this order: the whole
robot from the URDF (:func:`build_full`, which also says which joints are off the chain), the
model reduced to the chain with every other joint locked (:func:`reduce`), every name prefixed
and the chain appended onto an empty model at the base placement (:func:`place`), and the links'
inertias scaled (:func:`scale_inertias`). :func:`visual_model` does the same to the URDF's
visual geometry, for the viewers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError, URDFError
from cooppin.model.robots import RobotSource
from cooppin.model.urdf_intake import ChainInfo


def build_full(source: RobotSource, info: ChainInfo, locked: Mapping[str, float],
               name: str) -> tuple[pin.Model, list[int]]:
    """The whole robot's Pinocchio model, and the ids of its joints off the chain (to lock).

    Args:
        source: Where the URDF is.
        info: The chain the URDF intake read from it.
        locked: URDF joint name -> position of the locked joints that are set (checked here).
        name: The arm's name, for messages.

    Raises:
        URDFError: If Pinocchio cannot build the model.
        OptionError: If a joint of ``locked`` is on the chain, missing, or not a one-DOF joint.
    """
    try:
        full = pin.buildModelFromUrdf(str(source.urdf))
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError variants
        raise URDFError(source.urdf, f"Pinocchio could not build the model: {exc}") from None
    chain = {j.name for j in info.actuated_joints}
    off_chain = [i for i in range(1, full.njoints) if full.names[i] not in chain]
    names = list(full.names)
    for joint in locked:
        if joint in chain:
            raise OptionError(f"{name}: joint {joint!r} is on the arm's chain and cannot be locked")
        if joint not in names:
            others = ", ".join(full.names[i] for i in off_chain) or "none"
            raise OptionError(f"{name}: no joint {joint!r} to lock in {source.urdf}; "
                              f"locked joints: {others}")
        if full.joints[names.index(joint)].nq != 1:
            raise OptionError(f"{name}: joint {joint!r} is not a one-DOF joint; it cannot be set")
    return full, off_chain


def locked_configuration(full: pin.Model, locked: Mapping[str, float]) -> np.ndarray:
    """The full model's configuration the locked joints are held at: neutral, then ``locked``.

    Args:
        full: The whole robot's model (:func:`build_full`).
        locked: URDF joint name -> position [rad or m] of the joints set away from neutral.
    """
    q: np.ndarray = pin.neutral(full)
    names = list(full.names)
    for name, value in locked.items():
        q[full.joints[names.index(name)].idx_q] = value
    return q


def reduce(full: pin.Model, off_chain: list[int], locked: Mapping[str, float]) -> pin.Model:
    """The model with the joints ``off_chain`` locked at :func:`locked_configuration` (``full`` if none).

    Args:
        full: The whole robot's model.
        off_chain: Ids of the joints to lock (:func:`build_full`).
        locked: URDF joint name -> position of the locked joints that are set.
    """
    if not off_chain:
        return full
    return pin.buildReducedModel(full, off_chain, locked_configuration(full, locked))


def scale_inertias(model: pin.Model, mass: float, inertia: float, com: float) -> None:
    """Scale every link's mass, rotational inertia and centre-of-mass position, in place.

    Args:
        model: The arm's model.
        mass: Factor on every link's mass.
        inertia: Factor on its rotational inertia about the centre of mass.
        com: Factor on the centre of mass's position in the link frame.

    Raises:
        OptionError: If a factor is not a finite number > 0.
    """
    for name, value in (("mass", mass), ("inertia", inertia), ("centre-of-mass", com)):
        if not (math.isfinite(value) and value > 0):
            raise OptionError(f"link {name} scale must be a finite number > 0, got {value!r}")
    if mass == inertia == com == 1.0:
        return
    for i in range(1, model.njoints):
        I = model.inertias[i]  # noqa: E741 - the paper's symbol
        model.inertias[i] = pin.Inertia(I.mass * mass, I.lever * com, I.inertia * inertia)


def prefix_names(model: pin.Model, prefix: str) -> None:
    """Prefix every joint and frame name of ``model`` (in place) with ``prefix``, so copies of one URDF coexist.

    Args:
        model: The model to rename.
        prefix: What goes before each name (``"arm1:"``).
    """
    for i in range(1, model.njoints):
        model.names[i] = prefix + model.names[i]
    for i in range(len(model.frames)):
        frame = model.frames[i]
        if frame.name != "universe":
            frame.name = prefix + frame.name
            model.frames[i] = frame


def place(model: pin.Model, prefix: str, base: pin.SE3) -> pin.Model:
    """``model`` with its names prefixed (:func:`prefix_names`), appended onto an empty model at ``base``.

    Args:
        model: The reduced model.
        prefix: The names' prefix.
        base: Placement of the URDF's root link in the world.
    """
    prefix_names(model, prefix)
    return pin.appendModel(pin.Model(), model, 0, base)


def visual_model(source: RobotSource, info: ChainInfo, off_chain: list[int], locked: Mapping[str, float],
                 prefix: str, base: pin.SE3, static: bool, hide_joints: Sequence[str]) -> pin.GeometryModel:
    """The URDF's visual geometry, reduced and placed like the arm's model (see :meth:`Arm.visual_model`).

    Args:
        source: Where the URDF and its meshes are.
        info: The chain the URDF intake read.
        off_chain: Ids of the joints locked (:func:`build_full`).
        locked: URDF joint name -> position of the locked joints that are set.
        prefix: The names' prefix (geometry names carry it too).
        base: Placement of the URDF's root link in the world.
        static: Keep the bodies the chain's joints do not move.
        hide_joints: URDF joint names whose bodies are left out.
    """
    dirs = [str(p) for p in source.package_dirs]
    full = pin.buildModelFromUrdf(str(source.urdf))
    geom = pin.buildGeomFromUrdf(full, str(source.urdf), pin.VISUAL, package_dirs=dirs)
    if not static or hide_joints:
        chain = {full.getJointId(j.name) for j in info.actuated_joints}
        hidden = {full.getJointId(name) for name in hide_joints if full.existJointName(name)}
        kept = pin.GeometryModel()
        for obj in geom.geometryObjects:
            support = set(full.supports[obj.parentJoint])
            if (support & hidden) or (not static and not support & chain):
                continue
            kept.addGeometryObject(obj)
        geom = kept
    if off_chain:
        full, geom = pin.buildReducedModel(full, geom, off_chain, locked_configuration(full, locked))
    prefix_names(full, prefix)
    for obj in geom.geometryObjects:
        obj.name = prefix + obj.name
    _, placed = pin.appendModel(pin.Model(), full, pin.GeometryModel(), geom, 0, base)
    return placed
