"""Drawing a study's points and resolving each into one run with a stable id.

A *sample* is one draw of every factor (one row of the design); a *point* is
one run: a sample under one controller. Points are ordered sample-major,
controller-minor, and that order is the study's order (``--limit K`` takes the
first K points; results are read back in it).

Designs (:data:`~cooppin.study.spec.DESIGNS`):

- ``grid``: the full factorial of every factor's ``values``, the first factor
  varying slowest;
- ``lhs``, ``sobol``, ``random``: ``samples`` points in the unit cube
  (``scipy.stats.qmc.LatinHypercube``, scrambled ``Sobol``, or uniform
  numbers from ``numpy.random.default_rng(seed)``), each coordinate mapped
  through its factor's distribution (inverse CDF), or onto its ``values``
  list (equal shares) when the factor is discrete;
- ``saltelli``: Saltelli's scheme for Sobol' indices (``SALib.sample.sobol``
  without second-order terms): ``samples`` base rows give ``samples * (d + 2)``
  unit points, mapped the same way, in the order SALib's estimator reads them;
- one-at-a-time curves (``oat = K``, or ``design = "oat"`` alone), after the
  design's samples: the nominal run (no factor set), then each factor alone at
  its :func:`oat_levels` (a level equal to the nominal value is the nominal run).
  Their points have ``part = "oat"`` and name the factor they vary. One more
  point per controller, ``part = "reference"``, runs the nominal point with the
  integrator's tolerances at :data:`REFERENCE_TOLERANCES`: the difference is
  the integration error of a run, the noise below which no one-at-a-time effect
  is measurable (left out when the spec sets ``rtol``, ``atol`` or ``step``,
  which would override it).

A point's id is the first 16 hex digits of the sha256 of the canonical JSON
of its fully resolved run: the base scenario with every override applied and
the plant's truth set (:func:`~cooppin.scenario.scenario_to_dict`), the
controller and the run settings (plant, duration, log rate, integrator, the
divergence threshold). The same run has the same id in any study.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from cooppin.errors import CoopPinError, OptionError, ScenarioError
from cooppin.runner import prepare
from cooppin.scenario import Scenario, apply_overrides, load_scenario, scenario_to_dict
from cooppin.study.factors import Factor
from cooppin.study.spec import StudySpec

#: Hex digits of a point id.
ID_LENGTH = 16
#: The most points a study may have (its ``study.json`` lists every one; about 300 bytes each).
MAX_POINTS = 100_000
#: Integrator tolerances of the reference run of one-at-a-time curves: 100 and 1000 times tighter
#: than the default CVODE's (3e-8, 1e-9), 100 times tighter than the CNN's (1e-8, 1e-10).
REFERENCE_TOLERANCES = {"integrator.rtol": 1e-10, "integrator.atol": 1e-12}


@dataclass(frozen=True)
class Point:
    """One run of a study.

    Attributes:
        index: Position in the study's order (0-based).
        sample: Which draw of the factors (0-based).
        controller: Controller name.
        values: Factor name -> drawn value.
        overrides: Dotted keys set for the controllers and the plant (``RunOptions.overrides``).
        truth: Dotted keys set for the plant only (``RunOptions.truth``).
        point_id: Hash of the resolved run (explained at the top of ``cooppin/study/design.py``).
        part: ``"design"`` (a draw of the design), ``"oat"`` (a one-at-a-time point) or
            ``"reference"`` (the nominal run at tight tolerances).
        oat_factor: The factor a one-at-a-time point varies (None: the nominal run, or a design point).
    """

    index: int
    sample: int
    controller: str
    values: dict[str, Any]
    overrides: dict[str, Any]
    truth: dict[str, Any]
    point_id: str
    part: str = "design"
    oat_factor: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dataclasses.asdict(self)


def unit_samples(design: str, n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of the unit cube [0, 1)^d drawn by ``design`` (``lhs``, ``sobol``, ``random``).

    Args:
        design: ``lhs``, ``sobol`` or ``random``.
        n: Points.
        d: Dimensions (factors).
        seed: Seed of the draws.
    """
    if d == 0:
        return np.zeros((n, 0))
    if design == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc

    if design == "lhs":
        return np.asarray(qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(n))
    if design == "sobol":
        with warnings.catch_warnings():  # a count that is not a power of 2 loses balance, not validity
            warnings.simplefilter("ignore", UserWarning)
            return np.asarray(qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random(n))
    raise OptionError(f"design {design!r} draws no unit samples")


