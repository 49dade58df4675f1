"""The run log both drivers share: the logged samples, the extremes seen, the status, the result.

A run, continuous (:mod:`cooppin.sim.continuous`) or sampled
(:mod:`cooppin.sim.sampled`), logs its samples at ``k / log_rate`` into one
:class:`RunLog`: a buffer per logged quantity, filled row by row as samples
pass their checks, each new row handed to ``on_logged`` as it enters; the
largest closure gaps and condition numbers of the good rows
(:class:`Extremes`); and, once the run ends, its status, message and exit code
in a :class:`RunResult`. The drivers differ only in how time advances.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from cooppin.errors import Terminated, UserCodeError

if TYPE_CHECKING:
    from cooppin.system.cooperative import CooperativeSystem

#: Quantities logged per sample, and their width per sample (n task, N joints, mn grasp wrenches).
LOGGED = (
    ("xd", "n"), ("dxd", "n"), ("ddxd", "n"), ("xo", "n"), ("dxo", "n"), ("ddxo", "n"), ("e", "n"),
    ("q", "N"), ("dq", "N"), ("ddq", "N"), ("tau", "N"), ("taud", "N"),
    ("Fe", "mn"), ("FI", "mn"), ("FId", "mn"),
)

#: What ``on_logged`` receives: the new rows' times (1-D) and ``{quantity: rows x width}``.
OnLogged = Callable[[np.ndarray, dict[str, np.ndarray]], None]


@dataclass
class Extremes:
    """The largest closure gaps and condition numbers over the logged samples of a run.

    Attributes:
        closure_position: Largest grasp-constraint position gap [m or rad].
        closure_velocity: Largest grasp-constraint velocity gap [m/s or rad/s].
        cond_Je: Largest condition number of an arm's J_ei.
        cond_JoJ: Largest condition number of J_o^T J_o.
    """

    closure_position: float = 0.0
    closure_velocity: float = 0.0
    cond_Je: float = 0.0
    cond_JoJ: float = 0.0

    def add(self, conds: np.ndarray, closure_position: np.ndarray, closure_velocity: np.ndarray) -> None:
        """Take in good rows: their condition numbers (rows x (m + 1): each J_ei's, then J_o^T J_o's) and gaps.

        Args:
            conds: Condition numbers, one row per sample.
            closure_position: Position gap per sample.
            closure_velocity: Velocity gap per sample.
        """
        self.cond_Je = max(self.cond_Je, float(conds[:, :-1].max()))
        self.cond_JoJ = max(self.cond_JoJ, float(conds[:, -1].max()))
        self.closure_position = max(self.closure_position, float(closure_position.max()))
        self.closure_velocity = max(self.closure_velocity, float(closure_velocity.max()))


@dataclass
class RunResult:
    """The outcome of a run: logged arrays, status and statistics.

    Attributes:
        t: Sample times (T).
        data: Quantity name (see :data:`LOGGED`) -> array T x width.
        status: ``"ok"``; ``"stopped"`` with ``message`` saying why; or ``"interrupted"``
            (Ctrl-C or SIGTERM; every sample before it is kept).
        message: Why the run stopped ("" when ok).
        t_stop: Time reached [s].
        nfev: Closed-loop evaluations made by the integrator.
        nsteps: Integrator steps (None when the integrator does not report them: cvode).
        wall_time_s: Wall-clock time of the integration [s].
        max_closure_position, max_closure_velocity: Largest grasp-constraint
            violation over the samples [m or rad, m/s or rad/s].
        max_cond_Je, max_cond_JoJ: Largest condition numbers seen.
        extra: What a driver adds (``batching``, ``njev``, ``control_samples``, ``exit_code``...).
    """

    t: np.ndarray
    data: dict[str, np.ndarray]
    status: str
    message: str
    t_stop: float
    nfev: int
    nsteps: int | None
    wall_time_s: float
    max_closure_position: float
    max_closure_velocity: float
    max_cond_Je: float
    max_cond_JoJ: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run reached its end (status ``"ok"``)."""
        return self.status == "ok"


