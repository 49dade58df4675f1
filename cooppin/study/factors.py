"""The factors of a study: ``[[vary]]`` tables checked against the base scenario.

A factor names one or more dotted keys (all set to the same drawn value), a
grid of ``values`` or a distribution (``uniform`` and ``loguniform`` on
[low, high], ``normal`` with ``mean`` and ``std``, optionally truncated to
[low, high]), what it perturbs (``target``: ``"plant"``, the plant only, or
``"both"``, the controllers' nominal model too) and how (``mode``: ``"set"``
replaces the base value, ``"scale"`` multiplies it, elementwise for lists).

A ``*`` in a key stands for every arm or table entry *that has the rest of the
key* (:func:`expand_key`): ``controllers.*.kp`` names the linear and
nonlinear PID's kp and not the CNN, which has none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cooppin.errors import ScenarioError
from cooppin.scenario import get_path
from cooppin.scenario.table import TableReader

#: Distributions of a factor.
DISTRIBUTIONS = ("uniform", "loguniform", "normal")
#: What a factor perturbs.
TARGETS = ("plant", "both")
#: How a factor's value is applied.
MODES = ("set", "scale")

_VARY_KEYS = ("name", "key", "keys", "values", "distribution", "low", "high", "mean", "std", "target", "mode")


@dataclass(frozen=True)
class Factor:
    """One ``[[vary]]`` table, checked against the base scenario.

    Attributes:
        name: Column name in the results table.
        keys: The keys as written (may hold ``*``).
        expanded: The concrete keys they address in the base scenario.
        target: ``"plant"`` (the plant only) or ``"both"`` (controllers' model too).
        mode: ``"set"`` (replace) or ``"scale"`` (multiply the base value).
        values: Grid values, or None for a distribution.
        distribution: ``uniform``, ``loguniform`` or ``normal`` (None for a grid).
        low, high: Bounds (uniform, loguniform; optional truncation of a normal).
        mean, std: Of a normal.
        nominal: Concrete key -> the base scenario's value there.
    """

    name: str
    keys: tuple[str, ...]
    expanded: tuple[str, ...]
    target: str
    mode: str
    values: tuple[Any, ...] | None = None
    distribution: str | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    nominal: dict[str, Any] = field(default_factory=dict)

    @property
    def numeric(self) -> bool:
        """True when every value of the factor is a plain number (a float column)."""
        if self.values is None:
            return True
        return all(_is_number(v) for v in self.values)

    @property
    def logarithmic(self) -> bool:
        """True when the factor is best shown on a log axis."""
        if self.distribution == "loguniform":
            return True
        if self.values is not None and self.numeric and all(v > 0 for v in self.values):
            return bool(max(self.values) / min(self.values) >= 20)
        return False

    def assignments(self, value: Any) -> dict[str, Any]:
        """Concrete key -> what to set there for the drawn ``value``."""
        if self.mode == "set":
            return {k: value for k in self.expanded}
        return {k: _scaled(self.nominal[k], float(value)) for k in self.expanded}

    def nominal_value(self) -> float | None:
        """The factor value that leaves the base scenario as it is (1 for a scale), if it has one."""
        if self.mode == "scale":
            return 1.0
        values = {repr(v) for v in self.nominal.values()}
        v = next(iter(self.nominal.values()))
        return float(v) if len(values) == 1 and _is_number(v) else None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (for ``study.json`` and the report)."""
        return {"name": self.name, "keys": list(self.keys), "expanded": list(self.expanded), "target": self.target,
                "mode": self.mode, "values": None if self.values is None else list(self.values),
                "distribution": self.distribution, "low": self.low, "high": self.high, "mean": self.mean,
                "std": self.std, "nominal": self.nominal, "logarithmic": self.logarithmic,
                "nominal_value": self.nominal_value(), "numeric": self.numeric}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _scaled(value: Any, factor: float) -> Any:
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return float(value) * factor


def _scalable(value: Any) -> bool:
    if isinstance(value, list):
        return bool(value) and all(_scalable(v) for v in value)
    return _is_number(value)


def expand_key(raw: dict[str, Any], key: str) -> list[str]:
    """The concrete keys ``key`` addresses in a scenario's dictionary form.

    A ``*`` matches every arm (``1``, ``2``, ...) or table entry that has the
    rest of the key; a key without ``*`` must exist as written.

    Args:
        raw: The scenario's dictionary form.
        key: A dotted key, which may hold ``*``.

    Raises:
        ScenarioError: When nothing matches (the message names the key).
    """
    parts = key.split(".")
    if "*" not in parts:
        get_path(raw, key)
        return [key]
    candidates: list[tuple[list[str], Any]] = [([], raw)]
    for part in parts:
        nxt = []
        for prefix, node in candidates:
            if part == "*" and isinstance(node, list):
                nxt += [([*prefix, str(i + 1)], v) for i, v in enumerate(node)]
            elif part == "*" and isinstance(node, dict):
                nxt += [([*prefix, str(k)], v) for k, v in node.items()]
            elif isinstance(node, dict) and part in node:
                nxt.append(([*prefix, part], node[part]))
            elif isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):
                nxt.append(([*prefix, part], node[int(part) - 1]))
        candidates = nxt
    found = [".".join(prefix) for prefix, _ in candidates]
    if not found:
        get_path(raw, key)  # raises, naming what is missing
        raise ScenarioError(f"{key}: matches nothing")
    return found


