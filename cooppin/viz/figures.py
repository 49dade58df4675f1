"""Matplotlib figures of run records: the paper's Figs. 4-11 (Case 1) and 12-19 (Case 2).

Every figure reads :class:`~cooppin.record.Record` objects (``load_record``),
never the simulator, and overlays the runs it is given (one per controller):

========  ===================================================  ==============
offset    content                                              file slug
========  ===================================================  ==============
+0        payload path x_o vs x_od in the x-y plane            ``xy_path``
+1        tracking errors e_o = x_od - x_o (and ||e_o||, log)  ``tracking_errors``
+2, +3    joint angles q of arm 1, arm 2                       ``joint_angles_arm{i}``
+4, +5    joint torques tau of arm 1, arm 2                    ``torques_arm{i}``
+6, +7    internal wrench F_I (and F_Id) of arm 1, arm 2       ``internal_force_arm{i}``
========  ===================================================  ==============

The paper's Fig. 4 is offset 0 of Case 1, Fig. 12 offset 0 of Case 2. Files
are named ``fig{NN}_{slug}.png``.

Spatial (6-D) records get two more figures from :func:`record_figures`:
``path_projections`` (x_o vs x_od in the x-y, x-z and y-z planes, so that an
error along z shows) and ``orientation_error`` (the rotation-vector error
e_phi = log(R_od R_o^T) per axis and its norm).

Measured records (a sampled controller's, :attr:`Record.measured
<cooppin.record.record.Record.measured>`) also show what the controller saw,
dotted in the run's colour over the true signal: the tracking errors get
x_od - x_om, the joint angles q_m, the torques the command before delay and
limits (``taucmd``), and :func:`record_figures` adds ``wrench_arm{i}``: the
grasp wrench F_e and the wrist reading F_em. Records of continuous runs get
exactly the figures they always had.

matplotlib is a dependency of cooppin, imported only when a
figure is drawn, and drawing uses the Agg canvas directly, so it never touches
pyplot's global state or needs a display.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cooppin.errors import InputError, MissingOptionalDependency
from cooppin.record.record import Record
from cooppin.viz.measured import measured_error as measured_error
from cooppin.viz.measured import record_measured_error as record_measured_error
from cooppin.viz.measured import record_task_space

if TYPE_CHECKING:  # matplotlib is imported on first use
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

#: Line colours of the paper's three controllers (others cycle through the rest).
COLOURS = {"pid": "tab:blue", "npid": "tab:orange", "cnn": "tab:green"}
#: Line styles, so that curves lying on one another stay distinguishable.
LINESTYLES = {"pid": "-", "npid": "--", "cnn": "-."}
_SPARE = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
#: Resolution of the saved PNGs [dots per inch].
DPI = 120
_ROW_HEIGHT = 2.1  # [inch] per subplot row
_WIDTH = 8.0  # [inch]
#: The zoom column of torque and force figures starts at min(ZOOM_FROM, ZOOM_FRACTION * duration) [s].
ZOOM_FROM = 0.2
ZOOM_FRACTION = 0.1


def require_matplotlib() -> None:
    """Raise :class:`MissingOptionalDependency` now if matplotlib is not installed."""
    _matplotlib()


def _matplotlib() -> tuple[type[Figure], type[FigureCanvasAgg]]:
    """(Figure, FigureCanvasAgg), imported on first use."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingOptionalDependency(
            "matplotlib (a dependency of cooppin) is missing: reinstall it with pip install cooppin") from None
    return Figure, FigureCanvasAgg


