"""The stability conditions (Lemma 1, Theorems 1-2) and the bounds they use.

The formulas are checked against values worked out by hand here, for a small
made-up set of bounds and gains; the Gershgorin bounds of P against P's
eigenvalues; the bounds estimated on the paper's system against closed forms
and against direct evaluations at random states of the sampled region.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cooppin.model import PLANAR
from cooppin.theory.conditions import (
    Bounds,
    H_matrix,
    LinearGains,
    NonlinearGains,
    P_matrix,
    Q1_matrix,
    Q2_matrix,
    choose_mu,
    evaluate,
    feasible,
    lemma,
    psi1_growth,
    scan,
    smallest_feasible,
)

# A made-up system: the numbers are chosen so that the hand computation is short.
HAND = Bounds(xi_m=4.0, xi_M=5.0, sigma_min_Jo=1.0, sigma_max_Jo=2.0, xi_Je_min=0.5, xi_D=3.0, xi_C=1.0,
              xi_G=1.0, xi_tau=0.5, xi_Do=0.5, xi_Co=0.0, xi_Go=2.0, L0=0.1, V_M=0.5, A_M=2.0)
MU = 0.25


def _lambda_max_sym3(a, b, c, d, e, f) -> float:
    """Largest eigenvalue of [[a, b, c], [b, d, e], [c, e, f]] from its characteristic polynomial."""
    p2 = a + d + f
    p1 = a * d + a * f + d * f - b * b - c * c - e * e
    p0 = a * d * f + 2 * b * c * e - a * e * e - d * c * c - f * b * b
    roots = np.roots([1.0, -p2, p1, -p0])
    return float(max(r.real for r in roots))


def _lambda_max_Q1(mu: float) -> float:
    m2 = mu * mu
    return 0.5 * _lambda_max_sym3(0.0, m2, m2, 2 * m2, m2 + mu, 2 * mu)


def test_beta0_by_hand():
    # (B5): xi_M A_M + sigma_max / xi_Je_min (xi_G + xi_tau) + xi_Go + L0 V_M^2
    assert HAND.beta0 == pytest.approx(5 * 2 + 2 / 0.5 * 1.5 + 2 + 0.1 * 0.25, rel=1e-14)
    assert HAND.beta0 == pytest.approx(18.025, rel=1e-14)


def test_lemma_and_theorem_1_by_hand():
    gains = LinearGains([4000.0] * 3, [400.0] * 3, [400.0] * 3)
    ev = evaluate(HAND, gains, MU, y0_norm=1.0)
    # Lemma 1 (40), (41), (45), (46)
    assert ev.s1 == pytest.approx(0.25 * (4000 - 400) - 0.25 * 5 - 0.75 * 400, rel=1e-14)  # 598.75
    assert ev.s1 == pytest.approx(598.75, rel=1e-14)
    assert ev.s2 == pytest.approx(3598.75, rel=1e-14)
    assert ev.s3 == pytest.approx(1.25 * 400 + 0.25 * 4400 + 1.5 * 0.25 * 5, rel=1e-14)  # 1601.875
    assert ev.s4 == pytest.approx(4000 + 2 * 0.25 * 400 + 400 + 1.5 * 0.25 * 5, rel=1e-14)  # 4601.875
    # (43): max{1.5/2 * 5, s3/2, s4/2}; (44): min{0.5/2 * 4, s1/2, s2/2}
    assert ev.lambda_max_P == pytest.approx(4601.875 / 2, rel=1e-14)
    assert ev.lambda_min_P == pytest.approx(1.0, rel=1e-14)
    # H (49) = diag(mu kI, mu kp - mu kd - kI, kd) = diag(100, 500, 400); Q2 (52) = v v^T, v = (mu, mu, 1)
    assert ev.lambda_min_H == pytest.approx(100.0, rel=1e-12)
    assert ev.lambda_max_Q2 == pytest.approx(2 * MU**2 + 1, rel=1e-12)
    lQ1 = _lambda_max_Q1(MU)
    assert ev.lambda_max_Q1 == pytest.approx(lQ1, rel=1e-10)
    # (57)
    lQ2 = 1.125
    psi2 = lQ2 * 0.1 + lQ2 * 0.1 / MU
    psi1 = 100.0 - lQ1 * 5.0 - lQ2 * 0.1 * 0.5 - 2 / MU * 0.1 * 0.5 * lQ2
    psi0 = lQ2 * 18.025 / MU
    assert (ev.psi0, ev.psi1, ev.psi2) == pytest.approx((psi0, psi1, psi2), rel=1e-12)
    # (58)-(61)
    r = math.sqrt(2300.9375 / 1.0)
    root = math.sqrt(psi1**2 - 4 * psi0 * psi2)
    c = ev.conditions
    assert c["(58)"]["value"] == pytest.approx(psi1 - 2 * math.sqrt(psi0 * psi2), rel=1e-12)
    assert c["(59)"]["value"] == pytest.approx(psi1**2 + psi1 * root - 2 * psi0 * psi2 * (1 + r), rel=1e-12)
    assert c["(60)"]["value"] == pytest.approx(psi1 + root - 2 * psi2 * 1.0 * r, rel=1e-12)
    assert ev.varpi == pytest.approx(2 * psi0 / (psi1 + root) * r, rel=1e-12)
    assert all(c[eq]["holds"] for eq in ("(39)", "(40)", "(41)", "(58)", "(59)", "(60)"))
    assert ev.all_hold
    # A far start breaks (60) only: psi1 + root = 194.5 < 2 psi2 ||y0|| r for ||y0|| = 10
    far = evaluate(HAND, gains, MU, y0_norm=10.0)
    assert not far.conditions["(60)"]["holds"]
    assert far.conditions["(60)"]["value"] == pytest.approx(psi1 + root - 2 * psi2 * 10.0 * r, rel=1e-12)
    assert far.conditions["(59)"]["holds"] and far.conditions["(58)"]["holds"]


def test_theorem_2_by_hand():
    gains = NonlinearGains([10.0] * 3, [1.0] * 3, [2.0] * 3, [1.0] * 3, [1.0] * 3)
    ev = evaluate(HAND, gains, MU, y0_norm=1.0)
    # Gamma = kbar (k0 + k1) = (20, 2, 4); (73), (74)
    assert ev.s1 == pytest.approx(0.25 * (20 - 4) - 0.75 * 2 - 0.25 * 5, rel=1e-14)  # 1.25
    assert ev.s2 == pytest.approx(20 - 2 - 0.25 * 5, rel=1e-14)
    assert ev.lambda_min_P == pytest.approx(min(0.5 / 2 * 4, 1.25 / 2, 16.75 / 2), rel=1e-14)
    # H-bar (82) = diag(0.5, 5 - 1 - 2, 4)
    assert ev.lambda_min_H == pytest.approx(0.5, rel=1e-12)
    lQ1, lQ2 = _lambda_max_Q1(MU), 1.125
    # (87), J_M = V_M; kbar_p k1 + kbar_d k1 + kbar_I k1 = 13
    psi0 = lQ2 * 18.025 / MU
    psi1 = 0.5 - lQ1 * 5.0 - lQ2 * 0.1 * 0.5 - (2 * 0.1 * 0.5 + 10 + 2 + 1) * lQ2 / MU
    psi2 = (0.1 * 1.25 + 2.0) * lQ2 / MU
    assert (ev.psi0, ev.psi1, ev.psi2) == pytest.approx((psi0, psi1, psi2), rel=1e-12)
    assert list(ev.conditions) == ["(72)", "(73)", "(74)", "(88)", "(89)", "(90)"]
    assert not ev.conditions["(88)"]["holds"]  # psi1 < 0
    assert ev.varpi is None


def test_violating_40_is_reported():
    # s1 = mu (kp - kd) - mu xi_M - (1 - mu) kI = 5 mu - 50 (1 - mu) < 0 for every mu in (0, 1/2)
    gains = LinearGains([100.0] * 3, [50.0] * 3, [90.0] * 3)
    for mu in (0.01, 0.25, 0.49):
        ev = evaluate(HAND, gains, mu, y0_norm=1.0)
        assert not ev.conditions["(40)"]["holds"]
        assert ev.conditions["(40)"]["value"] == pytest.approx(mu * 10 - mu * 5 - (1 - mu) * 50, rel=1e-12)
        assert ev.conditions["(41)"]["holds"]
        assert not ev.all_hold
    assert not choose_mu(HAND, gains, 1.0).feasible
    assert not scan(HAND, gains, np.linspace(0.01, 0.49, 50), 1.0).holds[1].any()


def test_choose_mu_feasible_gives_smallest_varpi():
    gains = LinearGains([4000.0] * 3, [400.0] * 3, [400.0] * 3)
    choice = choose_mu(HAND, gains, 1.0)
    assert choice.feasible
    best = evaluate(HAND, gains, choice.mu, 1.0)
    assert best.all_hold
    mus = np.linspace(0.01, 0.49, 97)
    s = scan(HAND, gains, mus, 1.0)
    ok = s.all_hold & np.isfinite(s.theorem.varpi)
    assert best.varpi <= np.min(s.theorem.varpi[ok]) * (1 + 1e-9)


def test_gain_search_finds_the_threshold():
    gains = LinearGains([4000.0] * 3, [400.0] * 3, [400.0] * 3)
    c = smallest_feasible(gains.scaled, HAND, 1.0)
    assert c is not None and 1e-3 < c < 1.0
    assert feasible(HAND, gains.scaled(c * 1.01), 1.0) and not feasible(HAND, gains.scaled(c / 1.01), 1.0)
    # independently of the mu grid: a fine linear grid agrees
    grid = np.linspace(1e-4, 0.4999, 20000)
    assert np.any(scan(HAND, gains.scaled(c * 1.01), grid, 1.0).all_hold)
    assert not np.any(scan(HAND, gains.scaled(c / 1.01), grid, 1.0).all_hold)
    # kappa_p alone cannot help when lambda_min(H) <= mu kI is too small for lambda_max(Q1) xi_M
    weak = LinearGains([4000.0] * 3, [1.0] * 3, [400.0] * 3)
    assert smallest_feasible(lambda k: weak.with_kp(k * weak.kp), HAND, 1.0) is None


def test_P_matrix_blocks():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    M = A @ A.T + 3 * np.eye(3)
    kp, ki, kd, mu = np.array([5.0, 6, 7]), np.array([1.0, 2, 3]), np.array([4.0, 4, 5]), 0.3
    Kp, Ki, Kd = np.diag(kp), np.diag(ki), np.diag(kd)
    want = 0.5 * np.block([
        [mu * Kp + mu * Ki + mu**2 * M, mu * Kd + Ki + mu**2 * M, mu * M],
        [mu * Kd + Ki + mu**2 * M, mu * Kd + Kp + mu**2 * M, mu * M],
        [mu * M, mu * M, M],
    ])
    np.testing.assert_allclose(P_matrix(M, kp, ki, kd, mu), want, rtol=0, atol=1e-14)
    m2 = mu * mu
    Q1 = 0.5 * np.array([[0, m2, m2], [m2, 2 * m2, m2 + mu], [m2, m2 + mu, 2 * mu]])
    Q2 = np.outer([mu, mu, 1.0], [mu, mu, 1.0])
    np.testing.assert_allclose(Q1_matrix(3, mu), np.kron(Q1, np.eye(3)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(Q2_matrix(3, [0.1, mu])[1], np.kron(Q2, np.eye(3)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(H_matrix(kp, ki, kd, mu), np.diag(np.concatenate([mu * ki, mu * (kp - kd) - ki, kd])),
                               rtol=0, atol=1e-13)


def test_psi1_growth_under_scaling():
    mus = np.linspace(0.01, 0.49, 49)
    linear = LinearGains([800.0] * 3, [100.0] * 3, [200.0] * 3)
    assert np.max(psi1_growth(linear, mus)) > 0  # lambda_min(H) > 0 where mu (kp - kd) > kI
    # the paper's nonlinear PID: k_1 = 200 against k_0 = 20 makes psi1 fall as fast as lambda_min(H) rises
    paper = NonlinearGains([800.0] * 3, [100.0] * 3, [200.0] * 3, [20.0] * 3, [200.0] * 3)
    assert np.all(psi1_growth(paper, mus) < 0)
    assert smallest_feasible(paper.scaled, HAND, 1.0) is None
    big = 1e6
    ratio = evaluate(HAND, paper.scaled(big), 0.3, 1.0).psi1 / big
    assert ratio == pytest.approx(float(psi1_growth(paper, 0.3)), rel=1e-6)


@pytest.mark.parametrize("scalar_gains", [True, False])
def test_gershgorin_bounds_contain_P_eigenvalues(scalar_gains):
    rng = np.random.default_rng(7 if scalar_gains else 8)
    xi_m, xi_M = 1.5, 6.0
    b = Bounds(xi_m=xi_m, xi_M=xi_M, **{k: 1.0 for k in ("sigma_min_Jo", "sigma_max_Jo", "xi_Je_min", "xi_D", "xi_C",
                                                          "xi_G", "xi_tau", "xi_Do", "xi_Co", "xi_Go", "L0", "V_M",
                                                          "A_M")})
    checked = 0
    for _ in range(400):
        kp, ki, kd = rng.uniform(100, 2000, 3), rng.uniform(1, 150, 3), rng.uniform(1, 300, 3)
        if scalar_gains:
            kp, ki, kd = np.full(3, kp[0]), np.full(3, ki[0]), np.full(3, kd[0])
        mu = rng.uniform(0.02, 0.49)
        lem = lemma(b, kp, ki, kd, mu)
        if not (lem.s1 > 0 and lem.s2 > 0):
            continue
        Qr, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        eig = rng.uniform(xi_m, xi_M, 3)
        eig[0], eig[1] = xi_m, xi_M  # the extremes of Property 1
        M = Qr @ np.diag(eig) @ Qr.T
        e = np.linalg.eigvalsh(P_matrix(M, kp, ki, kd, mu))
        assert e[0] >= float(lem.lambda_min_P) - 1e-9
        assert e[-1] <= float(lem.lambda_max_P) + 1e-9
        assert e[0] > 0.0
        checked += 1
    assert checked > 100


def test_max_norm_over_unit_matches_brute_force():
    from cooppin.theory.bounds import max_norm_over_unit

    rng = np.random.default_rng(11)
    basis = rng.normal(size=(3, 3, 3))
    val, u = max_norm_over_unit(basis)
    U = rng.normal(size=(200000, 3))
    U /= np.linalg.norm(U, axis=1)[:, None]
    brute = np.linalg.svd(np.einsum("dk,kab->dab", U, basis), compute_uv=False)[:, 0].max()
    assert brute <= val * (1 + 1e-9)
    assert val == pytest.approx(brute, rel=1e-4)
    assert np.linalg.norm(np.tensordot(u, basis, axes=1), 2) == pytest.approx(val, rel=1e-12)


def _exhaustive_maxima(stacks, dirs) -> np.ndarray:
    """Per pose, the largest singular value over every part and direction: one SVD per pair."""
    out = np.zeros(stacks[0].shape[0])
    for stack in stacks:
        mats = np.einsum("dk,pkab->pdab", dirs, stack)
        out = np.maximum(out, np.linalg.svd(mats, compute_uv=False)[..., 0].max(axis=1))
    return out


@pytest.mark.parametrize("shape, parts", [((3, 3, 3), 1), ((6, 6, 6), 2), ((6, 12, 6), 1), ((6, 2, 6), 1)])
def test_sampled_maxima_equals_exhaustive_svd(shape, parts):
    from cooppin.theory.bounds import POLISHED_POSES, sampled_maxima, unit_directions

    rng = np.random.default_rng(sum(shape) + parts)
    P = 300
    dirs = unit_directions(shape[0])
    common = rng.normal(size=shape)  # poses close to each other (as on a tube), some exactly tied, some rank 1
    stacks = []
    for _ in range(parts):
        stack = common + 0.05 * rng.normal(size=(P, *shape))
        stack[:5] = stack[5]
        stack[10] = np.einsum("k,a,b->kab", rng.normal(size=shape[0]), rng.normal(size=shape[1]),
                              rng.normal(size=shape[2]))
        stacks.append(stack)
    exact = _exhaustive_maxima(stacks, dirs)
    fast = sampled_maxima(stacks, dirs, POLISHED_POSES)
    kth = np.sort(exact)[-POLISHED_POSES]
    top = exact >= kth
    np.testing.assert_allclose(fast[top], exact[top], rtol=1e-14, atol=0)
    assert fast.max() == pytest.approx(exact.max(), rel=1e-14)
    assert np.all(fast <= exact * (1 + 1e-14))  # elsewhere: values the pose attains ...
    assert np.all(fast[~top] <= kth * (1 + 1e-14))  # ... below the cut
    # fewer poses than kept: every maximum is exact
    np.testing.assert_allclose(sampled_maxima([s[:7] for s in stacks], dirs, POLISHED_POSES),
                               _exhaustive_maxima([s[:7] for s in stacks], dirs), rtol=1e-14, atol=0)


def test_measured_y_integrates_e():
    from cooppin.theory.check import measured_y

    t = np.linspace(0.0, 2.0, 201)
    e = np.column_stack([t, 2 * t, np.zeros_like(t)])
    dxd, dxo = np.ones((t.size, 3)), np.zeros((t.size, 3))
    y = measured_y(t, e, dxd, dxo)
    np.testing.assert_allclose(y[:, 0], t**2 / 2, rtol=0, atol=1e-12)  # trapezoid is exact for linear e
    np.testing.assert_allclose(y[:, 1], t**2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[:, 3:6], e, rtol=0, atol=0)
    np.testing.assert_allclose(y[:, 6:], 1.0, rtol=0, atol=0)


# ------------------------------------------------------------- bounds, paper
HORIZON = 1.0  # [s] short, to keep the file fast


@pytest.fixture(scope="module")
def paper_case2():
    from cooppin.scenario import build_system, build_trajectory, initial_condition, load_scenario
    from cooppin.sim.disturbances import disturbance_from_dict

    sc = load_scenario("paper", case=2)
    system = build_system(sc)
    trajectory = build_trajectory(sc)
    initial = initial_condition(sc, system, trajectory)
    disturbance = disturbance_from_dict(sc.disturbance, system.dofs)
    return system, trajectory, initial, disturbance


@pytest.fixture(scope="module")
def paper_bounds(paper_case2):
    from cooppin.theory.bounds import Region, estimate_bounds

    system, trajectory, initial, disturbance = paper_case2
    return estimate_bounds(system, trajectory, disturbance, Region(horizon=HORIZON), initial.q0, initial.branches)


def _dense_max(f, T: float, n: int = 400001) -> float:
    t = np.linspace(0.0, T, n)
    return float(np.max(f(t)))


def test_paper_bounds_are_sane(paper_bounds):
    b = paper_bounds.bounds
    assert 0 < b.xi_m <= b.xi_M
    assert 0 < b.xi_Je_min and b.xi_D > 0 and b.xi_C > 0 and b.L0 > 0
    # The bar (92): D_o = diag(0.2, 0.2, 0.1), G_o = (0, 0.2 g, 0), C_o = 0
    assert b.xi_Do == pytest.approx(0.2, rel=1e-12)
    assert b.xi_Go == pytest.approx(0.2 * 9.81, rel=1e-12)
    assert b.xi_Co == 0.0
    # J_o^T J_o = diag(2, 2, 2 + 2 * 0.5^2) at every angle (the grasps are opposite, l_2l = -l_1l)
    assert b.sigma_min_Jo == pytest.approx(math.sqrt(2.0), rel=1e-12)
    assert b.sigma_max_Jo == pytest.approx(math.sqrt(2.5), rel=1e-12)
    # M_c >= D_o and the sampling converged
    assert b.xi_m >= 0.1
    assert paper_bounds.sampling["converged"]
    assert paper_bounds.sampling["max_change"] <= 0.01


def test_paper_trajectory_bounds_match_closed_forms(paper_bounds):
    b = paper_bounds.bounds
    a = 0.125

    def speed(t):  # eq. (100) differentiated by hand
        return a * np.hypot(11 * np.cos(11 * t) + 2 * np.cos(2 * t),
                            11 * np.cos(11 * t + 1.6) + 2 * np.cos(2 * t + 1.6))

    def accel(t):
        return a * np.hypot(121 * np.sin(11 * t) + 4 * np.sin(2 * t),
                            121 * np.sin(11 * t + 1.6) + 4 * np.sin(2 * t + 1.6))

    def tau(t):  # eq. (98) on both arms
        return np.sqrt(2 * ((2 + np.cos(2 * t)) ** 2 + (np.sin(t) + np.cos(t)) ** 2 + (2 + 2 * np.sin(2 * t)) ** 2))

    assert b.V_M == pytest.approx(_dense_max(speed, HORIZON), abs=1e-3)
    assert b.A_M == pytest.approx(_dense_max(accel, HORIZON), abs=1e-3)
    assert b.xi_tau == pytest.approx(_dense_max(tau, HORIZON), abs=1e-3)
    # A sup refined past the sampling grid: within 1e-6 (relative) of a 400,001-point grid's max.
    assert b.V_M >= _dense_max(speed, HORIZON) * (1 - 1e-6)


def test_paper_bounds_cover_random_states(paper_case2, paper_bounds):
    system, trajectory, initial, _ = paper_case2
    b = paper_bounds.bounds
    margins = paper_bounds.region.margins(PLANAR)
    rng = np.random.default_rng(5)
    for _ in range(40):
        t = rng.uniform(0.0, HORIZON)
        x, dx, _ = trajectory.sample(t)
        pose = x + rng.uniform(-1, 1, 3) * margins
        q = system.joint_positions(pose, branches=initial.branches)
        v = rng.normal(size=3)
        terms = system.terms(q, pose, v)
        eig = np.linalg.eigvalsh(terms.M_c)
        assert eig[0] >= b.xi_m * 0.99 and eig[-1] <= b.xi_M * 1.01
        assert np.linalg.norm(terms.C_c, 2) <= b.L0 * np.linalg.norm(v) * 1.01
        for arm_terms, dq in zip(terms.arms, terms.dq):
            assert np.linalg.svd(arm_terms.J, compute_uv=False)[-1] >= b.xi_Je_min * 0.99
            assert np.linalg.norm(arm_terms.C, 2) <= b.xi_C * np.linalg.norm(dq) * 1.01
            assert np.linalg.eigvalsh(arm_terms.D)[-1] <= b.xi_D * 1.01


def test_pose_sample_basis_matches_closed_chain_terms(paper_case2):
    from cooppin.theory.bounds import pose_sample

    system, trajectory, initial, _ = paper_case2
    rng = np.random.default_rng(9)
    x, _, _ = trajectory.sample(0.7)
    pose = x + np.array([0.01, -0.015, 0.03])
    q = system.joint_positions(pose, branches=initial.branches)
    sample = pose_sample(system, pose, q)
    v, tau_d = rng.normal(size=3), rng.normal(size=6)
    terms = system.terms(q, pose, v, tau_d=tau_d)
    np.testing.assert_allclose(np.tensordot(v, sample.bases["L0"][0], axes=1), terms.C_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sample.M_c, terms.M_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sample.Gc0 - sample.AT @ tau_d, terms.G_c, rtol=0, atol=1e-12)


def test_reduce_equals_the_exhaustive_reduction(paper_case2):
    """The bounds over a level's poses are those of one SVD at every (pose, direction) pair."""
    from cooppin.theory import bounds as B

    system, trajectory, initial, _ = paper_case2
    tube = B.Tube(system, trajectory, B.Region(horizon=0.3), initial.q0, initial.branches, 4)
    samples = tube.level(1)
    values, where = B._reduce(samples)
    for name in B._LINEAR:
        k = samples[0].bases[name][0].shape[0]
        stacks = [np.array([s.bases[name][j] for s in samples]) for j in range(len(samples[0].bases[name]))]
        per_pose = _exhaustive_maxima(stacks, B.unit_directions(k))
        best, at = 0.0, int(np.argmax(per_pose))
        for i in np.argsort(per_pose)[::-1][:B.POLISHED_POSES]:
            for basis in samples[i].bases[name]:
                val, _ = B.max_norm_over_unit(basis)
                if val > best:
                    best, at = val, int(i)
        assert values[name] == pytest.approx(max(best, per_pose.max()), rel=1e-14), name
        assert where[name] == {"t": samples[at].t, "offset": samples[at].offset.tolist()}, name


