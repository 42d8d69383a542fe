"""The companion's figures: the core's style and drawings (:mod:`holocrack.plot`), and the
figure files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..plot import COLORS, LABELS, draw_crack, draw_plate, plot_detection, plot_types, style

__all__ = ["COLORS", "LABELS", "draw_crack", "draw_plate", "plot_detection", "plot_types", "save",
           "strategy_boxes", "style"]


def save(fig, name: str, out: Path, data: pd.DataFrame | None = None) -> None:
    """Write ``<out>/<name>.png`` and ``.pdf`` (and ``.csv``, the data behind the figure)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png")
    fig.savefig(out / f"{name}.pdf")
    if data is not None:
        data.to_csv(out / f"{name}.csv", index=False)


def strategy_boxes(ax, df: pd.DataFrame, column: str, strategies, experiments) -> None:
    """On ``ax``, one box (Q1-Q3, whiskers the full range, the median a line) of ``column``
    of a run table ``df`` per experiment and strategy, the strategies side by side in their
    colours and labelled for a legend."""
    width = 0.8 / len(strategies)
    for k, s in enumerate(strategies):
        data = [df[(df.experiment == n) & (df.strategy == s)][column].to_numpy() for n in experiments]
        pos = np.arange(len(experiments)) + (k - (len(strategies) - 1) / 2) * width
        bp = ax.boxplot(data, positions=pos, widths=0.8 * width, whis=(0, 100), patch_artist=True,
                        medianprops={"color": "k"})
        for box in bp["boxes"]:
            box.set_facecolor(COLORS[s])
        ax.plot([], [], "s", color=COLORS[s], label=LABELS[s])
