"""Stability of the sampled internal-force and motion loops (cooppin.theory.sampled).

The state matrices are checked three ways: against closed forms worked out by
hand (Jury's conditions for the degree-2 cases), against the characteristic
polynomials derived with z-transforms, and against a direct simulation of the
sampled loop written here step by step from the timing of the digital
controller (a filter, a queue of commands not yet applied, the wrench they
produce), whose growth per step must match the spectral radius.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from scipy.linalg import expm, null_space

from cooppin.errors import OptionError
from cooppin.theory import (
    ForceLoopDesign,
    continuous_pid_stable,
    filter_coefficient,
    force_loop_design,
    force_loop_matrix,
    force_loop_radius,
    lowest_stable_rate,
    motion_loop_matrix,
    motion_loop_radius,
)

K_PAPER = 100.0  # the paper's K_I


# --- independent formulations -------------------------------------------------------------------


def simulate_force_loop(gain, delay, alpha, law="direct", g=0.0, steps=3000, burn=500, seed=0):
    """Per-step growth of the homogeneous sampled force loop, simulated step by step.

    At t_k the sensor reads F_k, the wrench made by the command applied during [t_{k-1}, t_k),
    which is cmd_{k-1-d}; the filter updates y_k; the law computes cmd_k (as the internal wrench it
    produces: -K_I y_k for the direct law, phi_k for the integral one) and queues it. The whole
    state is renormalised every step (the loop is linear) and the log growth averaged.
    """
    rng = np.random.default_rng(seed)
    y = float(rng.normal())
    phi = float(rng.normal()) if law == "integral" else 0.0  # the direct law has no integral state
    queue = deque(float(v) for v in rng.normal(size=delay + 1))  # cmd_{k-1-d}, ..., cmd_{k-1}
    total = 0.0
    for k in range(steps):
        F = queue[0]  # F_k = F_e(t_k^-): the wrench of cmd_{k-1-d}
        y = y + alpha * (F - y)
        if law == "direct":
            cmd = -gain * y
        else:
            phi = phi - g * y  # phi_k = phi_{k-1} + w_I h L (y_k - F_Id), as a wrench: -w_I h K_I y_k
            cmd = phi
        queue.popleft()
        queue.append(cmd)
        norm = math.sqrt(y * y + phi * phi + sum(v * v for v in queue))
        y, phi = y / norm, phi / norm
        queue = deque(v / norm for v in queue)
        if k >= burn:
            total += math.log(norm)
    return math.exp(total / (steps - burn))


def simulate_motion_loop(mass, kp, kd, ki, rate, delay, steps=4000, burn=1000, seed=0):
    """Per-step growth of the sampled PID loop on e'' = u/m, the plant advanced by expm (ZOH)."""
    h = 1.0 / rate
    cont = np.zeros((3, 3))
    cont[0, 1] = 1.0
    cont[1, 2] = 1.0 / mass
    phi = expm(cont * h)  # [e, de, u] over one held interval
    rng = np.random.default_rng(seed)
    e, de, s = rng.normal(size=3)
    if ki == 0.0:
        s = 0.0  # a PD: no integral state (it would be an uncontrolled mode of eigenvalue 1)
    queue = deque(rng.normal(size=delay))  # u_{k-d}, ..., u_{k-1}
    total = 0.0
    for k in range(steps):
        u = -(kp * e + kd * de + ki * s)
        queue.append(u)
        applied = queue.popleft()  # u_{k-d}
        e, de, s = (phi[0, 0] * e + phi[0, 1] * de + phi[0, 2] * applied, phi[1, 1] * de + phi[1, 2] * applied,
                    s + h * e if ki else 0.0)
        norm = math.sqrt(e * e + de * de + s * s + sum(v * v for v in queue))
        e, de, s = e / norm, de / norm, s / norm
        queue = deque(v / norm for v in queue)
        if k >= burn:
            total += math.log(norm)
    return math.exp(total / (steps - burn))


def direct_polynomial(gain, delay, alpha):
    """z^(d+1) - (1 - alpha) z^d + alpha K_I, highest power first."""
    c = np.zeros(delay + 2)
    c[0] = 1.0
    c[1] = -(1.0 - alpha)
    c[-1] += alpha * gain
    return c


def integral_polynomial(delay, alpha, g):
    """(z - 1)(z - 1 + alpha) z^d + alpha g z, highest power first."""
    c = np.concatenate([np.polymul([1.0, -1.0], [1.0, alpha - 1.0]), np.zeros(delay)])
    c[-2] += alpha * g
    return c


# --- closed forms and polynomials -----------------------------------------------------------------


@pytest.mark.parametrize("delay", [0, 1, 2, 3, 5])
@pytest.mark.parametrize("law", ["direct", "integral"])
def test_matrix_has_the_derived_characteristic_polynomial(delay, law):
    for alpha in (1.0, 0.7, 0.05):
        for gain in (0.3, 4.0, 100.0):
            if law == "direct":
                m = force_loop_matrix(gain, delay, alpha)
                want = direct_polynomial(gain, delay, alpha)
            else:
                rate, w_i = 1000.0, 3.0
                m = force_loop_matrix(gain, delay, alpha, "integral", integral_rate=w_i, rate_hz=rate)
                want = integral_polynomial(delay, alpha, w_i * gain / rate)
            np.testing.assert_allclose(np.poly(m), want, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("delay", [0, 1, 2, 4])
def test_direct_unfiltered_radius_is_gain_root(delay):
    for gain in (0.5, 2.0, 100.0):
        assert force_loop_radius(gain, delay, 1.0) == pytest.approx(gain ** (1.0 / (delay + 1)), rel=1e-12)


def test_direct_no_delay_closed_form():
    for gain in (0.5, 10.0, 100.0):
        for alpha in (1.0, 0.5, 0.02, 1e-3):
            assert force_loop_radius(gain, 0, alpha) == pytest.approx(abs(1.0 - alpha * (1.0 + gain)), abs=1e-14)
        edge = 2.0 / (1.0 + gain)
        if edge < 1.0:
            assert force_loop_radius(gain, 0, edge * (1 - 1e-6)) < 1.0 < force_loop_radius(gain, 0, edge * (1 + 1e-6))


def test_direct_one_sample_delay_closed_form():
    # z^2 - (1 - alpha) z + alpha K_I: Jury gives alpha K_I < 1; complex roots have modulus sqrt(alpha K_I).
    for gain in (2.0, 10.0, 100.0):
        edge = 1.0 / gain
        assert force_loop_radius(gain, 1, edge * (1 - 1e-6)) < 1.0 < force_loop_radius(gain, 1, edge * (1 + 1e-6))
        alpha = 0.5 / gain
        assert (1 - alpha) ** 2 < 4 * alpha * gain  # complex pair
        assert force_loop_radius(gain, 1, alpha) == pytest.approx(math.sqrt(alpha * gain), rel=1e-12)


def test_integral_closed_forms():
    rate, gain = 1000.0, 100.0

    def radius(delay, alpha, g):
        return force_loop_radius(gain, delay, alpha, "integral", integral_rate=g * rate / gain, rate_hz=rate)

    # d = 0, no filter: eigenvalues 0 and 1 - g.
    for g in (0.1, 0.9, 1.5, 1.99, 2.5):
        assert radius(0, 1.0, g) == pytest.approx(abs(1.0 - g), abs=1e-12)
    # d = 0, filter: z^2 - (2 - alpha - alpha g) z + (1 - alpha): 0 < g < 4/alpha - 2.
    for alpha in (0.9, 0.5, 0.1):
        edge = 4.0 / alpha - 2.0
        assert radius(0, alpha, edge * (1 - 1e-6)) < 1.0 < radius(0, alpha, edge * (1 + 1e-6))
    # d = 1: z^2 - (2 - alpha) z + (1 - alpha + alpha g) (times z): 0 < g < 1 whatever alpha.
    for alpha in (1.0, 0.5, 0.01):
        assert radius(1, alpha, 1 - 1e-6) < 1.0 < radius(1, alpha, 1 + 1e-6)


def test_filter_coefficient():
    assert filter_coefficient(None, 100.0) == 1.0
    assert filter_coefficient(math.inf, 100.0) == 1.0
    assert filter_coefficient(10.0, 1000.0) == pytest.approx(1 - math.exp(-2 * math.pi * 0.01), rel=1e-14)
    assert 0.0 < filter_coefficient(1e-300, 1e300) <= 1.0


# --- the matrices against the simulated loop ---------------------------------------------------------

FORCE_CASES = [
    # gain, delay, alpha, law, g
    (100.0, 0, 0.019, "direct", 0.0),  # just inside alpha < 2/101
    (100.0, 0, 0.021, "direct", 0.0),  # just outside
    (100.0, 1, 0.005, "direct", 0.0),  # complex pair, radius sqrt(0.5)
    (100.0, 1, 0.012, "direct", 0.0),
    (100.0, 3, 0.002, "direct", 0.0),
    (100.0, 2, 1.0, "direct", 0.0),  # the paper's gain unfiltered: grows like 100^(1/3) per step
    (0.5, 2, 1.0, "direct", 0.0),
    (100.0, 0, 1.0, "integral", 0.8),
    (100.0, 0, 1.0, "integral", 2.3),
    (100.0, 0, 0.3, "integral", 10.0),
    (100.0, 1, 0.2, "integral", 0.6),
    (100.0, 1, 0.2, "integral", 1.5),
    (100.0, 3, 0.5, "integral", 0.3),
]


@pytest.mark.parametrize(("gain", "delay", "alpha", "law", "g"), FORCE_CASES)
def test_force_radius_matches_simulated_growth(gain, delay, alpha, law, g):
    rate = 1000.0
    w_i = g * rate / gain if law == "integral" else None
    radius = force_loop_radius(gain, delay, alpha, law, integral_rate=w_i, rate_hz=rate)
    grown = simulate_force_loop(gain, delay, alpha, law, g)
    assert abs(radius - 1.0) > 0.02  # each case is clearly stable or clearly unstable
    assert grown == pytest.approx(radius, rel=2e-3)
    assert (grown < 1.0) == (radius < 1.0)


@pytest.mark.parametrize("law", ["direct", "integral"])
def test_wrench_space_equilibrium_and_projection(law):
    """Two 6-D grasps, wrench in R^12: the internal part settles where the law's signs say."""
    rng = np.random.default_rng(3)
    G = np.hstack([np.eye(6), np.eye(6)])
    G[:3, 9:12] += np.array([[0.0, -0.2, 0.1], [0.2, 0.0, -0.3], [-0.1, 0.3, 0.0]])  # a lever arm
    basis = null_space(G)  # the internal subspace
    N = basis @ basis.T
    # d = 1; direct: alpha K_I = 0.8 < 1, radius sqrt(0.8); integral: g = 0.5 < 1, radius sqrt(0.9).
    gain, d, g = 100.0, 1, 0.5
    alpha = 0.008 if law == "direct" else 0.2
    c = rng.normal(size=12)  # the wrench of tau_free and of everything else
    F_Id = N @ rng.normal(size=12)
    y = rng.normal(size=12)
    phi = np.zeros(12)
    queue = deque(np.zeros(12) for _ in range(d + 1))
    for _ in range(4000):
        F = c + queue[0]
        y = y + alpha * (F - y)
        if law == "direct":
            cmd = -gain * (N @ y)  # J_e^T (-K_I N y): exactly this internal wrench
        else:
            phi = phi - g * (N @ (y - F_Id))
            cmd = -gain * (N @ F_Id) + phi
        queue.popleft()
        queue.append(cmd)
    if law == "direct":
        np.testing.assert_allclose(N @ y, N @ c / (1.0 + gain), atol=1e-9)  # the offset of a proportional law
    else:
        np.testing.assert_allclose(N @ y, F_Id, atol=1e-9)  # no offset
    np.testing.assert_allclose(y - N @ y, c - N @ c, atol=1e-9)  # the external part is the filtered c


