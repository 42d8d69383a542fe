"""The outlook page (beyond the paper, issues 22 and 23): the edge crack, and several cracks.

* :func:`sif_figure`: K_I of an edge crack by the reference FE, in a tall strip and in the
  paper's square, beside Tada's strip formula (:func:`holocrack.edge_study.edge_sif`).
* :func:`accuracy_rows`, :func:`accuracy_figure`: the one-tip Trefftz model
  (:mod:`holocrack.trefftz_edge`) at the true crack against the stored FE data of the random
  edge cracks, with its lightning poles and without, and the several-crack model with its
  image cracks (:mod:`holocrack.trefftz_cracks`).
* :func:`verdict_figure`: what the single internal crack model reports on those data
  (:func:`holocrack.edge_study.edge_runs`), and whether the adequacy check says so.
* :func:`several_rows`: the several-crack Trefftz model (:mod:`holocrack.trefftz_cracks`) at
  the shipped configurations of several cracks, internal and edge, against their reference FE
  data (:mod:`holocrack.multi_cases`).
* :func:`page_numbers`: what the prose glues (the page's computation is
  :func:`holocrack.companion.figures.outlook.compute`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .. import edge_study as es
from .. import multi_cases as mc
from ..calibration import LAYOUT_LABELS, layout_problem
from ..edge import EdgeCrack
from ..edge_fem import TADA_ACCURACY, tada_sen
from ..objective import fitness
from ..problem import MIN_GAP
from ..trefftz_cracks import CracksTrefftz
from ..trefftz_edge import N_POLES, EdgeTrefftzModel
from .plotting import COLORS, draw_crack, draw_plate
from .verdicts import F_BAR, clopper_pearson

__all__ = ["accuracy_figure", "accuracy_rows", "page_numbers", "several_numbers", "several_rows",
           "sif_figure", "verdict_figure"]

_LAYOUT_COLORS = {"I": "C0", "II": "C1", "grid": "C2"}


def sif_figure(sif: pd.DataFrame):
    """``F = K_I / (T sqrt(pi a))`` against ``a / b`` (``b = 2L``, the width): Tada's strip
    formula (line), the FE in each plate of ``sif`` (markers; of :func:`edge_sif`)."""
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    s = np.linspace(0.02, 0.45, 200)
    ax.plot(s, [tada_sen(v) for v in s], "k-", lw=1, label="Tada, Paris and Irwin (strip)")
    for (h, g), m in zip(sif.groupby("half_height"), "os^"):
        label = "FE, the paper's square" if h == 1 else f"FE, a strip {h:g} times as tall as wide"
        ax.plot(g.depth / 2, g.F, m, mfc="white", ms=6, label=label)
    ax.set_xlabel("$a / b$ (depth over plate width)")
    ax.set_ylabel(r"$K_I / (T\sqrt{\pi a})$")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _evaluated(problem, crack: EdgeCrack, model: str, n_poles: int):
    """``(responses, K_I at the tip, degree)`` of ``model`` ("one-tip" or "images") at ``crack``."""
    if model == "one-tip":
        r = EdgeTrefftzModel(problem, n_poles=n_poles).evaluate([crack])
        return r, float(r.sif[0, 0, 0]), r.states[0].degree
    r = CracksTrefftz(problem, n_poles=n_poles).evaluate([[crack]])
    return r, float(r.sif[0, 0, 0, 0]), r.states[0].K


def accuracy_rows(cracks: Sequence[EdgeCrack], data: Sequence[dict], layouts: Sequence[str],
                  poles: Sequence[int] = (0, N_POLES)) -> pd.DataFrame:  # fmt: skip
    """The edge-crack Trefftz models at each true crack and layout against the stored FE data
    records ``data`` (of :func:`holocrack.edge_study.edge_data`): the one-tip model
    (``model`` "one-tip") at each pole count, and the several-crack model with its image
    cracks ("images", :data:`~holocrack.trefftz_edge.N_POLES` poles): ``F`` (eq. (13)), the
    degree, whether it converged, ``K_I``'s relative difference to the FE's and the CPU
    milliseconds of the evaluation."""
    rows = []
    for i, (c, d) in enumerate(zip(cracks, data, strict=True)):
        for lay in layouts:
            problem = layout_problem(lay)
            for model, n in [("one-tip", n) for n in poles] + [("images", N_POLES)]:
                c0 = time.process_time()
                r, k_i, degree = _evaluated(problem, c, model, n)
                ms = 1e3 * (time.process_time() - c0)
                k_fe = d["sif"][0]
                rows.append({"crack": i, "depth": c.a, "layout": lay, "model": model, "poles": n,
                             "F": float(fitness(r.strains[0], np.asarray(d["strains"][lay]))),
                             "degree": degree, "converged": bool(r.converged[0]),
                             "K_I_error": abs(k_i - k_fe) / abs(k_fe), "ms": ms})  # fmt: skip
    return pd.DataFrame(rows)


def several_rows(configurations: Sequence[str]) -> pd.DataFrame:
    """Per shipped configuration of several cracks (of ``configurations``) and layout of its
    data: the cracks' kinds, ``F`` (eq. (13)) of the several-crack Trefftz model at its
    default degree against the reference FE's strains, the largest error of its SIFs over
    the largest FE SIF, whether its degree check converged, the CPU milliseconds of the
    evaluation; whether a tip near a face gave near-tip poles, and then ``F`` without them."""
    rows = []
    for name in configurations:
        cracks, strains, sif = mc.load(name)
        for lay in mc.LAYOUTS:
            r = CracksTrefftz(mc.problem(lay)).evaluate([cracks])
            near = bool(r.states[0].near)
            bare = CracksTrefftz(mc.problem(lay), near_gap=0.0).evaluate([cracks]) if near else None
            without = fitness(bare.strains[0], strains[lay]) if near else np.nan
            rows.append({"configuration": name, "layout": LAYOUT_LABELS[lay],
                         "cracks": " + ".join("edge" if isinstance(c, EdgeCrack) else "internal"
                                              for c in cracks),
                         "F": fitness(r.strains[0], strains[lay]),
                         "K_error": float(np.nanmax(np.abs(r.sif[0] - sif)) / np.nanmax(np.abs(sif))),
                         "converged": bool(r.converged[0]), "ms": 1e3 * r.cpu_seconds, "near_tip": near,
                         "F_without_poles": without})  # fmt: skip
    return pd.DataFrame(rows)


def several_numbers(several: pd.DataFrame) -> dict[str, float]:
    """The several-crack rows' numbers the page glues: configurations, largest ``F`` and SIF
    error, those with an edge crack apart, how many meet :data:`F_BAR`, the median time."""
    edge = several[several.cracks.str.contains("edge")]
    return {"several_configurations": int(several.configuration.nunique()),
            "several_edge_configurations": int(edge.configuration.nunique()),
            "several_F_max": float(several.F.max()), "several_F_edge_max": float(edge.F.max()),
            "several_below_bar": int((several.F <= F_BAR).sum()), "several_cases": int(len(several)),
            "several_K_error_max_pct": float(100 * several.K_error.max()),
            "several_ms_median": float(several.ms.median()), "min_gap": MIN_GAP,
            "several_near": int(several[several.near_tip].configuration.nunique()),
            "several_F_near_max": float(several[several.near_tip].F.max()),
            "several_F_near_bare_max": float(several.F_without_poles.max())}  # fmt: skip


def hnn_rows(cracks: Sequence[EdgeCrack], hnn: Sequence[dict], data: Sequence[dict],
             layouts: Sequence[str]) -> pd.DataFrame:  # fmt: skip
    """The edge-crack HNN's records ``hnn`` (of :func:`holocrack.edge_study.edge_hnn`)
    against the FE data: ``F`` per crack and layout, ``K_I``'s relative difference, the
    boundary loss and the CPU seconds of the training."""
    return pd.DataFrame([{
        "crack": i, "depth": c.a, "layout": lay,
        "F": float(fitness(np.asarray(h["strains"][lay]), np.asarray(d["strains"][lay]))),
        "K_I_error": abs(h["sif"][0] - d["sif"][0]) / abs(d["sif"][0]), "loss": h["loss"],
        "epochs": h["epochs"], "cpu_seconds": h["cpu_seconds"]}
        for i, (c, h, d) in enumerate(zip(cracks, hnn, data, strict=True)) for lay in layouts])  # fmt: skip


def internal_hnn(epochs: int) -> pd.DataFrame:
    """The paper's HNN (internal crack, :class:`holocrack.hnn.HNNModel`, ``epochs`` from seed
    0) at experiments I-III's true cracks against their shipped FE strains: ``F`` each."""
    from ..experiments import experiment
    from ..hnn import HNNModel  # loads torch: this page's HNN comparison only

    rows = []
    for n in (1, 2, 3):
        e = experiment(n)
        r = HNNModel(e.problem, epochs=epochs).evaluate([e.crack], outputs=("strains",))
        rows.append({"experiment": n, "F": float(fitness(r.strains[0], e.problem.sensors.strains))})
    return pd.DataFrame(rows)


