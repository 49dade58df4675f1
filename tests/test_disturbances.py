"""Disturbances: eq. (98) on every arm, and the scenario tables that build them."""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.errors import ScenarioError
from cooppin.sim.disturbances import disturbance_from_dict


def test_paper_disturbance_eq98_on_every_arm():
    d = disturbance_from_dict({"kind": "paper", "scale": 0.5}, (3, 3, 3))
    for t in (0.0, 0.4, 2.2):
        one = 0.5 * np.array([2 + np.cos(2 * t), np.sin(t) + np.cos(t), 2 + 2 * np.sin(2 * t)])
        np.testing.assert_allclose(d(t), np.tile(one, 3), rtol=1e-15)


def test_none_and_sines():
    np.testing.assert_array_equal(disturbance_from_dict({"kind": "none"}, (3, 6))(1.0), np.zeros(9))
    d = disturbance_from_dict({"kind": "sines", "bias": 0.1, "amplitude": [1, 2], "omega": 3.0, "phase": 0.5}, (2,))
    np.testing.assert_allclose(d(0.7), [0.1 + np.sin(2.6), 0.1 + 2 * np.sin(2.6)], rtol=1e-15)


@pytest.mark.parametrize("spec,dofs,msg", [
    ({"kind": "wind"}, (3,), "unknown disturbance kind 'wind'"),
    ({"kind": "sines", "omega": 1.0}, (3,), "needs parameter 'amplitude'"),
    ({"kind": "paper", "gain": 2}, (3,), "unknown parameters: gain"),
    ({"kind": "paper"}, (6, 6), "defined for 3-joint arms"),
    ({"kind": "sines", "amplitude": [1, 2], "omega": 1.0}, (3,), "needs 1 or 3 finite values"),
])
def test_bad_tables(spec, dofs, msg):
    with pytest.raises(ScenarioError, match=msg):
        disturbance_from_dict(spec, dofs)