# --- the paper's K_I ------------------------------------------------------------------------------------


def test_paper_gain_unfiltered_diverges_at_every_rate():
    for delay in (0, 1, 2, 5):
        for rate in np.geomspace(0.1, 1e8, 25):
            design = force_loop_design(K_PAPER, float(rate), delay=delay)
            assert design.alpha == 1.0
            assert not design.stable
            assert design.radius == pytest.approx(K_PAPER ** (1 / (delay + 1)), rel=1e-12)
        assert lowest_stable_rate(lambda f, d=delay: force_loop_design(K_PAPER, f, delay=d).radius, 1e-2, 1e9) is None
    assert simulate_force_loop(K_PAPER, 0, 1.0, steps=200, burn=10) == pytest.approx(K_PAPER, rel=1e-9)


@pytest.mark.parametrize("gain", [3.0, 100.0, 1000.0])
@pytest.mark.parametrize("cutoff", [1.0, 30.0, 100.0])
def test_bisection_matches_direct_closed_forms(gain, cutoff):
    # alpha < 2/(1+K) (d = 0) and alpha < 1/K (d = 1), with alpha = 1 - exp(-2 pi f_c / f_s).
    for delay, edge in ((0, 2.0 / (1.0 + gain)), (1, 1.0 / gain)):
        want = 2 * math.pi * cutoff / -math.log1p(-edge)
        got = lowest_stable_rate(lambda f, d=delay: force_loop_design(gain, f, cutoff_hz=cutoff, delay=d).radius,
                                 1.0, 1e7)
        assert got == pytest.approx(want, rel=2e-6)
        assert got >= want * (1 - 1e-12)  # the stable end of the bracket


