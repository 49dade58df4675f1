"""Checks on a parsed ``summary.json``: each part a reader of the record uses, well formed.

Each failure is one :class:`~cooppin.errors.InputError` line naming the file and the key.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cooppin.errors import InputError


class SummaryChecks:
    """Checks on the parsed ``summary.json`` (each failure one line naming the file and the key).

    Args:
        path: The file (named in errors).
        data: Its parsed content (anything but a JSON object is refused).
    """

    def __init__(self, path: Path, data: object) -> None:
        self.path = path
        if not isinstance(data, dict):
            raise InputError(f"{path}: not a run summary (a JSON object), got {type(data).__name__}")
        self.data = data

    def fail(self, key: str, what: str, value: object) -> InputError:
        """The error for ``key``, which must be ``what`` and is ``value``.

        Args:
            key: The dotted key (``"system.arms[0].joints"``).
            what: What it must be.
            value: What it is (shown cut to 80 characters).
        """
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        return InputError(f"{self.path}: {key} must be {what}, got {shown}")

    def get(self, table: object, key: str, where: str) -> Any:
        """``table[key]``, refused when ``table`` is no table or lacks ``key``.

        Args:
            table: A table of the summary.
            key: The key.
            where: The table's dotted prefix (``"system."``).
        """
        if not isinstance(table, dict) or key not in table:
            raise InputError(f"{self.path}: {where}{key} is missing (not a complete cooppin run summary)")
        return table[key]

    def number(self, table: object, key: str, where: str, positive: bool = False,
               optional: bool = False) -> float | None:
        """A finite number (> 0 with ``positive``; None allowed with ``optional``) as a float.

        Args:
            table: A table of the summary.
            key: The key.
            where: The table's dotted prefix.
            positive: Refuse numbers <= 0.
            optional: Accept null (returned as None).
        """
        v = self.get(table, key, where)
        if v is None and optional:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
            raise self.fail(where + key, "a finite number" + (" > 0" if positive else ""), v)
        return float(v)

    def vector(self, table: object, key: str, where: str, size: int | None = None) -> list[float]:
        """A list of finite numbers (of ``size`` when given).

        Args:
            table: A table of the summary.
            key: The key.
            where: The table's dotted prefix.
            size: The length it must have (None: any).
        """
        v = self.get(table, key, where)
        if (not isinstance(v, list) or (size is not None and len(v) != size)
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)):
            want = "a list of finite numbers" if size is None else f"a list of {size} finite numbers"
            raise self.fail(where + key, want, v)
        return v

    def string(self, table: object, key: str, where: str) -> str:
        """A non-empty string.

        Args:
            table: A table of the summary.
            key: The key.
            where: The table's dotted prefix.
        """
        v = self.get(table, key, where)
        if not isinstance(v, str) or not v:
            raise self.fail(where + key, "a non-empty string", v)
        return v

    def layout(self) -> tuple[int, tuple[int, ...]]:
        """(n, dofs): what the CSV's columns follow (see also :meth:`measured`)."""
        d = self.data
        layout = self.get(d, "layout", "")
        n = self.get(layout, "n", "layout.")
        dofs = self.get(layout, "dofs", "layout.")
        if isinstance(n, bool) or not isinstance(n, int) or n not in (3, 6):
            raise self.fail("layout.n", "3 (planar) or 6 (spatial)", n)
        if (not isinstance(dofs, list) or not dofs or len(dofs) > 64
                or any(isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64 for k in dofs)):
            raise self.fail("layout.dofs", "a list of joint counts (1 to 64 arms)", dofs)
        return n, tuple(dofs)

    def measured(self) -> bool:
        """``layout.measured``: the CSV also holds what a sampled controller saw (absent: False)."""
        value = self.data["layout"].get("measured", False)
        if not isinstance(value, bool):
            raise self.fail("layout.measured", "true or false", value)
        return value

    def check(self, n: int, dofs: tuple[int, ...]) -> int:
        """The sample count, once every part the record's readers use is well formed.

        Args:
            n: The task dimension (:meth:`layout`).
            dofs: Joints per arm (:meth:`layout`).
        """
        d = self.data
        self.string(d, "status", "")
        samples = self.get(d, "samples", "")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
            raise self.fail("samples", "a count >= 0", samples)
        metrics = self.get(d, "metrics", "")
        for key in ("ISE", "IAE", "ITAE"):
            self.number(metrics, key, "metrics.", optional=True)
        sha = d.get("timeseries_sha256")
        if sha is not None and not (isinstance(sha, str) and len(sha) == 64):
            raise self.fail("timeseries_sha256", "a SHA-256 in hex", sha)
        system = self.get(d, "system", "")
        task = self.get(system, "task", "system.")
        if task not in ("planar", "spatial") or (task == "planar") != (n == 3):
            raise self.fail("system.task", f"the task of layout.n = {n}", task)
        self.vector(system, "gravity", "system.", 3)
        payload = self.get(system, "payload", "system.")
        self.number(payload, "mass", "system.payload.", positive=True)
        inertia = self.get(payload, "inertia", "system.payload.")
        flat = inertia if not isinstance(inertia, list) else [x for row in inertia for x in
                                                               (row if isinstance(row, list) else [row])]
        flat = flat if isinstance(flat, list) else [flat]
        if (not flat or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
                            for x in flat) or len(flat) not in ((1,) if task == "planar" else (3, 9))):
            raise self.fail("system.payload.inertia", "the payload's inertia (finite numbers)", inertia)
        arms = self.get(system, "arms", "system.")
        if not isinstance(arms, list) or len(arms) != len(dofs):
            raise self.fail("system.arms", f"a list of {len(dofs)} arms (layout.dofs)", arms)
        for k, (arm, dof) in enumerate(zip(arms, dofs)):
            where = f"system.arms[{k}]."
            if not isinstance(arm, dict):
                raise self.fail(where[:-1], "a table", arm)
            for key in ("name", "urdf", "urdf_sha256", "ee_frame"):
                self.string(arm, key, where)
            for key in ("base_xyz", "base_rpy", "grasp_xyz", "grasp_rpy"):
                self.vector(arm, key, where, 3)
            for key in ("link_mass_scale", "link_inertia_scale", "link_com_scale"):
                self.number(arm, key, where, positive=True)
            joints = self.get(arm, "joints", where)
            if not isinstance(joints, list) or len(joints) != dof or not all(isinstance(j, str) and j for j in joints):
                raise self.fail(where + "joints", f"{dof} joint names (layout.dofs)", joints)
        return samples
