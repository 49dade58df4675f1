"""Files cooppin ships: the URDFs of ``urdf/`` and the scenarios of ``scenarios/``.

The repository keeps them at the top level (``urdf/``, ``scenarios/``) as the
design card asks; the build maps those folders into the package as
``cooppin.resources.urdf`` and ``cooppin.resources.scenarios``
so that an installed, non-editable cooppin finds them too. :func:`shipped_urdf`
looks in the installed package first, then beside the source tree.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parents[2]


def _installed_dir(kind: str) -> Path | None:
    try:
        base = resources.files(f"cooppin.resources.{kind}")
    except (ModuleNotFoundError, TypeError):
        return None
    path = Path(str(base))
    return path if path.is_dir() else None


def resource_dir(kind: str) -> Path:
    """The folder of shipped files of one kind (``"urdf"``).

    Raises:
        FileNotFoundError: If neither the installed package nor the source tree has it.
    """
    installed = _installed_dir(kind)
    if installed is not None and any(installed.iterdir()):
        return installed
    source = _SOURCE_ROOT / kind
    if source.is_dir():
        return source
    raise FileNotFoundError(f"cooppin's {kind}/ folder is missing from this installation")


def shipped_urdfs() -> dict[str, Path]:
    """Map of shipped URDF names (file stem) to their paths."""
    return {p.stem: p for p in sorted(resource_dir("urdf").glob("*.urdf"))}


def shipped_urdf(name: str) -> Path | None:
    """Path of a shipped URDF by stem (``"planar_3r"``), or None."""
    return shipped_urdfs().get(name)


def shipped_scenarios() -> dict[str, Path]:
    """Map of shipped scenario names (file stem) to their paths."""
    return {p.stem: p for p in sorted(resource_dir("scenarios").glob("*.toml"))}