def accuracy_figure(acc: pd.DataFrame, hnn: pd.DataFrame):
    """``F`` at the true crack per random edge crack (sorted by depth), per layout: the
    one-tip Trefftz model with the mouth's poles (filled) and without (open), the
    several-crack model with its image cracks (squares), the HNN (triangles); the bar
    :data:`F_BAR` dashed."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    order = {c: i for i, c in enumerate(acc.drop_duplicates("crack").sort_values("depth").crack)}
    layouts = list(dict.fromkeys(acc.layout))
    for j, (lay, g) in enumerate(acc.groupby("layout", sort=False)):
        for (model, n), h in g.groupby(["model", "poles"], sort=False):
            x = h.crack.map(order) + 0.12 * (j - (len(layouts) - 1) / 2)
            color, images = _LAYOUT_COLORS.get(lay, "k"), model == "images"
            what = "images" if images else f"{n} poles" if n else "none"
            ax.semilogy(x, h.F, "s" if images else "o", color=color, ms=4 if images else 5,
                        mfc=color if n and not images else "white", label=f"{LAYOUT_LABELS[lay]}, {what}")
        h = hnn[hnn.layout == lay]
        ax.semilogy(h.crack.map(order) + 0.12 * (j - (len(layouts) - 1) / 2), h.F, "^",
                    color=_LAYOUT_COLORS.get(lay, "k"), ms=5, mfc="white",
                    label=f"{LAYOUT_LABELS[lay]}, HNN")  # fmt: skip
    ax.axhline(F_BAR, color="0.4", ls="--", lw=0.8)
    ax.set_xticks(range(len(order)), [str(i + 1) for i in range(len(order))])
    ax.set_xlim(-0.6, len(order) - 0.4)
    ax.set_xlabel("random edge crack (by depth)")
    ax.set_ylabel("$F$ at the true crack")
    ax.legend(fontsize=6, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    fig.tight_layout()
    return fig


def verdict_figure(runs: pd.DataFrame, layout: str = "grid", noise: float = 0.0):
    """(a) The true edge cracks (black) and the internal cracks reported on their data (red:
    reported as explained by the model; blue: reported as not explained), at ``layout`` and
    ``noise``; (b) the reported crack's ``F`` against the true edge crack's under the edge
    model, every run (marker per level)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.4, 3.8))
    draw_plate(a, layout_problem(layout), search=False)
    sel = runs[(runs.layout == layout) & (runs.noise == noise)]
    for _, r in sel.iterrows():
        draw_crack(a, [r["x_m"], r["y_m"], r["x_t"], r["y_t"]], "k", lw=2.2)
        a.plot([r["found_x+"], r["found_x-"]], [r["found_y+"], r["found_y-"]], "--", lw=1.4,
               color=COLORS["sensor"] if r.explained else "C0", zorder=3)  # fmt: skip
    a.set_title(f"{LAYOUT_LABELS[layout]}, {100 * noise:g} % noise", fontsize=8)
    for (m, g), mk in zip(runs.groupby("noise"), "os^"):
        for ok, h in g.groupby("explained"):
            b.loglog(h.F_edge_truth, h.F, mk, ms=5, color=COLORS["sensor"] if ok else "C0",
                     mfc="white" if m else None,
                     label=f"{100 * m:g} % noise, {'explained' if ok else 'not explained'}")
    lo = min(runs.F_edge_truth.min(), runs.F.min()) / 2
    b.plot([lo, 1], [lo, 1], color="0.6", lw=0.8)
    b.set_xlabel("$F$ of the true edge crack, edge model")
    b.set_ylabel("$F$ of the reported internal crack")
    b.legend(fontsize=6)
    fig.tight_layout()
    return fig


