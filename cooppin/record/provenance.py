"""Provenance of a run record: the package versions, and the URDFs and meshes a run used, by content hash.

A record holds a copy of each URDF it ran (in :data:`URDF_DIR`, named by the first digits of its
SHA-256) and the hash of each mesh the URDF names, so that it checks and replays on another machine.
"""

from __future__ import annotations

import hashlib
import platform
from collections.abc import Iterable, Mapping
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
