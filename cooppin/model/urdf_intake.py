"""URDF intake: read and validate a URDF with yourdfpy before Pinocchio sees it.

Pinocchio's URDF parser accepts almost anything and reports problems late (a
NaN mass matrix, a frame that is not where one expects). cooppin checks the file
first and raises a one-line :class:`~cooppin.errors.URDFError` naming the file
and the cause:

- the file is missing or is not a regular file;
- the XML is malformed, or declares a DOCTYPE or entities (refused, never
  expanded: entity expansion is how XML bombs and external fetches happen);
- the end-effector frame does not exist (the error lists the frames that do);
- a joint on the path from the root link to the frame is not revolute,
  prismatic or fixed;
- the path's DOF differs from the task dimension (Assumption 1: each arm is
  non-redundant, its DOF equals the task dimension);
- a link declares a zero or negative mass, or an inertia that is not
  symmetric positive definite. An all-zero inertial (mass 0 and inertia 0,
  the usual idiom for a pure frame link such as UR's ``tool0``) is read as
  "no body" and accepted.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cooppin.errors import DOFMismatch, FrameNotFound, URDFError

#: Joint types an arm's chain may contain.
CHAIN_JOINT_TYPES = ("revolute", "prismatic", "fixed")
#: Joint types that carry one degree of freedom.
ACTUATED_JOINT_TYPES = ("revolute", "prismatic")

_UNSAFE_XML = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
#: Largest URDF file cooppin reads, in bytes (a URDF is text; meshes are separate).
MAX_URDF_BYTES = 16 * 1024 * 1024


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


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise URDFError(path, "file not found")
    if not path.is_file():
        raise URDFError(path, "not a regular file")
    size = path.stat().st_size
    if size == 0:
        raise URDFError(path, "file is empty")
    if size > MAX_URDF_BYTES:
        raise URDFError(path, f"file is {size} bytes, larger than the {MAX_URDF_BYTES} accepted")
    return path.read_bytes()


def _parse(path: Path, raw: bytes):
    """Parse with a hardened lxml parser, then hand the tree to yourdfpy."""
    import yourdfpy
    from lxml import etree

    if _UNSAFE_XML.search(raw):
        raise URDFError(path, "XML with a DOCTYPE or entity declarations is refused (not expanded)")
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=True
    )
    try:
        root = etree.fromstring(raw, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(path, f"malformed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(path, f"root element is <{root.tag}>, not <robot>")
    # yourdfpy logs problems (e.g. a joint naming an unknown link) instead of
    # raising; capture them so they become errors rather than console noise.
    records: list[logging.LogRecord] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = _Collect(level=logging.WARNING)
    ylog = logging.getLogger("yourdfpy")
    old_propagate = ylog.propagate
    ylog.addHandler(handler)
    ylog.propagate = False
    try:
        robot = yourdfpy.URDF._parse_robot(xml_element=root)
        urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises assorted types on bad content
        raise URDFError(path, f"not a valid URDF: {type(exc).__name__}: {exc}") from None
    finally:
        ylog.removeHandler(handler)
        ylog.propagate = old_propagate
    if records:
        raise URDFError(path, f"not a valid URDF: {records[0].getMessage()}")
    return urdf


def _float_or_none(value) -> float | None:
    return None if value is None else float(value)


def _check_inertials(path: Path, robot) -> tuple[LinkInfo, ...]:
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
        if mass is None or not np.isfinite(mass) or mass <= 0.0:
            raise URDFError(path, f"link {link.name!r} has mass {mass} kg; a body's mass must be > 0")
        if not np.all(np.isfinite(inertia)) or np.max(np.abs(inertia - inertia.T)) > 1e-12:
            raise URDFError(path, f"link {link.name!r} has a non-finite or non-symmetric inertia")
        eig = np.linalg.eigvalsh(inertia)
        if eig[0] <= 0.0:
            raise URDFError(
                path,
                f"link {link.name!r} has an inertia that is not positive definite "
                f"(eigenvalues {', '.join(f'{e:.6g}' for e in eig)} kg m^2)",
            )
        infos.append(LinkInfo(link.name, mass, tuple(tuple(r) for r in inertia.tolist())))
    return tuple(infos)


def read_urdf(path: str | Path, ee_frame: str | None, task_dim: int | None = None) -> ChainInfo:
    """Read and validate a URDF for an arm whose end effector is ``ee_frame``.

    Args:
        path: The URDF file.
        ee_frame: Name of a link, or of a fixed joint, that is the end effector;
            None takes the tree's only tip link (an error if there are several).
        task_dim: The task dimension (3 planar, 6 spatial). When given, the
            chain's DOF must equal it (Assumption 1).

    Returns:
        The chain from the root link to the end-effector frame.

    Raises:
        URDFError: For every problem listed in the module docstring.
    """
    path = Path(path)
    raw = _read_bytes(path)
    urdf = _parse(path, raw)
    robot = urdf.robot
    links = {link.name: link for link in robot.links}
    joints = {joint.name: joint for joint in robot.joints}
    frames = tuple(list(links) + list(joints))
    if not links:
        raise URDFError(path, "the robot has no links")

    if ee_frame is None:
        parents = {joint.parent for joint in robot.joints}
        leaves = [name for name in links if name not in parents]
        if len(leaves) != 1:
            raise URDFError(
                path,
                f"no end-effector frame given and the tree has {len(leaves)} tips "
                f"({', '.join(leaves)}); name one (--frame NAME)",
            )
        ee_frame = leaves[0]
    if ee_frame in links:
        ee_link = ee_frame
    elif ee_frame in joints and joints[ee_frame].type == "fixed":
        ee_link = joints[ee_frame].child
    else:
        raise FrameNotFound(path, ee_frame, list(links))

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
    if link != roots[0]:
        raise URDFError(path, f"no path from the root link {roots[0]!r} to frame {ee_frame!r}")
    chain.reverse()

    infos = []
    for joint in chain:
        if joint.type not in CHAIN_JOINT_TYPES:
            raise URDFError(
                path,
                f"joint {joint.name!r} on the chain to {ee_frame!r} is {joint.type!r}; "
                f"only {', '.join(CHAIN_JOINT_TYPES)} joints are supported",
            )
        axis = (0.0, 0.0, 0.0) if joint.type == "fixed" else tuple(float(a) for a in joint.axis)
        if joint.type != "fixed" and not np.isclose(np.linalg.norm(axis), 1.0, atol=1e-6):
            raise URDFError(path, f"joint {joint.name!r} has axis {axis}, not a unit vector")
        lim = joint.limit
        infos.append(
            JointInfo(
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
        )
    link_infos = _check_inertials(path, robot)
    info = ChainInfo(
        path=path,
        robot_name=str(robot.name),
        root_link=roots[0],
        ee_frame=ee_frame,
        ee_link=ee_link,
        joints=tuple(infos),
        links=link_infos,
        frames=frames,
        meshes=tuple(dict.fromkeys(
            g.geometry.mesh.filename for link in robot.links for g in (*link.visuals, *link.collisions)
            if g.geometry is not None and g.geometry.mesh is not None and g.geometry.mesh.filename)),
    )
    if task_dim is not None and info.dof != task_dim:
        names = ", ".join(j.name for j in info.actuated_joints)
        raise DOFMismatch(
            path,
            f"the chain to {ee_frame!r} has {info.dof} joints ({names}) but the task space has "
            f"{task_dim} coordinates; cooppin needs non-redundant arms (DOF = task dimension, "
            "the paper's Assumption 1)",
        )
    return info