def _new_figure(rows: int, cols: int = 1, height: float | None = None) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure on an Agg canvas and its axes, shape (rows, cols)."""
    Figure, FigureCanvasAgg = _matplotlib()
    width = _WIDTH if cols == 1 else _WIDTH * 1.45
    fig = Figure(figsize=(width, height if height is not None else max(3.0, _ROW_HEIGHT * rows + 1.0)),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex="col" if rows > 1 else False, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (folders created).

    Args:
        fig: The figure.
        path: The PNG file.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create figure folder {path.parent}: {exc.strerror}") from None
    fig.savefig(path, dpi=DPI)
    return path


def _colour(key: str, index: int) -> str:
    return COLOURS.get(key, _SPARE[index % len(_SPARE)])


def _style(key: str, index: int, names: Mapping[str, str] | None) -> dict[str, Any]:
    """Plot keywords of run ``key`` (the ``index``-th): colour, line style, width, legend label."""
    return {"color": _colour(key, index), "ls": LINESTYLES.get(key, "-"), "lw": 1.2, "label": _label(key, names)}


def _seen_style(style: dict[str, Any], what: str) -> dict[str, Any]:
    """The style of what a sampled controller saw of a signal drawn in ``style``: thin, dotted, same colour."""
    return {**style, "ls": ":", "lw": 0.9, "label": f"{style['label']}, {what}"}


def _check(records: Mapping[str, Record]) -> Record:
    if not records:
        raise InputError("no run records to plot")
    first = next(iter(records.values()))
    for key, rec in records.items():
        if rec.n != first.n or rec.m != first.m:
            raise InputError(f"record {key!r} has a different layout (n={rec.n}, m={rec.m}) from the others "
                             f"(n={first.n}, m={first.m})")
    return first


def _label(key: str, names: Mapping[str, str] | None) -> str:
    return (names or {}).get(key, key)


def _finish(fig: Figure, axes: np.ndarray, title: str) -> None:
    """Title, grids, time labels on the bottom row, one legend under the plots."""
    fig.suptitle(title, fontsize=11)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(handles), 4), fontsize=9,
                   frameon=False)


def zoom_start(t_end: float) -> float:
    """Where the right-hand zoom of torque and force figures starts [s]: past the initial transient.

    Args:
        t_end: The run's last time [s].
    """
    return min(ZOOM_FROM, ZOOM_FRACTION * t_end)


def _panels(axes: np.ndarray, t_series: Sequence[tuple[np.ndarray, np.ndarray, dict[str, Any]]],
            labels: Sequence[str], zoom: bool) -> None:
    """Plot ``t_series`` = [(t, values T x rows, plot kwargs)], one row per panel.

    With ``zoom``, a second column shows t >= :func:`zoom_start` with the y range of that window only.
    """
    for t, values, style in t_series:
        for j in range(values.shape[1]):
            for ax in axes[j]:
                ax.plot(t, values[:, j], **(style if j == 0 else {k: v for k, v in style.items() if k != "label"}))
    for j, text in enumerate(labels):
        axes[j, 0].set_ylabel(text)
    if not zoom:
        return
    t_end = max(float(t[-1]) for t, _, _ in t_series if len(t))
    t0 = zoom_start(t_end)
    for j in range(len(labels)):
        parts = [values[(t >= t0), j] for t, values, _ in t_series if len(t)]
        window = np.concatenate(parts) if parts else np.zeros(0)
        ax = axes[j, 1]
        ax.set_xlim(t0, t_end)
        if window.size and np.all(np.isfinite(window)):
            lo, hi = float(window.min()), float(window.max())
            pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-9) * 0.1 + 1e-9
            ax.set_ylim(lo - pad, hi + pad)
    axes[0, 0].set_title("whole run", fontsize=9)
    axes[0, 1].set_title(f"zoom: t >= {t0:g} s (after the initial transient)", fontsize=9)


def xy_path_figure(records: Mapping[str, Record], title: str, names: Mapping[str, str] | None = None) -> Figure:
    """Payload centre path x_o (each run) under the desired x_od in the x-y plane (Figs. 4, 12).

    Args:
        records: The runs' records by run name (the desired path is the first's).
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    fig, axes = _new_figure(1, height=6.5)
    ax = axes[0, 0]
    xd = first.task("xd")
    for k, (key, rec) in enumerate(records.items()):
        xo = rec.task("xo")
        style = _style(key, k, names)
        ax.plot(xo[:, 0], xo[:, 1], **{**style, "lw": 1.4, "label": f"$x_o$, {style['label']}"})
    # The desired path on top, thin and dashed, so that it stays visible over close tracking.
    ax.plot(xd[:, 0], xd[:, 1], "k--", lw=0.8, zorder=5, label="desired $x_{od}$")
    if len(xd):
        ax.plot(xd[0, 0], xd[0, 1], "ks", ms=6, zorder=6, label="$x_{od}(0)$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=3, fontsize=9, frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig


def tracking_error_figure(records: Mapping[str, Record], title: str, names: Mapping[str, str] | None = None) -> Figure:
    """Errors e_o = x_od - x_o per coordinate, and ||e_o|| on a log scale (Figs. 5, 13).

    A measured record's run also gets the error its controller saw, x_od - x_om, dotted.

    Args:
        records: The runs' records by run name (the desired path is the first's).
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    labels = record_task_space(first).coordinate_labels
    fig, axes = _new_figure(first.n + 1)
    series = []
    for k, (key, rec) in enumerate(records.items()):
        style = _style(key, k, names)
        series.append((rec.t, rec.task("e"), style))
        if rec.measured:
            series.append((rec.t, record_measured_error(rec),
                           _seen_style(style, "as the controller saw it ($x_{od} - x_{om}$)")))
    _panels(axes[:-1], series, [f"$e_{{{name}}}$ [{unit}]" for name, unit, _, _ in labels], zoom=False)
    for t, e, style in series:
        norm = np.linalg.norm(e, axis=1)
        axes[-1, 0].semilogy(t, np.where(norm > 0, norm, np.nan), **{k: v for k, v in style.items() if k != "label"})
    axes[-1, 0].set_ylabel(r"$\|e_o\|$ [m, rad]")
    _finish(fig, axes, title)
    return fig


def joint_figure(records: Mapping[str, Record], quantity: str, arm: int, title: str,
                 names: Mapping[str, str] | None = None) -> Figure:
    """Joint angles (``quantity="q"``, Figs. 6-7, 14-15) or torques (``"tau"``, Figs. 8-9, 16-17) of one arm.

    Torques get a second column zoomed past the initial transient (see :func:`zoom_start`).
    A measured record's run also gets, dotted, the joint angles its controller read (``qm``)
    or the torques it commanded before delay and limits (``taucmd``).

    Args:
        records: The runs' records by run name (the desired path is the first's).
        quantity: ``"q"`` (joint angles) or ``"tau"`` (torques).
        arm: The arm, from 1.
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    if not 1 <= arm <= first.m:
        raise InputError(f"arm {arm} does not exist; the records have {first.m} arm(s)")
    if quantity not in ("q", "tau"):
        raise InputError(f"joint quantity must be 'q' or 'tau', got {quantity!r}")
    symbol, unit = {"q": ("q", "rad"), "tau": (r"\tau", "N m")}[quantity]
    zoom = quantity == "tau"
    dof = first.dofs[arm - 1]
    fig, axes = _new_figure(dof, 2 if zoom else 1)
    seen, what = {"q": ("qm", "measured"), "tau": ("taucmd", "commanded")}[quantity]
    series = []
    for k, (key, rec) in enumerate(records.items()):
        style = _style(key, k, names)
        series.append((rec.t, rec.joints(quantity, arm=arm), style))
        if rec.measured:
            series.append((rec.t, rec.joints(seen, arm=arm), _seen_style(style, what)))
    _panels(axes, series, [f"${symbol}_{{{arm},{j + 1}}}$ [{unit}]" for j in range(dof)], zoom=zoom)
    _finish(fig, axes, title)
    return fig


