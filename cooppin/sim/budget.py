"""Memory and time budgets of a run, checked before anything is allocated or integrated.

Beside the loop (:mod:`cooppin.sim.loop`, :mod:`cooppin.sim.sampled`): the log buffers a run
allocates up front must fit in memory, and an integrator's settings must be ones it can meet
within the runaway guard's evaluations per simulated second. Each refusal is one
:class:`~cooppin.errors.OptionError` line.
"""

from __future__ import annotations

import math

import numpy as np

from cooppin.errors import OptionError
from cooppin.sim import integrators
from cooppin.sim.integrators import IntegratorSpec

#: Largest memory [bytes] a run may ask for up front: the log buffers (duration x log rate
#: samples of 7n + 5N + 3mn float64 each) and an implicit integrator's Jacobian. The run is
#: refused, before anything is allocated, above this or above the memory available now.
MAX_RUN_BYTES = 2 * 1024**3
#: Smallest relative tolerance an adaptive integrator can meet (100 x machine epsilon; scipy
#: raises smaller ones to this with a warning).
MIN_RTOL = 100 * float(np.finfo(float).eps)
#: Largest relative tolerance accepted.
MAX_RTOL = 1.0
#: Smallest absolute tolerance accepted (states in metres and radians: round-off below it).
MIN_ATOL = 1e-14


def _samples(duration: float, log_rate: float) -> float:
    """Rows of the log: one at t = 0 and one each 1 / log_rate (inf when the product is not finite)."""
    product = duration * log_rate
    return math.floor(product + 1e-9) + 1 if math.isfinite(product) else math.inf


def available_memory() -> int | None:
    """Memory [bytes] available to a new allocation now (Linux ``MemAvailable``), None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _memory_cap() -> tuple[int, str]:
    """The memory a run may take, and how an error names it."""
    avail = available_memory()
    if avail is not None and avail < MAX_RUN_BYTES:
        return avail, "the memory available now"
    return MAX_RUN_BYTES, f"the {MAX_RUN_BYTES / 1024**3:g} GiB cooppin allows a run"



def check_log_size(n: int, m: int, duration: float, log_rate: float) -> None:
    """Refuse a run whose log buffers would not fit, before anything is allocated.

    The loop allocates ``duration x log_rate + 1`` rows of ``7n + 5N + 3mn`` float64 up front
    (n task coordinates, N = m n joints for m non-redundant arms).

    Args:
        n: The task dimension.
        m: The number of arms.
        duration: Simulated time [s].
        log_rate: Samples per second [Hz].

    Raises:
        OptionError: The buffers would need more than :data:`MAX_RUN_BYTES` or the memory available now.
    """
    width = 7 * n + 5 * m * n + 3 * m * n
    samples = _samples(duration, log_rate)
    need = samples * width * 8.0
    cap, what = _memory_cap()
    if not need <= cap:
        largest = max(1, int(cap // (width * 8)) - 1)
        raise OptionError(
            f"duration {duration:g} s at log rate {log_rate:g} Hz logs {samples:.4g} samples of {width} values "
            f"({need / 1024**3:.3g} GiB), more than {what}; log at most {largest} samples "
            "(shorter --duration or lower --log-rate)")



def check_integrator(spec: IntegratorSpec, state_dim: int) -> None:
    """Refuse integrator settings that cannot work.

    It refuses a tolerance no method meets, a step that would trip the runaway guard at once, or an
    implicit method's Jacobian that would not fit in memory.

    Args:
        spec: The integrator settings.
        state_dim: Dimension of the integrated state.

    Raises:
        OptionError: For settings that cannot work (one line).
    """
    if spec.method != "rk4":
        if not MIN_RTOL <= spec.rtol <= MAX_RTOL:
            raise OptionError(f"integrator rtol = {spec.rtol:g} is outside [{MIN_RTOL:.3g}, {MAX_RTOL:g}] "
                              "(100 x machine epsilon is the smallest an integrator can meet)")
        if spec.atol < MIN_ATOL:
            raise OptionError(f"integrator atol = {spec.atol:g} is below {MIN_ATOL:g} (round-off of states in "
                              "metres and radians)")
    guard = integrators.MAX_EVALUATIONS_PER_SECOND
    if spec.step > 0:
        per_second = (4.0 if spec.method == "rk4" else 1.0) / spec.step
        if per_second > guard:
            raise OptionError(f"integrator step {spec.step:g} s needs {per_second:.3g} evaluations per simulated "
                              f"second, more than the {guard} the runaway guard allows")
    dense = spec.method != "cvode" or state_dim <= integrators.CVODE_DENSE_MAX  # else matrix-free GMRES
    if spec.method in integrators.IMPLICIT and dense:
        need = 8.0 * (state_dim + 1) ** 2 * 3  # the Jacobian, its LU factors and the batch that builds it
        cap, what = _memory_cap()
        if need > cap:
            raise OptionError(f"integrator {spec.method} needs {need / 1024**3:.3g} GiB for the Jacobian of "
                              f"{state_dim} states, more than {what}; choose an explicit method (rk45, dop853, rk4)")
