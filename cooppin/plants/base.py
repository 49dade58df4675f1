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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cooppin.linalg import mv
from cooppin.model.task_space import Pose
from cooppin.signals import Measurement
from cooppin.system.closed_chain import BAUMGARTE_KD, BAUMGARTE_KP, check_baumgarte
from cooppin.system.cooperative import CooperativeSystem
from cooppin.system.object_space import JointValues

#: Torques as a plant takes them: stacked (N, or B x N for a batch), one vector per arm, or None (zero).
Torques = np.ndarray | Sequence[np.ndarray] | None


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
    are then arrays, one value per state).
    """

    derivative: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    pose: Pose
    velocity: np.ndarray
    acceleration: np.ndarray
    F_e: np.ndarray
    F_I: np.ndarray
    closure_position: float | np.ndarray
    closure_velocity: float | np.ndarray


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
        F_e: np.ndarray = self.force_offset + mv(self.force_gain, tau)
        return F_e

    @abstractmethod
    def derivative(self, tau: np.ndarray) -> np.ndarray:
        """Time derivative of the plant state for the joint torques ``tau`` (a fresh array)."""

    @abstractmethod
    def output(self, tau: np.ndarray) -> PlantOutput:
        """Everything logged at this instant for torques tau."""


class Plant(ABC):
    """Interface shared by the plants.

    :class:`~cooppin.plants.FullOrderPlant` and :class:`~cooppin.plants.ReducedPlant` implement it.

    Args:
        system: The cooperative system (the truth) the plant simulates.

    Every evaluation takes the time ``t`` [s], the ``state``, the joint torques ``tau`` and the
    disturbance torques ``tau_d`` (None: zero), stacked over the arms.
    """

    #: Short name used in records and on the command line.
    name: str
    #: True when :meth:`prepare` also accepts a batch of states (B x state_dim)
    #: and gives a :class:`Prepared` whose every array has that leading axis.
    supports_batch: bool = False

    def __init__(self, system: CooperativeSystem) -> None:
        self.system = system

    @property
    @abstractmethod
    def state_dim(self) -> int:
        """Length of the state vector."""

    @abstractmethod
    def initial_state(self, q0: JointValues, pose0: Pose, velocity0: ArrayLike | None = None) -> np.ndarray:
        """State for joint positions ``q0`` (closing the chain at ``pose0``).

        The payload velocity is ``velocity0`` (default zero); the joint velocities follow (22).
        """

    @abstractmethod
    def prepare(self, t: float, state: np.ndarray, tau_d: np.ndarray | None = None) -> Prepared:
        """The state-dependent part of an evaluation at time ``t`` with disturbance torques ``tau_d``.

        Explained at the top of ``cooppin/plants/base.py``.
        """

    @abstractmethod
    def measure(self, state: np.ndarray) -> Measurement:
        """What the controller sees at ``state``."""

    @abstractmethod
    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        """The payload's integration coordinates within a state vector."""

    def evaluate(self, t: float, state: np.ndarray, tau: Torques, tau_d: np.ndarray | None = None) -> PlantOutput:
        """Derivative and logged outputs at (``t``, ``state``) for torques ``tau`` (N) and ``tau_d``."""
        return self.prepare(t, state, tau_d).output(self._stack(tau))

    def derivative(self, t: float, state: np.ndarray, tau: Torques, tau_d: np.ndarray | None = None) -> np.ndarray:
        """Time derivative of the state at ``t`` for torques ``tau`` and ``tau_d`` (a fresh array)."""
        return self.prepare(t, state, tau_d).derivative(self._stack(tau))

    def sense(self, t: float, state: np.ndarray, tau: Torques,
              tau_d: np.ndarray | None = None) -> tuple[Measurement, np.ndarray]:
        """What the sensors read at (``t``, ``state``) while torques tau (and ``tau_d``) act: the measurement and F_e.

        A sampled controller's reading, where the torque is known (held) and no gain in it is needed.
        """
        prep = self.prepare(t, state, tau_d)
        return prep.measurement, prep.forces(self._stack(tau))

    def _stack(self, values: Torques) -> np.ndarray:
        if values is None:
            return np.zeros(self.system.N)
        if isinstance(values, (tuple, list)):
            return np.concatenate([np.asarray(v, dtype=float) for v in values])
        return np.asarray(values, dtype=float)


