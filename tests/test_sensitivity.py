"""Global sensitivity indices and one-at-a-time curves of studies.

The indices are checked on a synthetic study whose response is a known function of its factors,
y = 10 a + b^2 + 0.01 c (d has no effect), computed by a stub executor in place of the runs: the
study machinery draws, stores and reads every point as for real runs, and SALib's estimates must
hold the analytic indices within their intervals. The one-at-a-time curves are checked on the
paper's Case 2 against the link-mass table of issue #28 (measured there through the public API).
"""

from __future__ import annotations

import math
import textwrap
from concurrent.futures import Executor, Future

import numpy as np
import pytest
import SALib  # noqa: F401  (a dependency of cooppin: missing, the tests fail rather than skip)

KEYS = ("arms.1.link_mass_scale", "arms.2.link_mass_scale", "arms.1.link_inertia_scale", "arms.2.link_inertia_scale")
LOW, HIGH = 1.0, 2.0  # every factor uniform on [1, 2]


def response(a: float, b: float, c: float, d: float) -> float:
    return 10.0 * a + b**2 + 0.01 * c + 0.0 * d


def analytic_indices() -> np.ndarray:
    """Var of each additive term over the total, for a, b, c, d uniform on [1, 2]: S1 = ST."""
    var_u = (HIGH - LOW) ** 2 / 12
    e2 = (HIGH**3 - LOW**3) / 3 / (HIGH - LOW)
    e4 = (HIGH**5 - LOW**5) / 5 / (HIGH - LOW)
    v = np.array([100 * var_u, e4 - e2**2, 1e-4 * var_u, 0.0])
    return v / v.sum()


class StubExecutor(Executor):
    """Computes ``response`` of a point's factor values instead of running it: ISE = 10^(y / 10)."""

    def submit(self, fn, /, *args, **kwargs):
        from cooppin.study.worker import failed_row

        task = args[0]
        y = response(*(task["truth"].get(k, 1.5) for k in KEYS))
        row = failed_row("ok", "", 0.0)
        row.update(t_stop=1.0, ISE=10 ** (y / 10), peak_force_error=10 ** (y / 10), rhs_evaluations=1)
        fut: Future = Future()
        fut.set_result(row)
        return fut


def synthetic_spec(tmp_path, design: str, samples: int):
    factors = "".join(f'\n[[vary]]\nname = "{n}"\nkey = "{k}"\ndistribution = "uniform"\nlow = {LOW}\n'
                      f'high = {HIGH}\n' for n, k in zip("abcd", KEYS))
    path = tmp_path / f"{design}.toml"
    path.write_text(f'[study]\ncontrollers = ["pid"]\ndesign = "{design}"\nsamples = {samples}\nseed = 3\n'
                    + factors)
    return path


def run_synthetic(tmp_path, design: str, samples: int):
    from cooppin.study import run_study

    out = tmp_path / design
    run_study(synthetic_spec(tmp_path, design, samples), out, executor=StubExecutor(), slots=8, progress=False,
              report=False)
    return out


def by_key(indices) -> dict:
    return {(ix.response, ix.factor, ix.kind): ix for ix in indices if not ix.note}


def test_sobol_indices_of_a_known_function_hold_the_analytic_ones(tmp_path):
    from cooppin.study import sensitivity_indices

    out = run_synthetic(tmp_path, "saltelli", 128)  # 128 x (4 + 2) points
    got = by_key(sensitivity_indices(out))
    true = analytic_indices()
    for j, name in enumerate("abcd"):
        for kind in ("first-order", "total"):
            ix = got[("log10 ISE", name, kind)]
            assert ix.estimator == "sobol" and ix.rows == 128 * 6
            assert ix.low <= true[j] <= ix.high, (name, kind, ix, true[j])
    assert got[("log10 ISE", "d", "total")].includes_zero  # no effect: its total index's interval holds 0
    assert not got[("log10 ISE", "c", "total")].includes_zero  # a small effect is not none
    assert got[("log10 ISE", "a", "total")].low > 0.7  # and a large one is large
    notes = [ix.note for ix in sensitivity_indices(out) if ix.note]
    assert notes == ["never fails over the design: no variance to apportion"]


def test_rbd_fast_first_order_indices_on_a_latin_hypercube(tmp_path):
    from cooppin.study import sensitivity_indices

    out = run_synthetic(tmp_path, "lhs", 500)
    indices = sensitivity_indices(out)
    got = by_key(indices)
    true = analytic_indices()
    for j, name in enumerate("abcd"):
        ix = got[("log10 ISE", name, "first-order")]
        assert ix.estimator == "rbd_fast" and ix.low <= true[j] <= ix.high, (name, ix, true[j])
    assert got[("log10 ISE", "d", "first-order")].includes_zero
    assert not any(ix.kind == "total" for ix in indices)  # this design cannot give them, and says so
    assert "total indices need design = 'saltelli' (Sobol' estimators); this design gives first-order indices only" in {
        ix.note for ix in indices}


