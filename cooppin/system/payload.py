"""The payload: a rigid body whose motion is eq. (9),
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

from cooppin.errors import ScenarioError
from cooppin.model.task_space import PLANAR, TaskSpace, task_space


def skew(v: np.ndarray) -> np.ndarray:
    """S(v), the matrix with S(v) x = v x x."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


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

    def __post_init__(self):
        object.__setattr__(self, "task", task_space(self.task))
        if not (np.isfinite(self.mass) and self.mass > 0.0):
            raise ScenarioError(f"payload mass must be > 0 kg, got {self.mass}")
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ScenarioError(f"gravity must be 3 finite numbers [m/s^2], got {self.gravity}")
        if self.task.dim == 3:
            inertia = float(np.asarray(self.inertia, dtype=float).reshape(()))
            if not (np.isfinite(inertia) and inertia > 0.0):
                raise ScenarioError(f"planar payload inertia must be > 0 kg m^2, got {self.inertia}")
            object.__setattr__(self, "inertia", inertia)
        else:
            arr = np.asarray(self.inertia, dtype=float)
            if arr.shape == (3,):
                arr = np.diag(arr)
            if arr.shape != (3, 3) or not np.allclose(arr, arr.T) or np.linalg.eigvalsh(arr)[0] <= 0.0:
                raise ScenarioError("payload inertia must be a 3x3 SPD matrix or 3 positive values, "
                                    f"got {self.inertia}")
            object.__setattr__(self, "inertia", arr)
        size = np.asarray(self.size, dtype=float)
        if size.shape != (3,) or np.any(~np.isfinite(size)) or np.any(size <= 0):
            raise ScenarioError(f"payload size must be 3 positive lengths [m], got {self.size}")
        gvec = np.asarray(self.gravity, dtype=float)
        if self.task.dim == 3:
            weight = np.array([-self.mass * gvec[0], -self.mass * gvec[1], 0.0])
            inertia_matrix = np.diag([self.mass, self.mass, self.inertia])
        else:
            weight = np.concatenate([-self.mass * gvec, np.zeros(3)])
            inertia_matrix = None
        object.__setattr__(self, "_weight", weight)
        object.__setattr__(self, "_planar_D", inertia_matrix)

    @property
    def dim(self) -> int:
        return self.task.dim

    def mass_matrix(self, pose) -> np.ndarray:
        """D_o(x_o) of eqs. (9), (92)."""
        if self.dim == 3:
            return self._planar_D.copy()
        R = pose.rotation
        D = np.zeros((6, 6))
        D[:3, :3] = self.mass * np.eye(3)
        D[3:, 3:] = R @ self.inertia @ R.T
        return D

    def coriolis_matrix(self, pose, velocity: np.ndarray) -> np.ndarray:
        """C_o(x_o, dx_o) of eq. (9) (zero for the planar payload)."""
        if self.dim == 3:
            return np.zeros((3, 3))
        R = pose.rotation
        Iw = R @ self.inertia @ R.T
        w = np.asarray(velocity, dtype=float)[3:]
        C = np.zeros((6, 6))
        C[3:, 3:] = 0.5 * (skew(w) @ Iw - Iw @ skew(w) - skew(Iw @ w))
        return C

    def gravity_vector(self, pose=None) -> np.ndarray:
        """G_o of eqs. (9), (92): the weight's generalized force, moved to the left side."""
        return self._weight.copy()

    def kinetic_energy(self, pose, velocity: np.ndarray) -> float:
        """1/2 dx_o^T D_o dx_o [J]."""
        v = np.asarray(velocity, dtype=float)
        return 0.5 * float(v @ self.mass_matrix(pose) @ v)

    def potential_energy(self, pose) -> float:
        """-m_o g . p_o [J] (zero at the world origin)."""
        p = np.asarray(pose, dtype=float)[:2] if self.dim == 3 else pose.translation
        g = np.asarray(self.gravity, dtype=float)[: p.size]
        return -self.mass * float(g @ p)
