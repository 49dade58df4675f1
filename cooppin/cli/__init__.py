"""Shared command-line plumbing: one-line errors and validated argument types.

Every entry point (``python -m cooppin ...``, ``scripts/*.py``) runs through
:func:`run`, which turns a :class:`~cooppin.errors.CoopPinError` into a single
line ``cooppin: error: <message>`` on stderr and the error's exit code, and
argparse errors into one line and exit code 2. A bare traceback reaches the
user only for a bug in cooppin itself.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence

from cooppin.errors import CoopPinError

PROG = "cooppin"


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump) and exit code 2."""

    def error(self, message: str):  # noqa: D102 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def float_list(values: Sequence[str]) -> list[float]:
    """Flatten ``["0.1,0.2", "0.3"]`` into finite floats (commas or spaces)."""
    out = []
    for item in values:
        for part in str(item).replace(",", " ").split():
            try:
                out.append(finite_float(part))
            except argparse.ArgumentTypeError as exc:
                raise CoopPinErrorFromArgs(str(exc)) from None
    return out


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """``--scenario`` and ``--case``, the options every scenario-driven command shares."""
    p.add_argument("--scenario", default="paper", metavar="FILE",
                   help="scenario TOML file or shipped name (default: paper)")
    p.add_argument("--case", default=None, help="case of the scenario (paper: 1 or 2; default 2)")


class CoopPinErrorFromArgs(CoopPinError):
    """A command-line value that argparse could not check by itself."""

    exit_code = 2


def run(main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None) -> int:
    """Call ``main(argv)``; map cooppin errors and Ctrl-C to one line and an exit code."""
    try:
        code = main(argv)
    except CoopPinError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    return 0 if code is None else int(code)