def _share(flags: pd.Series) -> dict[str, float]:
    k, n = int(flags.sum()), int(flags.size)
    lo, hi = clopper_pearson(k, n) if n else (math.nan, math.nan)
    return {"k": k, "n": n, "low": 100 * lo, "high": 100 * hi}


def page_numbers(sif: pd.DataFrame, acc: pd.DataFrame, runs: pd.DataFrame, hnn: pd.DataFrame,
                 internal: pd.DataFrame) -> tuple[dict[str, float], dict[str, str]]:  # fmt: skip
    """The numbers and statements the page glues."""
    square, strip = sif[sif.half_height == 1], sif[sif.half_height > 1]
    merged = square.merge(strip, on="depth", suffixes=("_square", "_strip"))
    one_tip, imaged = acc[acc.model == "one-tip"], acc[acc.model == "images"]
    with_poles, without = one_tip[one_tip.poles > 0], one_tip[one_tip.poles == 0]
    nums = {
        "strip_vs_tada_pct": float(100 * np.max(np.abs(strip.F / strip.F_tada - 1))),
        "square_over_strip_min_pct": float(100 * (merged.F_square / merged.F_strip - 1).min()),
        "square_over_strip_max_pct": float(100 * (merged.F_square / merged.F_strip - 1).max()),
        "strip_height": float(strip.half_height.max()) if len(strip) else math.nan,
        "edge_cracks": int(acc.crack.nunique()), "poles": int(with_poles.poles.max()),
        "F_max_poles": float(with_poles.F.max()), "F_max_plain": float(without.F.max()),
        "F_median_plain": float(without.F.median()),
        "below_bar_poles": int((with_poles.F <= F_BAR).sum()), "cases": int(len(with_poles)),
        "below_bar_plain": int((without.F <= F_BAR).sum()),
        "K_I_error_max_pct": float(100 * with_poles.K_I_error.max()),
        "ms_median_poles": float(with_poles.ms.median()), "runs": int(len(runs)),
        "F_max_images": float(imaged.F.max()), "below_bar_images": int((imaged.F <= F_BAR).sum()),
        "K_I_error_max_images_pct": float(100 * imaged.K_I_error.max()),
        "ms_median_images": float(imaged.ms.median()),
        "F_edge_truth_max": float(runs.F_edge_truth.max()),
        "F_internal_min": float(runs.F.min()), "F_internal_median": float(runs.F.median()),
        "run_cpu_median": float(runs.cpu_seconds.median()),
        "hnn_epochs": int(hnn.epochs.max()), "F_hnn_edge_median": float(hnn.F.median()),
        "F_hnn_edge_max": float(hnn.F.max()),
        "F_hnn_edge_min": float(hnn.F.min()),
        "K_I_hnn_error_median_pct": float(100 * hnn.K_I_error.median()),
        "hnn_cpu_median": float(hnn.cpu_seconds.median()),
        "F_hnn_internal_min": float(internal.F.min()), "F_hnn_internal_max": float(internal.F.max()),
    }  # fmt: skip
    nums |= {"tada_accuracy_pct": 100 * TADA_ACCURACY, "F_bar": F_BAR,
             "spread_deg": math.degrees(es.SPREAD)}
    parts = []
    for m, g in runs.groupby("noise"):
        s = _share(~g.explained.astype(bool))
        where = "of clean data (level unknown)" if m == 0 else f"at {100 * m:g} % noise (level given)"
        parts.append(f"{s['k']} of {s['n']} runs {where}, interval {s['low']:.0f}-{s['high']:.0f} %")
    stops = runs.stop.value_counts()
    texts = {"flagged_text": "; ".join(parts),
             "stops_text": ", ".join(f"{n} by {why}" for why, n in stops.items())}
    missed = runs[runs.explained.astype(bool)]
    texts["missed_text"] = ("none" if missed.empty else "; ".join(
        f"{LAYOUT_LABELS[r.layout]} at {100 * r.noise:g} % noise, an edge crack of depth "
        f"{r.depth:.2f} L (F {r.F:.2g})" for r in missed.itertuples()))
    return nums, texts
