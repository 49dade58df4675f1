"""URDF intake: read and validate a URDF with yourdfpy before Pinocchio sees it.

Pinocchio's URDF parser accepts almost anything and reports problems late (a
NaN mass matrix, a frame that is not where one expects). cooppin checks the file
first and raises a one-line :class:`~cooppin.errors.URDFError` naming the file
and the cause:

- the file is missing or is not a regular file;
- the file is not text in the encoding it declares (a byte-order mark, or the
  XML declaration's ``encoding``; UTF-8 otherwise), or is not UTF-8 (the only
  encoding Pinocchio's parser reads): it is decoded before any other check, so
  that nothing hides in a UTF-16 file;
- the XML is malformed, or declares a DOCTYPE or entities (refused, never
  expanded: entity expansion is how XML bombs and external fetches happen);
- a number (an origin, an axis, a mass, an inertia, a limit, a geometry size)
  is not a finite number, or a length, angle, mass or inertia is out of range
  (:data:`MAX_LENGTH`, :data:`MAX_ANGLE`, :data:`MAX_MASS`): Pinocchio would
  build NaN or overflowing dynamics from it;
- the end-effector frame does not exist (the error lists the frames that do);
- a joint on the path from the root link to the frame is not revolute,
  prismatic or fixed;
- the path has fewer joints than the task has coordinates (too few to hold a
  rigid grasp); more are accepted: a redundant arm (the paper's Assumption 1,
  non-redundant arms, is asked for only by the reduced model (25) and the
  theorems, :func:`require_square`);
- a moving link declares a zero or negative mass, an inertia that is not
  symmetric positive definite (a frame link on a fixed joint, merged into its
  parent body by Pinocchio, may be massless with a zero inertia), or principal moments that violate the
  triangle inequality (each at most the sum of the other two, as for every
  rigid body). An all-zero inertial (mass 0 and inertia 0,
  the usual idiom for a pure frame link such as UR's ``tool0``) is read as
  "no body" and accepted.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cooppin.errors import DOFMismatch, FrameNotFound, URDFError, name_list
from cooppin.model.urdf_file import MAX_ANGLE as MAX_ANGLE
from cooppin.model.urdf_file import MAX_LENGTH as MAX_LENGTH
from cooppin.model.urdf_file import MAX_MASS as MAX_MASS
from cooppin.model.urdf_file import MAX_URDF_BYTES as MAX_URDF_BYTES
from cooppin.model.urdf_file import load_urdf

if TYPE_CHECKING:
    import yourdfpy

    from cooppin.model.arm import Arm

#: Joint types an arm's chain may contain.
CHAIN_JOINT_TYPES = ("revolute", "prismatic", "fixed")
#: Joint types that carry one degree of freedom.
ACTUATED_JOINT_TYPES = ("revolute", "prismatic")

#: Relative tolerance of the triangle inequality on principal moments of inertia.
TRIANGLE_RTOL = 1e-6


@dataclass(frozen=True)
class JointInfo:
    """One joint on the chain from the root link to the end-effector frame."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class LinkInfo:
    """Mass properties of a link as written in the URDF (None when not given)."""

    name: str
    mass: float | None
    inertia: tuple[tuple[float, ...], ...] | None


@dataclass(frozen=True)
class ChainInfo:
    """What cooppin reads from a URDF for one arm.

    Attributes:
        path: The URDF file.
        robot_name: The ``<robot name=...>`` attribute.
        root_link: The tree's root link.
        ee_frame: The end-effector frame (a link, or a fixed joint's name).
        ee_link: The link the end-effector frame is attached to.
        joints: Joints from the root to the end-effector frame, root first
            (fixed ones included).
        links: Mass properties of every link of the file.
        frames: Every link and joint name of the file (candidate frames).
        meshes: Every mesh file name the links' visuals and collisions give
            (as written: a relative path or a ``package://`` URI).
    """

    path: Path
    robot_name: str
    root_link: str
    ee_frame: str
    ee_link: str
    joints: tuple[JointInfo, ...]
    links: tuple[LinkInfo, ...]
    frames: tuple[str, ...]
    meshes: tuple[str, ...] = ()

    @property
    def actuated_joints(self) -> tuple[JointInfo, ...]:
        """Chain joints that carry a degree of freedom, root first."""
        return tuple(j for j in self.joints if j.type in ACTUATED_JOINT_TYPES)

    @property
    def dof(self) -> int:
        """Number of degrees of freedom on the chain."""
        return len(self.actuated_joints)


def _float_or_none(value: float | str | None) -> float | None:
    return None if value is None else float(value)


def _fixed_links(robot: yourdfpy.Robot) -> set[str]:
    """Links that no joint of their own moves: the root and every child of a fixed joint (frame links).

    Pinocchio merges such a link's inertia into its parent body, so it may be massless.
    """
    children = {joint.child: joint.type for joint in robot.joints}
    return {link.name for link in robot.links if children.get(link.name, "fixed") == "fixed"}


