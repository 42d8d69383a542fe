"""The companion's figures: the core's style and drawings (:mod:`holocrack.plot`), and the
figure files."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..plot import COLORS, LABELS, draw_crack, draw_plate, plot_detection, plot_types, style

__all__ = ["COLORS", "LABELS", "draw_crack", "draw_plate", "plot_detection", "plot_types", "save",
           "style"]


def save(fig, name: str, out: Path, data: pd.DataFrame | None = None) -> None:
    """Write ``<out>/<name>.png`` and ``.pdf`` (and ``.csv``, the data behind the figure)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png")
    fig.savefig(out / f"{name}.pdf")
    if data is not None:
        data.to_csv(out / f"{name}.csv", index=False)
