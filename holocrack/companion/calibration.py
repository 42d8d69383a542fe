"""The calibration page (beyond the paper, issue 22): its figure, table and quoted numbers,
from the runs of :mod:`holocrack.calibration` (stored by :mod:`holocrack.calibration_store`).

* :func:`calibration_figure`: (a) the fraction of runs whose 95 % region contains the true
  crack against the noise level, per layout, for the posterior and the linearised
  ellipses, with Clopper-Pearson intervals; (b) the faulty sensor named, per offset.
* :func:`calibration_table`: every fraction per layout and level, ``k/n`` and interval.
* :func:`page_numbers`: the numbers and statements the page's prose glues; a verdict is
  only stated where every layout and level has at least :data:`MIN_RUNS` runs, else the
  statement says that the intervals are too wide to conclude.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator

from ..calibration import (
    CHI2_4D,
    GRID,
    LAYOUT_LABELS,
    LAYOUTS,
    LEVEL,
    fraction,
    layout_sensors,
)
from ..posterior import IDENTIFIABLE

__all__ = ["MIN_RUNS", "calibration_figure", "calibration_table", "data_text", "layouts_text",
           "page_numbers"]

#: Runs per layout and level below which the page states no verdict (a fraction of 20 runs
#: at 95 % has a Clopper-Pearson interval of about 0.75 to 1).
MIN_RUNS = 20
#: Marker, label and shift (of the log noise axis) per region of panel (a).
_REGIONS = {"posterior coverage": ("o", "posterior", -0.03),
            "linearised coverage": ("s", "linearised, from the best mode", 0.03)}  # fmt: skip
_LAYOUT_COLORS = dict(zip(LAYOUTS, ("C0", "C1", "C2")))


def _log_ticks(ax, values) -> None:
    """A log x axis ticked at ``values`` only, labelled as plain numbers, with a margin."""
    v = sorted({float(x) for x in values})
    ax.set_xscale("log")
    ax.set_xticks(v, [f"{x:g}" for x in v])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xlim(v[0] / 1.6, v[-1] * 1.6)


def _errorbar(ax, x, g: pd.DataFrame, **kw) -> None:
    y = g.fraction.to_numpy(dtype=float)
    err = np.array([y - g.low.to_numpy(dtype=float), g.high.to_numpy(dtype=float) - y])
    ax.errorbar(x, y, yerr=err, capsize=2, lw=0.9, ms=4, **kw)


def _legend(ax, layouts: list[str], markers: dict[str, str], loc: str = "lower left") -> None:
    """One legend: a colour per layout, a marker per series (filled, or open)."""
    handles = [Line2D([], [], color=_LAYOUT_COLORS.get(lay, "k"), label=LAYOUT_LABELS[lay])
               for lay in layouts]  # fmt: skip
    handles += [Line2D([], [], ls="", marker=m, color="0.3", mfc="0.3" if m == "o" else "white",
                       label=label) for label, m in markers.items()]  # fmt: skip
    ax.legend(handles=handles, fontsize=7, loc=loc)


def calibration_figure(summary: pd.DataFrame, level: float = LEVEL):
    """Panels (a) coverage against the noise level (%), per layout and region; (b) the
    faulty sensor named against its offset (%), per layout (side by side within a tick).
    ``summary``: of :func:`holocrack.calibration.summary`."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.4, 3.4))
    layouts = list(dict.fromkeys(summary.layout))
    for i, lay in enumerate(layouts):
        g = summary[summary.layout == lay]
        color, side = _LAYOUT_COLORS.get(lay, "k"), 0.1 * (i - (len(layouts) - 1) / 2)
        for name, (marker, _, shift) in _REGIONS.items():
            q = g[g.quantity == name]
            _errorbar(a, 100 * q.noise * np.exp(side + shift), q, fmt=marker, color=color,
                      mfc=color if marker == "o" else "white")  # fmt: skip
        q = g[g.quantity == "faulty sensor named"]
        if len(q):
            _errorbar(b, 100 * (q.factor - 1) * np.exp(side), q, fmt="o-", color=color)
    a.axhline(level, color="k", lw=0.8, ls="--")
    _log_ticks(a, 100 * summary.noise)
    a.set_xlabel("noise level m (%)")
    a.set_ylabel(f"truth inside the {100 * level:g} % region")
    _legend(a, layouts, {label: m for m, label, _ in _REGIONS.values()})
    named = summary[summary.quantity == "faulty sensor named"]
    if len(named):
        _log_ticks(b, 100 * (named.factor - 1))
        _legend(b, list(dict.fromkeys(named.layout)), {}, loc="best")
    b.set_xlabel("faulty sensor's offset (%)")
    b.set_ylabel("faulty sensor named")
    for ax, tag in ((a, "(a)"), (b, "(b)")):
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(tag, fontsize=9, loc="left")
    fig.tight_layout()
    return fig


