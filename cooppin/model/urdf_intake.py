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

import codecs
import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cooppin.errors import DOFMismatch, FrameNotFound, URDFError, name_list

#: Joint types an arm's chain may contain.
CHAIN_JOINT_TYPES = ("revolute", "prismatic", "fixed")
#: Joint types that carry one degree of freedom.
ACTUATED_JOINT_TYPES = ("revolute", "prismatic")

_UNSAFE_XML = re.compile(r"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
_DECLARED = re.compile(rb"""^\s*<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._:-]+)["']""")
#: Largest length [m] (origins, geometry sizes), angle [rad] (rpy), mass [kg] and inertia [kg m^2]
#: a URDF may give.
MAX_LENGTH = 1e3
MAX_ANGLE = 1e3
MAX_MASS = 1e6
#: Relative tolerance of the triangle inequality on principal moments of inertia.
TRIANGLE_RTOL = 1e-6
#: element -> numeric attributes, each with its largest magnitude (None: finite only).
_NUMERIC: dict[str, dict[str, float | None]] = {
    "origin": {"xyz": MAX_LENGTH, "rpy": MAX_ANGLE},
    "axis": {"xyz": None},
    "mass": {"value": MAX_MASS},
    "inertia": {k: MAX_MASS for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "limit": {"lower": None, "upper": None, "effort": None, "velocity": None},
    "dynamics": {"damping": None, "friction": None},
    "safety_controller": {"soft_lower_limit": None, "soft_upper_limit": None, "k_position": None,
                          "k_velocity": None},
    "calibration": {"rising": None, "falling": None},
    "mimic": {"multiplier": None, "offset": None},
    "box": {"size": MAX_LENGTH},
    "cylinder": {"radius": MAX_LENGTH, "length": MAX_LENGTH},
    "capsule": {"radius": MAX_LENGTH, "length": MAX_LENGTH},
    "sphere": {"radius": MAX_LENGTH},
    "mesh": {"scale": MAX_MASS},
    "color": {"rgba": None},
}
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
    """Decode and check the text, parse it with a hardened lxml parser, then hand the tree to yourdfpy."""
    import yourdfpy
    from lxml import etree

    text, encoding = _decode(path, raw)
    if _UNSAFE_XML.search(text):
        raise URDFError(path, "XML with a DOCTYPE or entity declarations is refused (not expanded)")
    if encoding not in ("utf-8", "ascii"):
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError:
            raise URDFError(path, f"the file is {encoding} text; Pinocchio reads UTF-8 URDFs only") from None
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=True
    )
    try:
        root = etree.fromstring(raw, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(path, f"malformed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(path, f"root element is <{root.tag}>, not <robot>")
    _check_numbers(path, root)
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


def _decode(path: Path, raw: bytes) -> tuple[str, str]:
    """The file's text and its encoding's name.

    The encoding is a byte-order mark's, that of the byte pattern of ``<?`` in a 16- or 32-bit
    encoding (XML 1.0, appendix F), or the XML declaration's ``encoding``; else UTF-8.
    """
    boms = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
            (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"))
    patterns = ((b"\x00\x00\x00<", "utf-32-be"), (b"<\x00\x00\x00", "utf-32-le"), (b"\x00<\x00?", "utf-16-be"),
                (b"<\x00?\x00", "utf-16-le"))
    encoding = next((name for bom, name in boms if raw.startswith(bom)), None)
    if encoding is None:
        encoding = next((name for head, name in patterns if raw.startswith(head)), None)
    if encoding is None and b"\x00" in raw[:4096]:
        even, odd = raw[0:4096:2], raw[1:4096:2]
        encoding = "utf-16-le" if odd.count(0) > len(odd) // 2 else "utf-16-be" if even.count(0) > len(even) // 2 \
            else None
        if encoding is None:
            raise URDFError(path, "the file holds NUL bytes: not XML text")
    if encoding is None:
        declared = _DECLARED.match(raw)
        encoding = declared.group(1).decode("ascii").lower() if declared else "utf-8"
        try:
            encoding = codecs.lookup(encoding).name
        except LookupError:
            raise URDFError(path, f"the XML declaration names an unknown encoding {encoding!r}") from None
        encoding = "ascii" if encoding == "ascii" else "utf-8" if encoding in ("utf-8", "utf-8-sig") else encoding
    try:
        return raw.decode(encoding), encoding.replace("-sig", "")
    except (UnicodeDecodeError, LookupError) as exc:
        where = f" (byte {exc.start})" if isinstance(exc, UnicodeDecodeError) else ""
        raise URDFError(path, f"the file is not valid {encoding} text{where}") from None


def _owner(element) -> str:
    """``link 'l1'`` or ``joint 'j2'``: where an element sits, for messages."""
    node = element
    while node is not None:
        if node.tag in ("link", "joint") and node.get("name") is not None:
            return f"{node.tag} {node.get('name')!r}"
        node = node.getparent()
    return "the robot"


def _check_numbers(path: Path, root) -> None:
    """Every numeric attribute of the elements cooppin and Pinocchio read: finite, and in range."""
    for element in root.iter():
        attrs = _NUMERIC.get(element.tag) if isinstance(element.tag, str) else None
        if not attrs:
            continue
        for name, limit in attrs.items():
            text = element.get(name)
            if text is None:
                continue
            where = f"{_owner(element)}: <{element.tag} {name}={text[:60]!r}>"
            try:
                values = [float(v) for v in text.split()]
            except ValueError:
                raise URDFError(path, f"{where} is not a number") from None
            if not all(math.isfinite(v) for v in values):
                raise URDFError(path, f"{where} is not a finite number")
            if limit is not None and any(abs(v) > limit for v in values):
                raise URDFError(path, f"{where} is out of range (|value| <= {limit:g})")


def _float_or_none(value) -> float | None:
    return None if value is None else float(value)


def _fixed_links(robot) -> set[str]:
    """Links that no joint of their own moves: the root and every child of a fixed joint (frame links).

    Pinocchio merges such a link's inertia into its parent body, so it may be massless.
    """
    children = {joint.child: joint.type for joint in robot.joints}
    return {link.name for link in robot.links if children.get(link.name, "fixed") == "fixed"}


def _check_inertials(path: Path, robot) -> tuple[LinkInfo, ...]:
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
                f"({name_list(leaves)}); name one (--frame NAME)",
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
    if root is not None:
        if root not in links:
            raise FrameNotFound(path, root, list(links))
        above = [k for k, joint in enumerate(chain) if joint.parent == root]
        if root != roots[0] and not above:
            raise URDFError(path, f"root link {root!r} is not on the path from {roots[0]!r} to frame {ee_frame!r}")
        chain = chain[above[0]:] if above else chain

    infos = []
    for joint in chain:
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
    if task_dim is not None and info.dof < task_dim:
        names = name_list(j.name for j in info.actuated_joints) or "none"
        raise DOFMismatch(
            path,
            f"too few joints: the chain to {ee_frame!r} has {info.dof} joints ({names}) but a rigid grasp in a "
            f"{task_dim}-D task needs at least {task_dim}, one per task coordinate",
        )
    return info


def require_square(arms, what: str) -> None:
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
