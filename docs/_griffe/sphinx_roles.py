"""Griffe extension for the docs build: show Sphinx cross-reference roles as code.

cooppin's docstrings are Google style and name other objects with Sphinx roles
(:class:`~cooppin.plants.Plant`, :func:`load_scenario`, :data:`METHODS`).
mkdocstrings would print those roles literally; this extension rewrites each one
into inline code the way Sphinx displays it: a leading ``~`` keeps only the last
dotted component, and functions and methods get ``()``. Only the rendered text
changes; nothing in the package is touched.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(class|func|meth|attr|data|mod|obj|exc|const):`([^`]+)`")


def _replace(match: re.Match) -> str:
    role, target = match.group(1), match.group(2).strip()
    if "<" in target and target.endswith(">"):  # :func:`title <target>`
        text = target[: target.index("<")].strip()
    else:
        text = target.lstrip("!")
        if text.startswith("~"):
            text = text[1:].rsplit(".", 1)[-1]
        if role in ("func", "meth") and not text.endswith(")"):
            text += "()"
    return f"`{text}`"


def rewrite(text: str) -> str:
    """``:role:`~a.b.C``` -> ```C``` (and ``:func:`f``` -> ```f()```)."""
    return _ROLE.sub(_replace, text)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring the docs render."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = rewrite(obj.docstring.value)