def test_the_report_writes_the_indices_table_and_recomputes_it(tmp_path):
    from cooppin.study import read_indices, sensitivity_indices, write_report

    out = run_synthetic(tmp_path, "saltelli", 32)
    report = write_report(out).read_text()
    stored = read_indices(out)
    # one writer, one reader; the report recomputes them from the rows (repr: NaN == NaN)
    assert list(map(repr, stored)) == list(map(repr, sensitivity_indices(out)))
    assert "## Global sensitivity" in report and "| log10 ISE | a |" in report
    assert (out / "figures" / "sensitivity.png").read_bytes()[:4] == b"\x89PNG"
    row = next(line for line in report.splitlines() if line.startswith("| log10 ISE | d |"))
    assert "0 [0, 0]" in row  # every number with its interval


def test_an_incomplete_saltelli_design_says_so(tmp_path):
    from cooppin.study import run_study, sensitivity_indices

    out = tmp_path / "part"
    run_study(synthetic_spec(tmp_path, "saltelli", 16), out, executor=StubExecutor(), slots=4, limit=50,
              progress=False, report=False)
    (note,) = sensitivity_indices(out)
    assert note.note.startswith("the Saltelli design has 50 of its 96 rows") and math.isnan(note.value)


@pytest.mark.parametrize(("study", "needle"), [
    ('design = "saltelli"\nsamples = 24', "power of 2"),
    ('design = "oat"\nsamples = 8', "drop samples"),
    ('design = "lhs"\nsamples = 8\noat = 1', "at least 2 levels"),
])
def test_bad_designs_are_one_line(tmp_path, study, needle):
    from cooppin import CoopPinError
    from cooppin.study import load_spec

    path = tmp_path / "bad.toml"
    path.write_text(f'[study]\ncontrollers = ["pid"]\n{study}\n\n[[vary]]\nkey = "disturbance.scale"\n'
                    'distribution = "uniform"\nlow = 0.5\nhigh = 1.5\n')
    with pytest.raises(CoopPinError) as info:
        load_spec(path)
    assert needle in str(info.value) and "\n" not in str(info.value) and str(path) in str(info.value)


def test_oat_levels_span_each_range():
    from cooppin.study.design import oat_levels
    from cooppin.study.factors import Factor

    f = Factor("g", ("k",), ("k",), "both", "scale", distribution="loguniform", low=0.1, high=10.0)
    np.testing.assert_allclose(oat_levels(f, 5), [0.1, 10**-0.5, 1.0, 10**0.5, 10.0], rtol=1e-12)
    u = Factor("m", ("k",), ("k",), "plant", "scale", distribution="uniform", low=0.5, high=1.5)
    np.testing.assert_allclose(oat_levels(u, 5), [0.5, 0.75, 1.0, 1.25, 1.5], rtol=1e-12)


# ---------------------------------------------------------------- Case 2, issue #28's table
def test_case2_link_mass_curves_reproduce_the_issue_table(tmp_path):
    from cooppin.study import run_study, write_report
    from cooppin.study.oat import oat_curves, reference_noise
    from cooppin.study.rows import StudyRows

    path = tmp_path / "links.toml"
    path.write_text(textwrap.dedent("""
        [study]
        case = "2"
        controllers = ["pid"]
        plant = "full"
        duration = 6.0
        design = "oat"

        [[vary]]
        name = "arm1_link_mass"
        key = "arms.1.link_mass_scale"
        values = [0.5, 1.5]

        [[vary]]
        name = "all_links"
        keys = ["arms.*.link_mass_scale", "arms.*.link_inertia_scale"]
        mode = "set"
        values = [0.5, 1.5]
    """))
    out = tmp_path / "out"
    result = run_study(path, out, workers=2, progress=False, report=False)
    assert result.points == 6  # the nominal run, its tight-tolerance twin, two levels of each factor
    data = StudyRows(out)
    curves = {cv.factor: cv for cv in oat_curves(data)}
    # issue #28: linear PID ISE, nominal 6.90e-3; arm 1 link masses x0.5 / x1.5: 4.34e-3 / 1.08e-2;
    # every link's mass and inertia x0.5 / x1.5: 2.15e-3 / 1.47e-2
    for name, want in (("arm1_link_mass", (4.34e-3, 6.90e-3, 1.08e-2)), ("all_links", (2.15e-3, 6.90e-3, 1.47e-2))):
        cv = curves[name]
        np.testing.assert_allclose(cv.levels, [0.5, 1.0, 1.5])
        np.testing.assert_allclose(cv.ends("ISE"), want, rtol=0.01)
    assert reference_noise(data, "pid", "ISE") < 1e-5  # far below a 2.5-fold effect
    report = write_report(out, figures=False).read_text()
    assert "design 'oat' draws no global sample" in report and "## One at a time" in report
    assert "| arm1_link_mass | 0.5-1.5 (3) | 0.00434, 0.0069, 0.0108 | 2.49 |" in report
