"""The signals between a plant and a controller: what is measured, what is wanted, what is commanded.

These are the only things that cross between :mod:`cooppin.plants` and
:mod:`cooppin.control`, which both import this module and not each other. A
controller sees a :class:`Measurement` (q, dq, x_o, dx_o) and a
:class:`Reference` (x_od, its rates, F_Id), and returns a :class:`ControlLaw`
that is affine in the measured grasp wrenches F_e, so that the simulation loop
can close the paper's internal-force feedback (35) instantaneously.

For a batch of states (planar tasks) every array carries a leading batch axis.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from cooppin.model.task_space import Pose


class Measurement(NamedTuple):
    """What sensors give a controller: joint and payload positions and velocities.

    Attributes:
        q: Stacked joint positions of all arms (N) [rad or m].
        dq: Stacked joint velocities (N) [rad/s or m/s].
        pose: Payload pose x_o (planar: the 3-vector (x, y, theta); spatial: a ``pin.SE3``).
        velocity: Payload velocity dx_o, world-aligned (n) [m/s, rad/s].
    """

    q: np.ndarray
    dq: np.ndarray
    pose: Pose
    velocity: np.ndarray


class Reference(NamedTuple):
    """The desired motion at one instant.

    Attributes:
        t: Time [s].
        x: Desired payload pose x_od (as :attr:`Measurement.pose`).
        dx: dx_od, world-aligned (n).
        ddx: ddx_od (n).
        F_Id: Desired internal wrenches F_Id (mn), task coordinates.
    """

    t: Any  # float, or an array of times for a batch (sim/loop.py indexes it)
    x: Pose
    dx: np.ndarray
    ddx: np.ndarray
    F_Id: np.ndarray


class ControlLaw(NamedTuple):
    """The torques ``tau = tau_free + force_gain @ F_e`` [N m] (``force_gain`` None: no force feedback).

    Attributes:
        tau_free: Torques for F_e = 0 (N).
        force_gain: d tau / d F_e (N x mn), or None.
        state_rate: dz/dt of the controller's state when it does not depend on
            F_e (e.g. an integrated error), so the loop need not call
            :meth:`~cooppin.control.Controller.state_derivative`; None otherwise.
    """

    tau_free: np.ndarray
    force_gain: np.ndarray | None = None
    state_rate: np.ndarray | None = None
