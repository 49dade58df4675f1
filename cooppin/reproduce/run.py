"""One (case, controller) run of the reproduction, a controller's parameter count, and what they return."""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.errors import CoopPinError, InputError, OptionError
from cooppin.plants import DEFAULT_PLANT, PLANTS
from cooppin.record.metrics import performance_indices
from cooppin.record.record import SUMMARY, TIMESERIES, Record, load_record
from cooppin.reproduce.paper import CASES, DEFAULT_DURATION, PAPER_CONTROLLERS
from cooppin.runner import RunOptions, prepare, simulate


@dataclass(frozen=True)
class ReproduceOptions:
    """What to reproduce.

    Attributes:
        out: Output folder (created).
        cases: Paper cases, from ``"1"``, ``"2"``.
        controllers: From :data:`PAPER_CONTROLLERS`, in legend order.
        duration: Simulated time per run [s].
        plant: A name of :data:`~cooppin.plants.PLANTS`.
        scenario: Scenario file or shipped name (default the paper's).
        figures: Draw the figures (needs matplotlib).
    """

    out: Path
    cases: tuple[str, ...] = CASES
    controllers: tuple[str, ...] = PAPER_CONTROLLERS
    duration: float = DEFAULT_DURATION
    plant: str = DEFAULT_PLANT
    scenario: str | Path = "paper"
    figures: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "cases", tuple(str(c) for c in self.cases))
        object.__setattr__(self, "controllers", tuple(self.controllers))
        _check_choices("case", self.cases, CASES)
        _check_choices("controller", self.controllers, PAPER_CONTROLLERS)
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
            raise OptionError(f"duration must be a finite number > 0 s, got {self.duration!r}")
        if self.plant not in PLANTS:
            raise OptionError(f"unknown plant {self.plant!r}; choose one of: {', '.join(PLANTS)}")


def _check_choices(what: str, values: Sequence[str], allowed: Sequence[str]) -> None:
    if not values:
        raise OptionError(f"no {what} given; choose from: {', '.join(allowed)}")
    for v in values:
        if v not in allowed:
            raise OptionError(f"unknown {what} {v!r}; choose from: {', '.join(allowed)}")
    if len(set(values)) != len(values):
        raise OptionError(f"{what} listed twice in {','.join(values)}")


def parse_choices(text: str, allowed: Sequence[str], what: str) -> tuple[str, ...]:
    """``"pid,npid"`` -> ``("pid", "npid")``, each checked against ``allowed`` (OptionError if not).

    Args:
        text: The comma-separated list.
        allowed: The values allowed.
        what: What they are (named in errors).
    """
    values = tuple(part.strip() for part in str(text).split(",") if part.strip())
    _check_choices(what, values, allowed)
    return values


@dataclass
class RunOutcome:
    """One (case, controller) run.

    Attributes:
        status: ``"ok"``, ``"stopped: ..."`` (record of the part that ran) or ``"failed: ..."`` (no record).
        record: The record read back from ``directory`` (None if failed).
        metrics: ISE, IAE, ITAE recomputed from the record's ``e`` columns.
        wall_time_s: Wall time of the whole call (prepare, simulate, write).
    """

    case: str
    controller: str
    directory: Path
    status: str
    record: Record | None = None
    metrics: dict[str, float] | None = None
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        """True if the run completed (status ``"ok"``)."""
        return self.status == "ok"

    @property
    def summary(self) -> dict[str, Any]:
        """The record's ``summary.json`` (empty if the run failed and left no record)."""
        return {} if self.record is None else self.record.summary


@dataclass
class ParameterCount:
    """A controller's adjustable parameters (Table 1), from the controller object."""

    controller: str
    status: str
    shapes: dict[str, tuple[int, ...]] = field(default_factory=dict)
    count: int | None = None


@dataclass
class CaseResult:
    """Everything produced for one case."""

    case: str
    folder: Path
    runs: list[RunOutcome]
    parameters: list[ParameterCount]
    figures: list[Path] = field(default_factory=list)
    figure_status: str = "not drawn"


@dataclass
class Reproduction:
    """The outcome of :func:`reproduce`."""

    options: ReproduceOptions
    cases: list[CaseResult]
    wall_time_s: float

    @property
    def runs(self) -> list[RunOutcome]:
        """Every (case, controller) run, case by case."""
        return [r for c in self.cases for r in c.runs]

    @property
    def all_ok(self) -> bool:
        """True if every run completed."""
        return all(r.ok for r in self.runs)


def _reason(exc: BaseException) -> str:
    """One line saying why something failed."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, CoopPinError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _run_options(opts: ReproduceOptions, case: str, controller: str) -> RunOptions:
    return RunOptions(scenario=opts.scenario, case=case, controller=controller, duration=float(opts.duration),
                      plant=opts.plant)


def _clear(folder: Path) -> None:
    """Remove what an earlier reproduction left in a run folder (so no stale record is read)."""
    for name in (TIMESERIES, SUMMARY, "error.txt"):
        p = folder / name
        if p.is_file():
            p.unlink()


def run_one(opts: ReproduceOptions, case: str, controller: str) -> RunOutcome:
    """Simulate one (case, controller) into ``OUT/case{k}/{controller}`` and read the record back.

    Any failure is caught and returned as a ``failed: ...`` outcome (with the traceback in
    ``error.txt`` when it is not a cooppin error), so that the other runs go on.

    Args:
        opts: The reproduction's options.
        case: The case.
        controller: The controller.
    """
    folder = opts.out / f"case{case}" / controller
    start = time.perf_counter()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _clear(folder)
    except OSError as exc:
        raise InputError(f"cannot write to {folder}: {exc.strerror}") from None
    try:
        simulate(_run_options(opts, case, controller), out=folder, progress=False, overwrite=True)
        record = load_record(folder)
    except Exception as exc:  # noqa: BLE001 - any failure of one run is reported, the others go on
        detail = "" if isinstance(exc, CoopPinError) else "\n" + traceback.format_exc()
        (folder / "error.txt").write_text(f"failed: {_reason(exc)}\n{detail}")
        return RunOutcome(case, controller, folder, f"failed: {_reason(exc)}",
                          wall_time_s=time.perf_counter() - start)
    status = str(record.summary.get("status", "unknown"))
    metrics = performance_indices(record.t, record.task("e")) if record.t.size else None
    return RunOutcome(case, controller, folder, status, record, metrics, time.perf_counter() - start)


def count_parameters(opts: ReproduceOptions, case: str, controller: str) -> ParameterCount:
    """Table 1 row: build the controller exactly as the run does and count ``parameters()``.

    Args:
        opts: The reproduction's options.
        case: The case.
        controller: The controller.
    """
    try:
        ctrl = prepare(_run_options(opts, case, controller)).controller
        shapes = {name: tuple(int(s) for s in np.shape(v)) for name, v in ctrl.parameters().items()}
        return ParameterCount(controller, "ok", shapes, int(ctrl.parameter_count()))
    except Exception as exc:  # noqa: BLE001 - reported in the table
        return ParameterCount(controller, f"failed: {_reason(exc)}")
