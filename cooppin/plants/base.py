"""The plant interface: the truth being simulated.

A plant owns a state vector and, for given joint torques tau and disturbance
torques tau_d, returns its time derivative and what a run logs. It never knows
which controller drives it.

Evaluation has two phases. :meth:`Plant.prepare` does all the work that
depends on the state (and tau_d) and returns a :class:`Prepared`: the
:class:`Measurement` a controller may see (q, dq, x_o, dx_o) and the grasp
wrenches as an affine function of the torques, ``F_e = force_offset +
force_gain @ tau``. At a given state every acceleration and every constraint
force is affine in tau, which is what lets the simulation loop close the
paper's instantaneous internal-force loop (35) exactly (docs/design.md, the first numerical trap).
Then ``Prepared.derivative(tau)`` and ``Prepared.output(tau)`` are cheap.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from cooppin.linalg import mv
from cooppin.signals import Measurement
from cooppin.system.cooperative import CooperativeSystem


@dataclass(frozen=True)
class PlantOutput:
    """Everything a run logs at one instant (all stacked over the arms).

    Attributes:
        derivative: Time derivative of the plant state.
        q, dq, ddq: Joint positions, velocities, accelerations (N).
        pose: Payload pose x_o; ``velocity`` dx_o and ``acceleration`` ddx_o (n).
        F_e: Wrench each gripper applies to the payload, task coordinates (mn).
        F_I: Its internal part, in the null space of J_o^T (mn), eq. (13).
        closure_position: Largest gap between an end effector and its grasp [m, rad].
        closure_velocity: Largest velocity gap ``|J_ei dq_i - J_oi dx_o|`` [m/s, rad/s].

    For a batch of states every field has a leading batch axis (the closures
    are then one value per state).
    """

    derivative: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    pose: object
    velocity: np.ndarray
    acceleration: np.ndarray
    F_e: np.ndarray
    F_I: np.ndarray
    closure_position: float
    closure_velocity: float


class Prepared(ABC):
    """A plant at one (t, state, tau_d), before the torques are known.

    Attributes:
        measurement: What the controller sees.
        force_offset: F_e for tau = 0 (mn).
        force_gain: dF_e/dtau (mn x N), so ``F_e = force_offset + force_gain @ tau``.
    """

    measurement: Measurement
    force_offset: np.ndarray
    force_gain: np.ndarray

    def forces(self, tau: np.ndarray) -> np.ndarray:
        """F_e for torques tau (or for each state of a batch)."""
        return self.force_offset + mv(self.force_gain, tau)

    @abstractmethod
    def derivative(self, tau: np.ndarray) -> np.ndarray:
        """Time derivative of the plant state (a fresh array)."""

    @abstractmethod
    def output(self, tau: np.ndarray) -> PlantOutput:
        """Everything logged at this instant for torques tau."""


class Plant(ABC):
    """Interface shared by the plants.

    :class:`~cooppin.plants.FullOrderPlant` and :class:`~cooppin.plants.ReducedPlant` implement it.
    """

    #: Short name used in records and on the command line.
    name: str
    #: True when :meth:`prepare` also accepts a batch of states (B x state_dim)
    #: and gives a :class:`Prepared` whose every array has that leading axis.
    supports_batch: bool = False

    def __init__(self, system: CooperativeSystem):
        self.system = system

    @property
    @abstractmethod
    def state_dim(self) -> int:
        """Length of the state vector."""

    @abstractmethod
    def initial_state(self, q0, pose0, velocity0=None) -> np.ndarray:
        """State for joint positions ``q0`` (closing the chain at ``pose0``).

        The payload velocity is ``velocity0`` (default zero); the joint velocities follow (22).
        """

    @abstractmethod
    def prepare(self, t: float, state: np.ndarray, tau_d=None) -> Prepared:
        """The state-dependent part of an evaluation (explained at the top of ``cooppin/plants/base.py``)."""

    @abstractmethod
    def measure(self, state: np.ndarray) -> Measurement:
        """What the controller sees at ``state``."""

    @abstractmethod
    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        """The payload's integration coordinates within a state vector."""

    def evaluate(self, t: float, state: np.ndarray, tau, tau_d=None) -> PlantOutput:
        """Derivative and logged outputs at ``state`` for torques ``tau`` (N)."""
        return self.prepare(t, state, tau_d).output(self._stack(tau))

    def derivative(self, t: float, state: np.ndarray, tau, tau_d=None) -> np.ndarray:
        """Time derivative of the state (a fresh array)."""
        return self.prepare(t, state, tau_d).derivative(self._stack(tau))

    def _stack(self, values) -> np.ndarray:
        if values is None:
            return np.zeros(self.system.N)
        if isinstance(values, (tuple, list)):
            return np.concatenate([np.asarray(v, dtype=float) for v in values])
        return np.asarray(values, dtype=float)
