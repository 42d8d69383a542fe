"""Fig. 10: the detection error against the noise level, GA-HNN beside GA-XFEM.

:func:`compute` reads the runs, the normalised errors with their paired bootstrap
intervals and the verdicts; :func:`noise_figure` draws them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import pandas as pd

from .. import noise_study
from ..figure import Figure, Row
from ..paper import PAPER_NUMBERS
from ..plotting import COLORS, LABELS
from ..store import load_runs, table
from ..studies import NOISE_STRATEGIES, noise_specs
from ..verdicts import interval_text
from ._shared import HNN_PAPER, HNN_QUICK, XFEM

__all__ = ["FIGURE", "compute", "noise_figure"]

FIGURE = Figure(
    "noise",
    paper={"experiment": 2, "levels": [0.0, 0.05, 0.10, 0.15], "runs": 10, "generations": 50,
           "hnn": HNN_PAPER, "xfem": XFEM},
    quick={"levels": [0.0, 0.15], "runs": 1, "generations": 3, "hnn": HNN_QUICK},
    fresh_s=1171,
    files=("noise_sensitivity",),
    numbers="noise_sensitivity",
    comparisons=(
        Row("GA-HNN error increase at 15 % noise", "noise15_hnn_increase", "%", ".0f"),
        Row("GA-XFEM error increase at 15 % noise", "noise15_xfem_increase", "%", ".0f"),
        Row("less affected by noise", "noise_ranking", "", paper_text="GA-HNN, at every level"),
    ),
    prose=("noise15_hnn_increase", "noise15_xfem_increase"),
)


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of ``"noise"``),
    runs read from (or computed into) ``store``: ``df`` (the runs), ``means`` (mean and
    normalised E per level), ``intervals`` (paired bootstrap over the seeds), ``numbers``
    and ``texts`` (the verdicts, the table's intervals)."""
    specs = noise_specs(p.experiment, p.levels, p.runs, p.generations, {"hnn": p.hnn, "xfem": p.xfem},
                        NOISE_STRATEGIES)
    df = table(specs, load_runs(specs, store, processes))
    means, intervals = noise_study.noise_means(df), noise_study.noise_intervals(df)
    numbers = noise_study.noise_numbers(means, intervals)
    tag = round(100 * max(p.levels))
    paper = {s: PAPER_NUMBERS[f"noise15_{s.removeprefix('ga-')}_increase"][0] for s in NOISE_STRATEGIES}
    texts = noise_study.noise_verdicts(intervals, paper)
    for s in ("hnn", "xfem"):  # the table's interval beside our increase
        texts[f"noise{tag}_{s}_increase_interval"] = interval_text(
            numbers[f"noise{tag}_{s}_low"], numbers[f"noise{tag}_{s}_high"], "+.0f")
    return SimpleNamespace(df=df, means=means, intervals=intervals, numbers=numbers, texts=texts)


def noise_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The normalised detection error against the noise level with its intervals, the
    strategies side by side."""
    fig, ax = plt.subplots(figsize=(4.8, 3.2))
    for k, s in enumerate(NOISE_STRATEGIES):
        norm = r.means["normalised"][s]
        iv = r.intervals[r.intervals.strategy == s]
        shift = 0.3 * (k - (len(NOISE_STRATEGIES) - 1) / 2)  # side by side, the bars apart
        ax.plot(100 * norm.index + shift, norm, "o-", color=COLORS[s], label=LABELS[s])
        ax.errorbar(100 * iv.noise + shift, iv.value, yerr=[iv.value - iv.low, iv.high - iv.value],
                    fmt="none", ecolor=COLORS[s], capsize=3, lw=1)
    ax.axhline(1.0, color="0.6", lw=0.8, zorder=0)
    ax.set(xlabel="noise level m (%)", ylabel="normalised detection error")
    ax.legend()
    fig.tight_layout()
    return fig, r.df[["strategy", "noise", "seed", "detection_error", "best_fitness"]]