def _check_inertials(path: Path, robot: yourdfpy.Robot) -> tuple[LinkInfo, ...]:
    fixed = _fixed_links(robot)
    infos = []
    for link in robot.links:
        inertial = link.inertial
        if inertial is None:
            infos.append(LinkInfo(link.name, None, None))
            continue
        mass = float(inertial.mass) if inertial.mass is not None else None
        inertia = None if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
        if inertia is None:
            raise URDFError(path, f"link {link.name!r} has an inertial but no inertia tensor")
        if mass == 0.0 and np.all(inertia == 0.0):
            # The common URDF idiom for a frame link (UR's tool0, ee_link):
            # an all-zero inertial is no body at all, not a zero-mass body.
            infos.append(LinkInfo(link.name, None, None))
            continue
        frame_link = link.name in fixed
        if mass is None or not np.isfinite(mass) or mass < 0.0 or (mass == 0.0 and not frame_link):
            raise URDFError(path, f"link {link.name!r} has mass {mass} kg; a moving body's mass must be > 0")
        if not np.all(np.isfinite(inertia)) or np.max(np.abs(inertia - inertia.T)) > 1e-12:
            raise URDFError(path, f"link {link.name!r} has a non-finite or non-symmetric inertia")
        eig = np.linalg.eigvalsh(inertia)
        # A frame link on a fixed joint (SO-101's gripper_frame_link: 1e-9 kg, zero inertia) only adds
        # to its parent body: a positive semi-definite inertia is enough there.
        if eig[0] < (-1e-12 * max(1.0, abs(eig[-1])) if frame_link else 0.0) or (eig[0] == 0.0 and not frame_link):
            raise URDFError(
                path,
                f"link {link.name!r} has an inertia that is not positive definite "
                f"(eigenvalues {', '.join(f'{e:.6g}' for e in eig)} kg m^2)",
            )
        if eig[0] + eig[1] < eig[2] * (1.0 - TRIANGLE_RTOL):
            raise URDFError(
                path,
                f"link {link.name!r} has principal moments of inertia {', '.join(f'{e:.6g}' for e in eig)} kg m^2, "
                f"which violate the triangle inequality ({eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g}): no rigid "
                "body has them",
            )
        infos.append(LinkInfo(link.name, mass, tuple(tuple(r) for r in inertia.tolist())))
    return tuple(infos)


def read_urdf(path: str | Path, ee_frame: str | None, task_dim: int | None = None,
              root: str | None = None) -> ChainInfo:
    """Read and validate a URDF for an arm whose end effector is ``ee_frame``.

    Args:
        path: The URDF file.
        ee_frame: Name of a link, or of a fixed joint, that is the end effector;
            None takes the tree's only tip link (an error if there are several).
        root: The link the arm's chain starts at (None: the tree's root); the joints
            above it belong to the rest of the robot, locked like every joint off the chain.
        task_dim: The task dimension (3 planar, 6 spatial). When given, the
            chain needs at least that many joints; more make a redundant arm
            (the paper's Assumption 1, exactly as many, is checked where it is
            used: :func:`require_square`).

    Returns:
        The chain from the root link to the end-effector frame.

    Raises:
        URDFError: For every problem listed in the module docstring.
    """
    path = Path(path)
    robot = load_urdf(path).robot
    links = {link.name: link for link in robot.links}
    joints = {joint.name: joint for joint in robot.joints}
    frames = tuple(list(links) + list(joints))
    if not links:
        raise URDFError(path, "the robot has no links")
    ee_frame, ee_link = _end_effector(path, robot, links, joints, ee_frame)
    parent_joint, tree_root = _tree(path, robot, links)
    chain = _chain(path, parent_joint, links, tree_root, ee_link, ee_frame, root)
    infos = [_joint_info(path, joint, ee_frame) for joint in chain]
    link_infos = _check_inertials(path, robot)
    info = ChainInfo(
        path=path,
        robot_name=str(robot.name),
        root_link=tree_root,
        ee_frame=ee_frame,
        ee_link=ee_link,
        joints=tuple(infos),
        links=link_infos,
        frames=frames,
        meshes=tuple(dict.fromkeys(
            g.geometry.mesh.filename for link in robot.links for g in (*link.visuals, *link.collisions)
            if g.geometry is not None and g.geometry.mesh is not None and g.geometry.mesh.filename)),
    )
    if task_dim is not None and info.dof < task_dim:
        names = name_list(j.name for j in info.actuated_joints) or "none"
        raise DOFMismatch(
            path,
            f"too few joints: the chain to {ee_frame!r} has {info.dof} joints ({names}) but a rigid grasp in a "
            f"{task_dim}-D task needs at least {task_dim}, one per task coordinate",
        )
    return info


