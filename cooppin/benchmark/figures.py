"""Figures of a benchmark: one per metric, a panel per scenario, the controllers side by side per condition.

Each figure (``figures/ISE.png``, ``figures/force_rms.png``, ``figures/tau_rms.png``) has a panel
per scenario; along x the conditions, and at each a bar per controller (log scale). A failed run
has no bar: a red x at the top of its slot marks it, so a failure never reads as a small value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cooppin.benchmark.ranking import failed
from cooppin.benchmark.suite import Suite

#: (metric column, axis label) of each figure.
FIGURES = (("ISE", "ISE (101) [m^2 s]"), ("force_rms", "RMS |F_I - F_Id| [N]"), ("tau_rms", "RMS torque [N m]"))


def metric_figure(rows: Sequence[dict[str, Any]], suite: Suite, controllers: Sequence[str], metric: str,
                  label: str, path: Path) -> Path:
    """Draw one metric of every run (explained at the top of ``cooppin/benchmark/figures.py``).

    Args:
        rows: The benchmark's result rows.
        suite: Its suite (the panels' and the slots' order).
        controllers: The controllers, in bar order.
        metric: The metric column.
        label: The y axis's label.
        path: The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    by_key = {(r["scenario"], r["condition"], r["controller"]): r for r in rows}
    labels = {r["controller"]: r["label"] for r in rows}
    conditions = [c.name for c in suite.conditions]
    n = len(suite.scenarios)
    fig, axes = plt.subplots(n, 1, figsize=(max(8.0, 1.6 * len(conditions) * max(1, len(controllers)) / 3), 2.6 * n),
                             squeeze=False)
    width = 0.8 / max(1, len(controllers))
    for ax, sc in zip(axes[:, 0], suite.scenarios):
        for k, name in enumerate(controllers):
            x = np.arange(len(conditions)) - 0.4 + width * (k + 0.5)
            values, misses = [], []
            for j, cond in enumerate(conditions):
                row = by_key.get((sc.name, cond, name))
                value = math.nan if row is None or failed(row) else float(row.get(metric) or math.nan)
                values.append(value if math.isfinite(value) and value > 0 else math.nan)
                if row is None or failed(row):
                    misses.append(x[j])
            ax.bar(x, values, width, label=labels.get(name, name), color=f"C{k % 10}")
            if misses:
                ax.plot(misses, [1.0] * len(misses), "x", color="red", ms=9, mew=2,
                        transform=ax.get_xaxis_transform(), clip_on=False)
        ax.set_yscale("log")
        ax.set_xticks(range(len(conditions)), conditions)
        ax.set_title(f"{sc.name}  (red x: failed run)", fontsize=10)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=min(len(controllers), 6), loc="lower left", bbox_to_anchor=(0.0, 1.15))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(rows: Sequence[dict[str, Any]], suite: Suite, controllers: Sequence[str],
                  folder: Path) -> dict[str, Path]:
    """Every figure of :data:`FIGURES` into ``folder``; returns ``{"figure_<metric>": path}``.

    Args:
        rows: The benchmark's result rows.
        suite: Its suite.
        controllers: The controllers, in bar order.
        folder: Where the PNGs go (made if missing).
    """
    folder.mkdir(parents=True, exist_ok=True)
    return {f"figure_{metric}": metric_figure(rows, suite, controllers, metric, label, folder / f"{metric}.png")
            for metric, label in FIGURES}
