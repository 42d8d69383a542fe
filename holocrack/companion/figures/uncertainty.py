"""The reported crack's uncertainty: the linearised covariance against the scatter of
repeated noisy detections, a user's detection, where the sensors cannot see a crack.

:func:`compute` computes the checks (:mod:`holocrack.companion.beyond`), reads the stored
detections and the page's numbers; :func:`validation_figure`, :func:`ratio_table`,
:func:`user_figure` and :func:`visibility_figure` draw them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ...cases import random_set
from ...experiments import experiment
from .. import beyond
from ..figure import Figure
from ..page_store import stored
from ..plotting import draw_plate
from ..report import titled
from ..store import load_runs
from ..studies import user_specs

__all__ = ["CHANCE", "FIGURE", "compute", "ratio_table", "user_figure", "validation_figure",
           "visibility_figure"]

FIGURE = Figure(
    "uncertainty",
    paper={
        "cases": list(random_set()),
        "levels": [0.0, 0.05, 0.10, 0.15],
        "seeds": 1,
        "validation_cases": ["exp1", "exp3", "r01", "r05", "r09"],
        "validation_levels": [0.01, 0.05],
        "draws": 60,
        "map_centres": 9,
        "map_angles": [0, 45, 90],
        "map_a": 0.2,
        "map_noise": 0.05,
    },
    quick={"cases": ["r01"], "levels": [0.0, 0.15], "seeds": 1,
           "validation_cases": ["exp1"], "validation_levels": [0.05], "draws": 5,
           "map_centres": 3, "map_angles": [0]},
    fresh_s=699,
    files=("uncertainty_validation", "user_detection", "visibility"),
    numbers="uncertainty",
    book_figures=("uncertainty_validation", "user_detection", "visibility"),
)

#: The probability of the chance range of the scatter's ratio to the prediction.
CHANCE = 0.99
#: The page's bar: the scatter within this factor of the prediction.
BAR = 1.5


def _user_rows(specs, runs) -> pd.DataFrame:
    """One row per stored target-free detection: E of the refined crack and of the search,
    the predicted error scale (the sum of the tips' deviations; NaN where not identifiable)."""
    rows = []
    for spec, run in zip(specs, runs, strict=True):
        ref = run.outcome["refined"]
        std = ref["uncertainty"]["std"]
        sig = (np.hypot(std[0], std[1]) + np.hypot(std[2], std[3])
               if ref["uncertainty"]["identifiable"] else float("nan"))
        rows.append({"case": Path(spec.data).stem, "noise": spec.noise, "seed": spec.seed,
                     "E": ref["detection_error"], "E_search": run.outcome["detection_error"],
                     "predicted": sig, "stop": run.outcome["stop"],
                     "cpu": run.outcome["cpu_seconds"] + ref["cpu_seconds"]})
    return pd.DataFrame(rows)


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"uncertainty"``), detections and the checks' records (:mod:`~holocrack.companion.page_store`)
    read from (or computed into) ``store``: ``val`` (the
    predicted against the scattered deviations), ``low``/``high`` (its chance range),
    ``user`` (the detections), ``vis`` (the sensor maps), ``numbers`` and ``texts``."""
    r = SimpleNamespace(val=stored(beyond.uncertainty_validation, store,
                                   {"cases": p.validation_cases, "levels": p.validation_levels,
                                    "draws": p.draws}, processes=processes))  # fmt: skip
    r.low, r.high = beyond.scatter_interval(p.draws, CHANCE)
    specs = user_specs(p.cases, p.levels, p.seeds)
    r.user = _user_rows(specs, load_runs(specs, store, processes))
    r.vis = stored(beyond.visibility_map, store, {"experiments": [1, 2], "centres": p.map_centres,
                                                  "angles_deg": p.map_angles, "a": p.map_a,
                                                  "noise": p.map_noise})  # fmt: skip
    r.numbers, r.texts = _numbers(p, r)
    return r


def _numbers(p: SimpleNamespace, r: SimpleNamespace) -> tuple[dict[str, float], dict[str, str]]:
    val, user, vis = r.val, r.user, r.vis
    numbers = {f"user_{q}_{k}": float("nan") for q in ("E", "E_search", "ratio", "cpu")
               for k in ("0", "5", "10", "15")}  # NaN: the level is not run at this profile
    worst = float(np.exp(np.max(np.abs(np.log(val.ratio)))))
    numbers |= {"validation_bar": BAR, "validation_worst_factor": worst,
                "validation_draws": p.draws, "validation_median_ratio": float(val.ratio.median()),
                "validation_low": r.low, "validation_high": r.high, "validation_chance": 100 * CHANCE,
                "validation_chance_outside": int(((val.ratio < r.low) | (val.ratio > r.high)).sum()),
                "seeds": p.seeds, "runs": len(user), "map_a": p.map_a, "map_noise": 100 * p.map_noise}
    for m, g in user.groupby("noise"):
        key = f"{100 * m:.0f}"
        numbers |= {f"user_E_{key}": float(g.E.median()), f"user_E_search_{key}": float(g.E_search.median()),
                    f"user_ratio_{key}": float((g.E / g.predicted).median()),
                    f"user_cpu_{key}": float(g.cpu.median())}
    numbers["user_E_over_2sigma"] = 100 * float((user.E <= 2 * user.predicted).mean())
    for n in (1, 2):
        g = vis[vis.experiment == n]
        numbers[f"map_median_exp{n}"] = float(g[g.angle == p.map_angles[0]].tip_std.median())
        numbers[f"map_blind_exp{n}"] = 100 * float(g.tip_std.isna().mean())
        steep = g[g.angle == max(p.map_angles)]
        numbers[f"map_blind_steep_exp{n}"] = 100 * float(steep.tip_std.isna().mean())
    outside = int((np.abs(np.log(val.ratio)) > np.log(BAR)).sum())
    numbers["validation_outside"], numbers["validation_coordinates"] = outside, len(val)
    texts = {"validation_verdict": "on every coordinate" if outside == 0 else
             f"on all but {outside} of the {len(val)} coordinates and levels",
             "steep_angle": f"{max(p.map_angles):g}"}
    return numbers, texts


def _diagonal(ax, frame: pd.DataFrame) -> np.ndarray:
    """The line y = x across ``frame``'s range (halved and doubled), drawn; its ends."""
    lim = np.array([frame.min().min() / 2, frame.max().max() * 2])
    ax.plot(lim, lim, "k-", lw=0.8)
    return lim