def test_circle_trajectory_closed_form():
    from cooppin.scenario import build_system, initial_condition, load_scenario
    from cooppin.sim.disturbances import NoDisturbance
    from cooppin.sim.trajectories import circle
    from cooppin.theory.bounds import Region, estimate_bounds

    sc = load_scenario("paper", case=2)
    system = build_system(sc)
    traj = circle((0.0, 2.0), 0.1, 3.0)
    initial = initial_condition(sc, system, traj)
    est = estimate_bounds(system, traj, NoDisturbance(system.dofs), Region(horizon=0.5), initial.q0,
                          initial.branches, base_intervals=8)
    assert est.bounds.V_M == pytest.approx(0.3, abs=1e-9)
    assert est.bounds.A_M == pytest.approx(0.9, abs=1e-9)
    assert est.bounds.xi_tau == 0.0


# ---------------------------------------------------------------- the command
def _parse(*argv):
    from cooppin.cli import ArgumentParser
    from cooppin.cli.check_gains import add_check_gains_arguments

    p = ArgumentParser(prog="cooppin check-gains")
    add_check_gains_arguments(p)
    return p.parse_args(list(argv))


@pytest.fixture(scope="module")
def weak_pid_scenario(tmp_path_factory):
    """The paper's scenario with kappa_I = 5000: s1 < 0 and s2 < 0 for every mu."""
    from cooppin.scenario import resolve_scenario_path

    text = resolve_scenario_path("paper").read_text()
    old = "[controllers.pid]\nkp = [800.0, 800.0, 800.0]\nki = [100.0, 100.0, 100.0]"
    assert old in text
    path = tmp_path_factory.mktemp("theory") / "weak.toml"
    path.write_text(text.replace(old, "[controllers.pid]\nkp = [800.0, 800.0, 800.0]\nki = [5000.0, 5000.0, 5000.0]"))
    return path