def saltelli_unit_samples(n: int, d: int, seed: int) -> np.ndarray:
    """Saltelli's scheme on [0, 1)^d for first-order and total Sobol' indices: ``n * (d + 2)`` rows.

    Rows come in blocks of ``d + 2``: A, then A with column j from B (j = 1..d), then B
    (``SALib.sample.sobol.sample`` with ``calc_second_order=False``, scrambled with ``seed``).
    """
    from SALib.sample import sobol as salib_sobol

    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0.0, 1.0]] * d}
    return np.asarray(salib_sobol.sample(problem, n, calc_second_order=False, scramble=True, seed=seed))


def oat_levels(factor: Factor, k: int) -> list[Any]:
    """The levels of ``factor`` on its one-at-a-time curve: its grid ``values``, else ``k`` steps of its range.

    Uniform and log-uniform factors get ``k`` equal steps from ``low`` to ``high`` (equal
    ratios for log-uniform); a normal one the midpoints of ``k`` equal shares of its
    (truncated) distribution.
    """
    if factor.values is not None:
        return list(factor.values)
    u = np.linspace(0.0, 1.0, k) if factor.distribution != "normal" else (np.arange(k) + 0.5) / k
    return factor_values(factor, u)


def _ndtri(u: np.ndarray) -> np.ndarray:
    from scipy.special import ndtri

    return np.asarray(ndtri(u))


def factor_values(factor: Factor, u: np.ndarray) -> list[Any]:
    """The factor's values for unit coordinates ``u`` (inverse CDF, or equal shares of ``values``)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, np.nextafter(1.0, 0.0))
    if factor.values is not None:
        index = np.minimum((u * len(factor.values)).astype(int), len(factor.values) - 1)
        return [factor.values[i] for i in index]
    lo, hi = factor.low, factor.high
    if factor.distribution == "uniform":
        assert lo is not None and hi is not None  # the spec reader requires both bounds
        x = lo + u * (hi - lo)
    elif factor.distribution == "loguniform":
        assert lo is not None and hi is not None
        x = np.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
    else:  # normal, truncated to [low, high] when given
        from scipy.special import ndtr

        assert factor.mean is not None and factor.std is not None  # the spec reader requires both
        a = 0.0 if lo is None else float(ndtr((lo - factor.mean) / factor.std))
        b = 1.0 if hi is None else float(ndtr((hi - factor.mean) / factor.std))
        p = np.clip(a + u * (b - a), 1e-12, 1.0 - 1e-12)
        x = factor.mean + factor.std * _ndtri(p)
        if lo is not None or hi is not None:
            x = np.clip(x, -np.inf if lo is None else lo, np.inf if hi is None else hi)
    return [float(v) for v in x]


def point_count(spec: StudySpec) -> int:
    """How many points the study has (samples times controllers), counted without drawing them.

    A grid's samples are the product of its factors' values; a Saltelli design's, its base draws times
    (factors + 2); one-at-a-time curves add at most each factor's levels, the nominal run and its reference.

    Args:
        spec: The study.
    """
    if spec.design == "oat":
        samples = 0
    elif spec.design == "grid":
        samples = math.prod(len(f.values or ()) for f in spec.factors)
    elif spec.design == "saltelli":
        samples = (spec.samples or 0) * (len(spec.factors) + 2)
    else:
        samples = spec.samples or 0
    curves = 0 if spec.oat is None else len(spec.factors) * spec.oat + 2
    return (samples + curves) * len(spec.controllers)


def check_size(spec: StudySpec) -> None:
    """Refuse a study of more than :data:`MAX_POINTS` points, before any is drawn (one line).

    Raises:
        ScenarioError: Naming the spec file, the count and how it arises.
    """
    count = point_count(spec)
    if count > MAX_POINTS:
        how = (" x ".join(str(len(f.values or ())) for f in spec.factors) if spec.design == "grid"
               else f"{spec.samples} samples")
        raise ScenarioError(f"{spec.source}: the study has {count:,} points ({how}, times {len(spec.controllers)} "
                            f"controller(s)); at most {MAX_POINTS:,} are allowed: split it, or draw samples "
                            "(lhs, sobol) instead of a full grid")


def draw_samples(spec: StudySpec) -> list[tuple[Any, ...]]:
    """Every sample of the study's design: one tuple of values (in factor order) per draw.

    The one-at-a-time samples are :func:`oat_samples`'.

    Args:
        spec: The study.

    Raises:
        ScenarioError: The study has more than :data:`MAX_POINTS` points (:func:`check_size`).
    """
    check_size(spec)
    factors = spec.factors
    if spec.design == "oat":
        return []
    if spec.design == "grid":
        return [tuple(combo) for combo in itertools.product(*(f.values or () for f in factors))]
    assert spec.samples is not None  # drawn designs require samples
    if spec.design == "saltelli":
        u = saltelli_unit_samples(spec.samples, len(factors), spec.seed)
        columns = [factor_values(f, u[:, j]) for j, f in enumerate(factors)]
        return [tuple(col[i] for col in columns) for i in range(u.shape[0])]
    u = unit_samples(spec.design, spec.samples, len(factors), spec.seed)
    columns = [factor_values(f, u[:, j]) for j, f in enumerate(factors)]
    return [tuple(col[i] for col in columns) for i in range(spec.samples)]


def oat_samples(spec: StudySpec) -> list[tuple[int | None, Any]]:
    """The one-at-a-time samples: (None, None) for the nominal run, then (factor index, level) per level.

    A level equal to the factor's nominal value (to 1e-12 relative) is the nominal run, so it is
    left out. Empty when the spec asks for no curves (``oat`` unset).
    """
    if spec.oat is None:
        return []
    out: list[tuple[int | None, Any]] = [(None, None)]
    for j, f in enumerate(spec.factors):
        nominal = f.nominal_value()
        for level in oat_levels(f, spec.oat):
            if nominal is not None and isinstance(level, (int, float)) and math.isclose(level, nominal,
                                                                                       rel_tol=1e-12):
                continue
            out.append((j, level))
    return out


def canonical_json(obj: Any) -> str:
    """Sorted keys, no spaces, no NaN: the same object always gives the same text.

    Args:
        obj: A JSON-ready object.
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)