def validation_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The predicted standard deviation of every tip coordinate against its scatter."""
    fig, ax = plt.subplots(figsize=(4.4, 3.2))
    for m, g in r.val.groupby("noise"):
        ax.loglog(g.predicted, g.empirical, "o", ms=4, label=f"m = {100 * m:g} %")
    lim = _diagonal(ax, r.val[["predicted", "empirical"]])
    ax.fill_between(lim, lim / BAR, lim * BAR, color="0.9", zorder=0, label=f"within a factor {BAR:g}")
    ax.fill_between(lim, lim * r.low, lim * r.high, color="0.75", zorder=0,
                    label=f"{100 * CHANCE:g} % range by chance ({p.draws} draws)")
    ax.set(xlabel="predicted standard deviation (L)", ylabel=f"standard deviation over {p.draws} draws (L)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, r.val


def ratio_table(r: SimpleNamespace):
    """The scatter over the prediction per case, level and tip coordinate, styled."""
    ratios = r.val.assign(noise=[f"{100 * m:g} %" for m in r.val.noise])
    styled = (ratios.pivot_table(index=["case", "noise"], columns="coordinate", values="ratio", sort=False)
              .style.format("{:.2f}")
              .set_table_styles([{"selector": "td, th", "props": [("padding", "0.1em 0.9em")]}]))
    return titled(styled, "Scatter over the draws divided by the predicted standard deviation, per "
                          "tip coordinate")


def user_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The detection error of the refined crack against its predicted error scale."""
    fig, ax = plt.subplots(figsize=(4.4, 3.2))
    for m, g in r.user.groupby("noise"):
        ax.loglog(g.predicted, g.E, "o", ms=4, label=f"m = {100 * m:g} %")
    _diagonal(ax, r.user.dropna()[["predicted", "E"]])
    ax.set(xlabel="predicted error scale, the sum of the tips' deviations (L)",
           ylabel="detection error E of the refined crack (L)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, r.user


def visibility_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The tip deviation over crack centres, per layout (rows) and crack angle (columns)."""
    vis = r.vis
    fig, axes = plt.subplots(2, len(p.map_angles), figsize=(2.6 * len(p.map_angles), 5.0), squeeze=False)
    vmax = np.nanmax(vis.tip_std) if vis.tip_std.notna().any() else 1.0
    for i, n in enumerate((1, 2)):
        for j, ang in enumerate(p.map_angles):
            ax = axes[i, j]
            g = vis[(vis.experiment == n) & (vis.angle == ang)]
            grid = g.pivot_table(index="y_c", columns="x_c", values="tip_std", dropna=False)
            im = ax.imshow(grid.to_numpy(dtype=float), origin="lower", cmap="magma_r", vmin=0, vmax=vmax,
                           extent=(g.x_c.min(), g.x_c.max(), g.y_c.min(), g.y_c.max()))
            ax.set_facecolor("0.8")
            draw_plate(ax, experiment(n, load_data=False).problem)
            ax.set_title(f"{experiment(n).name}: {ang:g} deg", fontsize=9)
            ax.set(xticks=[], yticks=[])
    fig.colorbar(im, ax=axes, label=f"tip deviation at m = {100 * p.map_noise:g} % (L)", shrink=0.8)
    return fig, vis
