"""Metrics (101)-(103) against closed-form integrals."""

from __future__ import annotations

import numpy as np
import pytest

from cooppin.record.metrics import performance_indices


def test_constant_error_exact():
    t = np.linspace(0, 6, 601)
    e = np.tile([0.003, -0.004, 0.0], (t.size, 1))  # |e| = 0.005
    m = performance_indices(t, e)
    assert m["ISE"] == pytest.approx(0.005**2 * 6, rel=1e-12)
    assert m["IAE"] == pytest.approx(0.005 * 6, rel=1e-12)
    assert m["ITAE"] == pytest.approx(0.005 * 36 / 2, rel=1e-12)


def test_sinusoid_closed_form_at_1khz():
    a, w, T = 0.02, 11.0, 6.0
    t = np.linspace(0, T, 6001)
    e = np.column_stack([a * np.sin(w * t), np.zeros_like(t), np.zeros_like(t)])
    m = performance_indices(t, e)
    ise = a**2 * (T / 2 - np.sin(2 * w * T) / (4 * w))
    # |sin| integrals: IAE = a * int |sin(wt)|; closed form via whole half-periods plus the rest
    half = np.pi / w
    k = np.floor(T / half)
    rest = T - k * half
    iae = a * (2 * k / w + (1 - np.cos(w * rest)) / w)
    assert m["ISE"] == pytest.approx(ise, rel=1e-5)
    assert m["IAE"] == pytest.approx(iae, rel=1e-5)


def test_itae_linear_error():
    t = np.linspace(0, 2, 2001)
    e = (0.1 * t)[:, None]  # ITAE = int t * 0.1 t = 0.1 T^3 / 3
    assert performance_indices(t, e)["ITAE"] == pytest.approx(0.1 * 8 / 3, rel=1e-6)
