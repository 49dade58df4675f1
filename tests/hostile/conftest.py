"""Helpers of the hostile-input tests: run the CLI as a user would, write scenario files, and
look at what a command left on disk.

Every case asserts the exit code, that exactly one line reached stderr (no traceback, no
library output before or instead of cooppin's line), and what is on disk afterwards.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
PAPER_TOML = REPO / "scenarios" / "paper.toml"
PAPER_URDF = REPO / "urdf" / "planar_3r.urdf"


def cli(*args: str, cwd: Path | None = None, timeout: float = 300.0, env: dict | None = None,
        preexec_fn=None) -> subprocess.CompletedProcess:
    """``python -m cooppin ARGS`` in a subprocess, as a user would run it."""
    full = dict(os.environ)
    full["PYTHONPATH"] = str(REPO) + os.pathsep + full.get("PYTHONPATH", "")
    full.update(env or {})
    return subprocess.run([sys.executable, "-m", "cooppin", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd or REPO, env=full, preexec_fn=preexec_fn)


#: cooppin's error line: ``cooppin: error: ...``, or argparse's ``cooppin simulate: error: ...``.
ERROR_LINE = re.compile(r"cooppin( [a-z-]+)?: error: ")


def one_line(proc: subprocess.CompletedProcess, code: int, *needles: str, prefix: str | None = None) -> str:
    """The command exited ``code`` with exactly one line on stderr, cooppin's own (an error line, or
    one starting with ``prefix``), naming ``needles``."""
    err = proc.stderr
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, f"{len(lines)} lines on stderr:\n{err}"
    assert lines[0].startswith(prefix) if prefix else ERROR_LINE.match(lines[0]), err
    assert proc.returncode == code, (proc.returncode, err)
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def refused(proc: subprocess.CompletedProcess, *needles: str, code: int = 2) -> str:
    """A refusal: exit ``code`` (2: a bad input), one line ``cooppin: error: ...``, nothing on stdout."""
    line = one_line(proc, code, *needles)
    assert proc.stdout == "", proc.stdout
    return line


# ------------------------------------------------------------------ scenario files
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {v!r}")


def toml_dumps(doc: dict) -> str:
    """A small TOML writer for scenario dictionaries (tables, arrays of tables, inline tables below)."""
    def is_tables(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)

    lines = [f"{json.dumps(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict) and not is_tables(v)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(str(kk))} = {_value(vv)}" for kk, vv in v.items()]
        elif is_tables(v):
            for item in v:
                lines.append(f"[[{json.dumps(k)}]]")
                lines += [f"{json.dumps(str(kk))} = {_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


_PAPER = tomllib.loads(PAPER_TOML.read_text())


def paper_dict() -> dict:
    """The paper scenario as a dictionary, to edit."""
    return copy.deepcopy(_PAPER)


def set_key(doc: dict, dotted: str, value) -> dict:
    """Set ``a.b.0.c`` (list items by index from 0) in ``doc``; ``DELETE`` removes the key."""
    parts = dotted.split(".")
    node = doc
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    last = int(parts[-1]) if isinstance(node, list) else parts[-1]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return doc


class _Delete:
    """The sentinel "remove this key", with a repr that is the same in every process: test ids
    built from it must not differ between pytest-xdist workers (an address would)."""

    def __repr__(self) -> str:
        return "DELETE"


DELETE = _Delete()


def write_scenario(folder: Path, edits: dict | None = None, name: str = "hostile.toml",
                   duration: float | None = 0.1) -> Path:
    """The paper scenario with ``edits`` (dotted key -> value) as a TOML file in ``folder``."""
    doc = paper_dict()
    if duration is not None:
        doc["simulation"]["duration"] = duration
    for key, value in (edits or {}).items():
        set_key(doc, key, value)
    path = folder / name
    path.write_text(toml_dumps(doc))
    return path


# ------------------------------------------------------------------ what is on disk
def snapshot(folder: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file below ``folder`` (folders as ``<dir>``)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = "<dir>" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def scratch_left(parent: Path) -> list[str]:
    """What a record writer may leave beside its target: lock files, scratch and old folders."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".") and
                  any(tag in p.name for tag in (".tmp-", ".old-", ".lock")))


@pytest.fixture(scope="session")
def short_record(tmp_path_factory) -> Path:
    """A 0.1 s run record of the paper scenario (linear PID), written once; copy it to damage it."""
    from cooppin.runner import RunOptions, simulate

    out = tmp_path_factory.mktemp("hostile-record") / "rec"
    simulate(RunOptions(controller="pid", duration=0.1), out=out, progress=False)
    return out


@pytest.fixture
def record_copy(short_record, tmp_path) -> Path:
    """A fresh copy of :func:`short_record` in this test's folder."""
    target = tmp_path / "rec"
    shutil.copytree(short_record, target)
    return target