def internal_force_figure(records: Mapping[str, Record], arm: int, title: str,
                          names: Mapping[str, str] | None = None) -> Figure:
    """Internal wrench F_I of one grasp, the desired F_Id dashed (Figs. 10-11, 18-19), with a zoom column.

    Args:
        records: The runs' records by run name (the desired path is the first's).
        arm: The arm, from 1.
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    if not 1 <= arm <= first.m:
        raise InputError(f"arm {arm} does not exist; the records have {first.m} arm(s)")
    labels = record_task_space(first).coordinate_labels
    fig, axes = _new_figure(first.n, 2)
    series = [(rec.t, rec.grasp("FI", arm=arm), _style(key, k, names))
              for k, (key, rec) in enumerate(records.items())]
    series.append((first.t, first.grasp("FId", arm=arm), {"color": "k", "ls": "--", "lw": 0.9,
                                                          "label": "desired $F_{Id}$"}))
    _panels(axes, series, [f"${symbol % f'I{arm}'}$ [{unit}]" for _, _, symbol, unit in labels], zoom=True)
    _finish(fig, axes, title)
    return fig


def wrench_figure(records: Mapping[str, Record], arm: int, title: str,
                  names: Mapping[str, str] | None = None) -> Figure:
    """Grasp wrench F_e of one arm, and dotted the wrist reading F_em its sampled controller used, with a zoom column.

    Records that are not measured show F_e alone.

    Args:
        records: The runs' records by run name (the desired path is the first's).
        arm: The arm, from 1.
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    if not 1 <= arm <= first.m:
        raise InputError(f"arm {arm} does not exist; the records have {first.m} arm(s)")
    labels = record_task_space(first).coordinate_labels
    fig, axes = _new_figure(first.n, 2)
    series = []
    for k, (key, rec) in enumerate(records.items()):
        style = _style(key, k, names)
        series.append((rec.t, rec.grasp("Fe", arm=arm), {**style, "label": f"{style['label']}, true $F_e$"}))
        if rec.measured:
            series.append((rec.t, rec.grasp("Fem", arm=arm),
                           _seen_style(style, "as the controller read it ($F_{em}$)")))
    _panels(axes, series, [f"${symbol % f'e{arm}'}$ [{unit}]" for _, _, symbol, unit in labels], zoom=True)
    _finish(fig, axes, title)
    return fig