def read_factor(k: int, table: Any, raw: dict[str, Any], truth_prefixes: tuple[str, ...]) -> Factor:
    """The ``k``-th ``[[vary]]`` table, validated against the base scenario's dictionary form ``raw``.

    Args:
        k: The table's number (1-based), for messages.
        table: The ``[[vary]]`` table as read.
        raw: The base scenario's dictionary form.
        truth_prefixes: The key prefixes the plant alone may differ in (``target = "plant"``).

    Raises:
        ScenarioError: An unknown or malformed key, or a dotted key the scenario does not have.
    """
    where = f"[[vary]] #{k}"
    vt = TableReader(where, table, _VARY_KEYS)
    if ("key" in table) == ("keys" in table):
        raise ScenarioError(f"{where}: give key = \"...\" or keys = [...] (one of them)")
    keys = vt.get("key", (str, list)) if "key" in table else vt.get("keys", list)
    keys = [keys] if isinstance(keys, str) else keys
    if not keys or not all(isinstance(x, str) and x for x in keys):
        raise ScenarioError(f"{where}: keys must be non-empty dotted keys, got {keys!r}")
    name = vt.get("name", str, keys[0])
    where = f"[[vary]] #{k} ({name})"
    expanded: list[str] = []
    for key in keys:
        try:
            expanded += [e for e in expand_key(raw, key) if e not in expanded]
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    physical = [key.startswith(truth_prefixes) for key in expanded]
    target = vt.get("target", str, "plant" if all(physical) else "both")
    if target not in TARGETS:
        raise ScenarioError(f"{where}.target = {target!r}; choose one of: {', '.join(TARGETS)}")
    if target == "plant" and not all(physical):
        bad = next(key for key, p in zip(expanded, physical) if not p)
        raise ScenarioError(f"{where}: {bad} cannot be target = 'plant' (only {', '.join(truth_prefixes)}* can; "
                            "gains, disturbance and trajectory always perturb both)")
    mode = vt.get("mode", str, "set")
    if mode not in MODES:
        raise ScenarioError(f"{where}.mode = {mode!r}; choose one of: {', '.join(MODES)}")
    nominal = {key: get_path(raw, key)[0] for key in expanded}
    if mode == "scale":
        for key, value in nominal.items():
            if not _scalable(value):
                raise ScenarioError(f"{where}: mode = 'scale' needs a number or list of numbers at {key}, "
                                    f"which holds {value!r}")
    return Factor(name=name, keys=tuple(keys), expanded=tuple(expanded), target=target, mode=mode, nominal=nominal,
                  **_draws(where, vt, table, mode))


def _draws(where: str, vt: TableReader, table: Any, mode: str) -> dict[str, Any]:
    """How a factor is drawn: its grid ``values``, or its distribution's fields."""
    values = vt.get("values", list, None)
    distribution = vt.get("distribution", str, None)
    if (values is None) == (distribution is None):
        raise ScenarioError(f"{where}: give values = [...] (a grid) or a distribution (one of them)")
    if values is None:
        return _distribution(where, vt, distribution)
    if not values:
        raise ScenarioError(f"{where}.values must not be empty")
    if mode == "scale" and not all(_is_number(v) for v in values):
        raise ScenarioError(f"{where}.values: mode = 'scale' needs numbers, got {values!r}")
    for key in ("low", "high", "mean", "std"):
        if key in table:
            raise ScenarioError(f"{where}.{key}: a grid factor (values) takes no {key}")
    return {"values": tuple(values)}


def _distribution(where: str, vt: TableReader, distribution: str) -> dict[str, Any]:
    if distribution not in DISTRIBUTIONS:
        raise ScenarioError(f"{where}.distribution = {distribution!r}; choose one of: {', '.join(DISTRIBUTIONS)}")
    out: dict[str, Any] = {"distribution": distribution}
    low, high = vt.number("low"), vt.number("high")
    if distribution in ("uniform", "loguniform"):
        for key in ("mean", "std"):
            if key in vt:
                raise ScenarioError(f"{where}.{key}: distribution {distribution!r} takes low and high")
        if low is None or high is None or not low < high:
            raise ScenarioError(f"{where}: distribution {distribution!r} needs low < high, got low = {low}, "
                                f"high = {high}")
        if distribution == "loguniform" and low <= 0:
            raise ScenarioError(f"{where}.low: distribution 'loguniform' needs low > 0, got {low}")
    else:
        out["mean"] = vt.number("mean", required=True)
        out["std"] = vt.number("std", required=True, positive=True)
        if low is not None and high is not None and not low < high:
            raise ScenarioError(f"{where}: truncation bounds need low < high, got {low}, {high}")
    out["low"], out["high"] = low, high
    return out
