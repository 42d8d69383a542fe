"""The noise page's numbers (Fig. 10): the mean detection error per level and strategy, its
bootstrap intervals over the seeds, and the verdicts they allow."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .verdicts import DRAWS, LEVEL, MIN_RUNS, bootstrap, resolved, unresolved, verdict

__all__ = ["noise_intervals", "noise_means", "noise_numbers", "noise_verdicts"]


def noise_means(df: pd.DataFrame) -> pd.DataFrame:
    """Mean detection error per noise level (rows) and strategy (columns), and the same
    normalised by the noise-free mean (columns ``("mean E" | "normalised", strategy)``)."""
    mean = df.groupby(["strategy", "noise"]).detection_error.mean().unstack("strategy")
    return pd.concat({"mean E": mean, "normalised": mean / mean.loc[0.0]}, axis=1)


def noise_intervals(df: pd.DataFrame, draws: int = DRAWS, level: float = LEVEL,
                    seed: int = 0) -> pd.DataFrame:
    """The normalised detection error of every strategy at every noisy level with its
    ``level`` bootstrap interval, and where GA-HNN and GA-XFEM both ran, the difference of
    theirs (GA-HNN minus GA-XFEM, ``strategy == "difference"``).

    The runs are resampled by seed, every strategy and level of a seed together: a seed fixes
    a run's initial population and its noise draw (``Y`` of eq. (19), scaled by the level) in
    every strategy and at every level, so the design is paired. Columns: strategy, noise,
    value, low, high, runs (the seeds run at every level by every strategy).
    """
    E = df.pivot_table(index="seed", columns=["strategy", "noise"],
                       values="detection_error").dropna()
    A, cols = E.to_numpy(dtype=float), list(E.columns)
    strategies = list(dict.fromkeys(s for s, _ in cols))
    levels = sorted({m for _, m in cols if m > 0})
    pairs = [(s, m) for s in strategies for m in levels]
    both = {"ga-hnn", "ga-xfem"} <= set(strategies)

    def statistic(index: np.ndarray) -> np.ndarray:
        mean = A[index].mean(axis=-2)  # (draws, columns), or (columns,) for one resample
        norm = {k: mean[..., cols.index(k)] / mean[..., cols.index((k[0], 0.0))] for k in pairs}
        diff = [norm["ga-hnn", m] - norm["ga-xfem", m] for m in levels] if both else []
        return np.stack([norm[k] for k in pairs] + diff, axis=-1)

    value = statistic(np.arange(len(E)))
    low, high = bootstrap(statistic, len(E), draws, level, seed)
    keys = pairs + ([("difference", m) for m in levels] if both else [])
    return pd.DataFrame([{"strategy": s, "noise": m, "value": v, "low": lo, "high": hi,
                          "runs": len(E)} for (s, m), v, lo, hi in zip(keys, value, low, high)])


def noise_numbers(means: pd.DataFrame, intervals: pd.DataFrame | None = None) -> dict[str, float]:
    """The increase (%) of each strategy's error at the largest noise level (with its
    interval, from :func:`noise_intervals`), its noise-free error, at how many noisy levels
    GA-HNN's normalised error is the smaller, GA-XFEM's smallest normalised error, and the
    interval of the difference of the two at the largest level."""
    norm, mean = means["normalised"], means["mean E"]
    top = float(norm.index.max())
    tag = round(100 * top)
    numbers = {f"noise{tag}_{s.removeprefix('ga-')}_increase": 100 * (norm.loc[top, s] - 1)
               for s in norm.columns}
    numbers.update({f"{s.removeprefix('ga-')}_noise_free_error": mean.loc[0.0, s]
                    for s in mean.columns})
    noisy = norm.index[norm.index > 0]
    numbers["noise_levels"] = len(noisy)
    less = norm.loc[noisy, "ga-hnn"] < norm.loc[noisy, "ga-xfem"]
    numbers["levels_hnn_less_affected"] = int(less.sum())
    numbers["xfem_smallest_normalised"] = float(norm.loc[noisy, "ga-xfem"].min())
    numbers["xfem_smallest_normalised_level"] = 100 * float(norm.loc[noisy, "ga-xfem"].idxmin())
    if intervals is not None:
        numbers["noise_runs"] = int(intervals.runs.iloc[0])
        numbers["interval_level"] = 100 * LEVEL
        for r in intervals[np.isclose(intervals.noise, top)].itertuples():
            short = r.strategy.removeprefix("ga-")
            scale, shift = (100, 1) if r.strategy != "difference" else (1, 0)
            numbers[f"noise{tag}_{short}_low"] = scale * (r.low - shift)
            numbers[f"noise{tag}_{short}_high"] = scale * (r.high - shift)
    return numbers


def _levels_text(levels: Sequence[float], every: Sequence[float]) -> str:
    """``"every noisy level"``, ``"10 % and 15 %"`` or ``"no noisy level"``."""
    if len(levels) and len(levels) == len(every):
        return "every noisy level"
    if not len(levels):
        return "no noisy level"
    words = [f"{100 * m:g} %" for m in levels]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def noise_verdicts(intervals: pd.DataFrame, paper_increase: dict[str, float]) -> dict[str, str]:
    """The noise page's verdicts from :func:`noise_intervals`, as texts to glue.

    ``paper_increase``: the paper's error increase (%) at the largest level per strategy.
    ``increase_<s>``: "reproduced" where the paper's increase lies in our interval, "not
    reproduced" where outside; ``grows_<s>``: the levels whose interval lies above the
    noise-free error; ``ranking_verdict``: "reproduced" where GA-HNN's normalised error is
    below GA-XFEM's at every level (interval of the difference below 0), "reversed" where
    above at the largest, else "not resolved with n runs"; ``noise_ranking`` the same for
    the table, with the interval; ``verdict`` the page's: the increases' verdict and, where
    it is not the paper's, the ranking's. Fewer than :data:`~.verdicts.MIN_RUNS` runs
    resolve nothing.
    """
    n = int(intervals.runs.iloc[0])
    top = float(intervals.noise.max())
    enough = n >= MIN_RUNS
    texts: dict[str, str] = {}
    checks = []
    for s, paper in paper_increase.items():
        short = s.removeprefix("ga-")
        own = intervals[intervals.strategy == s]
        r = own[np.isclose(own.noise, top)].iloc[0]
        inside = r.low <= 1 + paper / 100 <= r.high
        checks.append(enough and inside)
        texts[f"increase_{short}"] = (unresolved(n) if not enough
                                      else "reproduced" if inside else "not reproduced")
        grown = own.noise[own.low > 1].tolist()
        texts[f"grows_{short}"] = (_levels_text(grown, own.noise.tolist()) if enough
                                   else f"no noisy level ({unresolved(n)})")
    diff = intervals[intervals.strategy == "difference"].sort_values("noise")
    words = [resolved(r.low, r.high, -1, n) for r in diff.itertuples()]
    if words and all(w == "reproduced" for w in words):
        ranking = "reproduced"
    elif words and words[-1] == "reversed":
        ranking = "reversed"
    else:
        ranking = unresolved(n)
    texts["ranking_verdict"] = ranking
    d = diff.iloc[-1]
    span = f"GA-HNN minus GA-XFEM at {100 * top:g} %: {d.low:+.2f} to {d.high:+.2f}"
    texts["noise_ranking"] = {"reproduced": "GA-HNN, at every level",
                              "reversed": "GA-XFEM (reversed)"}.get(ranking, ranking) + f" ({span})"
    word = verdict(checks)
    texts["verdict"] = (unresolved(n) if not enough else "reversed" if ranking == "reversed"
                        else word if ranking == "reproduced" else f"{word}; ranking {ranking}")
    return texts