def stop_status(failure: BaseException, t_stop: float) -> tuple[str, str]:
    """(status, message) of a run that ``failure`` stopped at ``t_stop`` [s].

    Args:
        failure: What stopped it (a cooppin error, a singular linear system, an interrupt).
        t_stop: When [s].
    """
    if isinstance(failure, KeyboardInterrupt):
        return "interrupted", f"interrupted at t = {t_stop:.6g} s"
    if isinstance(failure, np.linalg.LinAlgError):
        return "stopped", f"singular linear system at t = {t_stop:.6g} s: {failure}"
    return "stopped", f"{type(failure).__name__} at t = {t_stop:.6g} s: {failure}"


class RunLog:
    """The logged samples of one run, its extremes, and the :class:`RunResult` built from them.

    Args:
        system: The cooperative system (its n, N and m give the widths).
        duration: Simulated time [s].
        log_rate: Samples per second [Hz] (samples at k / log_rate).
        columns: (quantity, width key ``"n"``, ``"N"`` or ``"mn"``) of each buffer.
        on_logged: Called with ``(t, rows)`` each time rows are logged (every column's new rows).
    """

    def __init__(self, system: CooperativeSystem, duration: float, log_rate: float,
                 columns: tuple[tuple[str, str], ...] = LOGGED, on_logged: OnLogged | None = None):
        widths = {"n": system.n, "N": system.N, "mn": system.m * system.n}
        count = int(np.floor(duration * log_rate + 1e-9)) + 1
        #: The sample times (all of them, logged or not yet).
        self.times = np.arange(count) / log_rate
        #: Quantity -> samples x width, NaN where nothing was logged.
        self.buffers = {name: np.full((count, widths[w]), np.nan) for name, w in columns}
        #: Rows logged so far.
        self.count = 0
        self.extremes = Extremes()
        #: The time of the logged sample that stopped the run [s], None when none did.
        self.failed_at: float | None = None
        self.on_logged = on_logged

    def append(self, rows: Mapping[str, np.ndarray], held: Mapping[str, np.ndarray] | None = None) -> int:
        """Log the next rows; returns how many.

        Args:
            rows: Quantity -> new rows x width (every row good).
            held: Quantity -> one value for every new row (a sampled controller's latest view), or None.
        """
        good = len(next(iter(rows.values())))
        if not good:
            return 0
        start, stop = self.count, self.count + good
        for name, values in rows.items():
            self.buffers[name][start:stop] = values
        for name, value in (held or {}).items():
            self.buffers[name][start:stop] = value
        if self.on_logged is not None:
            self.on_logged(self.times[start:stop], {name: buffer[start:stop] for name, buffer in self.buffers.items()})
        self.count = stop
        return good

    def result(self, failure: BaseException | None, t_stop: float, nfev: int, nsteps: int | None, wall: float,
               extra: dict[str, Any]) -> RunResult:
        """The run's :class:`RunResult`: the logged rows, the status ``failure`` gives, and the statistics.

        Args:
            failure: What stopped the run, None when it reached its end.
            t_stop: Time reached [s].
            nfev: Closed-loop evaluations.
            nsteps: Integrator steps (None: not reported).
            wall: Wall-clock time [s].
            extra: The driver's own entries; the user's traceback and an interrupt's exit code are added.
        """
        status, message = ("ok", "") if failure is None else stop_status(failure, t_stop)
        if isinstance(failure, UserCodeError) and failure.user_traceback:
            extra["user_traceback"] = failure.user_traceback
        if isinstance(failure, KeyboardInterrupt):
            extra["exit_code"] = failure.exit_code if isinstance(failure, Terminated) else 130  # 143, SIGINT 130
        k, e = self.count, self.extremes
        return RunResult(t=self.times[:k], data={name: v[:k] for name, v in self.buffers.items()}, status=status,
                         message=message, t_stop=t_stop, nfev=nfev, nsteps=nsteps, wall_time_s=wall,
                         max_closure_position=e.closure_position, max_closure_velocity=e.closure_velocity,
                         max_cond_Je=e.cond_Je, max_cond_JoJ=e.cond_JoJ, extra=extra)


def progress_bar(duration: float, progress: bool | None) -> Any:
    """A tqdm bar over ``duration`` simulated seconds, shown after 1 s of wall time; None when not wanted.

    Args:
        duration: Simulated time [s].
        progress: Show it; None shows it when stderr is a terminal.
    """
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=duration, unit="s", unit_scale=False, delay=1.0, leave=False,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]")