class JointSpacePlant(Plant):
    """A plant that integrates every joint and the payload, the grasps held as constraints.

    Its state is ``[q (N), payload coordinates (3 planar, 7 spatial), dq (N), dx_o (n)]``, and
    its unknowns at a state ``z = [ddq (N), ddx_o (n), F_e (mn)]`` are affine in tau. The
    numpy full-order plant and the Pinocchio plant share this layout, so their records and
    their states are interchangeable.

    Args:
        system: The cooperative system.
        baumgarte: (K_p [1/s^2], K_d [1/s]) of the drift stabilization, >= 0.
    """

    def __init__(self, system: CooperativeSystem,
                 baumgarte: tuple[float, float] = (BAUMGARTE_KP, BAUMGARTE_KD)) -> None:
        super().__init__(system)
        self.baumgarte = check_baumgarte(baumgarte)
        s = system
        self._nc = s.task.coord_dim
        self._iq = slice(0, s.N)
        self._ix = slice(s.N, s.N + self._nc)
        self._idq = slice(s.N + self._nc, 2 * s.N + self._nc)
        self._iv = slice(2 * s.N + self._nc, 2 * s.N + self._nc + s.n)

    @property
    def state_dim(self) -> int:
        """2N + coord_dim + n: ``[q, payload coordinates (3 planar, 7 spatial), dq, dx_o]``."""
        return 2 * self.system.N + self._nc + self.system.n

    def initial_state(self, q0: JointValues, pose0: Pose, velocity0: ArrayLike | None = None) -> np.ndarray:
        """``[q0, coordinates of pose0, dq0, velocity0]``, with dq0 from (22) for the payload velocity."""
        s = self.system
        v0 = np.zeros(s.n) if velocity0 is None else np.asarray(velocity0, dtype=float)
        qs = s.per_arm(q0)
        dqs = s.joint_velocities(qs, pose0, v0)
        return np.concatenate([np.concatenate(qs), s.task.to_coords(pose0), np.concatenate(dqs), v0])

    def split_state(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, payload coordinates, dq, dx_o) views of a state vector (or of each state of a batch)."""
        return state[..., self._iq], state[..., self._ix], state[..., self._idq], state[..., self._iv]

    def payload_coords(self, state: np.ndarray) -> np.ndarray:
        """The entries after q (3 planar, 7 spatial), a view; of each state of a batch too."""
        return state[..., self._ix]

    def measure(self, state: np.ndarray) -> Measurement:
        """Copies of q, dq and dx_o from the state, and the payload pose of its coordinates."""
        q, xc, dq, v = self.split_state(state)
        return Measurement(q=q.copy(), dq=dq.copy(), pose=self.system.task.from_coords(xc), velocity=v.copy())

    def closure_gaps(self, q: np.ndarray, dq: np.ndarray, pose: Pose,
                     velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e_p, e_v): each end effector's pose gap to its grasp and ``J_e dq - J_o dx_o``, stacked (mn each).

        At joint positions ``q`` and rates ``dq``, the payload at ``pose`` moving at ``velocity``.

        From the arms' forward kinematics and the grasp layer (world-aligned task coordinates);
        of each state of a planar batch too.
        """
        s = self.system
        J_o, _, targets = s.grasps.stacked_kinematics(pose, velocity)
        e_p = s.task.closure_gaps(s.stack.poses(q), targets)
        e_v: np.ndarray = mv(s.stack.jacobian(q), dq) - mv(J_o, velocity)
        return e_p, e_v


def _largest(gaps: np.ndarray) -> float | np.ndarray:
    """Largest |entry| of the stacked gaps: a float, or one per state of a batch."""
    worst = np.abs(gaps).max(axis=-1)
    return float(worst) if worst.ndim == 0 else worst


class ChainPrepared(Prepared):
    """A :class:`JointSpacePlant` at one state (or a batch): its unknowns ``z = z0 + Z tau``.

    Args:
        plant: The plant.
        state: The state (or a batch of states).
        z0: ``[ddq, ddx_o, F_e]`` at tau = 0; ``Z`` its gain d z / d tau.
        pose: The payload pose of the state.
        gaps: The closure gaps (e_p, e_v) when already known, else None (computed for an output).
    """

    def __init__(self, plant: JointSpacePlant, state: np.ndarray, z0: np.ndarray, Z: np.ndarray, pose: Pose,
                 gaps: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        s = plant.system
        q, xc, dq, v = plant.split_state(state)
        self._plant = plant
        self._z0, self._Z = z0, Z
        self._N, self._n = s.N, s.n
        self._pose, self._q, self._dq, self._v = pose, q, dq, v
        self._rate = s.task.coords_rate(xc, v)
        self._gaps = gaps
        f = slice(s.N + s.n, None)
        self.force_offset = z0[..., f]
        self.force_gain = Z[..., f, :]
        self.measurement = Measurement(q=q.copy(), dq=dq.copy(), pose=pose, velocity=v.copy())

    def _unknowns(self, tau: np.ndarray) -> np.ndarray:
        z: np.ndarray = self._z0 + mv(self._Z, tau)
        return z

    def derivative(self, tau: np.ndarray) -> np.ndarray:
        """``[dq, payload coordinates' rate, ddq, ddx_o]`` for torques tau (a fresh array)."""
        z = self._unknowns(tau)
        return np.concatenate([self._dq, self._rate, z[..., : self._N + self._n]], axis=-1)

    def output(self, tau: np.ndarray) -> PlantOutput:
        """The logged outputs for torques tau (the closure gaps from the arms' kinematics unless known)."""
        s = self._plant.system
        z = self._unknowns(tau)
        N, n = self._N, self._n
        F_e = z[..., N + n :]
        F_I = mv(s.grasps.force_matrices(self._pose).N, F_e)  # N F_e, eq. (13)
        gaps = self._gaps
        if gaps is None:
            gaps = self._plant.closure_gaps(self._q, self._dq, self._pose, self._v)
        return PlantOutput(
            derivative=np.concatenate([self._dq, self._rate, z[..., : N + n]], axis=-1),
            q=self._q.copy(),
            dq=self._dq.copy(),
            ddq=z[..., :N].copy(),
            pose=self._pose,
            velocity=self._v.copy(),
            acceleration=z[..., N : N + n].copy(),
            F_e=F_e.copy(),
            F_I=F_I,
            closure_position=_largest(gaps[0]),
            closure_velocity=_largest(gaps[1]),
        )
