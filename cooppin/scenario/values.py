"""The checks every scenario table shares: the ranges of physical values, finite numbers, angles in radians.

The readers of :mod:`.readers` check each value here, so that a limit is stated once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from cooppin.errors import ScenarioError
from cooppin.scenario.table import TableReader, is_number, shown

#: Ranges of the scenario's physical values (what a robot cell can hold; beyond them double
#: precision, IK and the integrators fail before any physics does). Lengths [m]:
MAX_LENGTH = 1e3
#: Angles [rad] (base_rpy, grasp_rpy) and joint positions (q0, q_seed) [rad or m].
MAX_ANGLE = 1e3
#: Largest |angle| of an orientation (base_rpy, grasp_rpy) [rad]: beyond a full turn, the number is
#: almost surely in degrees (180.0 for pi).
MAX_TURN = 2 * math.pi
#: Masses [kg] and inertias [kg m^2] of the payload.
MAX_MASS = 1e6
#: Largest null-space gain of a redundant arm (null_kp [N m/rad], null_kd [N m s/rad]).
MAX_NULL_GAIN = 1e6
#: |g_k| [m/s^2].
MAX_GRAVITY = 1e3
#: Link mass, inertia and centre-of-mass scales: [1 / MAX_SCALE, MAX_SCALE].
MAX_SCALE = 1e6
#: |F_Id| [N, N m].
MAX_WRENCH = 1e9
#: Simulated time [s] and log rate [Hz] (the memory the log takes is bounded when a run is prepared).
MAX_DURATION = 1e7
MAX_LOG_RATE = 1e7
#: Any number in the [trajectory] and [disturbance] tables.
MAX_TABLE_VALUE = 1e6
#: Any number in a [controllers.NAME] gain table.
MAX_GAIN = 1e12
#: Integrator tolerances: rtol in [MIN_RTOL, 1], atol in [MIN_ATOL, MAX_ATOL].
MIN_RTOL = 100 * 2.220446049250313e-16
MIN_ATOL = 1e-14
MAX_ATOL = 1e6
#: Arm names: the prefix of an arm's joints and frames (``name:joint``).
ARM_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,63}")



def check_values(where: str, value: Any, limit: float, allow_strings: bool = True) -> None:
    """Check that every number in ``value`` (a scalar, a list, nested lists) is finite and within +-``limit``.

    Strings are accepted only where allowed; booleans and tables never.

    Args:
        where: The key in errors (``"[controllers.pid].kp"``).
        value: The value read.
        limit: Largest magnitude accepted.
        allow_strings: Whether a string is accepted in place of a number.
    """
    if isinstance(value, list):
        for v in value:
            check_values(where, v, limit, allow_strings)
        return
    if isinstance(value, str):
        if not allow_strings:
            raise ScenarioError(f"{where} must be a number or a list of numbers, got {value!r}")
        return
    if not is_number(value):
        raise ScenarioError(f"{where} must be a number or a list of numbers, got {shown(value)}")
    if not math.isfinite(value):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    if abs(value) > limit:
        raise ScenarioError(f"{where} = {value!r} is out of range (|value| <= {limit:g})")


def radians(where: str, angles: Any) -> Any:
    """``angles`` [rad], refused beyond a full turn (:data:`MAX_TURN`): such a number is in degrees.

    Args:
        where: The key in errors.
        angles: The angles read [rad].
    """
    for a in angles:
        if abs(a) > MAX_TURN + 1e-9:
            raise ScenarioError(f"{where} holds {a:g}, more than a full turn (2 pi): radians expected "
                                f"({a:g} degrees is {math.radians(a):.6g} rad)")
    return angles


def joint_vector(table: TableReader, where: str, key: str, n: int, m: int) -> tuple[float, ...] | None:
    """Stacked joint positions [rad]: at least n per arm (the exact count is checked against the built arms).

    Args:
        table: The table holding them.
        where: The table's name in errors.
        key: Their key.
        n: The task dimension.
        m: The number of arms.
    """
    values: tuple[float, ...] | None = table.vector(key, None, required=False, limit=MAX_ANGLE)
    if values is not None and len(values) < n * m:
        raise ScenarioError(f"{where}.{key} has {len(values)} values; {m} arms in a {n}-D task have at least "
                            f"{n * m} joints in all")
    return values


def locked_joints(where: str, table: object) -> tuple[tuple[str, float], ...]:
    """A ``locked`` table (joint name -> position [rad or m]) as sorted pairs.

    Args:
        where: The key in errors.
        table: The parsed table, or None.
    """
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table of joint name = position, got {shown(table)}")
    out = []
    for name, value in table.items():
        if not is_number(value) or not abs(value) <= MAX_ANGLE:
            raise ScenarioError(f"{where}.{name} must be a finite position (|value| <= {MAX_ANGLE:g}), "
                                f"got {shown(value)}")
        out.append((str(name), float(value)))
    return tuple(sorted(out))


def relative_to(path: Path | None, text: str) -> str:
    """A relative file path in a scenario, taken relative to the scenario's folder.

    Args:
        path: The scenario file, or None (a path is kept as given).
        text: The path as the scenario writes it.
    """
    p = Path(text).expanduser()
    if path is None or p.is_absolute():
        return str(p) if text.startswith("~") else text
    return str((path.parent / p).resolve())


def looks_like_path(text: str) -> bool:
    """Whether a robot name is a file path (a URDF or XML suffix, or a folder separator).

    Args:
        text: The robot as the scenario names it.
    """
    return text.lower().endswith((".urdf", ".xml")) or "/" in text or "\\" in text


#: Most arms a scenario may hold.
MAX_ARMS = 64


def kind_table(where: str, table: Mapping[str, Any], build: Callable[[dict[str, Any]], object]) -> None:
    """Check a ``kind = ...`` table (trajectory, disturbance).

    The kind must be a string, every other value a finite number (or a list of them) in range;
    then the builder's own checks run, named ``where``.

    Args:
        where: The table's name in errors.
        table: The parsed table.
        build: Its builder (raises ScenarioError on what it refuses).
    """
    for key, value in table.items():
        if key == "kind":
            if not isinstance(value, str):
                raise ScenarioError(f"{where}.kind must be a string, got {shown(value)}")
            continue
        check_values(f"{where}.{key}", value, MAX_TABLE_VALUE, allow_strings=False)
    try:
        build(dict(table))
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
