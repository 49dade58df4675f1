"""The payload: a rigid body whose motion is eq. (9).

``D_o(x_o) ddx_o + C_o(x_o, dx_o) dx_o + G_o(x_o) = F_o``.

Velocities are world-aligned: planar (vx, vy, wz); spatial (v, w) with v the
velocity of the centre of mass and w the angular velocity in world axes.

- Planar, eq. (92): ``D_o = blockdiag(m_o, m_o, I_o)``, ``C_o = 0``,
  ``G_o = -m_o [g_x, g_y, 0]`` (= ``[0, m_o g, 0]`` for gravity along -y).
- Spatial: ``D_o = blockdiag(m_o I_3, R I_b R^T)`` (I_b the inertia in the body
  frame); ``C_o = blockdiag(0, 1/2 (S(w) I_w - I_w S(w) - S(I_w w)))``, which
  gives ``C_o dx_o = [0, w x I_w w]`` (Euler's equation) and makes
  ``dD_o/dt - 2 C_o = blockdiag(0, S(I_w w))`` skew-symmetric;
  ``G_o = -m_o [g, 0]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from cooppin.errors import ScenarioError
from cooppin.model.task_space import PLANAR, Pose, TaskSpace, task_space
from cooppin.model.task_space import skew as skew  # public here too


@dataclass(frozen=True)
class Payload:
    """A rigid payload.

    Args:
        mass: m_o [kg], > 0.
        inertia: Planar: I_o about z [kg m^2], > 0. Spatial: the 3x3 inertia
            about the centre of mass in the payload frame (or its 3 diagonal
            entries), symmetric positive definite.
        gravity: Gravity vector in the world [m/s^2].
        size: Box dimensions [m] for drawing (x, y, z of the payload frame).
        task: Task space of the payload's pose.
    """

    mass: float
    inertia: object
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    size: tuple[float, float, float] = (1.0, 0.05, 0.05)
    task: TaskSpace = field(default=PLANAR)
    _weight: np.ndarray = field(init=False, repr=False, compare=False)
    _constant_D: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "task", task_space(self.task))
        if not (np.isfinite(self.mass) and self.mass > 0.0):
            raise ScenarioError(f"payload mass must be > 0 kg, got {self.mass}")
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ScenarioError(f"gravity must be 3 finite numbers [m/s^2], got {self.gravity}")
        try:
            object.__setattr__(self, "inertia", self.task.payload_inertia(self.inertia))
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        size = np.asarray(self.size, dtype=float)
        if size.shape != (3,) or np.any(~np.isfinite(size)) or np.any(size <= 0):
            raise ScenarioError(f"payload size must be 3 positive lengths [m], got {self.size}")
        object.__setattr__(self, "_weight", self.task.payload_weight(self.mass, g))
        constant = self.task.payload_dynamics_constant
        object.__setattr__(self, "_constant_D", self.task.payload_mass_matrix(self.mass, self.inertia, None)
                           if constant else None)

    @property
    def constant_dynamics(self) -> bool:
        """True when D_o is constant and C_o zero (the planar payload): the plants fold them in once."""
        return self._constant_D is not None

    @property
    def dim(self) -> int:
        """The task dimension n (3 planar, 6 spatial)."""
        return self.task.dim

    def mass_matrix(self, pose: Pose | None) -> np.ndarray:
        """D_o(x_o) of eqs. (9), (92) at ``pose`` x_o (None: a constant D_o's)."""
        if self._constant_D is not None:
            return self._constant_D.copy()
        return self.task.payload_mass_matrix(self.mass, self.inertia, pose)

    def coriolis_matrix(self, pose: Pose, velocity: np.ndarray) -> np.ndarray:
        """C_o(x_o, dx_o) of eq. (9) at (``pose``, ``velocity``) (zero for the planar payload)."""
        return self.task.payload_coriolis(self.inertia, pose, velocity)

    def gravity_vector(self, pose: Pose | None = None) -> np.ndarray:
        """G_o of eqs. (9), (92): the weight's generalized force, moved to the left side (the same at any ``pose``)."""
        return self._weight.copy()

    def kinetic_energy(self, pose: Pose, velocity: ArrayLike) -> float:
        """1/2 dx_o^T D_o dx_o [J] at ``pose`` x_o and ``velocity`` dx_o."""
        v = np.asarray(velocity, dtype=float)
        return 0.5 * float(v @ self.mass_matrix(pose) @ v)

    def potential_energy(self, pose: Pose) -> float:
        """-m_o g . p_o [J] at ``pose`` x_o (zero at the world origin)."""
        p = self.task.position(pose)
        g = np.asarray(self.gravity, dtype=float)[: p.size]
        return -self.mass * float(g @ p)
