"""Rebuild the cooperative system of a run from its record alone (for ``--replay``)."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from cooppin.errors import CoopPinError, InputError
from cooppin.model.robots import resolve_robot
from cooppin.record.record import Record, load_record
from cooppin.scenario import build_system, scenario_from_dict
from cooppin.system.cooperative import CooperativeSystem


def as_record(source: Record | str | Path) -> Record:
    """A run record, or the record in a folder.

    Args:
        source: A record, or the folder that holds one.
    """
    return source if isinstance(source, Record) else load_record(source)


def system_from_record(record: Record) -> CooperativeSystem:
    """Rebuild the plant's arms, payload and grasps of a run from its record alone.

    Reads the resolved scenario ``summary.json`` holds (with the record's own
    URDF copies, so the record replays after the files it was made from are
    gone) and applies its ``truth``: the viewer shows what the plant did.
    A robot named by example-robot-data (meshes) is used from this machine's
    installation when its URDF is the one the run used; else the record's copy
    is drawn (a mesh it names that cannot be found is one error line, see
    :func:`cooppin.viz.meshes.check_meshes`).

    Args:
        record: The run's record (its ``summary.json`` and URDF copies).

    Raises:
        InputError: If the summary lacks the resolved scenario.
    """
    sc = record.summary.get("scenario")
    if not isinstance(sc, dict) or not sc.get("arms") or "payload" not in sc or record.path is None:
        raise InputError("the run record's summary.json holds no resolved scenario (scenario.arms, scenario.payload)")
    scenario = scenario_from_dict(sc, source=record.path / "summary.json")
    scenario = scenario.plant_scenario() if scenario.truth else scenario
    system = (record.summary.get("system") or {}).get("arms") or []
    arms = []
    for spec, entry in zip(scenario.arms, system):
        if not _same_urdf(spec.robot, entry.get("urdf_sha256")) and entry.get("urdf"):
            spec = dataclasses.replace(spec, robot=str(record.file(entry["urdf"])))
        arms.append(spec)
    return build_system(dataclasses.replace(scenario, arms=tuple(arms)))


def _same_urdf(robot: str, sha256: str | None) -> bool:
    """True when ``robot`` resolves here to the URDF file with this content hash."""
    try:
        path = resolve_robot(robot).urdf
        return sha256 is not None and path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == sha256
    except CoopPinError:
        return False
