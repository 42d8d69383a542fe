"""Fig. 5: the HNN's training epochs against GA-HNN's CPU time and convergence.

:func:`compute` reads the runs, the means per epoch value, their intervals over resampled
seeds (:func:`resampled`) and the verdict; :func:`epochs_figure` draws them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..analysis import epoch_means, epoch_numbers
from ..figure import Figure, Row
from ..paper import PAPER_NUMBERS
from ..plotting import COLORS
from ..store import load_runs, table
from ..studies import epoch_specs
from ..verdicts import DRAWS, LEVEL, MIN_RUNS, interval_text, unresolved, verdict
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK

__all__ = ["FIGURE", "SHARP_RISE", "compute", "epochs_figure", "resampled"]

FIGURE = Figure(
    "epochs",
    paper={
        "experiment": 1,
        "epochs": [25, 50, 100, 150, 200, 300, 400],
        "runs": 5,
        "hnn": HNN_PAPER,
        "ga": {"long_only": True, "max_generations": 100},
    },
    quick={"epochs": [10, 30], "runs": 1, "hnn": HNN_QUICK, "ga": {**GA_QUICK, "long_only": True}},
    fresh_s=600,
    files=("impact_n_epochs",),
    numbers="impact_n_epochs",
    comparisons=(
        Row("optimal number of epochs", "optimal_epochs", "epochs", ".0f"),
        Row("fewest epochs at which some run converges", "min_any_converging_epochs", "epochs", ".0f"),
        Row("mean long-range CPU time below the optimum", "cpu_below_optimum", "s", ".1f",
            "rises sharply below 100 epochs"),
    ),
)

#: "Rises sharply" (the paper's words) read as: the mean CPU time just below the optimum
#: more than this factor above the optimum's.
SHARP_RISE = 1.5


def resampled(df: pd.DataFrame, draws: int = DRAWS, seed: int = 0) -> np.ndarray:
    """The optimum epoch value and the CPU ratio below it over resamples of the seeds (with
    replacement; a seed fixes the initial population at every epoch value, so the pairing
    is kept): ``(draws, 2)``, NaN where a resample has no optimum or nothing converges below
    it (the definitions of :func:`~holocrack.companion.analysis.epoch_numbers`)."""
    cpu = df.pivot_table(index="seed", columns="epochs", values="long_cpu_seconds")
    ok = df.pivot_table(index="seed", columns="epochs", values="reached", aggfunc="max")
    cpu, ok, epochs = cpu.to_numpy(float), ok.to_numpy(bool), np.asarray(cpu.columns, float)
    rng = np.random.default_rng(seed)
    out = np.full((draws, 2), np.nan)
    for k in range(draws):
        i = rng.integers(0, len(cpu), len(cpu))
        reached = ok[i].sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(ok[i], cpu[i], 0.0).sum(axis=0) / reached
        every = np.flatnonzero(reached == len(i))
        if len(every) == 0:
            continue
        best = every[np.argmin(mean[every])]
        below = np.flatnonzero((reached > 0) & (epochs < epochs[best]))
        out[k] = epochs[best], mean[below[-1]] / mean[best] if len(below) else np.nan
    return out


def _intervals(df: pd.DataFrame, runs: int) -> dict[str, str | tuple[float, float]]:
    """The optimum's range and the CPU ratio's interval over the resamples, in words."""
    if runs < MIN_RUNS:
        return {"optimal": unresolved(runs), "ratio": unresolved(runs), "ratio_range": (np.nan, np.nan),
                "optimal_range": (np.nan, np.nan)}
    draws = resampled(df)
    q = ((1 - LEVEL) / 2, (1 + LEVEL) / 2)
    opt = np.nanquantile(draws[:, 0], q, method="inverted_cdf")
    ratio = np.nanquantile(draws[:, 1], q) if np.isfinite(draws[:, 1]).any() else (np.nan, np.nan)
    level = f"{100 * LEVEL:.0f} %"
    return {"optimal": f"{opt[0]:.0f} to {opt[1]:.0f} in {level} of the resamples",
            "ratio": f"{interval_text(*ratio, '.2f')} times the optimum's",
            "optimal_range": tuple(opt), "ratio_range": tuple(ratio)}


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of ``"epochs"``),
    runs read from (or computed into) ``store``: ``df`` (the runs, ``reached``: switched or
    converged), ``mean`` (per epoch value), ``numbers`` and ``texts`` (the verdict, the
    intervals over resampled seeds)."""
    specs = epoch_specs(p.experiment, p.epochs, p.runs, p.hnn, p.ga)
    df = table(specs, load_runs(specs, store, processes))
    df["reached"] = df.switched | df.converged
    mean = epoch_means(df)
    numbers = epoch_numbers(mean)
    iv = _intervals(df, p.runs)
    paper = PAPER_NUMBERS["optimal_epochs"][0]
    checks = [iv["optimal_range"][0] <= paper <= iv["optimal_range"][1],
              numbers["min_any_converging_epochs"] == PAPER_NUMBERS["min_any_converging_epochs"][0],
              iv["ratio_range"][0] > SHARP_RISE]
    numbers["sharp_rise"] = SHARP_RISE
    texts = {"verdict": verdict(checks), "optimal_epochs_interval": iv["optimal"],
             "cpu_below_optimum_interval": iv["ratio"]}
    return SimpleNamespace(df=df, mean=mean, numbers=numbers, texts=texts)


def epochs_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The long range's CPU time and generations per run against the epochs, the means of
    the converged runs labelled with how many converged."""
    df, mean = r.df, r.mean
    fig, axes = plt.subplots(2, 1, figsize=(4.8, 4.8), sharex=True)
    for ax, col, mcol, label in ((axes[0], "long_cpu_seconds", "cpu", "CPU time (s)"),
                                 (axes[1], "long_generations", "generations", "generations")):
        ok = df.reached
        ax.plot(df.epochs[ok], df[col][ok], ".", color=COLORS["population"], ms=4, label="converged run")
        ax.plot(df.epochs[~ok], df[col][~ok], "x", color=COLORS["sensor"], ms=5,
                label="not converged (cap)")
        ax.plot(mean.epochs, mean[mcol], "o-", color=COLORS["ga-hnn"], ms=6,
                label="mean of converged runs")
        for _, m in mean[mean.reached > 0].iterrows():
            ax.annotate(f"{m.reached:.0f}/{m.runs:.0f}", (m.epochs, m[mcol]), (4, 5),
                        textcoords="offset points", fontsize=7)
        ax.set_ylabel(f"long range: {label}")
    axes[0].set_yscale("log")
    axes[1].set_xlabel("training epochs")
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.1, 1.0))
    fig.tight_layout()
    return fig, df.drop(columns=[c for c in df if c.startswith("ga.")])
