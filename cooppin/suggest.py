"""'Did you mean' for a misspelt name: the closest of the names that exist (the standard library's difflib).

Every error that refuses an unknown name (a scenario key, a controller, a scenario, a robot,
an option's value) ends with :func:`did_you_mean`'s suggestion when one of the known names is
close enough.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from cooppin.errors import name_list

#: How close a known name must be to be suggested (difflib's ratio, 0 to 1).
CUTOFF = 0.6


def closest(word: object, choices: Iterable[object]) -> str | None:
    """The known name closest to ``word``, or None when none is close enough (or ``word`` is one of them).

    Args:
        word: The name as given (compared as text).
        choices: The names that exist.
    """
    names = [str(c) for c in choices]
    text = str(word)
    if text in names:
        return None
    match = difflib.get_close_matches(text, names, n=1, cutoff=CUTOFF)
    if not match:  # letters typed in another case ("NPID") count as close
        lowered = {n.lower(): n for n in names}
        match = difflib.get_close_matches(text.lower(), list(lowered), n=1, cutoff=CUTOFF)
        match = [lowered[m] for m in match]
    return match[0] if match else None


def did_you_mean(word: object, choices: Iterable[object]) -> str:
    """``"; did you mean 'mass'?"`` for the closest known name, or ``""``.

    Args:
        word: The name as given.
        choices: The names that exist (see :func:`closest`).
    """
    match = closest(word, choices)
    return "" if match is None else f"; did you mean {match!r}?"


def suggestions(words: Iterable[object], choices: Iterable[object]) -> str:
    """``" (did you mean 'mass'?)"`` for unknown ``words`` (each with its closest known name), or ``""``.

    Args:
        words: The unknown names as given.
        choices: The names that exist.
    """
    names = list(choices)
    pairs = [(str(w), closest(w, names)) for w in words]
    found = [f"{w!r} -> {m!r}" if len(pairs) > 1 else repr(m) for w, m in pairs if m is not None]
    return f" (did you mean {name_list(found)}?)" if found else ""  # bounded: thousands of typos stay one line