def _cell(row) -> str:
    if row.n == 0:
        return "no runs"
    return f"{row.k}/{row.n} ({100 * row.low:.0f}-{100 * row.high:.0f})"


def calibration_table(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per layout and noise level, one column per quantity: ``k/n`` and the 95 %
    interval in per cent (the faulty sensor's per offset; empty at the levels without it)."""
    s = summary.assign(
        quantity=[q if math.isnan(f) else f"{q}, offset {100 * (f - 1):.0f} %"
                  for q, f in zip(summary.quantity, summary.factor)],
        layout=[LAYOUT_LABELS[lay] for lay in summary.layout],
        noise=[f"{100 * m:g} %" for m in summary.noise],
        cell=[_cell(r) for r in summary.itertuples()],
    )  # fmt: skip
    return s.pivot_table(index=["layout", "noise"], columns="quantity", values="cell",
                         aggfunc="first", sort=False).fillna("").rename_axis(columns=None)


def _pooled(summary: pd.DataFrame, quantity: str, factor: float | None = None) -> dict:
    """``k``, ``n``, fraction and interval of ``quantity`` over every layout and level."""
    g = summary[summary.quantity == quantity]
    if factor is not None:
        g = g[np.isclose(g.factor, factor)]
    k, n = int(g.k.sum()), int(g.n.sum())
    return fraction([True] * k + [False] * (n - k))


def _verdict(summary: pd.DataFrame, quantity: str, level: float, what: str) -> str:
    """Whether every layout and level's interval of ``quantity`` holds ``level``; said only
    where each has at least :data:`MIN_RUNS` runs."""
    g = summary[summary.quantity == quantity]
    if len(g) == 0 or (g.n < MIN_RUNS).any():
        return (f"at this profile the intervals are wide (from {int(g.n.min()) if len(g) else 0} "
                f"runs per layout and level, fewer than {MIN_RUNS}): too few runs to conclude "
                f"whether {what} is calibrated")  # fmt: skip
    below = g[g.high < level]
    above = g[g.low > level]
    if len(below) == 0 and len(above) == 0:
        return f"{what} is calibrated: every layout and level's interval holds {100 * level:g} %"
    cells = ", ".join(f"{LAYOUT_LABELS[r.layout]} at {100 * r.noise:g} %"
                      for r in below.itertuples())  # fmt: skip
    out = f"{what} covers less than {100 * level:g} % ({cells})" if len(below) else ""
    if len(above):
        over = ", ".join(f"{LAYOUT_LABELS[r.layout]} at {100 * r.noise:g} %"
                         for r in above.itertuples())  # fmt: skip
        out += ("; " if out else f"{what} ") + f"covers more than {100 * level:g} % ({over})"
    return out


def _limit_verdict(summary: pd.DataFrame, quantity: str, bound: float, most: bool,
                   what: str) -> str:  # fmt: skip
    """Whether every layout and level's fraction of ``quantity`` is at most (``most``) or at
    least ``bound``; said only where each has at least :data:`MIN_RUNS` runs."""
    g = summary[summary.quantity == quantity]
    if len(g) == 0 or (g.n < MIN_RUNS).any():
        return "too few runs per layout and level to conclude"
    bad = g[g.fraction > bound] if most else g[g.fraction < bound]
    if len(bad) == 0:
        return f"{what} {'at most' if most else 'at least'} {100 * bound:g} % everywhere"
    cells = ", ".join(f"{LAYOUT_LABELS[r.layout]} at {100 * r.noise:g} %" for r in bad.itertuples())
    return f"{what} {'above' if most else 'below'} {100 * bound:g} % for {cells}"


def _fraction_numbers(summary: pd.DataFrame, name: str, quantity: str,
                      factor: float | None = None) -> dict[str, float]:  # fmt: skip
    f = _pooled(summary, quantity, factor)
    return {f"{name}_k": f["k"], f"{name}_n": f["n"], f"{name}_pct": 100 * f["fraction"],
            f"{name}_low": 100 * f["low"], f"{name}_high": 100 * f["high"]}  # fmt: skip


def data_text(source: str, fe_mesh: Sequence[float] | None, degree: int | None) -> str:
    """Where the page's data come from, in words."""
    if source == "fe":
        mesh = ("its reference mesh" if fe_mesh is None else
                f"a coarse mesh, h_boundary = {fe_mesh[0]:g} L and h_tip = {fe_mesh[1]:g} L")
        return (f"the finite elements ({mesh}), a model independent of the Trefftz model the "
                f"posterior uses: the calibration includes the model error")
    deg = "its automatic degree" if degree is None else f"degree {degree}"
    return (f"the Trefftz model itself at {deg}, the model the posterior uses: an inverse "
            f"crime, which measures the calibration of the sampler, not the model error")


def layouts_text(layouts: Sequence[str]) -> str:
    """The layouts in words, with their sensor counts."""
    words = {"I": "experiment I's {n} sensors", "II": "experiment II's {n}",
             "grid": "a {g} x {g} grid of {n} inside the plate (its corners the experiments')"}
    parts = [words[lay].format(n=layout_sensors(lay).size, g=GRID) for lay in layouts]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _sentence(f: dict, over: str, inside: str) -> str:
    """``"<inside> in k of the n <over> runs (p %, interval lo-hi %)"``, or that no run
    was ``over``."""
    if f["n"] == 0:
        return f"No run was {over}, so there is nothing to count"
    return (f"{inside} in {f['k']} of the {f['n']} {over} runs ({100 * f['fraction']:.0f} %, "
            f"interval {100 * f['low']:.0f}-{100 * f['high']:.0f} %)")


def page_numbers(runs: pd.DataFrame, summary: pd.DataFrame,
                 p: SimpleNamespace) -> tuple[dict[str, float], dict[str, str]]:  # fmt: skip
    """The numbers (pooled over layouts and levels) and statements the page glues; ``p`` the
    page's settings (``cracks``, ``layouts``, ``levels``, ``offsets``, ``faulty_noise``,
    ``source``, ``fe_mesh``, ``degree``, ``budget``, ``nlive``)."""
    nums: dict[str, float] = {"runs": len(runs), "cracks": p.cracks, "level_pct": 100 * LEVEL,
                              "chi2": CHI2_4D, "dof": 4, "min_runs": MIN_RUNS,
                              "identifiable_pct": 100 * IDENTIFIABLE,
                              "grid_sensors": GRID**2, "budget": p.budget, "nlive": p.nlive,
                              "faulty_noise_pct": 100 * p.faulty_noise,
                              "cpu_median": float(runs.cpu_seconds.median()),
                              "posterior_cpu_median": float(runs.posterior_cpu.median())}
    for name, q in (("post", "posterior coverage"), ("post_all", "posterior coverage, all runs"),
                    ("mode", "truth in a listed mode"), ("lin", "linearised coverage"),
                    ("lin_truth", "linearised coverage from the truth"),
                    ("nonid", "non-identifiable"), ("alarm", "false alarm")):
        nums |= _fraction_numbers(summary, name, q)
    for f in p.offsets:
        nums |= _fraction_numbers(summary, f"faulty_{100 * (f - 1):.0f}", "faulty sensor named", f)
    faulty = summary[summary.quantity == "faulty sensor named"]
    texts = {
        "data_source": data_text(p.source, p.fe_mesh, p.degree),
        "layouts_text": layouts_text(p.layouts),
        "levels_text": ", ".join(f"{100 * m:g} %" for m in p.levels),
        "offsets_text": ", ".join(f"{100 * (f - 1):.0f} %" for f in p.offsets),
        "post_sentence": _sentence(_pooled(summary, "posterior coverage"), "identifiable",
                                   "The posterior's region contains the truth"),
        "lin_sentence": _sentence(_pooled(summary, "linearised coverage"), "well-conditioned",
                                  "The linearised ellipse from the best mode contains the truth"),
        "mode_sentence": _sentence(_pooled(summary, "truth in a listed mode"), "non-identifiable",
                                   "The truth lies in a listed mode's region"),
        "post_verdict": _verdict(summary, "posterior coverage", LEVEL, "the posterior's region"),
        "lin_verdict": _verdict(summary, "linearised coverage", LEVEL, "the linearised ellipse"),
        "mode_verdict": _mode_verdict(runs, summary),
        "alarm_verdict": _limit_verdict(summary, "false alarm", 1 - LEVEL, True, "false alarms"),
        "faulty_verdict": ("no run at this profile: the faulty sensor's level is not among "
                           "the levels run" if len(faulty) == 0 else _offset_verdict(faulty)),
    }  # fmt: skip
    return nums, texts


def _mode_verdict(runs: pd.DataFrame, summary: pd.DataFrame) -> str:
    """Whether the pooled interval of "truth in a listed mode" (the non-identifiable runs of
    every layout and level) holds :data:`LEVEL`, and each miss in words: its layout, level,
    the true crack's angle to the load (the plate is pulled along y), its squared Mahalanobis
    distance to the nearest of its modes, and whether the whole posterior's region holds it."""
    f = _pooled(summary, "truth in a listed mode")
    if f["n"] == 0:
        return "no run was non-identifiable"
    holds = "holds" if f["high"] >= LEVEL else "does not hold"
    out = (f"pooled over every layout and level, its interval {holds} {100 * LEVEL:g} %: each "
           f"listed mode's region is a {100 * LEVEL:g} % region, so even a calibrated posterior "
           f"leaves the truth outside all of them in about {100 * (1 - LEVEL):g} % of such runs")
    for _, r in runs[~runs.identifiable & ~runs.in_mode].iterrows():
        angle = math.degrees(math.atan2(abs(r["x+"] - r["x-"]), abs(r["y+"] - r["y-"])))
        inside = "inside" if r.in_posterior else "outside"
        out += (f". Missed: {LAYOUT_LABELS[r.layout]} at {100 * r.noise:g} % noise, a crack at "
                f"{angle:.1f} degrees to the load (a crack along the load is hardly opened by "
                f"it), a squared distance of {r.d2_mode:.1f} to the nearest of its {r.modes} "
                f"modes against {CHI2_4D:.2f}, {inside} the whole posterior's region")
    return out


def _offset_verdict(faulty: pd.DataFrame) -> str:
    """The faulty sensor's detection per offset, pooled, in words."""
    parts = []
    for f, g in faulty.groupby("factor"):
        k, n = int(g.k.sum()), int(g.n.sum())
        parts.append(f"{k} of {n} runs at an offset of {100 * (f - 1):.0f} %")
    enough = (faulty.n >= MIN_RUNS).all()
    return "; ".join(parts) + ("" if enough else " (too few runs per layout to conclude)")
