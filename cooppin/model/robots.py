"""Find a robot's URDF: a file path, a URDF shipped with cooppin, or a robot of example-robot-data.

example-robot-data 6 ships data only (its Python loaders were removed), under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. cooppin finds
that folder from the installed distribution's file list.

Mesh URIs ``package://NAME/rest`` resolve without ``ROS_PACKAGE_PATH``
(:func:`package_dirs`): against the URDF's own ancestor folders (a URDF inside
its ROS package, ``NAME/urdf/arm.urdf``, finds ``NAME/meshes/...``) and then
against the installed example-robot-data ``share`` folder (so a URDF copied out
of it, anywhere, still finds ``package://example-robot-data/...``).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from cooppin.errors import RobotNotFound
from cooppin.resources import shipped_urdf, shipped_urdfs

#: example-robot-data robots cooppin knows by name: URDF path below ``robots/``
#: and the end-effector frame used when none is given. 6-joint arms are square
#: (the paper's Assumption 1), the 7-joint ones redundant (full-order plants);
#: the SO arms have 5 joints to their gripper frame, too few for a 6-D grasp
#: (example-robot-data's Kinova has continuous joints, which cooppin does not take).
#: baxter is a dual-arm robot: name the arm's end effector (``left_gripper`` or
#: ``right_gripper``; the other arm, the head and the fingers are locked).
ERD_ROBOTS: dict[str, tuple[str, str | None]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "z1": ("z1_description/urdf/z1.urdf", "link06"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "so100": ("so_arm_description/urdf/so100.urdf", "gripper"),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "baxter": ("baxter_description/urdf/baxter.urdf", None),
}

#: End-effector frame of the URDFs shipped with cooppin.
SHIPPED_EE_FRAME = "ee"


@dataclass(frozen=True)
class RobotSource:
    """Where an arm's description comes from.

    Attributes:
        spec: What the user wrote (a path or a name).
        urdf: The URDF file.
        package_dirs: Folders that ``package://`` URIs are resolved against.
        default_ee_frame: The end-effector frame to use when none is given.
    """

    spec: str
    urdf: Path
    package_dirs: tuple[Path, ...]
    default_ee_frame: str | None


def erd_robots_dir() -> Path | None:
    """The installed example-robot-data ``robots`` folder, or None if absent."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    marker = "cmeel.prefix/share/example-robot-data/robots/"
    for entry in dist.files or ():
        text = str(entry).replace("\\", "/")
        if text.startswith(marker):
            path = Path(str(dist.locate_file(marker)))
            if path.is_dir():
                return path
    return None


def erd_share_dir() -> Path | None:
    """The ``share`` folder that holds the installed ``example-robot-data`` package, or None."""
    robots = erd_robots_dir()
    return None if robots is None else robots.parent.parent


def package_dirs(urdf: Path, *first: Path) -> tuple[Path, ...]:
    """Folders ``package://NAME/...`` URIs of ``urdf`` are looked up in, in order.

    ``first`` (if any), the URDF's folder and each of its ancestors (so that an
    ancestor named NAME is the package), then example-robot-data's ``share``
    folder. Pinocchio tries ``<folder>/NAME/...`` in this order; the viewer
    embeds a mesh only from a package that is an ancestor of the URDF or lies in
    that ``share`` folder (:func:`cooppin.viz.meshes.mesh_roots`).
    """
    here = Path(urdf).expanduser().resolve().parent
    dirs = [*first, here, *here.parents]
    share = erd_share_dir()
    if share is not None:
        dirs.append(share.resolve())
    return tuple(dict.fromkeys(dirs))


def resolve_robot(spec: str | Path, robots_dir: str | Path | None = None) -> RobotSource:
    """Resolve a robot spec to a URDF file.

    Args:
        spec: A URDF path, the stem of a URDF shipped with cooppin
            (``"planar_3r"``), or an example-robot-data robot name (``"ur5"``).
        robots_dir: Override of example-robot-data's ``robots`` folder.

    Raises:
        RobotNotFound: If the spec is neither an existing path nor a known name.
    """
    text = str(spec)
    path = Path(text).expanduser()
    looks_like_path = path.suffix.lower() in (".urdf", ".xml") or "/" in text or "\\" in text
    if looks_like_path or path.exists():
        # Missing files are reported by the URDF intake, with the path.
        return RobotSource(text, path, package_dirs(path), None)
    shipped = shipped_urdf(text)
    if shipped is not None:
        return RobotSource(text, shipped, package_dirs(shipped), SHIPPED_EE_FRAME)
    if text in ERD_ROBOTS:
        root = Path(robots_dir) if robots_dir is not None else erd_robots_dir()
        if root is None or not root.is_dir():
            raise RobotNotFound(
                f"robot {text!r} comes from example-robot-data, which is not installed "
                "(pip install example-robot-data)"
            )
        rel, frame = ERD_ROBOTS[text]
        # share/ holds example-robot-data/, so package://example-robot-data/... resolves.
        return RobotSource(text, root / rel, package_dirs(root / rel, root.parent.parent.resolve()), frame)
    known = sorted(set(shipped_urdfs()) | set(ERD_ROBOTS))
    raise RobotNotFound(
        f"{text!r} is not a file, nor a known robot; known robots: {', '.join(known)}"
    )