def run_id(scenario_dict: dict[str, Any], controller: str, settings: dict[str, Any]) -> str:
    """The id of a resolved run (explained at the top of ``cooppin/study/design.py``).

    Args:
        scenario_dict: The resolved scenario (:func:`~cooppin.scenario.scenario_to_dict`).
        controller: The controller's name.
        settings: :meth:`~cooppin.study.spec.StudySpec.run_settings`.
    """
    text = canonical_json({"scenario": scenario_dict, "controller": controller, "settings": settings})
    return hashlib.sha256(text.encode()).hexdigest()[:ID_LENGTH]


@lru_cache(maxsize=8)
def base_scenario(scenario: str, case: str | None) -> Scenario:
    """The loaded base scenario (cached per process: workers load it once)."""
    return load_scenario(scenario, case=case)


def resolve(base: Scenario, overrides: dict[str, Any], truth: dict[str, Any],
            where: str = "override") -> Scenario:
    """The scenario a run with these options simulates, as :func:`cooppin.prepare` resolves it.

    Args:
        base: The base scenario.
        overrides: Dotted keys for the controllers and the plant.
        truth: Dotted keys for the plant only.
        where: What an error names as the keys' source.
    """
    scenario: Scenario = apply_overrides(base, overrides, where=where)
    if truth:
        scenario = dataclasses.replace(scenario, truth={**scenario.truth, **truth})
    return scenario


