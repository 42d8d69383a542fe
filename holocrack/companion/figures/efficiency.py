"""Figs. 8 and 9: CPU time and generations of GA-HNN, GA-XFEM and the modified GA-XFEM.

:func:`compute` reads the runs, their medians with paired bootstrap intervals and the
verdicts that follow from them; :func:`boxes_figure` draws one of the two figures.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ...experiments import experiment
from .. import analysis
from ..figure import Figure, Row
from ..plotting import LABELS, strategy_boxes
from ..store import load_runs, table
from ..studies import EFFICIENCY_STRATEGIES, efficiency_specs
from ..verdicts import MIN_RUNS, bootstrap, interval_text, resolved, unresolved
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

__all__ = ["FIGURE", "boxes_figure", "compute", "median_ratio"]

#: the paper's order of the three strategies
_ORDER = "GA-HNN < modified < GA-XFEM"

FIGURE = Figure(
    "efficiency",
    paper={"experiments": [1, 2, 3], "runs": 5, "hnn": HNN_PAPER, "xfem": XFEM, "ga": {}},
    quick={"runs": 1, "hnn": HNN_QUICK, "ga": GA_QUICK},
    fresh_s=758,
    files=("box_plot_computation_time", "box_plot_num_generations"),
    numbers="efficiency",
    comparisons=(
        Row("GA-HNN median CPU time, experiment I", "hnn_median_cpu_exp1", "s", ".0f"),
        Row("GA-HNN median CPU time, experiment III", "hnn_median_cpu_exp3", "s", ".0f"),
        Row("GA-XFEM median CPU time, experiment I (paper: implied, 23 x 527 s)",
            "xfem_median_cpu_exp1", "s", ".0f"),
        Row("GA-XFEM median CPU time, experiment III (paper: implied, 7 x 1339 s)",
            "xfem_median_cpu_exp3", "s", ".0f"),
        Row("GA-XFEM / GA-HNN CPU time, experiment I", "xfem_over_hnn_cpu_exp1", "x", ".2g"),
        Row("GA-XFEM / GA-HNN CPU time, experiment III", "xfem_over_hnn_cpu_exp3", "x", ".2g"),
        Row("median CPU time, order (I, II, III)", "cpu_order", "", paper_text=_ORDER),
        Row("median generations, order, experiment I", "generations_order_exp1", "",
            paper_text=_ORDER),
        Row("median generations, order, experiments II, III", "generations_order_exp23", "",
            paper_text="GA-HNN = modified < GA-XFEM"),
    ),
    prose=("hnn_median_cpu_exp1", "xfem_over_hnn_cpu_exp3"),
)


def median_ratio(df: pd.DataFrame, column: str, a: str, b: str, n: int
                 ) -> tuple[float, float, float, int]:  # fmt: skip
    """Strategy ``a``'s median ``column`` over strategy ``b``'s on experiment ``n``, with its
    paired bootstrap interval (the runs resampled by seed, which fixes a run's initial
    population in both): ``(ratio, low, high, runs)``."""
    part = df[df.experiment == n].pivot_table(index="seed", columns="strategy", values=column)
    x, y = part[a].to_numpy(float), part[b].to_numpy(float)
    low, high = bootstrap(lambda i: np.median(x[i], -1) / np.median(y[i], -1), len(x))
    return float(np.median(x) / np.median(y)), float(low), float(high), len(x)


def _verdict(ratios: list[tuple[float, float, float, int]]) -> str:
    """The paper's claim "the ratio is above 1" on every experiment, each experiment's
    interval deciding (:func:`~holocrack.companion.verdicts.resolved`): all alike give their
    word; else "partly" where some reproduce it, "not reproduced" where some reverse it and
    none reproduces it."""
    words = [resolved(low, high, +1, runs, value=1.0) for _, low, high, runs in ratios]
    if len(set(words)) == 1:
        return words[0]
    return "partly" if "reproduced" in words else "not reproduced"


def _interval(low: float, high: float, runs: int, fmt: str) -> str:
    return interval_text(low, high, fmt) if runs >= MIN_RUNS else unresolved(runs)


def _median_interval(df: pd.DataFrame, column: str, s: str, n: int) -> str:
    """The bootstrap interval of strategy ``s``'s median ``column`` on experiment ``n``."""
    x = df[(df.experiment == n) & (df.strategy == s)][column].to_numpy(float)
    low, high = bootstrap(lambda i: np.median(x[i], -1), len(x))
    return _interval(float(low), float(high), len(x), ".0f")


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"efficiency"``), runs read from (or computed into) ``store``: ``df`` (the runs),
    ``numbers`` and ``texts`` (the intervals of the table's medians and ratios, the verdicts,
    the orders)."""
    specs = efficiency_specs(p.experiments, p.runs, {"hnn": p.hnn, "xfem": p.xfem}, p.ga,
                             EFFICIENCY_STRATEGIES)
    df = table(specs, load_runs(specs, store, processes))
    med = analysis.efficiency_medians(df)
    numbers = analysis.efficiency_numbers(med, EFFICIENCY_STRATEGIES)
    numbers |= analysis.reported_numbers(df, EFFICIENCY_STRATEGIES)  # the crack each run reports
    cpu = {n: median_ratio(df, "cpu_seconds", "ga-xfem", "ga-hnn", n) for n in p.experiments}
    gen = {n: median_ratio(df, "generations", "ga-xfem", "ga-hnn", n) for n in p.experiments}
    texts = {**analysis.efficiency_orders(med, LABELS), "verdict_cpu": _verdict(list(cpu.values())),
             "verdict_generations": _verdict(list(gen.values())),
             "unconverged": analysis.unconverged_text(df, LABELS)}
    for n in p.experiments:
        texts[f"xfem_over_hnn_cpu_exp{n}_interval"] = _interval(*cpu[n][1:], ".2g")
        texts[f"xfem_over_hnn_generations_exp{n}_interval"] = _interval(*gen[n][1:], ".2g")
        texts[f"xfem_over_hnn_generations_exp{n}_word"] = resolved(*gen[n][1:3], +1, gen[n][3],
                                                                   value=1.0)
        for s in ("hnn", "xfem"):
            texts[f"{s}_median_cpu_exp{n}_interval"] = _median_interval(df, "cpu_seconds", f"ga-{s}", n)
    return SimpleNamespace(df=df, numbers=numbers, texts=texts)


def boxes_figure(r: SimpleNamespace, p: SimpleNamespace, column: str, ylabel: str,
                 log: bool) -> tuple[plt.Figure, pd.DataFrame]:  # fmt: skip
    """One box of ``column`` per experiment and strategy (Fig. 8: CPU time, Fig. 9:
    generations)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    strategy_boxes(ax, r.df, column, EFFICIENCY_STRATEGIES, p.experiments)
    ax.set_xticks(range(len(p.experiments)), [f"experiment {experiment(n).name}" for n in p.experiments])
    ax.set(yscale="log" if log else "linear", ylabel=ylabel)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return fig, r.df.drop(columns=[c for c in r.df if c.startswith("ga.")])