def test_bisection_matches_integral_closed_forms():
    for w_i in (0.1, 1.0, 10.0):
        for delay, want in ((0, w_i * K_PAPER / 2.0), (1, w_i * K_PAPER)):
            for cutoff in (None, 5.0, 200.0):
                got = lowest_stable_rate(
                    lambda f, d=delay, fc=cutoff, w=w_i: force_loop_design(
                        K_PAPER, f, cutoff_hz=fc, delay=d, law="integral", integral_rate=w).radius)
                if delay == 1 or cutoff is None:
                    assert got == pytest.approx(want, rel=2e-6)  # d = 1: g < 1 whatever the filter
                else:
                    assert got <= want * (1 + 2e-6)  # d = 0: the filter only widens g < 4/alpha - 2


def test_stable_rates_form_an_upper_interval():
    """The assumption of the bisection, checked over a grid of rates and designs."""
    rates = np.geomspace(1.0, 1e6, 61)
    designs = [dict(law="direct", cutoff_hz=fc) for fc in (0.3, 10.0, 300.0)]
    designs += [dict(law="integral", integral_rate=w, cutoff_hz=fc) for w in (0.1, 10.0) for fc in (None, 2.0, 300.0)]
    for gain in (2.0, 100.0):
        for delay in (0, 1, 3):
            for kw in designs:
                stable = [force_loop_design(gain, float(f), delay=delay, **kw).stable for f in rates]
                assert any(stable)
                first = stable.index(True)
                assert all(stable[first:]), (gain, delay, kw)
    for mass, kp, kd, ki in ((1.0, 800.0, 200.0, 100.0), (0.2, 10.0, 1.0, 1.0), (5.0, 100.0, 30.0, 0.0)):
        for delay in (0, 2):
            stable = [motion_loop_radius(mass, kp, kd, ki, float(f), delay) < 1.0 for f in rates]
            first = stable.index(True)
            assert all(stable[first:])


