"""Provenance of a run record: the package versions, and the URDFs and meshes a run used, by content hash.

A record holds a copy of each URDF it ran (in :data:`URDF_DIR`, named by the first digits of its
SHA-256) and the hash of each mesh the URDF names, so that it checks and replays on another machine.
"""

from __future__ import annotations

import dataclasses
import hashlib
import platform
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from cooppin.errors import OptionError

#: Folder of a run record that holds copies of the URDFs the run used.
URDF_DIR = "urdf"


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for dist in ("cooppin", "pin", "example-robot-data", "yourdfpy", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _sha256(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise OptionError(f"cannot read {path} for the run record: {exc.strerror or exc}") from None


def _mesh_entries(arm: Any) -> list[dict[str, Any]]:
    """Each mesh the arm's URDF names, with the content hash of the file it resolves to here."""
    out = []
    for uri in arm.info.meshes:
        path = _mesh_path(uri, arm.source)
        out.append({"uri": uri, "sha256": _sha256(path) if path is not None else None})
    return out


def _mesh_path(uri: str, source: Any) -> Path | None:
    if uri.startswith("package://"):
        rel = uri[len("package://"):]
        for root in source.package_dirs:
            if (Path(root) / rel).is_file():
                return Path(root) / rel
        return None
    p = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
    p = p if p.is_absolute() else Path(source.urdf).parent / p
    return p if p.is_file() else None


def robot_files(arms: Iterable[Any]) -> tuple[dict[str, dict[str, Any]], dict[str, Path]]:
    """Per distinct URDF of ``arms`` (a run's nominal and plant arms): its record copy, hash and meshes.

    Args:
        arms: The arms (:class:`~cooppin.model.arm.Arm`), each with its ``source`` and ``info``.

    Returns:
        Resolved URDF path -> its record copy, hash and meshes; and the files to copy into the record
        (record-relative name -> source).
    """
    robots: dict[str, dict[str, Any]] = {}
    files: dict[str, Path] = {}
    for arm in arms:
        src = Path(arm.source.urdf)
        key = str(src.resolve())
        if key in robots:
            continue
        digest = _sha256(src)
        rel = f"{URDF_DIR}/{digest[:12]}-{src.name}"
        files[rel] = src
        robots[key] = {"file": rel, "sha256": digest, "meshes": _mesh_entries(arm)}
    return robots, files


def is_path(robot: str) -> bool:
    """Whether a scenario names its robot by a file path (a URDF or XML suffix, or a folder separator).

    Args:
        robot: The robot as the scenario names it.
    """
    return Path(robot).suffix.lower() in (".urdf", ".xml") or "/" in robot or "\\" in robot


def portable(scenario_dict: dict[str, Any], robots: Mapping[str, Mapping[str, Any]],
             arms: Iterable[Any]) -> dict[str, Any]:
    """The scenario's arms with URDF paths replaced by the record's copies (names kept).

    Args:
        scenario_dict: The scenario in the layout of a scenario file (changed in place).
        robots: Resolved URDF path -> its record copy (:func:`robot_files`).
        arms: The built arms of the scenario, in its order.
    """
    for entry, arm in zip(scenario_dict["arms"], arms):
        if is_path(entry["robot"]):
            entry["robot"] = robots[str(Path(arm.source.urdf).resolve())]["file"]
    return scenario_dict


@dataclass(frozen=True)
class ArmRecord:
    """One arm of the plant as ``summary.json`` states it (``system.arms``, in this order).

    Attributes:
        name, robot, urdf, urdf_sha256, meshes: The arm, its robot as the scenario names it (a
            path becomes the record's copy), that copy, its hash and its meshes' hashes.
        ee_frame, dof, base_xyz, base_rpy, grasp_xyz, grasp_rpy, elbow: The built arm's end
            effector and joint count, and the scenario's placement and IK branch.
        link_mass_scale, link_inertia_scale, link_com_scale: The scenario's link scales.
        joints, root, locked: The built arm's joint names, root link and locked joints.
    """

    name: str
    robot: str
    urdf: str
    urdf_sha256: str
    meshes: list[dict[str, Any]]
    ee_frame: str
    dof: int
    base_xyz: list[float]
    base_rpy: list[float]
    grasp_xyz: list[float]
    grasp_rpy: list[float]
    elbow: str | None
    link_mass_scale: float
    link_inertia_scale: float
    link_com_scale: float
    joints: list[str]
    root: str
    locked: dict[str, float]

    @classmethod
    def of(cls, spec: Any, arm: Any, robot: Mapping[str, Any]) -> ArmRecord:
        """The record of a built ``arm`` from its scenario ``spec`` and its URDF's ``robot`` entry.

        Args:
            spec: The arm in the (plant's) scenario (:class:`~cooppin.scenario.ArmSpec`).
            arm: The built arm (:class:`~cooppin.model.arm.Arm`).
            robot: Its URDF's record copy, hash and meshes (:func:`robot_files`).
        """
        return cls(name=arm.name, robot=robot["file"] if is_path(spec.robot) else spec.robot, urdf=robot["file"],
                   urdf_sha256=robot["sha256"], meshes=robot["meshes"], ee_frame=arm.ee_frame, dof=arm.dof,
                   base_xyz=list(spec.base_xyz), base_rpy=list(spec.base_rpy), grasp_xyz=list(spec.grasp_xyz),
                   grasp_rpy=list(spec.grasp_rpy), elbow=spec.elbow, link_mass_scale=spec.link_mass_scale,
                   link_inertia_scale=spec.link_inertia_scale, link_com_scale=spec.link_com_scale,
                   joints=arm.joint_names, root=arm.root, locked=dict(arm.locked))

    def to_dict(self) -> dict[str, Any]:
        """The entry of ``system.arms`` (the fields, in order; lists and tables as they are)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
