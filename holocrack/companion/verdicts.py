"""A verdict on every result: reproduced, partly, not reproduced, reversed, or not resolved.

Each function takes the numbers a notebook computed and says how they compare with the
paper's; the notebook glues the word, the book prints it. A comparison of runs carries its
uncertainty: :func:`bootstrap` gives a percentile interval over the runs (resampled by seed),
:func:`clopper_pearson` the exact interval of a fraction of runs, and :func:`side` and
:func:`resolved` turn an interval into a verdict word, ``"not resolved with n runs"`` where
the interval holds both answers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy import stats

__all__ = ["DRAWS", "F_BAR", "LEVEL", "MIN_RUNS", "VERDICTS", "bootstrap", "clopper_pearson",
           "interval_text", "order", "resolved", "side", "unresolved", "verdict"]

#: The verdicts, from best to worst (and, apart, :func:`unresolved`'s words).
VERDICTS = ("reproduced", "partly", "not reproduced", "reversed")

#: The probability of every interval of the book.
LEVEL = 0.95

#: Bootstrap resamples (the seed of the resampling is fixed: the page recomputes its interval).
DRAWS = 4000

#: The bar on a forward model's misfit F (eq. (13)) at the true crack against the reference
#: FE: a model this close is "accurate" on every page.
F_BAR = 1e-6

#: Fewer runs than this resolve nothing (a bootstrap of one or two runs is no interval).
MIN_RUNS = 3


def verdict(checks: Sequence[bool], reversed_: bool = False) -> str:
    """``"reversed"`` if ``reversed_`` (ours says the opposite of the paper), else
    ``"reproduced"`` when every check holds, ``"not reproduced"`` when none does and
    ``"partly"`` in between."""
    if reversed_:
        return "reversed"
    if all(checks):
        return "reproduced"
    return "not reproduced" if not any(checks) else "partly"


def unresolved(n: int, what: str = "runs") -> str:
    """The verdict where the data cannot decide: ``"not resolved with 10 runs"``."""
    return f"not resolved with {n} {what if n != 1 else what.rstrip('s')}"


def bootstrap(statistic: Callable[[np.ndarray], np.ndarray], n: int, draws: int = DRAWS,
              level: float = LEVEL, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The percentile ``level`` interval of ``statistic`` over ``draws`` resamples.

    ``statistic(index)`` computes the quantity from the runs ``index``, every resample at
    once: ``index`` has shape ``(draws, n)``, each row ``n`` indices drawn with replacement
    from ``0 .. n-1``, and the statistic returns shape ``(draws,)`` or ``(draws, k)`` (the
    interval is then elementwise); a statistic written over the last axis (``x[i].mean(-1)``)
    also takes one resample. Resampling an index shared by every group (the seed of a run,
    which fixes its initial population and its noise draw in every strategy and at every
    level) keeps the pairing of the design.
    """
    if n < 1:
        raise ValueError(f"bootstrap needs at least one run, got n={n}")
    index = np.random.default_rng(seed).integers(0, n, (draws, n))
    values = np.asarray(statistic(index), dtype=float)
    low, high = np.quantile(values, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return low, high


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """The exact (Clopper-Pearson) ``level`` interval of the fraction ``k / n``."""
    if not 0 <= k <= n or n < 1:
        raise ValueError(f"clopper_pearson needs 0 <= k <= n and n >= 1, got k={k}, n={n}")
    a = (1 - level) / 2
    low = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - a, k + 1, n - k))
    return low, high


def interval_text(low: float, high: float, fmt: str = ".2g") -> str:
    """An interval at the book's :data:`LEVEL` in words: ``"95 % interval 0.16 to 0.44"``."""
    return f"{100 * LEVEL:.0f} % interval {low:{fmt}} to {high:{fmt}}"


def side(low: float, high: float, value: float = 0.0) -> int:
    """``+1`` where the interval ``[low, high]`` lies above ``value``, ``-1`` below, ``0``
    where it holds it (undecided)."""
    if low > value:
        return 1
    return -1 if high < value else 0


def resolved(low: float, high: float, expected: int, n: int, value: float = 0.0,
             what: str = "runs") -> str:
    """The verdict on a claim that a quantity lies on the side ``expected`` (+1 above
    ``value``, -1 below) from its interval over ``n`` runs: ``"reproduced"`` when the
    interval lies on that side, ``"reversed"`` when on the other, else
    :func:`unresolved`; fewer than :data:`MIN_RUNS` runs resolve nothing."""
    s = side(low, high, value) if n >= MIN_RUNS else 0
    if s == 0:
        return unresolved(n, what)
    return "reproduced" if s == expected else "reversed"


def order(values: Mapping[str, float], rel: float = 0.05) -> str:
    """``values`` (label -> value) in increasing order, ``"a < b = c"``: two values within
    ``rel`` of each other are equal."""
    items = sorted(values.items(), key=lambda kv: kv[1])
    text = items[0][0]
    for (_, prev), (label, value) in zip(items, items[1:]):
        text += (" = " if abs(value - prev) <= rel * max(abs(prev), abs(value)) else " < ") + label
    return text
