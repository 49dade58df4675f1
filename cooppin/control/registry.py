"""The one controller registry: find a controller class by name, entry point or file.

Python, the command line (``--controller``), scenario files (``[simulation]
controller = ...``) and ``check-gains`` all resolve a controller here. A
controller is named by

- a registered name: the built-in ``pid`` (28), ``npid`` (63) and ``cnn`` (94), the classic
  baselines ``ct`` (object-space computed torque), ``impedance`` (Caccavale et al. 2008) and
  ``bonitz_hsia`` (Bonitz and Hsia 1996), and any class passed to :func:`register_controller`;
- an entry point of an installed package, in the group ``cooppin.controllers``
  (``[project.entry-points."cooppin.controllers"] mine = "pkg.module:Class"``);
- a file: ``path/to/file.py:ClassName``;
- a module: ``package.module:ClassName``;
- or, from Python, the class itself.

Its gains come from the scenario's ``[controllers.NAME]`` table, NAME being the
class's :meth:`~cooppin.control.base.Controller.label`.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from cooppin.control.base import Controller
from cooppin.control.guard import plugin_error
from cooppin.control.kinematics import Kinematics
from cooppin.errors import OptionError
from cooppin.suggest import did_you_mean
from cooppin.system.cooperative import CooperativeSystem

#: Entry-point group under which installed packages offer controllers.
ENTRY_POINT_GROUP = "cooppin.controllers"
#: The built-in controllers, "module:Class" (imported when first asked for: the CNN is large).
BUILTIN = {
    "pid": "cooppin.control.pid:PIDController",
    "npid": "cooppin.control.npid:NPIDController",
    "cnn": "cooppin.control.cnn:CNNController",
    "ct": "cooppin.control.ct:ComputedTorqueController",
    "impedance": "cooppin.control.impedance:ImpedanceController",
    "bonitz_hsia": "cooppin.control.bonitz_hsia:BonitzHsiaController",
}
_registered: dict[str, type[Controller]] = {}
_from_files: dict[tuple[str, float], ModuleType] = {}


def register_controller(cls: type[Controller], name: str | None = None) -> type[Controller]:
    """Make ``cls`` known by ``name`` (default: its label); usable as a class decorator."""
    _check_class(cls, repr(cls))
    _registered[name or cls.label()] = cls
    return cls


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def controller_names() -> list[str]:
    """Every controller known by name: built-in, registered, and from entry points."""
    names = list(BUILTIN)
    names += [n for n in _registered if n not in names]
    names += [n for n in _entry_points() if n not in names]
    return names


def _check_class(obj: object, spec: str) -> type[Controller]:
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        raise OptionError(f"controller {spec}: {obj!r} is not a subclass of cooppin.Controller")
    if getattr(obj, "__abstractmethods__", None):
        missing = ", ".join(sorted(obj.__abstractmethods__))
        raise OptionError(f"controller {spec}: {obj.__name__} does not define {missing}")
    return obj


def _load_file(path: Path, spec: str) -> ModuleType:
    """Import a controller file once per version of it (its own module name, kept in sys.modules)."""
    if not path.is_file():
        raise OptionError(f"controller {spec}: file {path} not found")
    resolved = path.resolve()
    key = (str(resolved), resolved.stat().st_mtime)
    if key in _from_files:
        return _from_files[key]
    digest = hashlib.sha1(str(resolved).encode()).hexdigest()[:10]
    name = f"cooppin_controller_{resolved.stem}_{digest}"
    module_spec = importlib.util.spec_from_file_location(name, resolved)
    if module_spec is None or module_spec.loader is None:
        raise OptionError(f"controller {spec}: {path} is not a Python file")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except Exception as exc:  # the user's file: any failure is reported in one line, with its own frames
        sys.modules.pop(name, None)
        raise plugin_error(f"controller {spec}: importing {path}", exc) from None
    _from_files[key] = module
    return module


def _from_target(target: str, spec: str) -> type[Controller]:
    """``file.py:Class`` or ``package.module:Class``."""
    where, _, attr = target.rpartition(":")
    if not where or not attr:
        raise OptionError(f"controller {spec}: write FILE.py:CLASS or MODULE:CLASS")
    if where.endswith(".py") or "/" in where or "\\" in where:
        module = _load_file(Path(where).expanduser(), spec)
    else:
        try:
            module = importlib.import_module(where)
        except Exception as exc:
            raise plugin_error(f"controller {spec}: importing {where}", exc) from None
    if not hasattr(module, attr):
        classes = [k for k, v in vars(module).items() if isinstance(v, type) and issubclass(v, Controller)]
        raise OptionError(f"controller {spec}: {where} has no {attr!r}{did_you_mean(attr, classes)}")
    return _check_class(getattr(module, attr), spec)


def controller_class(spec: str | type[Controller]) -> type[Controller]:
    """The controller class a name, entry point, ``file.py:Class`` or ``module:Class`` names.

    Args:
        spec: A registered or built-in name, an entry point's name, ``file.py:Class``,
            ``module:Class``, or the class itself.

    Raises:
        OptionError: Nothing by that name, or not a usable Controller subclass (one line).
    """
    if isinstance(spec, type):
        return _check_class(spec, spec.__name__)
    text = str(spec)
    if text in _registered:
        return _registered[text]
    if text in BUILTIN:
        return _from_target(BUILTIN[text], text)
    if ":" in text:
        return _from_target(text, text)
    entry = _entry_points().get(text)
    if entry is not None:
        try:
            return _check_class(entry.load(), text)
        except OptionError:
            raise
        except Exception as exc:
            raise plugin_error(f"controller {text}: loading the entry point {entry.value}", exc) from None
    raise OptionError(f"unknown controller {text!r}; choose one of: {', '.join(controller_names())}, "
                      f"or give FILE.py:CLASS{did_you_mean(text, controller_names())}")


def build_controller(spec: str | type[Controller], kinematics: Kinematics, table: Mapping[str, Any] | None = None,
                     model: CooperativeSystem | None = None) -> Controller:
    """The controller ``spec`` names, with gains from ``table`` (defaults: its own).

    Args:
        spec: See :func:`controller_class`.
        kinematics: What the controller knows of the arms and grasps.
        table: Its gain table (a scenario's ``[controllers.NAME]``).
        model: The nominal model, for controllers that need one.

    Raises:
        OptionError: Unknown controller or a bad gain value.
        ScenarioError: Unknown keys in the gain table.
    """
    return controller_class(spec).from_parameters(kinematics, table, model=model)
