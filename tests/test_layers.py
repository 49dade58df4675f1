"""The package's shape as docs/design.md draws it: layers import downward, no import circles, lazy imports only
where they pay, and every function and module small enough to read.

Read from the source with :mod:`ast` (nothing is imported), so a test here fails the moment someone adds an
upward import, a circle held together by a function-level import, a 60-line function or a 500-line module.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

from tests.conftest import REPO

PACKAGE = REPO / "cooppin"

#: The layers from the bottom, as docs/design.md's table lists them. A module may import its own unit (the
#: sub-package or top-level module it belongs to) and any unit of a lower layer; units that share a layer do
#: not import each other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "version"),
    ("linalg", "suggest", "resources"),
    ("model",),
    ("record",),
    ("system",),
    ("signals",),
    ("plants", "control"),
    ("sim",),
    ("scenario",),
    ("theory",),
    ("viz",),
    ("runner",),
    ("plant_check", "gain_check", "peers"),
    ("reproduce", "study"),
    ("bench", "benchmark"),
    ("cli",),
    ("cooppin",),
    ("__main__",),
)
LEVEL = {unit: i for i, units in enumerate(LAYERS) for unit in units}

#: Where a function-level ``cooppin`` import is the design: the command table (a command's modules load when it
#: runs) and the facade's PEP 562 ``__getattr__``.
LAZY_ALLOWED_IN = ("cooppin.cli", "cooppin.__main__", "cooppin")
#: Units whose import pulls a heavy third-party library (matplotlib, meshcat, pyarrow, scipy.optimize,
#: SALib, dask, mujoco): a function-level import of them keeps ``import cooppin.runner`` and ``--help`` cheap.
HEAVY_UNITS = ("viz", "study", "theory", "peers", "bench", "benchmark", "reproduce")


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "cooppin"


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _resolve(module: str, path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, str, int]]:
    """(imported cooppin module, where: "top" | "typing" | "function", line) for each import in ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text())
    out: list[tuple[str, str, int]] = []

    def visit(nodes: list[ast.stmt], where: str) -> None:
        for node in nodes:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:  # ``from package import module`` imports the module
                    base = _resolve(module, path, node)
                    names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
                out.extend((n, where, node.lineno) for n in names if n == "cooppin" or n.startswith("cooppin."))
            elif isinstance(node, ast.If) and _is_type_checking(node):
                visit(node.body, "typing")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(node.body, "function")
            elif isinstance(node, ast.ClassDef):
                visit(node.body, where)
            else:
                for field in ("body", "orelse", "finalbody", "handlers"):
                    block = getattr(node, field, None)
                    if isinstance(block, list):
                        visit([n for n in block if isinstance(n, ast.stmt)] +
                              [s for h in block if isinstance(h, ast.ExceptHandler) for s in h.body], where)

    visit(tree.body, "top")
    return out


def test_every_module_belongs_to_a_layer():
    assert sorted({_unit(m) for m in MODULES} - set(LEVEL)) == []


def test_layers_import_only_lower_layers():
    """A layer imports its own unit or a lower layer's, at run time and for typing alike."""
    upward = []
    for module in MODULES:
        unit = _unit(module)
        for target, _, line in _imports(module):
            other = _unit(target)
            if other != unit and LEVEL[other] >= LEVEL[unit]:
                upward.append(f"{MODULES[module].relative_to(REPO)}:{line} imports {target} "
                              f"({other}, layer {LEVEL[other]} >= {LEVEL[unit]})")
    assert not upward, "\n".join(upward)


def test_function_level_imports_only_where_they_pay():
    lazy = []
    for module in MODULES:
        if module.startswith(LAZY_ALLOWED_IN[:2]) or module == "cooppin":
            continue
        for target, where, line in _imports(module):
            if where == "function" and _unit(target) not in HEAVY_UNITS:
                lazy.append(f"{MODULES[module].relative_to(REPO)}:{line} imports {target} in a function")
    assert not lazy, "\n".join(lazy)


def test_no_import_circles():
    """The module-level import graph (typing-only imports aside) has no cycle."""
    graph: dict[str, set[str]] = defaultdict(set)
    for module in MODULES:
        for target, where, _ in _imports(module):
            if where == "top":
                # ``from cooppin.x import y`` imports cooppin.x (y may be a module: count it when it is one)
                graph[module].add(target if target in MODULES else target.rsplit(".", 1)[0])
    state: dict[str, int] = {}
    cycles = []

    def dfs(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if nxt == node or nxt not in MODULES:
                continue
            if state.get(nxt) == 1:
                if not (nxt in stack and _is_parent_package(nxt, stack[-1])):
                    cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                dfs(nxt, stack + [nxt])
        state[node] = 2

    for module in sorted(MODULES):
        if module not in state:
            dfs(module, [module])
    assert not cycles, "\n".join(cycles)


def _is_parent_package(package: str, module: str) -> bool:
    """A package's ``__init__`` re-exporting its own modules is not a circle."""
    return module.startswith(package + ".")


#: The largest function and module the package keeps (issue 26: under 60 lines, under 500 lines).
MAX_FUNCTION_LINES = 59
MAX_MODULE_LINES = 499


@pytest.mark.parametrize("module", sorted(MODULES))
def test_functions_and_modules_are_small(module):
    path = MODULES[module]
    text = path.read_text()
    lines = len(text.splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(REPO)} has {lines} lines"
    long = [f"{node.name} (line {node.lineno}): {node.end_lineno - node.lineno + 1} lines"
            for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno is not None and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{path.relative_to(REPO)}: " + "; ".join(long)
