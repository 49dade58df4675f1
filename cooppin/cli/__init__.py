"""Shared command-line plumbing: one-line errors and validated argument types.

Every entry point (``python -m cooppin ...``, ``scripts/*.py``) runs through
:func:`run`, which turns a :class:`~cooppin.errors.CoopPinError` into a single
line ``cooppin: error: <message>`` on stderr and the error's exit code, and
argparse errors into one line and exit code 2. A bare traceback reaches the
user only for a bug in cooppin itself.

While a command runs, what the libraries below cooppin print is kept from the
user: Python warnings (numpy's RuntimeWarnings, scipy's UserWarnings) and
library log records are collected, and whatever C++ code (Pinocchio, coal,
urdfdom) writes to file descriptor 2 goes to a scratch file, while cooppin's
own ``sys.stderr`` keeps writing to the terminal. Only after a bug (an
exception that is not a cooppin error) is that collected output shown, after
the traceback, to help find it. SIGTERM raises
:class:`~cooppin.errors.Terminated` (a ``KeyboardInterrupt``), so a terminated
run stops like an interrupted one: its samples kept, its record written, exit
code 143.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import math
import os
import re
import signal
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from types import FrameType
from typing import IO, NoReturn

from cooppin.errors import CoopPinError, Terminated

PROG = "cooppin"


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse API
        self.exit(2, f"{self.prog}: error: {one_line(message)}{_choice_hint(message)}\n")


_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")


def _choice_hint(message: str) -> str:
    """Argparse's "invalid choice" answered with the closest choice ("; did you mean 'cvode'?"), else ""."""
    from cooppin.suggest import did_you_mean

    match = _INVALID_CHOICE.search(message)
    if match is None:
        return ""
    choices = [c.strip().strip("'") for c in match.group(2).split(",")]
    return did_you_mean(match.group(1), choices)


def finite_float(text: str) -> float:
    """Argparse type: ``text`` as a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    """Argparse type: ``text`` as a finite float > 0."""
    value = finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def positive_int(text: str) -> int:
    """Argparse type: ``text`` as an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def float_list(values: Sequence[str]) -> list[float]:
    """Flatten ``["0.1,0.2", "0.3"]`` into finite floats (commas or spaces).

    Args:
        values: The option's values as typed.
    """
    out = []
    for item in values:
        for part in str(item).replace(",", " ").split():
            try:
                out.append(finite_float(part))
            except argparse.ArgumentTypeError as exc:
                raise CoopPinErrorFromArgs(str(exc)) from None
    return out


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """``--scenario`` and ``--case``, the options every scenario-driven command shares.

    Args:
        p: The command's parser, to which its options are added.
    """
    p.add_argument("--scenario", default="paper", metavar="FILE",
                   help="scenario TOML file or shipped name (default: paper)")
    p.add_argument("--case", default=None, help="case of the scenario (paper: 1 or 2; default 2)")


class CoopPinErrorFromArgs(CoopPinError):
    """A command-line value that argparse could not check by itself."""

    exit_code = 2


_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def one_line(message: object) -> str:
    """``message`` as one printable line: line breaks become spaces, other control characters escapes."""
    text = re.sub(r"\s*[\r\n]+\s*", " ", str(message)).strip()
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


class _Collected(logging.Handler):
    """Keeps the first library log records (shown only after a bug)."""

    LIMIT = 50

    def __init__(self) -> None:
        super().__init__(level=logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        if len(self.records) < self.LIMIT:
            self.records.append(record)


class _Quiet:
    """What the libraries print while a command runs, held back.

    Explained at the top of ``cooppin/cli/__init__.py``.
    """

    def __init__(self) -> None:
        self.warnings: list[warnings.WarningMessage] = []
        self.log = _Collected()
        self.sink: IO[bytes] | None = None  # the scratch file behind file descriptor 2, when it could be redirected

    @contextlib.contextmanager
    def active(self) -> Iterator[_Quiet]:
        root = logging.getLogger()
        root.addHandler(self.log)
        try:
            with warnings.catch_warnings(record=True) as caught, self._fd2():
                warnings.simplefilter("default")  # once per place: the list stays short
                self.warnings = caught
                yield self
        finally:
            root.removeHandler(self.log)

    @contextlib.contextmanager
    def _fd2(self) -> Iterator[None]:
        """Point file descriptor 2 at a scratch file; keep ``sys.stderr`` on the real one."""
        try:
            fd = sys.stderr.fileno()
        except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
            fd = -1
        if fd != 2:  # stderr is already redirected in-process (e.g. captured by a test): leave it
            yield
            return
        old = sys.stderr
        old.flush()
        saved = os.dup(2)
        self.sink = tempfile.TemporaryFile()
        os.dup2(self.sink.fileno(), 2)
        mine = os.fdopen(saved, "w", buffering=1, encoding=getattr(old, "encoding", None) or "utf-8",
                         errors="backslashreplace")
        sys.stderr = mine
        try:
            yield
        finally:
            with contextlib.suppress(Exception):
                mine.flush()
            os.dup2(saved, 2)
            sys.stderr = old
            with contextlib.suppress(Exception):
                mine.close()
            with contextlib.suppress(Exception):
                self.sink.close()

    def replay(self) -> None:
        """Show what was held back (after a bug, with its traceback)."""
        lines = [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}" for w in self.warnings]
        lines += [f"{r.name}: {r.levelname}: {r.getMessage()}" for r in self.log.records]
        if self.sink is not None:
            with contextlib.suppress(Exception):
                self.sink.seek(0)
                lines += self.sink.read(64 * 1024).decode("utf-8", "replace").splitlines()
        if lines:
            print("library output held back during the command:", *lines, sep="\n", file=sys.stderr)


#: Set when SIGTERM reached the running command (what caught the interrupt may have returned).
_terminated = {"seen": False}


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises :class:`~cooppin.errors.Terminated` while the command runs (main thread only)."""
    _terminated["seen"] = False

    def handler(signum: int, frame: FrameType | None) -> None:
        _terminated["seen"] = True
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError, AttributeError):  # not the main thread, or no SIGTERM here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None) -> int:
    """Call ``main(argv)``; map cooppin errors, Ctrl-C and SIGTERM to one line and an exit code."""
    quiet = _Quiet()
    with _sigterm_interrupts(), quiet.active():
        try:
            code = main(argv)
        except CoopPinError as exc:
            user_frames = getattr(exc, "user_traceback", "")
            if user_frames:  # an exception in the user's own code: their frames, then the one line
                print(user_frames, file=sys.stderr)
            print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
            return exc.exit_code
        except KeyboardInterrupt as exc:
            code = int(getattr(exc, "exit_code", 130))
            print(f"{PROG}: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}", file=sys.stderr)
            return code
        except BrokenPipeError:
            _silence_stdout()
            return 0
        except MemoryError:
            print(f"{PROG}: error: out of memory (an input asks for more than this machine has)", file=sys.stderr)
            return 2
        except SystemExit:
            raise
        except BaseException:
            import traceback

            traceback.print_exc(file=sys.stderr)
            quiet.replay()
            return 1
    code = 0 if code is None else int(code)
    if _terminated["seen"] and code == 0:  # e.g. a viewer that stops on an interrupt and returns
        print(f"{PROG}: terminated", file=sys.stderr)
        return Terminated.exit_code
    return code


def _silence_stdout() -> None:
    """After a closed pipe (``cooppin ... | head``), keep Python from complaining when it flushes stdout."""
    with contextlib.suppress(Exception):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
