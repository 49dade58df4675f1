"""Dotted keys into the dictionary form of a scenario: flatten a nested table, read and set what a key addresses.

A key addresses one value of the scenario's dictionary form
(:func:`~cooppin.scenario.spec.scenario_to_dict`, the layout of a scenario
TOML file): ``payload.mass``, ``arms.1.link_mass_scale`` (arms counted from 1),
``arms.*.link_inertia_scale`` (every arm), ``controllers.npid.k1``,
``disturbance.scale``, ``trajectory.amplitude``. Plain dictionaries only: applying
a set of overrides to a scenario is :func:`~cooppin.scenario.spec.apply_overrides`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from cooppin.errors import ScenarioError, name_list
from cooppin.suggest import did_you_mean


def flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"payload": {"mass": 1}}`` -> ``{"payload.mass": 1}`` (TOML's nested and quoted dotted keys alike).

    Args:
        table: A nested table.
        prefix: Put in front of every key (``"payload."`` below the top).
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _children(node: Any, part: str, key: str, create: bool) -> list[tuple[Any, Any]]:
    """(container, index) pairs that ``part`` names inside ``node``."""
    if isinstance(node, list):
        if part == "*":
            return [(node, i) for i in range(len(node))]
        try:
            index = int(part)
        except ValueError:
            raise ScenarioError(f"{key}: {part!r} is not an index (1..{len(node)} or *)") from None
        if not 1 <= index <= len(node):
            raise ScenarioError(f"{key}: index {index} is out of range 1..{len(node)}")
        return [(node, index - 1)]
    if isinstance(node, dict):
        if part == "*":
            return [(node, k) for k in node]
        if part not in node and not create:
            known = name_list(node) or "none"
            raise ScenarioError(f"{key}: no key {part!r} here{did_you_mean(part, node)}; known: {known}")
        return [(node, part)]
    raise ScenarioError(f"{key}: {part!r} goes below a value, not a table")


def _resolve(raw: dict[str, Any], key: str, create: bool) -> list[tuple[Any, Any]]:
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise ScenarioError(f"{key!r} is not a dotted key")
    nodes: list[Any] = [raw]
    for depth, part in enumerate(parts[:-1]):
        nxt = []
        for node in nodes:
            for container, index in _children(node, part, key, create):
                if create and isinstance(container, dict) and index not in container:
                    container[index] = {}
                nxt.append(container[index])
        nodes = nxt
        if not nodes:
            raise ScenarioError(f"{key}: {'.'.join(parts[: depth + 1])} matches nothing")
    return [pair for node in nodes for pair in _children(node, parts[-1], key, create)]


def get_path(raw: dict[str, Any], key: str) -> list[Any]:
    """Every value ``key`` addresses in the dictionary form (one, or one per ``*`` match).

    Args:
        raw: The dictionary form of a scenario.
        key: The dotted key.
    """
    return [container[index] for container, index in _resolve(raw, key, create=False)]


def set_path(raw: dict[str, Any], key: str, value: Any) -> None:
    """Set what ``key`` addresses (in place).

    Missing tables on the way are created, so that the reader can name an unknown key with the
    keys it knows.

    Args:
        raw: The dictionary form of a scenario (changed in place).
        key: The dotted key.
        value: The value to set.
    """
    for container, index in _resolve(raw, key, create=True):
        container[index] = value
