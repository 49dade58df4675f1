"""Controllers that signal their own process, so that a test can interrupt a run at a known
moment (tests/hostile/test_hostile_signals.py): ``--controller tests/data/hostile_signals.py:TermAtPointTwo``."""

import os
import signal

import numpy as np

from cooppin import Controller


class _SelfSignal(Controller):
    """A PD law in object space that sends ``SIGNAL`` to its own process once t >= ``AT``."""

    SIGNAL = signal.SIGTERM
    AT = 0.2

    def __init__(self, kinematics, kp=900.0, kd=60.0):
        super().__init__(kinematics)
        self.kp, self.kd = kp, kd
        self._sent = False

    def law(self, meas, ref, z):
        if not self._sent and float(np.max(ref.t)) >= self.AT:
            self._sent = True
            os.kill(os.getpid(), self.SIGNAL)
        e, de = self.tracking_error(meas, ref)
        return self.object_law(meas, ref, self.kp * e + self.kd * de)


class TermAtPointTwo(_SelfSignal):
    name = "term_at_0.2"


class IntAtPointTwo(_SelfSignal):
    name = "int_at_0.2"
    SIGNAL = signal.SIGINT


class TermWhenBuilt(_SelfSignal):
    """SIGTERM while the run is being prepared, before the simulation starts."""

    name = "term_when_built"

    def __init__(self, kinematics, kp=900.0, kd=60.0):
        super().__init__(kinematics, kp, kd)
        os.kill(os.getpid(), signal.SIGTERM)
