"""The simulation loop: one system, whatever the timebase.

A :class:`Simulation` is a plant, a controller, a desired trajectory and a
disturbance in one closed loop (:class:`~cooppin.sim.closed_loop.ClosedLoop`:
the evaluation at an instant, the rows a sample logs). How time advances is an
attribute of it, as python-control keeps one system class and makes the
timebase an attribute: its ``digital`` options. With ``rate_hz = 0`` (the
default) the run is continuous (:func:`~cooppin.sim.continuous.run_continuous`:
the closed loop as one ODE, the internal-force loop of eq. (35) solved with the
plant at every evaluation); with ``rate_hz > 0`` it is sampled
(:func:`~cooppin.sim.sampled.run_sampled`: a digital controller at a fixed
rate, the plant integrated between samples). Both log into one
:class:`~cooppin.sim.runlog.RunLog` and return the same :class:`RunResult`.

At every logged sample the run is checked: finite numbers, J_ei and J_o^T
J_o not singular (:data:`~cooppin.system.conditioning.JE_COND_MAX`,
:data:`~cooppin.system.conditioning.JOJ_COND_MAX`). A cooppin error
(singular configuration, IK failure, non-finite state) stops the run cleanly:
the samples logged so far are kept and the status says why and when.
"""

from __future__ import annotations

import numpy as np

from cooppin.errors import OptionError
from cooppin.sim.closed_loop import FD_STEP, ClosedLoop, Evaluation, PerState, Rows, Start
from cooppin.sim.continuous import SAMPLE_BATCH, run_continuous
from cooppin.sim.integrators import DEFAULT, IntegratorSpec
from cooppin.sim.runlog import LOGGED, Extremes, OnLogged, RunResult, progress_bar, stop_status
from cooppin.sim.sampled import run_sampled

__all__ = ["FD_STEP", "LOGGED", "SAMPLE_BATCH", "Evaluation", "Extremes", "PerState", "RunResult", "Rows",
           "Simulation", "Start", "progress_bar", "stop_status"]


class Simulation(ClosedLoop):
    """A plant, a controller, a desired trajectory and a disturbance, in one loop that runs.

    Built as its :class:`~cooppin.sim.closed_loop.ClosedLoop` (the same arguments); its ``digital``
    options say whether :meth:`run` is continuous or sampled.
    """

    def run(self, initial: Start, duration: float, integrator: IntegratorSpec = DEFAULT, log_rate: float = 200.0,
            progress: bool | None = None, on_logged: OnLogged | None = None) -> RunResult:
        """Simulate from ``initial`` (an InitialCondition) for ``duration`` seconds.

        Args:
            initial: The start (joint angles closing the chain, payload pose and velocity).
            duration: Simulated time [s].
            integrator: Method and tolerances (of the continuous run; a sampled run steps its plant by RK4).
            log_rate: Samples per second logged [Hz] (samples at k / log_rate).
            progress: Show a tqdm bar (after 1 s of wall time); default when
                stderr is a terminal.
            on_logged: Called with ``(t, rows)`` each time samples are logged: their
                times (1-D) and ``{quantity: len(t) x width}`` (see :data:`LOGGED`), as
                they enter the record; for watching a run while it is simulated.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise OptionError(f"duration must be > 0 s, got {duration}")
        if not (np.isfinite(log_rate) and log_rate > 0):
            raise OptionError(f"log rate must be > 0 Hz, got {log_rate}")
        if self.digital.sampled:
            return run_sampled(self, initial, duration, log_rate, progress, on_logged)
        return run_continuous(self, initial, duration, integrator, log_rate, progress, on_logged)
