"""The one reader of a TOML table: typed getters that name the table and the key in every error.

Scenario files (:mod:`cooppin.scenario.load`) and study specs (:mod:`cooppin.study`)
read every table through :class:`TableReader`. Each problem is one
:class:`~cooppin.errors.ScenarioError` line naming the table (``[payload]``,
``[[arms]] #2``, ``[study]``; the caller puts the file in front) and the key.

Unknown keys are refused either way a table is read: when its keys are declared
up front (``known``), at once, listing them all; otherwise by
:meth:`TableReader.done`, listing the keys asked for.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from cooppin.errors import ScenarioError, name_list
from cooppin.suggest import closest, did_you_mean, suggestions


def is_number(value: Any) -> bool:
    """True for an int or a float (a TOML boolean is not a number).

    Args:
        value: The value read.
    """
    return not isinstance(value, bool) and isinstance(value, (int, float))


def shown(value: Any) -> str:
    """``repr(value)``, cut to 80 characters, for an error message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _g(x: float | None) -> str:
    return "inf" if x is None else f"{x:g}"


class TableReader:
    """Take keys from one TOML table, checking their types; refuse the keys nobody asked for.

    Args:
        where: The table's name in errors (``"[payload]"``, ``"[[vary]] #1"``).
        table: The parsed table (anything else is refused).
        known: Every key the table may hold, when they are declared up front (others are refused
            at once); None to refuse, at :meth:`done`, the keys that no getter asked for.

    Raises:
        ScenarioError: If ``table`` is not a table, or holds a key outside ``known``.
    """

    def __init__(self, where: str, table: object, known: Sequence[str] | None = None):
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
        self.where = where
        self.data = dict(table)
        #: The keys declared or asked for so far, in that order (listed when an unknown key is refused).
        self.known: list[str] = [] if known is None else list(known)
        if known is not None:
            unknown = sorted(set(map(str, self.data)) - set(self.known))
            if unknown:
                raise ScenarioError(f"{where}: unknown key(s) {name_list(unknown)}"
                                    f"{suggestions(unknown, self.known)}; known keys: {', '.join(self.known)}")

    def __contains__(self, key: object) -> bool:
        return key in self.data

    def value(self, key: str, required: bool = False, default: Any = None) -> Any:
        """The value of ``key`` as it is, unchecked (``default`` when absent and not ``required``)."""
        if key not in self.known:
            self.known.append(key)
        if key not in self.data:
            if required:
                near = [k for k in map(str, self.data) if k not in self.known and closest(k, [key]) == key]
                typo = f"; {near[0]!r} is not a key: did you mean {key!r}?" if near else ""
                raise ScenarioError(f"{self.where}: missing key {key!r}{typo}")
            return default
        return self.data[key]

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = None, required: bool = False) -> Any:
        """The value of ``key``, of type ``kind`` (``default`` when absent and not ``required``).

        A boolean is refused unless ``kind`` names ``bool``.
        """
        if key not in self.data:
            return self.value(key, required, default)
        value = self.value(key)
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if (isinstance(value, bool) and bool not in kinds) or not isinstance(value, kind):
            raise ScenarioError(f"{self.where}.{key} has the wrong type: {value!r}")
        return value

    def string(self, key: str, required: bool = True, default: str | None = None,
               choices: Sequence[str] | None = None) -> Any:
        """A printable string of at most 4096 characters, one of ``choices`` when given.

        Args:
            key: The key.
            required: Refuse a table without it.
            default: The value when it is absent.
            choices: The values it may take (None: any).
        """
        value = self.value(key, required, default)
        if value is None:
            return None
        if not isinstance(value, str):
            raise ScenarioError(f"{self.where}.{key} must be a string, got {shown(value)}")
        if choices is not None and value not in choices:
            raise ScenarioError(f"{self.where}.{key} = {value!r}; choose one of: {', '.join(map(str, choices))}"
                                f"{did_you_mean(value, choices)}")
        if len(value) > 4096 or any(ord(c) < 32 or ord(c) == 127 for c in value):
            raise ScenarioError(f"{self.where}.{key} must be a printable string of at most 4096 characters")
        return value

    def number(self, key: str, default: float | None = None, required: bool = False, positive: bool = False,
               lo: float | None = None, hi: float | None = None) -> Any:
        """A finite number as a float (> 0 with ``positive``, within [``lo``, ``hi``] when given), or ``default``.

        Args:
            key: The key.
            default: The value when it is absent.
            required: Refuse a table without it.
            positive: Refuse numbers <= 0.
            lo: Smallest value accepted (None: no bound).
            hi: Largest value accepted (None: no bound).
        """
        value = self.value(key, required, default)
        if value is None:
            return None
        if not is_number(value) or not math.isfinite(value):
            raise ScenarioError(f"{self.where}.{key} must be a finite number, got {shown(value)}")
        if positive and value <= 0:
            raise ScenarioError(f"{self.where}.{key} must be > 0, got {value!r}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            low = f"[{_g(lo)}" if lo is not None else "(0" if positive else "(-inf"
            raise ScenarioError(f"{self.where}.{key} = {value!r} is out of range {low}, {_g(hi)}]")
        return float(value)

    def vector(self, key: str, size: int | tuple[int, ...] | None, required: bool = True, default: Any = None,
               limit: float | None = None, positive: bool = False) -> Any:
        """A list of finite numbers as a tuple of floats, of ``size`` (or one of the sizes) when given.

        Each number within +-``limit`` when given, and > 0 with ``positive``.

        Args:
            key: The key.
            size: Its length, or the lengths it may have (None: any).
            required: Refuse a table without it.
            default: The value when it is absent.
            limit: Largest magnitude of a number (None: any).
            positive: Refuse numbers <= 0.
        """
        value = self.value(key, required, default)
        if value is None:
            return None
        sizes = (size,) if isinstance(size, int) else size
        if not isinstance(value, list) or (sizes is not None and len(value) not in sizes):
            want = "" if sizes is None else f" of {' or '.join(map(str, sizes))} numbers"
            raise ScenarioError(f"{self.where}.{key} must be a list{want}, got {shown(value)}")
        out = []
        for v in value:
            if not is_number(v) or not math.isfinite(v):
                raise ScenarioError(f"{self.where}.{key} must hold finite numbers, got {shown(value)}")
            if limit is not None and abs(v) > limit:
                raise ScenarioError(f"{self.where}.{key} holds {v!r}, out of range (|value| <= {limit:g})")
            if positive and v <= 0:
                raise ScenarioError(f"{self.where}.{key} must hold numbers > 0, got {shown(value)}")
            out.append(float(v))
        return tuple(out)

    def table(self, key: str, required: bool = True) -> Any:
        """The value of ``key``, unchecked (a nested table for the caller to read), or None when absent.

        Args:
            key: The key.
            required: Refuse a table without it.
        """
        return self.value(key, required)

    def done(self) -> None:
        """Refuse the keys that no getter asked for (one error listing them and the known keys).

        Raises:
            ScenarioError: If the table holds such keys.
        """
        unknown = sorted(str(k) for k in self.data if k not in self.known)
        if unknown:
            raise ScenarioError(f"{self.where}: unknown key(s) {name_list(sorted(map(str, unknown)))}"
                                f"{suggestions(unknown, self.known)}; known keys: {', '.join(self.known)}")
