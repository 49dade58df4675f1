"""Read and write scenario TOML files.

A scenario TOML file is read (stdlib ``tomllib``) into a validated :class:`Scenario`,
and a resolved scenario is written back into the same layout.

:func:`scenario_from_dict` is the one reader of that layout and
:func:`scenario_to_dict` its one writer (both in :mod:`.spec`, with the
:class:`Scenario` they read and write; one reader per table in :mod:`.readers`).

Every problem is a one-line :class:`~cooppin.errors.ScenarioError` naming the
file and the key: unknown keys (with the known ones listed), wrong types or
shapes, non-finite numbers, values out of range. Relative paths in a scenario
file (URDFs, controller files) are taken relative to that file.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from cooppin.errors import ScenarioError
from cooppin.resources import shipped_toml
from cooppin.scenario.spec import Scenario, scenario_from_dict, scenario_to_dict
from cooppin.suggest import did_you_mean

__all__ = ["MAX_SCENARIO_BYTES", "load_scenario", "resolve_scenario_path", "scenario_from_dict", "scenario_to_dict"]

#: Largest scenario file read [bytes] (a scenario is a few kilobytes of text).
MAX_SCENARIO_BYTES = 4 * 1024 * 1024


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario path, or the name of a shipped scenario (``"paper"``).

    Args:
        spec: A TOML path or a shipped scenario name.
    """
    path, shipped = shipped_toml(spec, "scenarios")
    if path is not None:
        return path
    raise ScenarioError(f"{spec!r} is not a file nor a shipped scenario; shipped: {', '.join(shipped)}"
                        f"{did_you_mean(spec, shipped)}")


def load_scenario(spec: str | Path, case: str | int | None = None, initial: str | None = None) -> Scenario:
    """Read, validate and resolve a scenario.

    Args:
        spec: A TOML path or a shipped scenario name.
        case: Which ``[cases.N]`` to use (default: ``scenario.default_case``).
        initial: Override of ``initial.mode`` (``"ik"``, ``"paper"``, ``"q"``).

    Raises:
        ScenarioError: For any invalid content (one line, naming file and key).
    """
    path = resolve_scenario_path(spec)
    if not path.exists():
        raise ScenarioError(f"{path}: scenario file not found")
    if not path.is_file():
        raise ScenarioError(f"{path}: not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{path}: {size} bytes, more than the {MAX_SCENARIO_BYTES} a scenario file may have")
        raw = tomllib.loads(path.read_bytes().decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    except RecursionError:
        raise ScenarioError(f"{path}: invalid TOML: nested too deeply") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return scenario_from_dict(raw, source=path, case=case, initial=initial)
