"""The controller interface, and what a controller may know.

A controller sees only what a real controller would measure: q, dq, x_o,
dx_o (:class:`~cooppin.plants.Measurement`), the grasp wrenches F_e, and the
desired trajectory (:class:`Reference`). It knows the arms' kinematics and the
grasp geometry (the paper's Assumption 3) through :class:`Kinematics`, never
the plant's dynamics or tau_d.

A controller's own state (integrals, adaptive weights) is a vector ``z``
integrated with the plant's. Its output is a :class:`ControlLaw`, affine in
the measured grasp wrenches, ``tau = tau_free + force_gain @ F_e``: that is how
the paper's internal-force feedback (35), which has no filter, is closed
instantaneously by the simulation loop (DESIGN.md, trap 1).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from cooppin.errors import OptionError, SingularityError
from cooppin.plants.base import Measurement
from cooppin.system.cooperative import JE_COND_MAX, CooperativeSystem
from cooppin.system.grasp import JOJ_COND_MAX


class Reference(NamedTuple):
    """The desired motion at one instant.

    Attributes:
        t: Time [s].
        x, dx, ddx: x_od, dx_od, ddx_od (task coordinates / world-aligned rates).
        F_Id: Desired internal wrenches F_Id (mn).
    """

    t: float
    x: object
    dx: np.ndarray
    ddx: np.ndarray
    F_Id: np.ndarray


class ControlLaw(NamedTuple):
    """``tau = tau_free + force_gain @ F_e`` (force_gain None: no force feedback).

    ``state_rate`` is dz/dt when it does not depend on F_e (the PIDs: the
    integrated error), so the loop need not ask :meth:`Controller.state_derivative`.
    """

    tau_free: np.ndarray
    force_gain: np.ndarray | None = None
    state_rate: np.ndarray | None = None


class Kinematics:
    """The kinematic knowledge a controller has: J_ei(q_i), J_o(x_o) and the force split.

    Built from a :class:`CooperativeSystem`, it exposes only kinematic
    quantities (no D, C, G, no disturbance).
    """

    def __init__(self, system: CooperativeSystem):
        self._arms = system.arms
        self._stack = system.stack
        self._cond_limits = np.array([JE_COND_MAX] * system.m + [JOJ_COND_MAX])
        self.grasps = system.grasps
        self.task = system.task
        self.n, self.m, self.N = system.n, system.m, system.N
        self.dofs = system.dofs
        self.slices = system.joint_slices

    def arm_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """J_ei(q_i) for every arm (world-aligned task rows)."""
        return [arm.jacobian(q[sl]) for arm, sl in zip(self._arms, self.slices)]

    def joint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_e = blockdiag(J_ei(q_i)) of eq. (3), mn x N (B x mn x N for a batch of q)."""
        return self._stack.jacobian(q)

    def condition_numbers(self, q: np.ndarray, pose) -> np.ndarray:
        """[cond(J_e1), ..., cond(J_em), cond(J_o^T J_o)] from one batched SVD (inf when singular);
        for a batch of states (planar), one row per state."""
        J = self.joint_jacobian(q)
        n = self.n
        blocks = [J[..., i * n : (i + 1) * n, sl] for i, sl in enumerate(self.slices)]
        J_o = self.grasps.force_matrices(pose)[0]
        stack = np.stack([*blocks, J_o.mT @ J_o], axis=-3)
        sv = np.linalg.svd(stack, compute_uv=False)
        small = sv[..., -1]
        return np.where(small > 0, sv[..., 0] / np.where(small > 0, small, 1.0), np.inf)

    def regular(self, conds: np.ndarray) -> np.ndarray:
        """For rows of :meth:`condition_numbers`: True where every condition number is below its threshold."""
        return np.all(conds < self._cond_limits, axis=-1)

    def singularity(self, conds: np.ndarray) -> SingularityError | None:
        """The error for a row of :meth:`condition_numbers` past :data:`JE_COND_MAX` or
        :data:`JOJ_COND_MAX` (None when the configuration is regular)."""
        for arm, c in zip(self._arms, conds[:-1]):
            if not c < JE_COND_MAX:
                return SingularityError(f"{arm.name}: J_e is singular (condition number {c:.3g} > {JE_COND_MAX:.0e})")
        if not conds[-1] < JOJ_COND_MAX:
            return SingularityError(f"J_o^T J_o is singular (condition number {conds[-1]:.3g} > {JOJ_COND_MAX:.0e})")
        return None

    def grasp_matrix(self, pose) -> np.ndarray:
        """J_o(x_o), eq. (10)."""
        return self.grasps.stacked(pose)

    def joint_transpose(self, jacobians: Sequence[np.ndarray], wrenches: np.ndarray) -> np.ndarray:
        """J_e^T F for block-diagonal J_e, eq. (34): stacked torques (N)."""
        n = self.n
        return np.concatenate([J.T @ wrenches[i * n : (i + 1) * n] for i, J in enumerate(jacobians)])