def test_lowest_stable_rate_bracket_ends():
    assert lowest_stable_rate(lambda f: 0.5, 2.0, 10.0) == 2.0
    assert lowest_stable_rate(lambda f: 2.0, 2.0, 10.0) is None
    assert lowest_stable_rate(lambda f: 10.0 / f, 1.0, 1e3) == pytest.approx(10.0, rel=1e-6)
    with pytest.raises(OptionError, match="high"):
        lowest_stable_rate(lambda f: 0.5, 10.0, 2.0)


def test_force_loop_design_fields():
    design = force_loop_design(100.0, 2000.0, cutoff_hz=5.0, delay=1, law="integral", integral_rate=4.0)
    assert isinstance(design, ForceLoopDesign)
    assert design.alpha == pytest.approx(1 - math.exp(-2 * math.pi * 5.0 / 2000.0))
    assert design.integral_step == pytest.approx(4.0 * 100.0 / 2000.0)
    assert design.stable and design.radius < 1.0
    direct = force_loop_design(100.0, 2000.0, integral_rate=4.0)
    assert direct.integral_rate is None and direct.integral_step is None and direct.cutoff_hz is None


# --- the motion loop ------------------------------------------------------------------------------------


def test_motion_matrix_is_the_exact_zoh():
    m, h = 2.5, 0.01
    A = motion_loop_matrix(m, 0.0, 0.0, 1.0, 1.0 / h)[:2, :2]
    cont = np.zeros((3, 3))
    cont[0, 1], cont[1, 2] = 1.0, 1.0 / m
    phi = expm(cont * h)
    np.testing.assert_allclose(A, phi[:2, :2], atol=1e-15)
    B = motion_loop_matrix(m, 1.0, 0.0, 1.0, 1.0 / h)[:2, 0] - A[:, 0]  # u = -e: B enters column 0 as -B
    np.testing.assert_allclose(-B, phi[:2, 2], rtol=1e-10)


