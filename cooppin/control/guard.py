"""Guards around a user's controller: its ``law`` and ``state_derivative`` checked, its failures named.

A controller that is not cooppin's own (a class from a file, a module, an entry point or a
script) is called through a :class:`LawGuard`. What it returns is checked at every call: a
:class:`~cooppin.signals.ControlLaw` (not a bare array), real numbers, finite, of the
shapes the loop needs (N joint torques, an N x mn force gain, the controller's state
rate). A bad value stops the run with one line naming the class, the file and line of its
``law``, the expected and actual shapes and the time. An exception raised inside it stops
the run as a :class:`~cooppin.errors.ControllerError` that keeps the user's own traceback
frames, and only those (:func:`user_traceback`): not cooppin's, numpy's or the integrator's.

The same frames are kept when a controller's ``__init__`` or its file fails
(:func:`plugin_error`). cooppin's own controllers are tested and not guarded: a failure in
them is a bug and shows its whole traceback.
"""

from __future__ import annotations

import inspect
import os
import sysconfig
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.control.base import Controller
from cooppin.errors import ControllerError, CoopPinError, InputError, PluginError
from cooppin.signals import ControlLaw, Measurement, Reference

#: Folders whose frames are never the user's: cooppin itself, the standard library and installed packages.
_NOT_USER = tuple(
    {str(Path(__file__).resolve().parents[1])}
    | {str(Path(p).resolve()) for k, p in sysconfig.get_paths().items() if k in ("stdlib", "platstdlib", "purelib",
                                                                                "platlib")}
)


def is_user_class(cls: type) -> bool:
    """True for a controller class that is not one of cooppin's own (those are tested, and not guarded)."""
    module = getattr(cls, "__module__", "") or ""
    return not (module == "cooppin" or module.startswith("cooppin."))


def _shown_path(path: str) -> str:
    """``path`` relative to the working folder when it is inside it, else as it is."""
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive (Windows)
        return path
    return path if rel.startswith("..") else rel


def source_site(function: Callable[..., Any]) -> str:
    """``file.py:line`` where ``function`` is defined ("unknown place" when Python cannot tell)."""
    function = inspect.unwrap(function)
    try:
        path = inspect.getsourcefile(function) or inspect.getfile(function)
        line = inspect.getsourcelines(function)[1]
    except (TypeError, OSError):
        return "unknown place"
    return f"{_shown_path(path)}:{line}"


def _is_user_frame(filename: str, also: tuple[str, ...]) -> bool:
    if filename.startswith("<") and not filename.startswith("<string"):
        return False  # <frozen importlib._bootstrap> and the like
    path = str(Path(filename).resolve()) if not filename.startswith("<") else filename
    if path in also:
        return True
    return not any(path == root or path.startswith(root + os.sep) for root in _NOT_USER)


def user_traceback(exc: BaseException, also: tuple[str, ...] = ()) -> str:
    """The traceback of ``exc`` cut to the user's frames (files outside cooppin, the stdlib and installed packages).

    ``also`` names files that count as the user's wherever they are (a controller installed as a package).
    """
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if _is_user_frame(f.filename, also)]
    if not frames:
        return ""
    lines = ["Traceback (most recent call last), your code's frames only:\n", *traceback.format_list(frames),
             *traceback.format_exception_only(type(exc), exc)]
    return "".join(lines).rstrip("\n")


def _class_file(cls: type) -> tuple[str, ...]:
    try:
        return (str(Path(inspect.getfile(cls)).resolve()),)
    except (TypeError, OSError):
        return ()


def plugin_error(what: str, exc: BaseException, cls: type | None = None) -> PluginError:
    """A :class:`~cooppin.errors.PluginError` for ``exc``, raised by the user's code while doing ``what``.

    Its message names the place the exception was raised in the user's code (file:line), and it
    keeps the user's frames of the traceback.
    """
    also = _class_file(cls) if cls is not None else ()
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if _is_user_frame(f.filename, also)]
    if isinstance(exc, SyntaxError) and exc.filename:
        place = f" ({_shown_path(exc.filename)}:{exc.lineno})"
    else:
        place = f" ({_shown_path(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    return PluginError(f"{what} failed{place}: {type(exc).__name__}: {exc}", user_traceback(exc, also))


def _time(ref: Reference) -> str:
    t = np.ravel(np.asarray(getattr(ref, "t", np.nan), dtype=float))
    if t.size == 0:
        return "t = ?"
    if t.size == 1 or np.all(t == t[0]):
        return f"t = {t[0]:.6g} s"
    return f"t = {t.min():.6g} to {t.max():.6g} s (a batch of {t.size} states)"


