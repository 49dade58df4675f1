"""A study spec (TOML) read into validated values: the base run and the varied factors.

A spec has one ``[study]`` table, the base every point starts from and how the
points are drawn, and any number of ``[[vary]]`` tables, the factors::

    [study]
    scenario = "paper"            # shipped scenario name, or a path relative to this file
    case = "2"
    controllers = ["pid", "npid"]
    plant = "pinocchio"           # default: the scenario's
    duration = 6.0                # [s] simulated per point
    design = "lhs"                # grid | lhs | sobol | random | saltelli | oat
    samples = 100                 # draws of the factors (not with design = "grid" or "oat")
    oat = 9                       # also run one-at-a-time curves: each factor at 9 levels, the others nominal
    seed = 1
    diverge_error = 1.0           # [m, rad] max ||e_o|| above which a finished run is "diverged"

    [[vary]]
    name = "payload_scale"        # column name (default: the first key)
    keys = ["payload.mass", "payload.inertia"]   # or key = "..."; all get the same drawn value
    mode = "scale"                # scale: multiply the base value (elementwise); set (default): replace it
    distribution = "loguniform"   # uniform (low, high) | loguniform (low, high > 0) | normal (mean, std)
    low = 0.5
    high = 250.0
    target = "plant"              # plant: the plant only (RunOptions.truth); both: controllers' model too

``design = "saltelli"`` draws Saltelli's scheme for Sobol' indices
(``SALib.sample.sobol``, no second-order terms): ``samples`` (a power of 2)
base draws become ``samples * (factors + 2)`` points, in the order its
estimator needs. ``oat = K`` adds one-at-a-time points after the design's:
each factor at ``K`` levels across its range (its grid ``values``, or equal
steps of its distribution's CDF) with every other factor nominal, plus the
nominal run itself; ``design = "oat"`` runs those alone (``oat`` default 9).

A grid factor gives ``values = [...]`` instead of a distribution. Optional in
``[study]``: ``name``, ``description``, ``log_rate`` [Hz], ``integrator``,
``rtol``, ``atol``, ``step`` (as for ``cooppin simulate``), and ``overrides``
/ ``truth`` tables of dotted keys applied to every point.

Keys are the dotted keys of :mod:`cooppin.scenario.overrides`, resolved on the
base scenario's dictionary form; a ``*`` stands for every arm or every
controller *that has the rest of the key* (``controllers.*.kp`` names the
linear and nonlinear PID's kp, not the CNN, which has none). Physical keys
(``payload.*``, ``arms.*``, ``scenario.gravity``) default to ``target =
"plant"``; every other key (gains, disturbance, trajectory) is always
``"both"``. Every problem is one :class:`~cooppin.errors.ScenarioError` or
:class:`~cooppin.errors.OptionError` line naming the spec file and the key.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cooppin.control.registry import controller_class
from cooppin.errors import OptionError, ScenarioError
from cooppin.plants import PLANTS
from cooppin.resources import shipped_toml
from cooppin.runner import RunOptions
from cooppin.scenario import Scenario, apply_overrides, flatten, load_scenario, scenario_to_dict
from cooppin.scenario.spec import TRUTH_PREFIXES
from cooppin.scenario.table import TableReader
from cooppin.study.factors import Factor, read_factor
from cooppin.study.table import BASE_COLUMNS, RESULT_COLUMNS

#: Ways to draw the points (:mod:`cooppin.study.design`).
DESIGNS = ("grid", "lhs", "sobol", "random", "saltelli", "oat")
#: Levels per factor of one-at-a-time curves when ``design = "oat"`` does not say.
OAT_LEVELS = 9

_STUDY_KEYS = ("name", "description", "scenario", "case", "controllers", "plant", "duration", "design", "samples",
               "seed", "oat", "diverge_error", "log_rate", "integrator", "rtol", "atol", "step", "overrides", "truth")


def run_options(scenario: Scenario, controller: str, settings: Mapping[str, Any], overrides: dict[str, Any],
                truth: dict[str, Any]) -> RunOptions:
    """The run of one point: the one mapping from a study's run settings to :class:`~cooppin.runner.RunOptions`.

    Args:
        scenario: The base scenario (loaded once, :func:`~cooppin.study.design.base_scenario`).
        controller: The controller's name.
        settings: :meth:`StudySpec.run_settings` (what a worker receives in its task).
        overrides: Dotted keys for the controllers and the plant (``RunOptions.overrides``).
        truth: Dotted keys for the plant only (``RunOptions.truth``).
    """
    return RunOptions(scenario=scenario, controller=controller, plant=settings["plant"],
                      duration=settings["duration"], overrides=overrides, truth=truth,
                      log_rate=settings["log_rate"], integrator=settings["integrator"], rtol=settings["rtol"],
                      atol=settings["atol"], step=settings["step"])


@dataclass(frozen=True)
class StudySpec:
    """A validated study.

    Attributes:
        source: The spec file.
        name: Study name (default: the file's stem).
        description: Free text.
        scenario: The base scenario as workers load it (shipped name or absolute path).
        case: Its case (None: the scenario's default).
        controllers: Controller names, each run at every sample.
        plant: A name of :data:`~cooppin.plants.PLANTS` (default: the scenario's).
        duration: Simulated time per point [s].
        design: ``grid``, ``lhs``, ``sobol``, ``random``, ``saltelli`` or ``oat``.
        samples: Draws of the factors (None for a grid, every combination, and for ``oat``);
            for ``saltelli`` the base draws (each gives ``factors + 2`` points).
        seed: Seed of the draws.
        diverge_error: A finished run whose max ||e_o|| exceeds this [m, rad] is ``"diverged"``.
        log_rate: Samples per second [Hz] (None: the scenario's).
        integrator, rtol, atol, step: Integrator overrides (None: the controller's choice).
        overrides, truth: Dotted keys applied to every point (both / plant only).
        factors: The ``[[vary]]`` tables.
        text: The spec file's text.
        oat: Levels per factor of the one-at-a-time curves (None: none).
    """

    source: Path
    name: str
    description: str
    scenario: str
    case: str | None
    controllers: tuple[str, ...]
    plant: str
    duration: float
    design: str
    samples: int | None
    seed: int
    diverge_error: float
    log_rate: float | None
    integrator: str | None
    rtol: float | None
    atol: float | None
    step: float | None
    overrides: dict[str, Any]
    truth: dict[str, Any]
    factors: tuple[Factor, ...]
    text: str = ""
    oat: int | None = None

    def run_settings(self) -> dict[str, Any]:
        """The run options every point shares (JSON-ready; part of each point's id)."""
        return {"plant": self.plant, "duration": self.duration, "log_rate": self.log_rate,
                "integrator": self.integrator, "rtol": self.rtol, "atol": self.atol, "step": self.step,
                "diverge_error": self.diverge_error}

    def run_options(self, scenario: Scenario, controller: str, overrides: dict[str, Any] | None = None,
                    truth: dict[str, Any] | None = None) -> RunOptions:
        """One run of this study (:func:`run_options` on :meth:`run_settings`).

        Args:
            scenario: The base scenario.
            controller: The controller's name.
            overrides: Dotted keys for the controllers and the plant (None: the spec's own).
            truth: Dotted keys for the plant only (None: the spec's own).
        """
        return run_options(scenario, controller, self.run_settings(),
                           self.overrides if overrides is None else overrides, self.truth if truth is None else truth)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (for ``study.json``)."""
        return {"source": str(self.source), "name": self.name, "description": self.description,
                "scenario": self.scenario, "case": self.case, "controllers": list(self.controllers),
                "design": self.design, "samples": self.samples, "seed": self.seed, "oat": self.oat,
                **self.run_settings(),
                "overrides": self.overrides, "truth": self.truth, "factors": [f.to_dict() for f in self.factors]}


def resolve_spec_path(spec: str | Path) -> Path:
    """A spec file, or the name of a shipped study (``"robustness"``, ``"smoke"``).

    Args:
        spec: A path, or a shipped study's name.
    """
    path, shipped = shipped_toml(spec, "sweeps")
    if path is not None:
        return path
    raise OptionError(f"{spec!r} is not a file nor a shipped study; shipped: {', '.join(shipped)}")


def load_spec(spec: str | Path) -> StudySpec:
    """Read and validate a study spec against its base scenario (nothing runs).

    Args:
        spec: A spec file, or a shipped study name.

    Raises:
        ScenarioError: Unknown key, bad value or bad table, naming the file and the key.
        OptionError: Unknown controller, plant or design.
    """
    path = resolve_spec_path(spec)
    if not path.is_file():
        raise OptionError(f"{path}: study spec not found")
    try:
        text = path.read_text()
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    try:
        return _read(path, raw, text)
    except (ScenarioError, OptionError) as exc:
        msg = " ".join(str(exc).split())
        raise type(exc)(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def _read(path: Path, raw: dict[str, Any], text: str) -> StudySpec:
    top = TableReader("top level", raw, ("study", "vary"))
    st = TableReader("[study]", top.get("study", dict, required=True), _STUDY_KEYS)
    scenario, case, base = _read_base(path, st)
    controllers = _read_controllers(path, st, base)
    plant = st.get("plant", str, base.simulation.plant)
    if plant not in PLANTS:
        raise OptionError(f"[study].plant = {plant!r}; choose one of: {', '.join(PLANTS)}")
    design, samples, oat = _read_design(st)
    integrator = st.get("integrator", str, None)
    overrides = flatten(st.get("overrides", dict, {}))
    truth = flatten(st.get("truth", dict, {}))
    for key in truth:
        if not key.startswith(TRUTH_PREFIXES):
            raise ScenarioError(f"[study].truth.{key}: the plant may differ in {', '.join(TRUTH_PREFIXES)}* only")
    where = f"{path}: [study].overrides"
    base = apply_overrides(base, overrides, where=where)
    if truth:
        dataclasses.replace(base, truth={**base.truth, **truth}).plant_scenario()
    factors = _read_factors(top, base, design)
    duration = st.number("duration", base.simulation.duration, positive=True)
    return StudySpec(
        source=path, name=st.get("name", str, path.stem), description=st.get("description", str, ""),
        scenario=scenario, case=base.case if case is None else case, controllers=tuple(controllers), plant=plant,
        duration=duration, design=design, samples=samples, seed=st.get("seed", int, 0),
        diverge_error=st.number("diverge_error", 1.0, positive=True),
        log_rate=st.number("log_rate", None, positive=True), integrator=integrator,
        rtol=st.number("rtol", None, positive=True), atol=st.number("atol", None, positive=True),
        step=st.number("step", None, positive=True), overrides=overrides, truth=truth, factors=tuple(factors),
        text=text, oat=oat)


def _read_base(path: Path, st: TableReader) -> tuple[str, str | None, Scenario]:
    """``[study].scenario`` (a path relative to the spec made absolute) and ``case``, and the base loaded."""
    scenario = st.get("scenario", str, "paper")
    if scenario.endswith(".toml") or "/" in scenario or "\\" in scenario:
        scenario = str((path.parent / Path(scenario).expanduser()).resolve())
    case = st.get("case", (str, int), None)
    case = None if case is None else str(case)
    try:
        base = load_scenario(scenario, case=case)
    except ScenarioError as exc:
        raise ScenarioError(f"[study].scenario: {exc}") from None
    return scenario, case, base


def _read_controllers(path: Path, st: TableReader, base: Scenario) -> list[str]:
    """``[study].controllers``: distinct names the registry finds (a ``file.py:Class`` relative to the spec)."""
    controllers = st.get("controllers", list, [base.simulation.controller])
    if not controllers or not all(isinstance(c, str) for c in controllers) or len(set(controllers)) < len(controllers):
        raise OptionError(f"[study].controllers must list distinct controller names, got {controllers!r}")
    for k, name in enumerate(controllers):
        if ".py:" in name:  # a controller class in a file, relative to the spec
            file, _, cls = name.rpartition(":")
            controllers[k] = f"{(path.parent / Path(file).expanduser()).resolve()}:{cls}"
    for name in controllers:
        try:
            controller_class(name)
        except Exception as exc:  # noqa: BLE001 - any refusal is the spec's problem
            raise OptionError(f"[study].controllers: {exc}") from None
    return list(controllers)


def _read_design(st: TableReader) -> tuple[str, int | None, int | None]:
    """``[study].design``, ``samples`` and ``oat``, checked together."""
    design = st.get("design", str, "grid")
    if design not in DESIGNS:
        raise OptionError(f"[study].design = {design!r}; choose one of: {', '.join(DESIGNS)}")
    samples = st.get("samples", int, None)
    if design == "grid" and samples is not None:
        raise ScenarioError("[study].samples: design 'grid' runs every combination of the values; drop samples")
    if design == "oat" and samples is not None:
        raise ScenarioError("[study].samples: design 'oat' runs oat levels of each factor; drop samples")
    if design not in ("grid", "oat") and (samples is None or samples < 1):
        raise ScenarioError(f"[study].samples: design {design!r} needs samples >= 1")
    if design == "saltelli" and samples is not None and samples & (samples - 1):
        raise ScenarioError(f"[study].samples: design 'saltelli' needs a power of 2 (Sobol' balance), got {samples}")
    oat = st.get("oat", int, OAT_LEVELS if design == "oat" else None)
    if oat is not None and oat < 2:
        raise ScenarioError(f"[study].oat: one-at-a-time curves need at least 2 levels per factor, got {oat}")
    return design, samples, oat


def _read_factors(top: TableReader, base: Scenario, design: str) -> list[Factor]:
    """The ``[[vary]]`` tables, on the base with the spec's overrides applied."""
    nominal_raw = scenario_to_dict(base)
    varies = top.get("vary", list, [])
    factors = [read_factor(k, v, nominal_raw, TRUTH_PREFIXES) for k, v in enumerate(varies, start=1)]
    names = [f.name for f in factors]
    reserved = set(names) & set(_reserved_columns())
    if reserved or len(set(names)) < len(names):
        raise ScenarioError(f"[[vary]] names must be distinct and not one of the result columns, got {names}")
    if design == "grid" and any(f.values is None for f in factors):
        bad = next(f.name for f in factors if f.values is None)
        raise ScenarioError(f"[[vary]] {bad}: design 'grid' needs values = [...] for every factor")
    return factors


def _reserved_columns() -> tuple[str, ...]:
    return tuple(name for name, _ in (*BASE_COLUMNS, *RESULT_COLUMNS))