MOTION_CASES = [
    # mass, kp, kd, ki, rate, delay
    (1.0, 800.0, 200.0, 100.0, 150.0, 0),
    (1.0, 800.0, 200.0, 100.0, 80.0, 0),  # kd h / m > 2: too slow for these gains
    (1.0, 800.0, 200.0, 100.0, 400.0, 1),
    (1.0, 800.0, 200.0, 100.0, 150.0, 1),
    (1.0, 10.0, 3.0, 20.0, 50.0, 2),  # kd kp < ki m: unstable at every rate
    (0.5, 40.0, 8.0, 10.0, 30.0, 1),
    (0.5, 40.0, 8.0, 0.0, 30.0, 1),  # a PD
]


@pytest.mark.parametrize(("mass", "kp", "kd", "ki", "rate", "delay"), MOTION_CASES)
def test_motion_radius_matches_simulated_growth(mass, kp, kd, ki, rate, delay):
    radius = motion_loop_radius(mass, kp, kd, ki, rate, delay)
    grown = simulate_motion_loop(mass, kp, kd, ki, rate, delay)
    # Compared as growth rates per second, log(radius) / h: near 1 per step, they are what tells stable from not.
    assert abs(math.log(radius) * rate) > 0.1  # each case clearly decays or grows
    assert math.log(grown) * rate == pytest.approx(math.log(radius) * rate, rel=0.03)
    assert (grown < 1.0) == (radius < 1.0)


@pytest.mark.parametrize(("mass", "kp", "kd", "ki"),
                         [(1.0, 800.0, 200.0, 100.0), (1.0, 10.0, 3.0, 20.0), (2.0, 10.0, 3.0, 20.0),
                          (1.0, 4.0, 2.0, 1.0), (3.0, 5.0, 1.0, 0.0)])
def test_motion_loop_tends_to_the_continuous_pid(mass, kp, kd, ki):
    poles = np.roots([mass, kd, kp, ki] if ki else [mass, kd, kp])
    abscissa = float(poles.real.max())
    for delay in (0, 2):
        errors = []
        for rate in (1e3, 1e4, 1e5):
            radius = motion_loop_radius(mass, kp, kd, ki, rate, delay)
            assert (radius < 1.0) == continuous_pid_stable(mass, kp, kd, ki)
            errors.append(abs(math.log(radius) * rate - abscissa))  # log(z)/h = lambda + O(h) (forward-Euler integral)
        assert errors[-1] < 1e-3 * max(1.0, abs(abscissa))
        assert errors[-1] < errors[0]


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_motion_matrix_has_the_derived_characteristic_polynomial(delay):
    # z^d (z-1)^3 + (kd h/m)(z-1)^2 + (kp h^2/2m)(z^2-1) + (ki h^3/2m)(z+1); a PD: one factor z-1 less, no ki term.
    m, kp, kd, ki, rate = 2.0, 300.0, 40.0, 70.0, 50.0
    h = 1.0 / rate
    for integral in (True, False):
        n = 3 if integral else 2
        want = np.concatenate([np.poly(np.ones(n)), np.zeros(delay)])
        kp_roots = [1.0, -1.0] if integral else [-1.0]
        terms = [(kd * h / m, np.poly(np.ones(n - 1))), (kp * h * h / (2 * m), np.poly(kp_roots))]
        if integral:
            terms.append((ki * h**3 / (2 * m), np.array([1.0, 1.0])))
        for coef, poly in terms:
            want[-poly.size:] += coef * poly
        got = np.poly(motion_loop_matrix(m, kp, kd, ki if integral else 0.0, rate, delay))
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_motion_no_delay_derivative_bound():
    # (-1)^3 P(-1) = 8 - 4 kd h / m > 0: f_s > kd / (2 m), which binds for the paper's gains.
    for m in (0.5, 1.0, 5.0):
        got = lowest_stable_rate(lambda f, m=m: motion_loop_radius(m, 800.0, 200.0, 100.0, f, 0))
        assert got == pytest.approx(200.0 / (2 * m), rel=2e-6)