class LawGuard:
    """A user's controller, called and checked (explained at the top of ``cooppin/control/guard.py``).

    Args:
        controller: The controller.
        N: Joints of the system (the length of tau).
        mn: Grasp-wrench coordinates (the columns of the force gain).
    """

    def __init__(self, controller: Controller, N: int, mn: int) -> None:
        self.controller = controller
        self.N, self.mn = N, mn
        cls = type(controller)
        self._label = f"{cls.__name__}" + (f" ({controller.label()!r})" if controller.label() != cls.__name__ else "")
        self._law_site = source_site(cls.law)
        self._files = _class_file(cls)

    def _name(self, method: str) -> str:
        site = self._law_site if method == "law" else source_site(getattr(type(self.controller), method))
        return f"controller {self._label}, {method} at {site}"

    def _raised(self, method: str, exc: Exception, ref: Reference, batch: tuple[int, ...]) -> ControllerError:
        hint = f" (it was given a batch of {batch[0]} states: supports_batch = True)" if batch else ""
        return ControllerError(f"{self._name(method)}: raised {type(exc).__name__} at {_time(ref)}{hint}: {exc}",
                               user_traceback(exc, self._files))

    def _checked(self, method: str, what: str, value: Any, shapes: tuple[tuple[int, ...], ...],
                 ref: Reference) -> np.ndarray:
        """``value`` as a float array of one of ``shapes``, finite; else the one-line error."""
        try:
            arr = np.asarray(value)
        except Exception:  # noqa: BLE001 - anything numpy cannot take is refused alike
            arr = np.asarray(None, dtype=object)
        if arr.dtype.kind not in "fiu":
            raise ControllerError(f"{self._name(method)}: {what} must hold real numbers, got {type(value).__name__} "
                                  f"of dtype {arr.dtype} at {_time(ref)}")
        if arr.shape not in shapes:
            raise ControllerError(f"{self._name(method)}: {what} has shape {arr.shape}, expected {shapes[0]} "
                                  f"at {_time(ref)}")
        arr = arr.astype(float, copy=False)
        if not np.all(np.isfinite(arr)):
            raise ControllerError(f"{self._name(method)}: {what} is not finite "
                                  f"({int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))} of {arr.size} "
                                  f"values) at {_time(ref)}")
        return arr

    def law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """The controller's :meth:`~cooppin.control.Controller.law` at ``meas``, ``ref``, ``z``, its output checked."""
        batch = tuple(np.shape(z)[:-1])
        try:
            out = self.controller.law(meas, ref, z)
        except (CoopPinError, KeyboardInterrupt) as exc:
            if isinstance(exc, InputError):  # a value of the user's refused by cooppin's helpers, at run time
                raise self._raised("law", exc, ref, batch) from exc
            raise
        except Exception as exc:
            raise self._raised("law", exc, ref, batch) from exc
        if not isinstance(out, ControlLaw):
            raise ControllerError(f"{self._name('law')}: returned {type(out).__name__}, not a ControlLaw, at "
                                  f"{_time(ref)}; return ControlLaw(tau_free=tau), or self.object_law(...)")
        N, mn = self.N, self.mn
        tau = self._checked("law", "tau_free", out.tau_free, (batch + (N,),), ref)
        gain = out.force_gain
        if gain is not None:
            gain = self._checked("law", "force_gain", gain, (batch + (N, mn), (N, mn)), ref)
        rate = out.state_rate
        if rate is not None:
            rate = self._checked("law", "state_rate", rate, (batch + (self.controller.state_dim,),), ref)
        return ControlLaw(tau, gain, rate)

    def torque_law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """:meth:`law` at ``meas``, ``ref``, ``z``, checked, with the null-space term.

        As :meth:`~cooppin.control.Controller.torque_law`.
        """
        return self.controller.with_null_space(self.law(meas, ref, z), meas)

    def state_derivative(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray) -> np.ndarray:
        """The controller's :meth:`~cooppin.control.Controller.state_derivative`, its output checked.

        At ``meas``, ``ref``, ``z`` and the measured grasp wrenches ``F_e``.
        """
        batch = tuple(np.shape(z)[:-1])
        try:
            out = self.controller.state_derivative(meas, ref, z, F_e)
        except (CoopPinError, KeyboardInterrupt) as exc:
            if isinstance(exc, InputError):
                raise self._raised("state_derivative", exc, ref, batch) from exc
            raise
        except Exception as exc:
            raise self._raised("state_derivative", exc, ref, batch) from exc
        return self._checked("state_derivative", "dz/dt", out, (batch + (self.controller.state_dim,),), ref)