def diagonal(name: str, values, size: int, allow_zero: bool = False) -> np.ndarray:
    """A validated diagonal gain: a scalar or ``size`` finite values, > 0 (>= 0 with allow_zero)."""
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(size, arr[0])
    if arr.size != size:
        raise OptionError(f"gain {name} needs 1 or {size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise OptionError(f"gain {name} has non-finite values: {arr.tolist()}")
    if np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise OptionError(f"gain {name} must be {bound}, got {arr.tolist()}")
    return arr


class Controller(ABC):
    """Interface of the controllers (see the module docstring)."""

    #: Short name used in records and on the command line.
    name: str
    #: Integrator settings this controller runs best with (``method``, ``rtol``,
    #: ``atol``, ``step``), used unless the scenario or the user says otherwise;
    #: None for the package default.
    preferred_integrator: dict | None = None
    #: True when :meth:`law` and :meth:`state_derivative` also accept a batch of
    #: measurements and states (leading axis B, planar task), as the simulation
    #: loop uses for finite-difference Jacobians and logged samples.
    supports_batch: bool = False

    def __init__(self, kinematics: Kinematics):
        self.kin = kinematics
        self.state = self.initial_state()

    @property
    @abstractmethod
    def state_dim(self) -> int:
        """Length of the controller's state vector z."""

    def initial_state(self) -> np.ndarray:
        """z at t = 0 (zeros: integrals and adaptive weights start at zero)."""
        return np.zeros(self.state_dim)

    def reset(self) -> None:
        """Forget the integrals and adapted weights."""
        self.state = self.initial_state()

    @abstractmethod
    def law(self, meas: Measurement, ref: Reference, z: np.ndarray) -> ControlLaw:
        """The torque law at this instant (see :class:`ControlLaw`)."""

    @abstractmethod
    def state_derivative(self, meas: Measurement, ref: Reference, z: np.ndarray, F_e: np.ndarray) -> np.ndarray:
        """dz/dt given the measured grasp wrenches F_e."""

    @abstractmethod
    def parameters(self) -> dict[str, list]:
        """The adjustable parameters (Table 1), name -> values."""

    def parameter_count(self) -> int:
        """Number of adjustable scalars (Table 1, counted from :meth:`parameters`)."""
        return int(sum(np.asarray(v).size for v in self.parameters().values()))

    def describe(self) -> dict:
        """JSON-ready description for run records."""
        return {"name": self.name, "parameters": {k: np.asarray(v).tolist() for k, v in self.parameters().items()},
                "parameter_count": self.parameter_count(), "state_dim": self.state_dim}


def tracking_error(kin: Kinematics, ref: Reference, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
    """e_o = x_od - x_o and de_o = dx_od - dx_o, eq. (26) (SO(3) log for spatial poses)."""
    return kin.task.difference(ref.x, meas.pose), ref.dx - meas.velocity