def test_routh_condition():
    assert continuous_pid_stable(1.0, 800.0, 200.0, 100.0)
    assert continuous_pid_stable(2.0, 10.0, 3.0, 14.9)  # kd kp = 30 > ki m = 29.8
    assert not continuous_pid_stable(2.0, 10.0, 3.0, 15.1)
    assert not continuous_pid_stable(1.0, 0.0, 3.0, 1.0)
    assert continuous_pid_stable(1.0, 1.0, 1.0, 0.0)


def test_motion_loop_unstable_far_too_slow():
    for delay in (0, 1, 3):
        assert motion_loop_radius(1.0, 800.0, 200.0, 100.0, 20.0, delay) > 1.5
        assert motion_loop_radius(1.0, 800.0, 200.0, 100.0, 5e3, delay) < 1.0


# --- bad inputs -------------------------------------------------------------------------------------------

BAD = [
    (lambda: force_loop_matrix(-1.0, 0, 1.0), "gain"),
    (lambda: force_loop_matrix(math.nan, 0, 1.0), "gain"),
    (lambda: force_loop_matrix(1.0, -1, 1.0), "delay"),
    (lambda: force_loop_matrix(1.0, 1.5, 1.0), "delay"),
    (lambda: force_loop_matrix(1.0, True, 1.0), "delay"),
    (lambda: force_loop_matrix(1.0, 0, 0.0), "alpha"),
    (lambda: force_loop_matrix(1.0, 0, 1.5), "alpha"),
    (lambda: force_loop_matrix(1.0, 0, 1.0, "pi"), "law"),
    (lambda: force_loop_matrix(1.0, 0, 1.0, "integral"), "integral_rate"),
    (lambda: force_loop_matrix(1.0, 0, 1.0, "integral", integral_rate=1.0, rate_hz=0.0), "rate_hz"),
    (lambda: force_loop_matrix(1.0, 0, 1.0, "integral", integral_rate=-1.0, rate_hz=10.0), "integral_rate"),
    (lambda: force_loop_design(1.0, -5.0), "rate_hz"),
    (lambda: force_loop_design(1.0, math.inf), "rate_hz"),
    (lambda: force_loop_design(1.0, 10.0, cutoff_hz=0.0), "cutoff_hz"),
    (lambda: force_loop_design(1.0, 10.0, law="integral"), "integral_rate"),
    (lambda: filter_coefficient(1.0, 0.0), "rate_hz"),
    (lambda: filter_coefficient("10", 1.0), "cutoff_hz"),
    (lambda: motion_loop_matrix(0.0, 1.0, 1.0, 1.0, 10.0), "mass"),
    (lambda: motion_loop_matrix(1.0, -1.0, 1.0, 1.0, 10.0), "kp"),
    (lambda: motion_loop_matrix(1.0, 1.0, math.inf, 1.0, 10.0), "kd"),
    (lambda: motion_loop_matrix(1.0, 1.0, 1.0, -2.0, 10.0), "ki"),
    (lambda: motion_loop_matrix(1.0, 1.0, 1.0, 1.0, 0.0), "rate_hz"),
    (lambda: motion_loop_matrix(1.0, 1.0, 1.0, 1.0, 10.0, -1), "delay"),
    (lambda: continuous_pid_stable(-1.0, 1.0, 1.0, 1.0), "mass"),
    (lambda: lowest_stable_rate(lambda f: 0.5, low=0.0), "low"),
    (lambda: lowest_stable_rate(lambda f: 0.5, high=math.nan), "high"),
    (lambda: lowest_stable_rate(lambda f: 0.5, rtol=0.0), "rtol"),
]


@pytest.mark.parametrize(("call", "name"), BAD)
def test_bad_inputs_raise_option_error(call, name):
    with pytest.raises(OptionError) as info:
        call()
    message = str(info.value)
    assert name in message and "\n" not in message
