"""The paper's arm from its URDF against closed-form planar 3R expressions.

The expressions below are written from the paper's parameters (lengths, masses,
inertias, centre of mass at each link's midpoint, gravity along -y), not
computed by Pinocchio: absolute link angles alpha_k = q_1 + ... + q_k, centre
of mass of link k at b + sum_{j<k} l_j u(alpha_j) + (l_k / 2) u(alpha_k).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PAPER_INERTIAS, PAPER_LENGTHS, PAPER_MASSES, PAPER_URDF, G, run_cli

TOL = 1e-9


def u(a):
    return np.array([np.cos(a), np.sin(a)])


def uperp(a):
    return np.array([-np.sin(a), np.cos(a)])


def closed_form(q, dq, base=(0.0, 0.0)):
    """D, h = C dq, G, J, dJ dq and pose of the paper's planar 3R, by hand."""
    lengths = PAPER_LENGTHS
    m = PAPER_MASSES
    inertia = PAPER_INERTIAS
    alpha = np.cumsum(q)
    dalpha = np.cumsum(dq)
    # d alpha_k / d q_j = 1 for j <= k.
    A = np.tril(np.ones((3, 3)))
    D = np.zeros((3, 3))
    h = np.zeros(3)
    Gv = np.zeros(3)
    for k in range(3):
        # Jacobian of the COM of link k, and its bias acceleration dJ dq.
        Jc = np.zeros((2, 3))
        bias = np.zeros(2)
        for j in range(k + 1):
            r = lengths[j] if j < k else 0.5 * lengths[j]
            Jc += np.outer(r * uperp(alpha[j]), A[j])
            bias += -r * dalpha[j] ** 2 * u(alpha[j])
        Jw = A[k]
        D += m[k] * Jc.T @ Jc + inertia[k] * np.outer(Jw, Jw)
        h += m[k] * Jc.T @ bias
        Gv += m[k] * Jc.T @ np.array([0.0, G])
    tip = np.asarray(base) + sum(lengths[j] * u(alpha[j]) for j in range(3))
    J = np.zeros((3, 3))
    dJdq = np.zeros(3)
    for j in range(3):
        J[:2] += np.outer(lengths[j] * uperp(alpha[j]), A[j])
        dJdq[:2] += -lengths[j] * dalpha[j] ** 2 * u(alpha[j])
    J[2] = 1.0
    pose = np.array([tip[0], tip[1], alpha[2]])
    return D, h, Gv, J, dJdq, pose


@pytest.fixture(scope="module")
def arm():
    from cooppin.model import Arm, placement

    return Arm(PAPER_URDF, base=placement((-1.0, 0.0, 0.0)), name="arm1")


def random_states(rng, count):
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)


def test_terms_match_closed_form(arm, rng):
    for q, dq in random_states(rng, 200):
        D, h, Gv, J, dJdq, pose = closed_form(q, dq, base=(-1.0, 0.0))
        t = arm.terms(q, dq)
        np.testing.assert_allclose(t.D, D, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.C @ dq, h, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.G, Gv, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.J, J, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.dJ @ dq, dJdq, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.pose, pose, rtol=0, atol=TOL)


def test_single_term_methods_agree_with_terms(arm, rng):
    q, dq = next(random_states(rng, 1))
    t = arm.terms(q, dq)
    np.testing.assert_allclose(arm.mass_matrix(q), t.D, atol=1e-14)
    np.testing.assert_allclose(arm.coriolis_matrix(q, dq), t.C, atol=1e-14)
    np.testing.assert_allclose(arm.gravity(q), t.G, atol=1e-14)
    np.testing.assert_allclose(arm.jacobian(q), t.J, atol=1e-14)
    np.testing.assert_allclose(arm.pose(q), t.pose, atol=1e-14)


def test_angle_is_continuous_not_wrapped(arm):
    q = np.array([3.0, 2.5, 2.0])  # sum 7.5 rad: beyond pi, must not wrap
    assert arm.pose(q)[2] == pytest.approx(7.5, abs=1e-12)


def test_describe_json_matches_closed_form(rng):
    q, dq = next(random_states(rng, 1))
    proc = run_cli("describe", str(PAPER_URDF), "--q", *[repr(float(v)) for v in q],
                   "--dq", *[repr(float(v)) for v in dq], "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    D, h, Gv, J, dJdq, pose = closed_form(q, dq)
    assert out["dof"] == 3
    np.testing.assert_allclose(out["D"], D, atol=TOL)
    np.testing.assert_allclose(np.array(out["C"]) @ dq, h, atol=TOL)
    np.testing.assert_allclose(out["G"], Gv, atol=TOL)
    np.testing.assert_allclose(out["J"], J, atol=TOL)
    np.testing.assert_allclose(out["dJdq"], dJdq, atol=TOL)
    np.testing.assert_allclose(out["pose"], pose, atol=TOL)