def test_command_reports_failing_40(weak_pid_scenario, capsys):
    from cooppin.cli.check_gains import check_gains_command
    from cooppin.theory.report import format_report

    args = _parse("--scenario", str(weak_pid_scenario), "--case", "2", "--controller", "pid", "--duration", "0.3",
                  "--no-simulate", "--json")
    assert check_gains_command(args) == 0
    r = json.loads(capsys.readouterr().out)
    for key in ("xi_m", "xi_M", "sigma_min_Jo", "sigma_max_Jo", "xi_Je_min", "xi_D", "xi_C", "xi_G", "xi_tau",
                "xi_Do", "xi_Co", "xi_Go", "L0", "beta0", "V_M", "A_M"):
        assert isinstance(r["bounds"][key], float)
    for key in ("gains", "mu", "s1", "s2", "s3", "s4", "lambda_min_P", "lambda_max_P", "psi0", "psi1", "psi2",
                "conditions", "varpi", "measured_sup_y"):
        assert key in r
    assert r["gains"]["kappa_I"] == [5000.0] * 3
    assert r["conditions"]["(40)"]["holds"] is False
    assert r["conditions"]["(40)"]["value"] == pytest.approx(r["s1"], rel=1e-12)
    assert r["conditions"]["(40)"]["value"] < 0
    assert r["mu_search"]["feasible"] is False
    assert r["measured_sup_y"] is None

    text = format_report(r)  # what check-gains prints without --json
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("(40)"))
    assert "FAILS" in line and "s1 > 0" in line


def test_command_bad_case_is_one_line_error(capsys):
    from cooppin.cli import run
    from cooppin.cli.check_gains import check_gains_command

    code = run(lambda argv: check_gains_command(_parse(*argv)), ["--case", "7", "--no-simulate"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("cooppin: error:") and "7" in err