def path_projections_figure(records: Mapping[str, Record], title: str,
                            names: Mapping[str, str] | None = None) -> Figure:
    """Payload centre path x_o (each run) and the desired x_od in the x-y, x-z and y-z planes (6-D records).

    Args:
        records: The runs' records by run name (the desired path is the first's).
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    if record_task_space(first).in_plane:
        raise InputError(f"path projections need spatial (6-D) records; these have n = {first.n}")
    fig, axes = _new_figure(1, 3, height=4.2)
    xd = first.task("xd")
    for ax, (i, j) in zip(axes[0], ((0, 1), (0, 2), (1, 2))):
        for k, (key, rec) in enumerate(records.items()):
            xo = rec.task("xo")
            style = _style(key, k, names)
            ax.plot(xo[:, i], xo[:, j], **{**style, "lw": 1.4, "label": f"$x_o$, {style['label']}"})
        ax.plot(xd[:, i], xd[:, j], "k--", lw=0.8, zorder=5, label="desired $x_{od}$")
        if len(xd):
            ax.plot(xd[0, i], xd[0, j], "ks", ms=5, zorder=6, label="$x_{od}(0)$")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{'xyz'[i]} [m]")
        ax.set_ylabel(f"{'xyz'[j]} [m]")
        ax.set_title(f"{'xyz'[i]}-{'xyz'[j]} plane", fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=3, fontsize=9,
               frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig


def orientation_error_figure(records: Mapping[str, Record], title: str,
                             names: Mapping[str, str] | None = None) -> Figure:
    """The orientation error e_phi (rotation vector, per axis) and its norm against time (6-D records).

    Args:
        records: The runs' records by run name (the desired path is the first's).
        title: The figure's title.
        names: Legend labels by run name (default: the run names).
    """
    first = _check(records)
    if record_task_space(first).in_plane:
        raise InputError(f"the orientation error figure needs spatial (6-D) records; these have n = {first.n}")
    fig, axes = _new_figure(4)
    series = [(rec.t, rec.task("e")[:, 3:], _style(key, k, names)) for k, (key, rec) in enumerate(records.items())]
    _panels(axes[:-1], series, [rf"$e_{{\phi_{a}}}$ [rad]" for a in "xyz"], zoom=False)
    for t, e, style in series:
        norm = np.linalg.norm(e, axis=1)
        axes[-1, 0].semilogy(t, np.where(norm > 0, norm, np.nan), **{k: v for k, v in style.items() if k != "label"})
    axes[-1, 0].set_ylabel(r"$\|e_\phi\|$ [rad]")
    _finish(fig, axes, title)
    return fig


#: (slug, caption, drawer(records, title, names)) in the paper's order.
PAPER_FIGURES: tuple[tuple[str, str, Callable[..., Figure]], ...] = (
    ("xy_path", "payload path in the x-y plane", xy_path_figure),
    ("tracking_errors", "position/orientation tracking errors $e_o = x_{od} - x_o$", tracking_error_figure),
    ("joint_angles_arm1", "joint angles of arm 1", lambda r, t, n: joint_figure(r, "q", 1, t, n)),
    ("joint_angles_arm2", "joint angles of arm 2", lambda r, t, n: joint_figure(r, "q", 2, t, n)),
    ("torques_arm1", "control torques of arm 1", lambda r, t, n: joint_figure(r, "tau", 1, t, n)),
    ("torques_arm2", "control torques of arm 2", lambda r, t, n: joint_figure(r, "tau", 2, t, n)),
    ("internal_force_arm1", "internal wrench $F_I$ of arm 1", lambda r, t, n: internal_force_figure(r, 1, t, n)),
    ("internal_force_arm2", "internal wrench $F_I$ of arm 2", lambda r, t, n: internal_force_figure(r, 2, t, n)),
)


def figure_names(first_number: int) -> list[str]:
    """File names of the eight figures numbered from ``first_number`` (4 for Case 1, 12 for Case 2)."""
    return [f"fig{first_number + k:02d}_{slug}.png" for k, (slug, _, _) in enumerate(PAPER_FIGURES)]


def paper_figures(records: Mapping[str, Record], folder: str | Path, first_number: int, context: str = "",
                  names: Mapping[str, str] | None = None) -> list[Path]:
    """Draw and save the paper's eight figures for one case.

    Args:
        records: Run key (controller name) -> record, overlaid in this order.
        folder: Where the PNGs go.
        first_number: The paper's number of the first figure (4 for Case 1, 12 for Case 2).
        context: Text after the figure number in titles, e.g. ``"Case 2, 6 s"``.
        names: Run key -> legend label.

    Returns:
        The written paths, in the paper's order.
    """
    out = []
    for k, ((_, caption, draw), file) in enumerate(zip(PAPER_FIGURES, figure_names(first_number))):
        where = f" ({context})" if context else ""
        fig = draw(records, f"Fig. {first_number + k}{where}: {caption}", names)
        out.append(save_figure(fig, Path(folder) / file))
    return out


def record_figures(records: Mapping[str, Record], folder: str | Path, context: str = "",
                   names: Mapping[str, str] | None = None) -> list[Path]:
    """Draw and save the same figures for any scenario.

    The figures: the path, the errors, and per arm (any m) the joint angles, torques and
    internal wrench; when a record is measured (a sampled controller's), per arm also the
    grasp wrench, true and as read. Runs are overlaid; they must share the layout.

    Args:
        records: Run key (controller name) -> record, overlaid in this order.
        folder: Where the PNGs go.
        context: Text appended to the titles in parentheses, e.g. ``"Case 2, 6 s"``.
        names: Run key -> legend label.

    Returns:
        The written paths: ``xy_path.png``, ``tracking_errors.png``, for spatial (6-D)
        records ``path_projections.png`` and ``orientation_error.png``, then
        ``joint_angles_arm{i}.png``, ``torques_arm{i}.png``, ``internal_force_arm{i}.png``
        and, when a record is measured, ``wrench_arm{i}.png``.
    """
    first = _check(records)
    measured = any(rec.measured for rec in records.values())
    where = f" ({context})" if context else ""
    plan: list[tuple[str, str, Callable[..., Any]]] = [
        ("xy_path", f"payload path in the x-y plane{where}", xy_path_figure),
        ("tracking_errors", f"tracking errors $e_o = x_{{od}} - x_o${where}", tracking_error_figure)]
    if not record_task_space(first).in_plane:
        plan += [("path_projections", f"payload path in the x-y, x-z and y-z planes{where}", path_projections_figure),
                 ("orientation_error", f"orientation error $e_{{\\phi}}${where}", orientation_error_figure)]
    for i in range(1, first.m + 1):
        plan += [
            (f"joint_angles_arm{i}", f"joint angles of arm {i}{where}",
             lambda r, t, n, i=i: joint_figure(r, "q", i, t, n)),
            (f"torques_arm{i}", f"control torques of arm {i}{where}",
             lambda r, t, n, i=i: joint_figure(r, "tau", i, t, n)),
            (f"internal_force_arm{i}", f"internal wrench $F_I$ of arm {i}{where}",
             lambda r, t, n, i=i: internal_force_figure(r, i, t, n)),
        ]
        if measured:
            plan.append((f"wrench_arm{i}", f"grasp wrench $F_e$ of arm {i}: true and as the controller read it{where}",
                         lambda r, t, n, i=i: wrench_figure(r, i, t, n)))
    return [save_figure(draw(records, title, names), Path(folder) / f"{slug}.png") for slug, title, draw in plan]
