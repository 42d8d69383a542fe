"""The companion's figures: the core's style and drawings (:mod:`holocrack.plot`), and the
figure files."""

from __future__ import annotations

import struct
from pathlib import Path

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Image

from ..plot import COLORS, LABELS, draw_crack, draw_plate, plot_detection, plot_types, style

__all__ = ["COLORS", "LABELS", "draw_crack", "draw_plate", "plot_detection", "plot_types", "save",
           "strategy_boxes", "style"]


def save(fig, name: str, out: Path, data: pd.DataFrame | None = None) -> Image:
    """Write ``<out>/<name>.png`` and ``.pdf`` (and ``.csv``, the data behind the figure) and
    close ``fig``; returns the PNG for the notebook to show (``display(save(...))``), drawn
    once: at the size ``figure.dpi`` gives it on screen, with ``savefig.dpi``'s pixels."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png")
    fig.savefig(out / f"{name}.pdf")
    plt.close(fig)
    if data is not None:
        data.to_csv(out / f"{name}.csv", index=False)
    png = (out / f"{name}.png").read_bytes()
    width, _ = struct.unpack(">II", png[16:24])  # the PNG's IHDR chunk: width, height
    scale = mpl.rcParams["figure.dpi"] / mpl.rcParams["savefig.dpi"]
    return Image(data=png, format="png", width=round(width * scale))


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
