"""A benchmark suite (TOML) read into scenarios and conditions, and each pair written as a sweep spec.

A suite has one ``[suite]`` table, any number of ``[[scenario]]`` tables and any number of
``[[condition]]`` tables; every condition is run on every scenario::

    [suite]
    name = "quick"
    description = "..."
    diverge_error = 1.0         # [m, rad] max ||e_o|| above which a finished run is "diverged"

    [[scenario]]
    name = "case2"              # column group of the leaderboard
    scenario = "paper"          # shipped scenario name, or a path relative to the suite file
    case = "2"
    duration = 6.0              # [s] (default: the scenario's)
    overrides = { ... }         # dotted keys for every run of this scenario, before the condition's

    [[condition]]
    name = "payload_x10"
    description = "the payload 10 times heavier (the plant only)"
    overrides = { ... }         # dotted keys for the controllers and the plant, as a sweep's [study].overrides
    truth = { ... }             # dotted keys for the plant only, as a sweep's [study].truth
    [[condition.vary]]          # one-valued factors, as a sweep's [[vary]] (mode = "scale" multiplies)
    keys = ["payload.mass", "payload.inertia"]
    mode = "scale"
    values = [10.0]
    target = "plant"

A condition's factor may list keys that only some scenarios have (``keys =
["disturbance.scale", "disturbance.amplitude"]``: the scale of the paper's
disturbance (98), the amplitude of the sines): each pair keeps the keys its
scenario has (:func:`pair_factor`), and refuses a factor none of whose keys it has.

Each (scenario, condition) pair becomes one ordinary sweep spec (``design = "grid"``, one sample),
written by :func:`spec_text` and read back by :func:`cooppin.study.load_spec`: the sweep machinery
checks it, names its point ids and runs it (``cooppin sweep`` runs the written file alike).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cooppin.errors import OptionError, ScenarioError
from cooppin.resources import resource_dir
from cooppin.scenario import flatten
from cooppin.scenario.table import TableReader

#: The folder (inside the shipped sweeps) that holds the shipped suites and their cached baselines.
SUITES_DIR = "benchmark"
#: The shipped suites.
SUITES = ("standard", "quick")


@dataclass(frozen=True)
class SuiteScenario:
    """One scenario of a suite.

    Attributes:
        name: Its short name (a column group of the leaderboard; a folder name).
        scenario: The scenario as a sweep spec names it (shipped name or absolute path).
        case: Its case (None: the scenario's default).
        duration: Simulated time per run [s] (None: the scenario's).
        plant: The plant (None: the scenario's).
        overrides: Dotted keys applied to every run of this scenario, before the condition's.
    """

    name: str
    scenario: str
    case: str | None
    duration: float | None
    plant: str | None
    overrides: dict[str, Any]


@dataclass(frozen=True)
class Condition:
    """One condition every scenario is run under.

    Attributes:
        name: Its short name (a column of the leaderboard; a folder name).
        description: What it changes, in words.
        overrides: Dotted keys for the controllers and the plant.
        truth: Dotted keys for the plant only.
        vary: One-valued ``[[vary]]`` tables, as a sweep spec has them.
    """

    name: str
    description: str
    overrides: dict[str, Any]
    truth: dict[str, Any]
    vary: tuple[dict[str, Any], ...]


@dataclass(frozen=True)
class Suite:
    """A validated suite.

    Attributes:
        source: The suite file.
        name: Its name (default: the file's stem).
        description: Free text.
        diverge_error: Max ||e_o|| [m, rad] above which a finished run is ``"diverged"``.
        scenarios: Its scenarios, in leaderboard order.
        conditions: Its conditions, in leaderboard order.
    """

    source: Path
    name: str
    description: str
    diverge_error: float
    scenarios: tuple[SuiteScenario, ...]
    conditions: tuple[Condition, ...]


def suite_path(suite: str | Path) -> Path:
    """The file of a suite: a path, or the name of a shipped one (``"standard"``, ``"quick"``).

    Args:
        suite: A suite file, or a shipped suite's name.

    Raises:
        OptionError: Neither a file nor a shipped suite (one line, listing the shipped ones).
    """
    text = str(suite)
    if text in SUITES:
        return resource_dir("sweeps") / SUITES_DIR / f"{text}.toml"
    path = Path(text).expanduser()
    if path.is_file():
        return path
    raise OptionError(f"suite {text!r} is not a file nor a shipped suite; shipped: {', '.join(SUITES)}")


def _name(reader: TableReader, default: str | None = None) -> str:
    name = reader.get("name", str, default)
    if name is None:
        raise ScenarioError(f"{reader.where}.name is required")
    if not name or any(c in name for c in "/\\ |") or name.startswith("."):
        raise ScenarioError(f"{reader.where}.name = {name!r}: a short name without spaces, slashes or '|'")
    return str(name)


def _scenario(k: int, table: object, folder: Path) -> SuiteScenario:
    r = TableReader(f"[[scenario]] #{k}", table, ("name", "scenario", "case", "duration", "plant", "overrides"))
    scenario = r.get("scenario", str, "paper")
    if scenario.endswith(".toml") or "/" in scenario or "\\" in scenario:
        scenario = str((folder / Path(scenario).expanduser()).resolve())
    case = r.get("case", (str, int), None)
    return SuiteScenario(_name(r), scenario, None if case is None else str(case),
                         r.number("duration", None, positive=True), r.get("plant", str, None),
                         r.get("overrides", dict, {}))


def _condition(k: int, table: object) -> Condition:
    r = TableReader(f"[[condition]] #{k}", table, ("name", "description", "overrides", "truth", "vary"))
    vary = r.get("vary", list, [])
    if not all(isinstance(v, dict) for v in vary):
        raise ScenarioError(f"[[condition]] #{k}.vary must be tables ([[condition.vary]])")
    for v in vary:
        values = v.get("values")
        if not isinstance(values, list) or len(values) != 1:
            raise ScenarioError(f"[[condition]] #{k}.vary: each factor of a condition has one value "
                                f"(values = [x]), got {values!r}")
    return Condition(_name(r), r.get("description", str, ""), r.get("overrides", dict, {}),
                     r.get("truth", dict, {}), tuple(vary))


def load_suite(suite: str | Path) -> Suite:
    """Read and check a suite's own tables (each pair's sweep spec is checked when it is built).

    Args:
        suite: A suite file, or a shipped suite's name.

    Raises:
        OptionError: No such suite.
        ScenarioError: Bad TOML, an unknown key, a bad value or a repeated name, naming the file.
    """
    path = suite_path(suite)
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    try:
        top = TableReader("top level", raw, ("suite", "scenario", "condition"))
        st = TableReader("[suite]", top.get("suite", dict, {}), ("name", "description", "diverge_error"))
        scenarios = tuple(_scenario(k, t, path.parent) for k, t in enumerate(top.get("scenario", list, []), 1))
        conditions = tuple(_condition(k, t) for k, t in enumerate(top.get("condition", list, []), 1))
        if not scenarios or not conditions:
            raise ScenarioError("a suite needs at least one [[scenario]] and one [[condition]]")
        for kind, names in (("scenario", [s.name for s in scenarios]), ("condition", [c.name for c in conditions])):
            if len(set(names)) < len(names):
                raise ScenarioError(f"[[{kind}]] names must be distinct, got {names}")
        return Suite(path, _name(st, path.stem), st.get("description", str, ""),
                     st.number("diverge_error", 1.0, positive=True), scenarios, conditions)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {' '.join(str(exc).split())}") from None


# ---------------------------------------------------------------- the sweep spec of one pair
def toml_value(value: Any) -> str:
    """``value`` as TOML text (a string, number, boolean, list or table of them).

    Args:
        value: What a sweep spec holds: str, bool, int, float, list or dict.

    Raises:
        OptionError: Of a type TOML cannot hold.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise OptionError(f"a {type(value).__name__} cannot be written into a sweep spec")


def pair_factor(factor: dict[str, Any], raw: dict[str, Any], where: str) -> dict[str, Any]:
    """A condition's factor with only the keys the scenario has (its ``key`` becomes ``keys``).

    Args:
        factor: One ``[[condition.vary]]`` table.
        raw: The scenario's dictionary form (:func:`cooppin.scenario.scenario_to_dict`), its overrides applied.
        where: The pair, for the error.

    Raises:
        ScenarioError: The scenario has none of the factor's keys.
    """
    from cooppin.study.factors import expand_key

    keys = factor.get("keys", [factor["key"]] if "key" in factor else [])
    if not isinstance(keys, list):
        return factor
    kept = []
    for key in keys:
        try:
            expand_key(raw, str(key))
        except ScenarioError:
            continue
        kept.append(key)
    if not kept:
        raise ScenarioError(f"{where}: the scenario has none of the keys {keys}")
    out = {k: v for k, v in factor.items() if k not in ("key", "keys")}
    out.setdefault("name", str(keys[0]))
    return {**out, "keys": kept}


def spec_text(suite: Suite, scenario: SuiteScenario, condition: Condition, controllers: list[str],
              raw: dict[str, Any]) -> str:
    """The sweep spec (TOML text) of one (scenario, condition) pair under ``controllers``.

    Args:
        suite: The suite.
        scenario: One of its scenarios.
        condition: One of its conditions.
        controllers: Controller names (registered, or absolute ``FILE.py:CLASS``).
        raw: The scenario's dictionary form with its overrides (the factors keep the keys it has).
    """
    study: dict[str, Any] = {
        "name": f"{suite.name}-{scenario.name}-{condition.name}",
        "description": f"benchmark suite {suite.name}: scenario {scenario.name}, condition {condition.name}"
                       + (f" ({condition.description})" if condition.description else ""),
        "scenario": scenario.scenario, "controllers": controllers, "design": "grid",
        "diverge_error": suite.diverge_error}
    if scenario.case is not None:
        study["case"] = scenario.case
    if scenario.duration is not None:
        study["duration"] = scenario.duration
    if scenario.plant is not None:
        study["plant"] = scenario.plant
    lines = [f"# Written by cooppin benchmark from {suite.source.name}; `cooppin sweep THIS_FILE` reruns it.",
             "", "[study]"]
    lines += [f"{k} = {toml_value(v)}" for k, v in study.items()]
    overrides = {**flatten(scenario.overrides), **flatten(condition.overrides)}
    for table, values in (("overrides", overrides), ("truth", flatten(condition.truth))):
        if values:
            lines += ["", f"[study.{table}]"] + [f"{json.dumps(k)} = {toml_value(v)}" for k, v in values.items()]
    where = f"{suite.source}: scenario {scenario.name}, condition {condition.name}"
    for factor in condition.vary:
        lines += ["", "[[vary]]"] + [f"{k} = {toml_value(v)}" for k, v in pair_factor(factor, raw, where).items()]
    return "\n".join(lines) + "\n"
