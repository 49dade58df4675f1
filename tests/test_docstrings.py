"""Every public argument of every public function, method and class is documented.

A name counts as documented when it appears as a word in the docstring that a reader of ``help()`` sees for
it: the function's own, any class's in the method resolution order that defines the same method (an override
of a seam method, such as ``Controller.law``, inherits its contract), and for ``__init__`` the class's. This
is what lets a new plant, task space or controller be written from the docstrings alone.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import cooppin


def _public_modules() -> list[str]:
    names = ["cooppin"]
    for info in pkgutil.walk_packages(cooppin.__path__, "cooppin."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return sorted(names)


MODULES = _public_modules()


def _documented(doc: str, name: str) -> bool:
    return re.search(rf"(?<![\w.]){re.escape(name)}\b", doc) is not None


def _docs_of_method(cls: type, name: str) -> str:
    docs = [inspect.getdoc(base.__dict__[name]) or "" for base in cls.__mro__ if name in base.__dict__
            and callable(base.__dict__[name]) or isinstance(base.__dict__.get(name), (classmethod, staticmethod))]
    return "\n".join(docs)


def _undocumented(func, doc: str, where: str) -> list[str]:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    missing = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if not _documented(doc, p.name):
            missing.append(f"{where}({p.name})")
    return missing


def _own(obj, module) -> bool:
    code = getattr(inspect.unwrap(obj), "__code__", None)
    return getattr(obj, "__module__", None) == module.__name__ and (code is None or "cooppin" in code.co_filename)


@pytest.mark.parametrize("name", MODULES)
def test_public_arguments_are_documented(name):
    module = importlib.import_module(name)
    missing: list[str] = []
    for attr, obj in vars(module).items():
        if attr.startswith("_") or not _own(obj, module):
            continue
        if inspect.isfunction(obj):
            missing += _undocumented(obj, inspect.getdoc(obj) or "", f"{attr}")
        elif inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if meth_name.startswith("_") and meth_name != "__init__":
                    continue
                func = meth.__func__ if isinstance(meth, (classmethod, staticmethod)) else meth
                if not inspect.isfunction(func) or "cooppin" not in func.__code__.co_filename:
                    continue
                doc = _docs_of_method(obj, meth_name)
                if meth_name == "__init__":
                    doc += "\n" + (inspect.getdoc(obj) or "")
                missing += _undocumented(func, doc, f"{attr}.{meth_name}")
    assert not missing, f"{name}: undocumented arguments: " + ", ".join(missing)