def _end_effector(path: Path, robot: yourdfpy.Robot, links: dict[str, yourdfpy.Link],
                  joints: dict[str, yourdfpy.Joint], ee_frame: str | None) -> tuple[str, str]:
    """(the end-effector frame, the link it is attached to): the frame named, or the tree's only tip link."""
    if ee_frame is None:
        parents = {joint.parent for joint in robot.joints}
        leaves = [name for name in links if name not in parents]
        if len(leaves) != 1:
            raise URDFError(
                path,
                f"no end-effector frame given and the tree has {len(leaves)} tips "
                f"({name_list(leaves)}); name one (--frame NAME)",
            )
        ee_frame = leaves[0]
    if ee_frame in links:
        ee_link = ee_frame
    elif ee_frame in joints and joints[ee_frame].type == "fixed":
        ee_link = str(joints[ee_frame].child)
    else:
        raise FrameNotFound(path, ee_frame, list(links))
    return ee_frame, ee_link


def _tree(path: Path, robot: yourdfpy.Robot,
          links: dict[str, yourdfpy.Link]) -> tuple[dict[str, yourdfpy.Joint], str]:
    """(each link's parent joint, the root link), refusing unknown links, two parents and several roots."""
    parent_joint = {}
    for joint in robot.joints:
        if joint.parent not in links or joint.child not in links:
            raise URDFError(path, f"joint {joint.name!r} connects unknown links")
        if joint.child in parent_joint:
            raise URDFError(path, f"link {joint.child!r} has more than one parent joint")
        parent_joint[joint.child] = joint
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise URDFError(path, f"expected one root link, found {len(roots)}: {roots}")
    return parent_joint, roots[0]


def _chain(path: Path, parent_joint: dict[str, yourdfpy.Joint], links: dict[str, yourdfpy.Link], tree_root: str,
           ee_link: str, ee_frame: str, root: str | None) -> list[yourdfpy.Joint]:
    """The joints from ``root`` (the tree's root when None) to the end-effector link, root first."""
    chain = []
    link = ee_link
    seen = set()
    while link in parent_joint:
        if link in seen:
            raise URDFError(path, f"the kinematic tree has a loop through link {link!r}")
        seen.add(link)
        joint = parent_joint[link]
        chain.append(joint)
        link = joint.parent
    if link != tree_root:
        raise URDFError(path, f"no path from the root link {tree_root!r} to frame {ee_frame!r}")
    chain.reverse()
    if root is not None:
        if root not in links:
            raise FrameNotFound(path, root, list(links))
        above = [k for k, joint in enumerate(chain) if joint.parent == root]
        if root != tree_root and not above:
            raise URDFError(path, f"root link {root!r} is not on the path from {tree_root!r} to frame {ee_frame!r}")
        chain = chain[above[0]:] if above else chain
    return chain


def _joint_info(path: Path, joint: yourdfpy.Joint, ee_frame: str) -> JointInfo:
    """A chain joint's :class:`JointInfo`, refusing a type off :data:`CHAIN_JOINT_TYPES` and a bad axis."""
    if joint.type not in CHAIN_JOINT_TYPES:
        raise URDFError(
            path,
            f"joint {joint.name!r} on the chain to {ee_frame!r} is {joint.type!r}; "
            f"only {', '.join(CHAIN_JOINT_TYPES)} joints are supported",
        )
    values = (0.0, 0.0, 0.0) if joint.type == "fixed" else tuple(float(a) for a in joint.axis)
    if len(values) != 3:
        raise URDFError(path, f"joint {joint.name!r} has axis {values}, not 3 numbers")
    axis = (values[0], values[1], values[2])
    if joint.type != "fixed" and not np.isclose(np.linalg.norm(axis), 1.0, atol=1e-6):
        raise URDFError(path, f"joint {joint.name!r} has axis {axis}, not a unit vector")
    lim = joint.limit
    return JointInfo(
        name=joint.name,
        type=joint.type,
        parent=joint.parent,
        child=joint.child,
        axis=axis,
        lower=None if lim is None else _float_or_none(lim.lower),
        upper=None if lim is None else _float_or_none(lim.upper),
        effort=None if lim is None else _float_or_none(lim.effort),
        velocity=None if lim is None else _float_or_none(lim.velocity),
    )


def require_square(arms: Iterable[Arm], what: str) -> None:
    """Refuse redundant arms where the paper's Assumption 1 (square J_ei, n_i = n) is needed.

    Args:
        arms: The arms (each with ``name``, ``dof`` and ``task.dim``).
        what: What needs it, e.g. ``"the reduced plant (25)"``.

    Raises:
        DOFMismatch: One line naming the first redundant arm, the assumption and the full-order plant.
    """
    for arm in arms:
        if arm.dof != arm.task.dim:
            raise DOFMismatch(
                arm.source.urdf,
                f"arm {arm.name} has {arm.dof} joints for a {arm.task.dim}-D task (redundant), but {what} needs "
                f"square J_ei (the paper's Assumption 1, n_i = n); simulate it on a full-order plant (--plant full)",
            )
