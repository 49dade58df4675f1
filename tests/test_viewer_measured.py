"""What a sampled controller saw, shown beside the truth: ``cooppin plot``'s figures and the viewer's plots.

One measured record (0.5 s, 500 Hz, delay 2, the lab's sensor noise, torque
limits that saturate the start-up) and one continuous record are simulated
once for the module. The exported page of the measured record is opened in
headless Chromium (tests/browser.py); no browser process may outlive it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from browser import BROWSER_TIMEOUT, chromium_session

#: The sampled run: ``cooppin simulate --controller pid --control-rate 500 --delay 2 --noise
#: --force-law integral --force-integral-rate 1 --torque-limit 200``.
CONTROL = {"control.rate_hz": 500.0, "control.delay_samples": 2, "control.noise": True,
           "control.force_law": "integral", "control.force_integral_rate": 1.0, "control.torque_limit": 200.0}
DURATION = 0.5  # [s]
#: The figures of a continuous two-arm planar record, as they were before measured records existed.
CONTINUOUS_FIGURES = ["xy_path.png", "tracking_errors.png", "joint_angles_arm1.png", "torques_arm1.png",
                      "internal_force_arm1.png", "joint_angles_arm2.png", "torques_arm2.png",
                      "internal_force_arm2.png"]


def _options(**changes):
    from cooppin.runner import RunOptions

    return RunOptions(**{"controller": "pid", "duration": DURATION, **changes})


@pytest.fixture(scope="module")
def measured_dir(tmp_path_factory) -> Path:
    from cooppin.runner import simulate

    out = tmp_path_factory.mktemp("measured") / "run"
    simulate(_options(overrides=CONTROL), out=out, progress=False)
    return out


@pytest.fixture(scope="module")
def measured(measured_dir):
    from cooppin.record.record import load_record

    return load_record(measured_dir)


@pytest.fixture(scope="module")
def continuous(tmp_path_factory):
    from cooppin.record.record import load_record
    from cooppin.runner import simulate

    out = tmp_path_factory.mktemp("continuous") / "run"
    simulate(_options(duration=0.2), out=out, progress=False)
    return load_record(out)


@pytest.fixture(scope="module")
def system(measured):
    from cooppin.viz import system_from_record

    return system_from_record(measured)


# ------------------------------------------------------------------ the record
def test_record_says_whether_it_is_measured(measured, continuous):
    assert measured.measured is True and measured.summary["layout"]["measured"] is True
    assert continuous.measured is False
    # the start-up saturates: the command differs from the torque applied
    assert np.max(np.abs(measured.joints("taucmd"))) > 200.0 >= np.max(np.abs(measured.joints("tau")))


def test_measured_error_is_the_task_space_difference(measured, rng):
    from cooppin.model.task_space import task_space
    from cooppin.viz.figures import measured_error, record_measured_error

    em = record_measured_error(measured)
    np.testing.assert_allclose(em, measured.task("xd") - measured.task("xom"), atol=0)
    spatial = task_space("spatial")
    a, b = rng.normal(size=(4, 6)), rng.normal(size=(4, 6))
    want = [spatial.difference(spatial.from_vector(x), spatial.from_vector(y)) for x, y in zip(a, b)]
    np.testing.assert_allclose(measured_error(spatial, a, b), want, atol=1e-12)
    assert measured_error(spatial, a, a) == pytest.approx(np.zeros((4, 6)), abs=1e-12)
    assert measured_error(spatial, np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)


# ------------------------------------------------------------------ figures
def _only_render(monkeypatch, prefix: str) -> None:
    """Save the PNGs of figures whose name starts with ``prefix``; the others are drawn but written empty.

    (Rendering a figure to PNG takes a second or more; the names are what these tests check.)
    """
    from cooppin.viz import figures

    real = figures.save_figure

    def save(fig, path):
        if Path(path).name.startswith(prefix):
            return real(fig, path)
        Path(path).write_bytes(b"")
        return Path(path)

    monkeypatch.setattr(figures, "save_figure", save)


def test_measured_figures_add_the_wrench_and_the_controllers_view(measured, tmp_path, monkeypatch):
    import matplotlib.image as mpimg

    from cooppin.viz.figures import record_figures

    _only_render(monkeypatch, "wrench_")
    paths = record_figures({"pid": measured}, tmp_path)
    names = [p.name for p in paths]
    want = CONTINUOUS_FIGURES[:5] + ["wrench_arm1.png"] + CONTINUOUS_FIGURES[5:] + ["wrench_arm2.png"]
    assert names == want
    for name in ("wrench_arm1.png", "wrench_arm2.png"):
        assert np.std(mpimg.imread(tmp_path / name)) > 0.01, name


def test_the_torque_figure_overlays_the_command(measured):
    """Per joint: the applied tau solid, the command taucmd dotted in its colour, in both columns."""
    from cooppin.viz.figures import joint_figure

    for arm in (1, 2):
        fig = joint_figure({"pid": measured}, "tau", arm, "t")
        tau, cmd = measured.joints("tau", arm=arm), measured.joints("taucmd", arm=arm)
        for j in range(measured.dofs[arm - 1]):
            for ax in fig.axes[2 * j: 2 * j + 2]:  # whole run, zoom
                applied, commanded = ax.lines
                np.testing.assert_array_equal(applied.get_ydata(), tau[:, j])
                np.testing.assert_array_equal(commanded.get_ydata(), cmd[:, j])
                np.testing.assert_array_equal(commanded.get_xdata(), measured.t)
                assert commanded.get_linestyle() == ":" and commanded.get_color() == applied.get_color()
        assert fig.axes[0].lines[1].get_label() == "pid, commanded"


def test_angles_errors_and_wrench_show_what_the_controller_saw(measured):
    from cooppin.viz.figures import joint_figure, record_measured_error, tracking_error_figure, wrench_figure

    fig = joint_figure({"pid": measured}, "q", 2, "t")
    np.testing.assert_array_equal(fig.axes[1].lines[1].get_ydata(), measured.joints("qm", arm=2)[:, 1])
    assert fig.axes[0].lines[1].get_label() == "pid, measured"
    fig = tracking_error_figure({"pid": measured}, "t")
    em = record_measured_error(measured)
    for k in range(measured.n):
        np.testing.assert_array_equal(fig.axes[k].lines[1].get_ydata(), em[:, k])
    np.testing.assert_allclose(fig.axes[-1].lines[1].get_ydata(), np.linalg.norm(em, axis=1))
    fig = wrench_figure({"pid": measured}, 1, "t")
    for k in range(measured.n):
        true, read = fig.axes[2 * k].lines
        np.testing.assert_array_equal(true.get_ydata(), measured.grasp("Fe", arm=1)[:, k])
        np.testing.assert_array_equal(read.get_ydata(), measured.grasp("Fem", arm=1)[:, k])
        assert read.get_linestyle() == ":"


def test_continuous_records_keep_their_figures(continuous, tmp_path, monkeypatch):
    from cooppin.viz.figures import joint_figure, record_figures, tracking_error_figure

    _only_render(monkeypatch, "none")
    assert [p.name for p in record_figures({"pid": continuous}, tmp_path)] == CONTINUOUS_FIGURES
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(CONTINUOUS_FIGURES)
    assert all(len(ax.lines) == 1 for ax in joint_figure({"pid": continuous}, "tau", 1, "t").axes)
    assert all(len(ax.lines) == 1 for ax in tracking_error_figure({"pid": continuous}, "t").axes)


# ------------------------------------------------------------------ the viewer's data
def test_panel_series_and_layout(measured, continuous, system):
    from cooppin.viz.figures import record_measured_error
    from cooppin.viz.panel import MAX_PLOT_POINTS, plot_layout, record_plot_series

    series = record_plot_series(measured, system)
    assert measured.t.size <= MAX_PLOT_POINTS  # nothing decimated: the series is the record's
    for i, arm in enumerate((1, 2)):
        for j in range(measured.dofs[i]):
            np.testing.assert_allclose(series["taucmd"][i][j], measured.joints("taucmd", arm=arm)[:, j], rtol=1e-4)
    np.testing.assert_allclose(series["em"], np.linalg.norm(record_measured_error(measured), axis=1), rtol=1e-4)
    plain = record_plot_series(continuous, system)
    assert "taucmd" not in plain and "em" not in plain
    layout = plot_layout(system, measured=True)
    dashed = [ln["key"] for plot in layout for ln in plot["lines"] if ln.get("dashed") and ln["key"][0] != "fId"]
    assert dashed == [["em"]] + [["taucmd", i, j] for i in range(2) for j in range(3)]
    assert not [ln for plot in plot_layout(system) for ln in plot["lines"] if ln["key"][0] in ("em", "taucmd")]


def test_live_stream_of_a_sampled_run_sends_the_command(monkeypatch, tmp_path):
    """--meshcat --live of a sampled run: the streamed plots carry taucmd and the error the controller saw."""
    from cooppin.runner import prepare, run_prepared
    from cooppin.viz import LiveView, live

    sent: list[tuple[str, dict]] = []
    real = live.send_panel
    monkeypatch.setattr(live, "send_panel", lambda vis, op, data: (sent.append((op, data)), real(vis, op, data)))
    view = LiveView(prepare(_options(duration=0.3, overrides=CONTROL)), realtime=False, out=open(os.devnull, "w"),
                    run_prepared=run_prepared)
    try:
        view.simulate(out=tmp_path / "rec", progress=False)
        view._thread.join(timeout=BROWSER_TIMEOUT)
        assert not view._thread.is_alive() and view.error is None
    finally:
        view.close()
    metas = [d for op, d in sent if op == "meta"]
    assert metas and all(m.get("measured") is True for m in metas)
    plots = [d["plots"] for op, d in sent if op == "append" and "plots" in d]
    assert plots and all("taucmd" in p and "em" in p for p in plots)
    assert sum(len(p["taucmd"][0][0]) for p in plots) == sum(len(p["t"]) for p in plots)
    assert any(abs(v) > 200.0 for p in plots for v in p["taucmd"][0][1])  # the saturated start-up


# ------------------------------------------------------------------ the page
@pytest.fixture(scope="module")
def page(measured_dir, tmp_path_factory) -> Path:
    from cooppin.viz import export_html

    return export_html(measured_dir, tmp_path_factory.mktemp("page") / "measured.html", at_time=0.1)


@pytest.fixture(scope="module")
def browser():
    with chromium_session(1100, 700) as chromium:
        yield chromium


#: Records, from now on, every stroke drawn with a dash: [canvas index, colour].
_DASHED_STROKES = """(function () {
  var C = CanvasRenderingContext2D.prototype, stroke = C.stroke;
  window.dashedStrokes = [];
  C.stroke = function () {
    if (this.getLineDash().length) {
      var all = Array.prototype.slice.call(document.querySelectorAll('#cooppin-plots canvas'));
      window.dashedStrokes.push([all.indexOf(this.canvas), this.strokeStyle]);
    }
    return stroke.apply(this, arguments);
  };
  cooppin.plotsDirty = true;
  return true;
})()"""


def test_the_page_draws_the_commanded_torques_dashed(page, browser, measured, system, tmp_path):
    from cooppin.viz.panel import JOINT_COLOURS, record_plot_series

    browser.goto(page.resolve().as_uri())
    browser.wait_for("window.cooppin && cooppin.meta && cooppin.attached && cooppin.series && cooppin.plotBoxes",
                     timeout=BROWSER_TIMEOUT)
    assert browser.evaluate("cooppin.meta.measured") is True
    # the series the page holds is the record's command
    want = record_plot_series(measured, system)
    assert browser.evaluate("cooppin.series.plots.taucmd") == want["taucmd"]
    assert browser.evaluate("cooppin.series.plots.em") == want["em"]
    # the torque plots draw every joint's command, dashed, in the joint's colour
    browser.evaluate(_DASHED_STROKES)
    browser.wait_for("!cooppin.plotsDirty && window.dashedStrokes.length > 0", timeout=BROWSER_TIMEOUT)
    strokes = browser.evaluate("window.dashedStrokes")
    for canvas in (1, 2):  # the error plot is canvas 0, the torque plots of arm 1 and arm 2 follow
        assert sorted(c for k, c in strokes if k == canvas) == sorted(JOINT_COLOURS[:3]), strokes
    assert [k for k, _ in strokes if k == 0] == [0]  # the error the controller saw
    note = browser.evaluate("(function () { var n = document.getElementById('cooppin-plots-note');"
                            " return {text: n.textContent, shown: n.offsetHeight > 0}; })()")
    assert note["shown"] and "dashed: as the controller saw/commanded it" in note["text"], note
    browser.screenshot(tmp_path / "measured.png")
