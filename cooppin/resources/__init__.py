"""Files cooppin ships: the URDFs of ``urdf/`` and the scenarios of ``scenarios/``.

The repository keeps them at the top level (``urdf/``, ``scenarios/``) as the
design card asks; the build maps those folders into the package as
``cooppin.resources.urdf`` and ``cooppin.resources.scenarios``
so that an installed, non-editable cooppin finds them too. :func:`shipped_urdf`
looks in the installed package first, then beside the source tree.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCE_ROOT = _HERE.parents[1]


def resource_dir(kind: str) -> Path:
    """The folder of shipped files of one kind (``"urdf"``, ``"scenarios"``).

    An installed cooppin has them as package data beside this file
    (``cooppin/resources/<kind>``); an editable install or a source checkout
    has them at the repository's top level.

    Raises:
        FileNotFoundError: If neither place has it.
    """
    for folder in (_HERE / kind, _SOURCE_ROOT / kind):
        if folder.is_dir() and any(folder.iterdir()):
            return folder
    raise FileNotFoundError(f"cooppin's {kind}/ folder is missing from this installation")


def shipped_urdfs() -> dict[str, Path]:
    """Map of shipped URDF names (file stem) to their paths."""
    return {p.stem: p for p in sorted(resource_dir("urdf").glob("*.urdf"))}


def shipped_urdf(name: str) -> Path | None:
    """Path of a shipped URDF by stem, or None.

    Args:
        name: The file's stem (``"planar_3r"``).
    """
    return shipped_urdfs().get(name)


def shipped_scenarios() -> dict[str, Path]:
    """Map of shipped scenario names (file stem) to their paths."""
    return _shipped("scenarios")


def _shipped(kind: str) -> dict[str, Path]:
    return {p.stem: p for p in sorted(resource_dir(kind).glob("*.toml"))}


def shipped_toml(spec: str | Path, kind: str) -> tuple[Path | None, dict[str, Path]]:
    """A TOML file named by path, or by the stem of a shipped one of ``kind`` (``"scenarios"``, ``"sweeps"``).

    Returns:
        (the path, or None when ``spec`` is neither a path nor a shipped name; the shipped files by name).
    """
    path = Path(spec).expanduser()
    shipped = _shipped(kind)
    if path.is_file() or path.suffix == ".toml" or "/" in str(spec):
        return path, shipped
    return shipped.get(str(spec)), shipped


def shipped_sweeps() -> dict[str, Path]:
    """Map of shipped study (sweep spec) names (file stem) to their paths."""
    return _shipped("sweeps")
