"""What the page's panel shows besides the 3-D scene: the run's description, and its time series.

:func:`panel_meta` describes a scene for the page (title, duration, where the
page opens, camera, toggles, arrow legends, the plots to draw);
:func:`hud_series` and :func:`plot_series` hold the numbers. A measured run (a sampled
controller's) also plots, dashed, what its controller saw or commanded: the
error norm |x_od - x_om| and the commanded torques. They travel to
the page as :class:`~cooppin.viz.geometry.PanelCommand` messages, embedded in
an exported file or sent by the live server, and :mod:`cooppin.viz.page`
draws them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cooppin.record.record import Record
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.frames import Frames
from cooppin.viz.geometry import ROOT, Visualizer, css, decimate, send_panel
from cooppin.viz.measured import measured_error
from cooppin.viz.scene import (
    ARROWS,
    DESIRED_PATH_RGB,
    GRASP_FORCE_RGB,
    INTERNAL_FORCE_RGB,
    PAYLOAD_RGB,
    TRACE_RGB,
    RunScene,
)

#: Largest number of samples per plotted series.
MAX_PLOT_POINTS = 1500
#: Colours of the plotted lines: joints in order, and the force axes x, y, z.
JOINT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _numbers(values: ArrayLike) -> list[float | None]:
    """Floats for the page, 5 significant digits; non-finite ones as None (a gap)."""
    return [float(f"{v:.5g}") if math.isfinite(v) else None for v in np.asarray(values, dtype=float).ravel()]


def title_of(summary: dict[str, Any] | None) -> str:
    """"scenario case N controller" from a run summary (what is known of it)."""
    summary = summary if isinstance(summary, dict) else {}
    sc = (summary.get("scenario") or {}).get("scenario") or {}
    controller = (summary.get("controller") or {}).get("name")
    parts = (sc.get("name"), f"case {sc['case']}" if sc.get("case") else None, controller)
    return " · ".join(str(p) for p in parts if p) or "cooppin run"


def panel_meta(scene: RunScene, title: str, duration: float | None = None, at_time: float | None = None,
               live: bool = False, measured: bool | None = None) -> dict[str, Any]:
    """The page's description of a scene.

    Args:
        scene: The scene.
        title: The line above the head-up display.
        duration: Run time the page's clock and plots span [s] (default: the scene's).
        at_time: Open paused at this run time [s] (None: play from the start, looped).
        live: The scene is being streamed while its run goes on.
        measured: The run is a sampled controller's, whose plots also show what it saw and
            commanded (None: whether the scene's record is measured).
    """
    s, ov = scene.system, scene.overlays
    if measured is None:
        measured = scene.record is not None and scene.record.measured
    t0 = float(scene.frames.time[0])
    duration = scene.duration if duration is None else float(duration)
    planar = s.task.in_plane
    node = ["meshcat", ROOT]
    toggles = [
        {"key": "desired_path", "label": "desired path", "colour": css(DESIRED_PATH_RGB), "on": ov.desired_path,
         "paths": [node + ["desired_path"]]},
        {"key": "trace", "label": "payload trace", "colour": css(TRACE_RGB), "on": ov.trace,
         "paths": [node + ["trace"]]},
        {"key": "ghost", "label": "desired pose", "colour": css(PAYLOAD_RGB), "on": ov.ghost,
         "paths": [node + ["desired"]]},
        {"key": "grasp_forces", "label": "F_e arrows", "colour": css(GRASP_FORCE_RGB), "on": ov.grasp_forces,
         "paths": [node + ["forces", "Fe"]]},
        {"key": "internal_forces", "label": "F_I arrows", "colour": css(INTERNAL_FORCE_RGB),
         "on": ov.internal_forces, "paths": [node + ["forces", "FI"]]},
    ]
    for arm in s.arms:
        toggles.append({"key": f"arm:{arm.name}", "label": arm.name, "colour": "#55595f", "on": True,
                        "paths": [node + ["arms", arm.name], node + ["bases", arm.name]]})
    arrows = {}
    for kind, _, rgb, _ in ARROWS:
        scale = scene.scales[kind]
        arrows[kind] = {"label": "F_e" if kind == "Fe" else "F_I", "colour": css(rgb), "legend": scale.legend(),
                        "newtons_per_metre": scale.newtons_per_metre, "clip_newtons": scale.clip_force}
    start = {"time": 0.0, "paused": False}
    if at_time is not None:
        start = {"time": float(min(max(float(at_time) - t0, 0.0), duration)), "paused": True}
    meta = {
        "title": title, "planar": planar, "t0": t0, "duration": duration, "fps": scene.fps, "start": start,
        "live": bool(live), "camera": scene.camera(), "toggles": toggles, "arrows": arrows,
        "hud": ov.hud, "plots_open": ov.plots, "plots": plot_layout(s, measured),
        "zoom_from": min(0.2, 0.1 * duration),
    }
    if measured:
        meta["measured"] = True
    return meta


def plot_layout(system: CooperativeSystem, measured: bool = False) -> list[dict[str, Any]]:
    """The plots of the pane: the error norm (log scale), then per arm its torques and F_I's force.

    Args:
        system: The run's cooperative system.
        measured: A sampled controller's run: the error plot also draws, dashed, the error the
            controller saw (series key ``em``), each torque plot the commanded torques (``taucmd``);
            the page's note above the plots says so (``meta["measured"]``).
    """
    axes = "xyz"[: system.task.position_dims]
    error: list[dict[str, object]] = [{"key": ["e"], "label": "|e_o|", "colour": "#222"}]
    if measured:
        error.append({"key": ["em"], "label": "|x_od - x_om|", "colour": "#222", "dashed": True})
    plots: list[dict[str, Any]] = [{"title": "error norm |e_o|", "unit": "m, rad", "log": True, "lines": error}]
    for i, arm in enumerate(system.arms):
        torques: list[dict[str, object]] = [
            {"key": ["tau", i, j], "label": f"τ{j + 1}", "colour": JOINT_COLOURS[j % len(JOINT_COLOURS)]}
            for j in range(system.dofs[i])]
        if measured:
            torques += [{"key": ["taucmd", i, j], "label": f"τ{j + 1} commanded",
                         "colour": JOINT_COLOURS[j % len(JOINT_COLOURS)], "dashed": True}
                        for j in range(system.dofs[i])]
        plots.append({"title": f"{arm.name}: joint torques", "unit": "N m", "log": False, "lines": torques})
    for i, arm in enumerate(system.arms):
        lines: list[dict[str, object]] = [{"key": ["fI", i, a], "label": axis, "colour": AXIS_COLOURS[a]}
                                          for a, axis in enumerate(axes)]
        lines += [{"key": ["fId", i, a], "label": f"{axis} desired", "colour": AXIS_COLOURS[a], "dashed": True}
                  for a, axis in enumerate(axes)]
        plots.append({"title": f"{arm.name}: F_I (dashed: F_Id)", "unit": "N", "log": False, "lines": lines})
    return plots


def hud_series(frames: Frames, start: int = 0) -> dict[str, list[float | None]]:
    """The head-up display's numbers at each animation frame (from frame ``start`` on).

    Args:
        frames: The frames.
        start: The first frame.
    """
    sl = slice(start, None)
    return {"t": _numbers(frames.time[sl]), "e": _numbers(frames.error[sl]),
            "ep": _numbers(frames.error_position[sl]), "ea": _numbers(frames.error_angle[sl]),
            "fi": _numbers(frames.internal_deviation[sl])}


def plot_series(system: CooperativeSystem, t: ArrayLike, e: ArrayLike, tau: ArrayLike, FI: ArrayLike,
                FId: ArrayLike, limit: int = MAX_PLOT_POINTS, taucmd: ArrayLike | None = None,
                em: ArrayLike | None = None) -> dict[str, Any]:
    """The plotted samples from logged arrays: t (T), e (T x n), tau (T x N), FI, FId (T x mn).

    A sampled controller's run also gives ``taucmd`` (T x N, its command before delay and
    limits) and ``em`` (T x n, the error it saw, x_od - x_om), plotted under the keys
    ``taucmd`` and ``em`` (its norm); without them the series has neither key.

    Args:
        system: The run's cooperative system.
        t: The sample times [s].
        e: The tracking errors.
        tau: The joint torques.
        FI: The internal forces.
        FId: The desired internal forces.
        limit: The most samples kept (spread over the run).
        taucmd: The commanded torques (a sampled controller's run), or None.
        em: The error the controller saw, or None.
    """
    times = np.asarray(t, dtype=float)
    keep = decimate(times.size, limit)
    errors = np.atleast_2d(np.asarray(e, dtype=float))[keep]
    torques = np.atleast_2d(np.asarray(tau, dtype=float))[keep]
    n, m = system.n, system.m
    forces = system.task.position_dims
    f_I = np.atleast_2d(np.asarray(FI, dtype=float))[keep].reshape(-1, m, n)[:, :, :forces]
    f_Id = np.atleast_2d(np.asarray(FId, dtype=float))[keep].reshape(-1, m, n)[:, :, :forces]
    splits = np.cumsum(system.dofs)[:-1]

    def joints(values: np.ndarray) -> list[list[list[float | None]]]:
        return [[_numbers(col) for col in part.T] for part in np.split(values, splits, axis=1)]

    series: dict[str, Any] = {
        "t": _numbers(times[keep]),
        "e": _numbers(np.linalg.norm(errors, axis=1)),
        "tau": joints(torques),
        "fI": [[_numbers(f_I[:, i, a]) for a in range(forces)] for i in range(m)],
        "fId": [[_numbers(f_Id[:, i, a]) for a in range(forces)] for i in range(m)],
    }
    if taucmd is not None:
        series["taucmd"] = joints(np.atleast_2d(np.asarray(taucmd, dtype=float))[keep])
    if em is not None:
        series["em"] = _numbers(np.linalg.norm(np.atleast_2d(np.asarray(em, dtype=float))[keep], axis=1))
    return series


def record_plot_series(record: Record, system: CooperativeSystem) -> dict[str, Any]:
    """:func:`plot_series` of a whole run record (with what the controller saw, for a measured record).

    Args:
        record: The run's record.
        system: The run's cooperative system.
    """
    taucmd = em = None
    if record.measured:
        taucmd, em = record.joints("taucmd"), measured_error(system.task, record.task("xd"), record.task("xom"))
    return plot_series(system, record.t, record.task("e"), record.joints("tau"), record.grasp("FI"),
                       record.grasp("FId"), taucmd=taucmd, em=em)


def send_scene_panel(vis: Visualizer, scene: RunScene, title: str, at_time: float | None = None) -> None:
    """Send a recorded scene's panel (description, then every series) to a visualizer.

    Args:
        vis: The visualizer.
        scene: The recorded scene.
        title: The run's title (:func:`title_of`).
        at_time: The run time the page opens paused at [s] (None: it plays).
    """
    assert scene.record is not None  # a recorded scene
    send_panel(vis, "meta", panel_meta(scene, title, at_time=at_time))
    send_panel(vis, "series", {"hud": hud_series(scene.frames),
                               "plots": record_plot_series(scene.record, scene.system)})
