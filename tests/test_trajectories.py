"""Trajectory derivatives against finite differences, and the paper's values."""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.errors import ScenarioError
from cooppin.sim.trajectories import PaperCase1, PaperCase2, circle, ellipse, trajectory_from_dict

H = 1e-5

TRAJ = [
    PaperCase1(),
    PaperCase2(),
    circle((0.0, 2.0), 0.2, 1.5),
    ellipse((0.1, 1.8), 0.3, 0.1, 2.0, theta=0.2),
    trajectory_from_dict({"kind": "sum_of_sines", "offset": [0, 2, 0],
                          "amplitude": [[0.1, 0.05], [0.1, 0.0], [0.02, 0]],
                          "omega": [[1, 3], [2, 1], [1, 1]], "phase": [[0, 1], [0.5, 0], [0, 0]]}),
    trajectory_from_dict({"kind": "constant", "value": [0.0, 2.0, 0.1]}),
]


@pytest.mark.parametrize("traj", TRAJ, ids=lambda t: t.kind)
def test_derivatives_by_finite_differences(traj):
    for t in np.linspace(0.0, 7.0, 50):
        x, dx, ddx = traj.sample(t)
        xp, dxp, _ = traj.sample(t + H)
        xm, dxm, _ = traj.sample(t - H)
        np.testing.assert_allclose(dx, (xp - xm) / (2 * H), atol=1e-8)
        np.testing.assert_allclose(ddx, (dxp - dxm) / (2 * H), atol=1e-7)


def test_paper_formulas_at_sample_times():
    for t in (0.0, 0.7, 2.3):
        x1 = PaperCase1().sample(t)[0]
        expected1 = [
            0.5 * np.cos(t + 4) / (1 + np.sin(t) ** 2),
            0.5 * np.cos(t) * np.sin(t) / (1 + np.sin(t + 4) * np.sin(t)) + 1.65,
            0.0,
        ]
        np.testing.assert_allclose(x1, expected1, atol=1e-15)
        x2 = PaperCase2().sample(t)[0]
        expected2 = [
            0.125 * np.sin(11 * t) + 0.125 * np.sin(2 * t),
            0.125 * np.sin(11 * t + 1.6) + 2 + 0.125 * np.sin(2 * t + 1.6),
            0.0,
        ]
        np.testing.assert_allclose(x2, expected2, atol=1e-15)


def test_circle_is_a_circle():
    c = circle((0.0, 2.0), 0.2, 1.5)
    for t in np.linspace(0, 5, 20):
        x = c.sample(t)[0]
        assert np.hypot(x[0], x[1] - 2.0) == pytest.approx(0.2, abs=1e-14)


@pytest.mark.parametrize("spec,msg", [({"kind": "spiral"}, "unknown trajectory kind"),
                                      ({"kind": "circle", "center": [0, 2]}, "needs parameter 'radius'"),
                                      ({"kind": "constant", "value": [0, 1, 2], "speed": 2},
                                       "unknown parameters: speed")])
def test_bad_specs(spec, msg):
    with pytest.raises(ScenarioError, match=msg):
        trajectory_from_dict(spec)


def test_figure_eight_spatial_derivatives():
    """Position rates by differences; angular velocity from log(R(t+h) R(t-h)^T) / 2h (world axes)."""
    import pinocchio as pin

    from cooppin.sim.trajectories import FigureEight

    traj = trajectory_from_dict({"kind": "figure_eight", "center": [0.4, 0.0, 0.3], "a": 0.08, "b": 0.05,
                                 "omega": 1.3, "tilt": 0.3, "yaw": 0.2, "omega_yaw": 0.7, "rpy": [0.1, -0.2, 0.3]})
    assert isinstance(traj, FigureEight) and traj.dim == 6
    for t in np.linspace(0.0, 5.0, 21):
        x, dx, ddx = traj.sample(t)
        xp, dxp, _ = traj.sample(t + H)
        xm, dxm, _ = traj.sample(t - H)
        np.testing.assert_allclose(dx[:3], (xp[:3] - xm[:3]) / (2 * H), atol=1e-8)
        w = pin.log3(pin.exp3(xp[3:]) @ pin.exp3(xm[3:]).T) / (2 * H)
        np.testing.assert_allclose(dx[3:], w, atol=1e-8)
        np.testing.assert_allclose(ddx, (dxp - dxm) / (2 * H), atol=1e-7)
    with pytest.raises(ScenarioError, match="needs parameter 'omega'"):
        trajectory_from_dict({"kind": "figure_eight", "center": [0, 0, 0], "a": 0.1, "b": 0.1})
