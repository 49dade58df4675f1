"""The paper reproduction: tables from records, the paper's values, figures, failures, CLI."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, assert_one_line_error

from cooppin.errors import MissingOptionalDependency, OptionError
from cooppin.record import load_record, performance_indices
from cooppin.reproduce import PAPER_TABLE2, ReproduceOptions, reproduce

SCRIPT = REPO / "scripts" / "reproduce_paper.py"
SHORT = 0.3  # [s] simulated per run: enough for non-trivial errors, fast enough for CI


def read_csv(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def short_case2(tmp_path_factory):
    """Case 2, linear and nonlinear PID, 0.3 s each, with figures."""
    out = tmp_path_factory.mktemp("reproduce")
    rep = reproduce(ReproduceOptions(out=out, cases=("2",), controllers=("pid", "npid"), duration=SHORT))
    return out, rep


def test_runs_ok_and_layout(short_case2):
    out, rep = short_case2
    assert [(r.case, r.controller, r.status) for r in rep.runs] == [("2", "pid", "ok"), ("2", "npid", "ok")]
    for name in ("pid", "npid"):
        rec = load_record(out / "case2" / name)
        assert rec.summary["controller"]["name"] == name
        assert rec.summary["duration_s"] == pytest.approx(SHORT)
        assert rec.t[-1] == pytest.approx(SHORT, abs=1e-9)
    for name in ("table1.md", "table1.csv", "table2.md", "table2.csv"):
        assert (out / "case2" / name).stat().st_size > 0, name
    assert not (out / "case1").exists()
    readme = (out / "README.md").read_text()
    method = load_record(out / "case2" / "npid").summary["integrator"]["method"]
    assert "Table 2 (Case 2)" in readme and method in readme and f"{SHORT:g} s" in readme


def test_table2_metrics_are_recomputed_from_records(short_case2):
    out, _ = short_case2
    rows = read_csv(out / "case2" / "table2.csv")
    md = (out / "case2" / "table2.md").read_text()
    assert [r["controller"] for r in rows] == ["pid", "npid"]
    for row in rows:
        rec = load_record(out / "case2" / row["controller"])
        expected = performance_indices(rec.t, rec.task("e"))
        for key in ("ISE", "IAE", "ITAE"):
            ours = float(row[key])
            assert ours > 0.0
            np.testing.assert_allclose(ours, expected[key], rtol=1e-12, atol=0.0)
            np.testing.assert_allclose(ours, rec.summary["metrics"][key], rtol=1e-9, atol=0.0)
            assert f"{ours:.4g}" in md, (key, ours)
    # The nonlinear PID tracks better than the linear PID (the paper's finding).
    assert float(rows[1]["ISE"]) < float(rows[0]["ISE"])


def test_paper_values_and_ratios_appear(short_case2):
    out, _ = short_case2
    rows = {r["controller"]: r for r in read_csv(out / "case2" / "table2.csv")}
    md = (out / "case2" / "table2.md").read_text()
    for name in ("pid", "npid"):
        for key, value in PAPER_TABLE2[name].items():
            assert float(rows[name][f"paper_{key}"]) == value
            np.testing.assert_allclose(float(rows[name][f"ratio_{key}"]), float(rows[name][key]) / value,
                                       rtol=1e-12, atol=0.0)
            assert f"{value:.4g}" in md
    for text in ("0.006854", "0.1952", "0.5843", "1.654e-05", "0.009621", "0.0187"):
        assert text in md, text


def test_table1_counts_come_from_the_controllers(short_case2):
    from cooppin.control import Kinematics
    from cooppin.control.registry import build_controller
    from cooppin.scenario import build_system, load_scenario

    out, _ = short_case2
    rows = {r["controller"]: r for r in read_csv(out / "case2" / "table1.csv")}
    sc = load_scenario("paper", case="2")
    kin = Kinematics(build_system(sc))
    for name, paper_names in (("pid", {"kappa_p": "kp", "kappa_I": "ki", "kappa_d": "kd", "K_I": "force_ki"}),
                              ("npid", {"kbar_p": "kp", "kbar_I": "ki", "kbar_d": "kd", "K_I": "force_ki",
                                        "k_0": "k0", "k_1": "k1"})):
        ctrl = build_controller(name, kin, sc.controllers.get(name))
        assert rows[name]["status"] == "ok"
        assert int(rows[name]["our_count"]) == ctrl.parameter_count()
        for p, key in paper_names.items():  # ours by the scenario's keys, each beside the paper's name
            assert f"{p} [diag " in rows[name]["paper_parameters"] and f"({key})" in rows[name]["paper_parameters"]
            assert f"{key} [" in rows[name]["our_parameters"]
        assert rows[name]["missing_from_ours"] == ""
    assert int(rows["pid"]["our_count"]) == 15 and int(rows["npid"]["our_count"]) == 21
    assert "kappa_p" in (out / "case2" / "table1.md").read_text()


def test_figures_exist_and_are_not_blank(short_case2):
    from matplotlib.image import imread

    from cooppin.viz.figures import figure_names

    out, rep = short_case2
    names = figure_names(12)
    assert names[0] == "fig12_xy_path.png" and names[-1] == "fig19_internal_force_arm2.png"
    assert [p.name for p in rep.cases[0].figures] == names
    for name in names:
        img = imread(out / "case2" / "figures" / name)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 400, name
        gray = img[..., :3].mean(axis=2)
        assert gray.var() > 1e-3, name  # not a blank canvas
        assert (gray < 0.5).mean() > 0.005, name  # some dark ink: axes, text, lines


@pytest.mark.parametrize("error, figures", [(OptionError("gain table refused on purpose"), True),
                                            (ModuleNotFoundError("No module named 'cooppin.control.fake'"), False)])
def test_a_failing_controller_is_reported_not_fatal(tmp_path, monkeypatch, error, figures):
    from cooppin.control import registry

    opts = ReproduceOptions(out=tmp_path, cases=("2",), controllers=("pid", "npid"), duration=0.05, figures=False)
    first = reproduce(opts)
    assert first.all_ok and (tmp_path / "case2" / "npid" / "timeseries.csv").is_file()
    opts = ReproduceOptions(out=tmp_path, cases=("2",), controllers=("pid", "npid"), duration=0.05, figures=figures)

    class Refuse(registry.controller_class("npid")):
        @classmethod
        def from_parameters(cls, kinematics, table=None, model=None):
            raise error

    monkeypatch.setitem(registry._registered, "npid", Refuse)  # a registered name shadows the built-in
    rep = reproduce(opts)  # same folder: the earlier npid record must not be read back
    assert not rep.all_ok
    status = {r.controller: r.status for r in rep.runs}
    assert status["pid"] == "ok"
    assert status["npid"].startswith("failed: ") and str(error) in status["npid"]
    rows = {r["controller"]: r for r in read_csv(tmp_path / "case2" / "table2.csv")}
    assert rows["npid"]["status"] == status["npid"] and rows["npid"]["ISE"] == ""
    assert float(rows["pid"]["ISE"]) > 0
    t1 = {r["controller"]: r for r in read_csv(tmp_path / "case2" / "table1.csv")}
    assert t1["npid"]["status"].startswith("failed: ") and t1["pid"]["status"] == "ok"
    assert not (tmp_path / "case2" / "npid" / "timeseries.csv").exists()
    assert str(error) in (tmp_path / "case2" / "npid" / "error.txt").read_text()
    assert status["npid"] in (tmp_path / "README.md").read_text()
    if figures:  # drawn from the runs that worked
        assert [p.name for p in rep.cases[0].figures][0] == "fig12_xy_path.png"
        assert len(list((tmp_path / "case2" / "figures").glob("fig1*.png"))) == 8


def test_missing_matplotlib_is_a_one_line_error_before_any_run(tmp_path, monkeypatch):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingOptionalDependency, match="pip install"):
        reproduce(ReproduceOptions(out=tmp_path / "out", cases=("2",), controllers=("pid",), duration=0.05))
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kwargs", [{"controllers": ("pid", "pid")}, {"controllers": ("pdi",)}, {"cases": ("3",)},
                                    {"duration": 0.0}, {"duration": float("nan")}, {"plant": "rigid"}])
def test_bad_options_raise(tmp_path, kwargs):
    with pytest.raises(OptionError):
        ReproduceOptions(out=tmp_path, **kwargs)


@pytest.mark.parametrize("args, needle", [(["--controllers", "pid,foo"], "foo"), (["--cases", "1,3"], "'3'"),
                                          (["--controllers", ""], "no controller"), (["--duration", "-1"], "-1"),
                                          (["--plant", "rigid"], "rigid")])
def test_cli_bad_values_exit_2_with_one_line(tmp_path, args, needle):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), *args], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert_one_line_error(proc, needle)
    assert not out.exists()


def test_matplotlib_is_imported_only_to_draw():
    code = ("import sys, cooppin.reproduce, cooppin.viz.figures; "
            "sys.exit(1 if 'matplotlib' in sys.modules else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stderr or "matplotlib was imported"
