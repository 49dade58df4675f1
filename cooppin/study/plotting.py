"""What the study figures and tables share: a number as the reports print it, a grid of axes, a colour.

:mod:`~cooppin.study.report`, :mod:`~cooppin.study.sensitivity_report` and
:mod:`~cooppin.study.rate_report` draw with these; matplotlib and the viewer's
colours load only when a figure is drawn.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["axes_grid", "controller_colour", "fmt_value"]


def fmt_value(x: float | None) -> str:
    """A value as the reports print it: ``-`` for none or NaN, ``failed`` for infinity, else 4 digits.

    Args:
        x: The value.
    """
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if math.isinf(x):
        return "failed"
    return f"{x:.4g}"


def axes_grid(rows: int, cols: int, width: float = 13.0, height: float = 6.0) -> tuple[Any, Any]:
    """A figure (no pyplot, an Agg canvas) and its ``rows`` x ``cols`` array of axes.

    Args:
        rows: Rows of axes.
        cols: Columns of axes.
        width: The figure's width [in].
        height: The figure's height [in].
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def controller_colour(controller: str, k: int) -> str:
    """The colour of a controller in every figure (the run figures' own, else the ``k``-th after them).

    Args:
        controller: The controller's name.
        k: Its position among the study's controllers.
    """
    from cooppin.viz.figures import COLOURS

    return COLOURS.get(controller, f"C{k + 3}")
