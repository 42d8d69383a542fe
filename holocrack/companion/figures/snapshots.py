"""Fig. 7: snapshots of GA-HNN's population over the generations.

:func:`compute` reads the run, its snapshots and numbers; :func:`snapshots_figure` draws them.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ...experiments import experiment
from ..analysis import snapshot_generations, snapshot_numbers
from ..figure import Figure, Row
from ..paper import PAPER_NUMBERS
from ..plotting import COLORS, draw_crack, draw_plate
from ..store import load_runs
from ..studies import single_spec
from ..verdicts import verdict
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK

__all__ = ["FIGURE", "compute", "snapshots_figure"]

FIGURE = Figure(
    "snapshots",
    paper={"experiment": 1, "seed": 0, "generations": [0, 1, 5, 20], "hnn": HNN_PAPER, "ga": {}},
    quick={"hnn": HNN_QUICK, "ga": GA_QUICK},
    needs=("efficiency",),
    fresh_s=40,
    files=("pop_snapshots",),
    numbers="pop_snapshots",
    comparisons=(
        Row("last generation of the run", "last_generation", "generation", ".0f"),
        Row("first refill of the population", "first_refill_generation", "generation", ".0f"),
        Row("switch to the short range", "switch_generation", "generation", ".0f",
            "before generation 20"),
    ),
)

#: A crack's genes, the tips' coordinates (the population table's columns).
GENES = ["x_plus", "y_plus", "x_minus", "y_minus"]
#: The paper's last generation is matched within this fraction.
LAST_GENERATION_TOLERANCE = 0.25


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"snapshots"``), the run read from (or computed into) ``store``: ``exp``, ``pop`` (the
    population of every generation), ``shown`` (the snapshots' generations), ``numbers``
    and ``texts`` (the verdict)."""
    spec = single_spec("ga-hnn", p.experiment, p.seed, p.hnn, p.ga)
    (run,) = load_runs([spec], store, processes)
    pop = run.population
    numbers = snapshot_numbers(run)
    checks = [abs(numbers["last_generation"] / PAPER_NUMBERS["last_generation"][0] - 1)
              <= LAST_GENERATION_TOLERANCE,
              numbers["first_refill_generation"] == PAPER_NUMBERS["first_refill_generation"][0],
              (numbers["switch_generation"] or math.inf) < 20]
    return SimpleNamespace(exp=experiment(p.experiment), pop=pop, numbers=numbers,
                           shown=snapshot_generations(pop, p.generations),
                           texts={"verdict": verdict(checks)})


def _zoom(r: SimpleNamespace, short: list[int]) -> tuple[tuple[float, float], float]:
    """The one window of the short-range panels: around the target and their populations,
    the same for all of them so that the clusters' narrowing shows; its centre, half side."""
    tips = r.pop[r.pop.generation.isin(short)][GENES].to_numpy(float)
    c = r.exp.crack
    xs = np.r_[tips[:, 0], tips[:, 2], c.tip_plus.real, c.tip_minus.real]
    ys = np.r_[tips[:, 1], tips[:, 3], c.tip_plus.imag, c.tip_minus.imag]
    half = 0.55 * max(np.ptp(xs), np.ptp(ys)) + 0.02 * r.exp.problem.plate.L
    return ((xs.max() + xs.min()) / 2, (ys.max() + ys.min()) / 2), half


def snapshots_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """One panel per shown generation: the target, the population and its fittest; the
    short-range panels zoomed (ticks in L give the scale)."""
    pop, shown = r.pop, r.shown
    cols = min(3, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 3.4 * rows), squeeze=False)
    short = [g for g in shown if (pop[pop.generation == g].phase == "short").any()]
    mid, half = _zoom(r, short) if short else (None, None)
    for k, (ax, g) in enumerate(zip(axes.flat, shown)):
        draw_plate(ax, r.exp.problem)
        draw_crack(ax, r.exp.crack, COLORS["target"], lw=5, zorder=2)
        members = pop[pop.generation == g].sort_values("rank")
        for _, m in members.iloc[1:].iterrows():
            draw_crack(ax, m[GENES].to_numpy(float), COLORS["population"], lw=1.2)
        draw_crack(ax, members.iloc[0][GENES].to_numpy(float), COLORS["fittest"], lw=2)
        zoomed = g in short
        ax.set_title(f"({'abcdefghi'[k]}) generation {g}, {members.phase.iloc[0]} range, "
                     f"N = {len(members)}" + ("\n(zoomed)" if zoomed else ""), fontsize=9)
        if zoomed:
            ax.set(xlim=(mid[0] - half, mid[0] + half), ylim=(mid[1] - half, mid[1] + half))
            ax.tick_params(labelsize=7)
            ax.set_xlabel("x / L", fontsize=7)
        else:
            ax.set(xticks=[], yticks=[])
    for ax in axes.flat[len(shown):]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig, pop[pop.generation.isin(shown)]