def sample_options(spec: StudySpec, values: tuple[Any, ...]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(overrides, truth) of one sample: the study's own, then each factor's assignments.

    Args:
        spec: The study (its overrides, truth and factors).
        values: One value per factor, in factor order.
    """
    overrides, truth = dict(spec.overrides), dict(spec.truth)
    for factor, value in zip(spec.factors, values):
        (truth if factor.target == "plant" else overrides).update(factor.assignments(value))
    return overrides, truth


def build_points(spec: StudySpec) -> list[Point]:
    """Draw the samples, resolve each (refusing a value the scenario refuses), and give every point its id.

    Raises:
        ScenarioError: A drawn value the scenario refuses, naming the spec file and the factor.
    """
    base = base_scenario(spec.scenario, spec.case)
    settings = spec.run_settings()
    points: list[Point] = []

    def add(sample: int, values: tuple[Any, ...], sets: StudySpec, set_values: tuple[Any, ...],
            oat_factor: str | None = None,
            part: str = "oat") -> None:
        """Points of one sample; ``sets`` and ``set_values``: the factors it sets (all, one, or none)."""
        overrides, truth = sample_options(sets, set_values)
        try:
            scenario = resolve(base, overrides, truth, where=str(spec.source))
            if scenario.truth:
                scenario.plant_scenario()
        except ScenarioError:
            raise _culprit(sets, base, set_values, sample) from None
        raw = scenario_to_dict(scenario)
        named = {f.name: v for f, v in zip(spec.factors, values)}
        for controller in spec.controllers:
            points.append(Point(len(points), sample, controller, named, overrides, truth,
                                run_id(raw, controller, settings), "design" if sets is spec else part,
                                oat_factor))

    design = draw_samples(spec)
    for sample, values in enumerate(design):
        add(sample, values, spec, values)
    nominal = tuple(f.nominal_value() for f in spec.factors)
    sample = len(design)
    for j, level in oat_samples(spec):
        if j is None:
            add(sample, nominal, dataclasses.replace(spec, factors=()), ())
            if spec.rtol is None and spec.atol is None and spec.step is None:
                sample += 1
                tight = dataclasses.replace(spec, factors=(), overrides={**spec.overrides, **REFERENCE_TOLERANCES})
                add(sample, nominal, tight, (), part="reference")
        else:
            values = tuple(level if i == j else v for i, v in enumerate(nominal))
            add(sample, values, dataclasses.replace(spec, factors=(spec.factors[j],)), (level,),
                spec.factors[j].name)
        sample += 1
    return points


def _culprit(spec: StudySpec, base: Scenario, values: tuple[Any, ...], sample: int) -> ScenarioError:
    """The error of the first factor that alone makes the scenario refuse this sample."""
    for factor, value in zip(spec.factors, values):
        one = dataclasses.replace(spec, factors=(factor,))  # on the spec's own overrides: they make the base
        overrides, truth = sample_options(one, (value,))
        try:
            scenario = resolve(base, overrides, truth)
            if scenario.truth:
                scenario.plant_scenario()
        except ScenarioError as exc:
            detail = str(exc).replace(f"{base.source}: ", "")
            return ScenarioError(f"{spec.source}: [[vary]] {factor.name} = {value!r} (sample {sample}) is "
                                 f"refused: {detail}")
    return ScenarioError(f"{spec.source}: sample {sample} ({', '.join(map(repr, values))}) is refused together")


def check_points(spec: StudySpec, points: list[Point]) -> None:
    """Build each controller once on the base system, then every distinct gain table the points give it.

    A gain the controller refuses is reported before anything runs, naming the
    spec file, the factor and its keys (the scenario reader does not look
    inside ``[controllers.NAME]`` tables; the controllers do).

    Raises:
        OptionError, ScenarioError: A refused gain table or run option.
    """
    base = base_scenario(spec.scenario, spec.case)
    for controller in spec.controllers:
        try:
            run = prepare(spec.run_options(base, controller))
        except CoopPinError as exc:
            raise type(exc)(f"{spec.source}: [study] base run ({controller}): {exc}") from None
        name = base.gain_table(controller, type(run.controller).label())
        prefix = f"controllers.{name}."
        gain_factors = [f for f in spec.factors if any(k.startswith(prefix) for k in f.expanded)]
        if not gain_factors:
            continue
        cls = type(run.controller)
        seen: set[str] = set()
        for p in points:
            if p.controller != controller:
                continue
            table = resolve(base, p.overrides, {}).controllers.get(name)
            text = canonical_json(table)
            if text in seen:
                continue
            seen.add(text)
            try:
                cls.from_parameters(run.controller.kin, table, model=run.nominal)
            except CoopPinError as exc:
                what = "; ".join(f"{f.name} = {p.values[f.name]!r} "
                                 f"({', '.join(k for k in f.expanded if k.startswith(prefix))})" for f in gain_factors)
                raise OptionError(f"{spec.source}: [[vary]] {what} at point {p.index} ({controller}): {exc}") from None

