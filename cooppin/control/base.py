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

from cooppin.errors import OptionError
from cooppin.plants.base import Measurement
from cooppin.system.cooperative import JE_COND_MAX, CooperativeSystem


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
        self.grasps = system.grasps
        self.task = system.task
        self.n, self.m, self.N = system.n, system.m, system.N
        self.dofs = system.dofs
        self.slices = system.joint_slices
        self._split = system.split_joints

    def arm_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """J_ei(q_i) for every arm (world-aligned task rows)."""
        return [arm.jacobian(q[sl]) for arm, sl in zip(self._arms, self.slices)]

    def check_conditioning(self, q: np.ndarray, pose) -> tuple[float, float]:
        """(largest cond(J_ei), cond(J_o^T J_o)) from one batched SVD.

        Raises:
            SingularityError: Past :data:`JE_COND_MAX` or :data:`JOJ_COND_MAX`.
        """
        from cooppin.errors import SingularityError
        from cooppin.system.grasp import JOJ_COND_MAX

        jacobians = self.arm_jacobians(q)
        J_o = self.grasps.force_matrices(pose)[0]
        sv = np.linalg.svd(np.stack([*jacobians, J_o.T @ J_o]), compute_uv=False)
        conds = np.where(sv[:, -1] > 0, sv[:, 0] / np.where(sv[:, -1] > 0, sv[:, -1], 1.0), np.inf)
        for arm, c in zip(self._arms, conds[:-1]):
            if not c < JE_COND_MAX:
                raise SingularityError(f"{arm.name}: J_e is singular (condition number {c:.3g} > {JE_COND_MAX:.0e})")
        if not conds[-1] < JOJ_COND_MAX:
            raise SingularityError(f"J_o^T J_o is singular (condition number {conds[-1]:.3g} > {JOJ_COND_MAX:.0e})")
        return float(np.max(conds[:-1])), float(conds[-1])

    def grasp_matrix(self, pose) -> np.ndarray:
        """J_o(x_o), eq. (10)."""
        return self.grasps.stacked(pose)

    def joint_transpose(self, jacobians: Sequence[np.ndarray], wrenches: np.ndarray) -> np.ndarray:
        """J_e^T F for block-diagonal J_e, eq. (34): stacked torques (N)."""
        n = self.n
        return np.concatenate([J.T @ wrenches[i * n : (i + 1) * n] for i, J in enumerate(jacobians)])

    def joint_transpose_matrix(self, jacobians: Sequence[np.ndarray]) -> np.ndarray:
        """blockdiag(J_ei^T), N x mn."""
        out = np.zeros((self.N, self.m * self.n))
        for i, (J, sl) in enumerate(zip(jacobians, self.slices)):
            out[sl, i * self.n : (i + 1) * self.n] = J.T
        return out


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
