"""Every forward model's accuracy against its cost, at every resolution.

:func:`compute` sweeps the models (:func:`holocrack.companion.beyond.accuracy_cost`) and
the page's numbers; :func:`cost_figure` and :func:`front_table` draw them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ...experiments import experiment
from ..beyond import accuracy_cost
from ..figure import Figure
from ..page_store import stored
from ..plotting import COLORS
from ..verdicts import F_BAR

__all__ = ["FIGURE", "MARKERS", "compute", "cost_figure", "front_table"]

FIGURE = Figure(
    "accuracy_cost",
    paper={
        "experiments": [1, 2, 3],
        "fe_meshes": [0.04, 0.02],
        "xfem_sizes": [0.12, 0.06, 0.03],
        "hnn_epochs": [50, 100, 200, 500, 1000, 2000],
        "hnn_seeds": 3,
        "trefftz_degrees": [8, 12, 16, 20, 24, 28, 32, 40, 48],
    },
    quick={"experiments": [1], "fe_meshes": [0.1], "xfem_sizes": [0.12],
           "hnn_epochs": [10, 20], "hnn_seeds": 1, "trefftz_degrees": [8, 16]},
    fresh_s=168,
    files=("accuracy_per_cost",),
    numbers="accuracy_cost",
    book_figures=("accuracy_per_cost",),
)

#: Each model's colour and marker.
MARKERS = {"FE": ("k", "s"), "XFEM": (COLORS["ga-xfem"], "D"), "HNN": (COLORS["ga-hnn"], "o"),
           "HNN + least-squares output": ("#56b4e9", "^"), "Trefftz": (COLORS["ga-trefftz"], "v")}
#: The paper's settings the page quotes: the nearest swept ones are picked.
PAPER_EPOCHS, PAPER_XFEM_SIZE = 200, 0.06


def compute(p: SimpleNamespace, store: Path) -> SimpleNamespace:
    """The sweep for the settings ``p`` (:func:`holocrack.companion.settings` of
    ``"accuracy_cost"``), a record read from (or computed into) ``store``
    (:mod:`~holocrack.companion.page_store`): ``df`` (one row per model, setting and
    experiment, its F, CPU ms and whether it is on the Pareto front), ``numbers`` and
    ``texts``."""
    df = stored(accuracy_cost, store, {"experiments": p.experiments, "fe_meshes": p.fe_meshes,
                                       "xfem_sizes": p.xfem_sizes, "hnn_epochs": p.hnn_epochs,
                                       "hnn_seeds": p.hnn_seeds, "trefftz_degrees": p.trefftz_degrees})
    numbers, texts = _numbers(p, df)
    return SimpleNamespace(df=df, numbers=numbers, texts=texts)


def _pick(df: pd.DataFrame, n: int, model: str, setting: str) -> tuple[float, float]:
    row = df[(df.experiment == n) & (df.model == model) & (df.setting == setting)].iloc[0]
    return row.F, row.cpu_ms


def _numbers(p: SimpleNamespace, df: pd.DataFrame) -> tuple[dict[str, float], dict[str, str]]:
    keys = ("hnn_F", "hnn_ms", "lstsq_F", "xfem_F", "xfem_ms", "trefftz_F", "trefftz_ms", "hnn_err",
            "lstsq_err", "xfem_err", "trefftz_err", "hnn_over_trefftz_ms")
    numbers = {f"{k}_exp{n}": float("nan") for k in keys for n in (1, 2, 3)}  # NaN: not at this profile
    texts = {f"{k}_exp{n}": "(not computed)" for k in ("trefftz_setting", "front") for n in (1, 2, 3)}
    hnn_ref = f"{min(p.hnn_epochs, key=lambda e: abs(e - PAPER_EPOCHS))} epochs"
    xfem_ref = f"h = {min(p.xfem_sizes, key=lambda h: abs(h - PAPER_XFEM_SIZE)):g}L"
    for n in p.experiments:
        numbers[f"hnn_F_exp{n}"], numbers[f"hnn_ms_exp{n}"] = _pick(df, n, "HNN", hnn_ref)
        numbers[f"lstsq_F_exp{n}"], _ = _pick(df, n, "HNN + least-squares output", hnn_ref)
        numbers[f"xfem_F_exp{n}"], numbers[f"xfem_ms_exp{n}"] = _pick(df, n, "XFEM", xfem_ref)
        tr = df[(df.experiment == n) & (df.model == "Trefftz")]
        good = tr[tr.F <= F_BAR]
        best = good.iloc[0] if len(good) else tr.loc[tr.F.idxmin()]
        numbers[f"trefftz_F_exp{n}"], numbers[f"trefftz_ms_exp{n}"] = best.F, best.cpu_ms
        texts[f"trefftz_setting_exp{n}"] = best.setting
        for key in ("hnn", "lstsq", "xfem", "trefftz"):
            numbers[f"{key}_err_exp{n}"] = 100 * np.sqrt(numbers[f"{key}_F_exp{n}"])
        numbers[f"hnn_over_trefftz_ms_exp{n}"] = numbers[f"hnn_ms_exp{n}"] / best.cpu_ms
        front = df[(df.experiment == n) & df.pareto]
        texts[f"front_exp{n}"] = ", ".join(dict.fromkeys(front.sort_values("cpu_ms").model))
    texts["hnn_setting"], texts["xfem_setting"] = hnn_ref, xfem_ref
    on_front = sum(bool(df[(df.experiment == n) & (df.model == "HNN")].pareto.any())
                   for n in p.experiments)
    texts["hnn_fronts"] = f"{on_front} of {len(p.experiments)}" if on_front else "none"
    return numbers, texts


def cost_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """F at the true crack against the CPU ms per evaluation, per experiment; the Pareto
    front circled."""
    fig, axes = plt.subplots(1, len(p.experiments), figsize=(3.2 * len(p.experiments), 3.4),
                             sharey=True, squeeze=False)
    for ax, n in zip(axes[0], p.experiments):
        part = r.df[r.df.experiment == n]
        for model, (color, marker) in MARKERS.items():
            m = part[part.model == model]
            ax.plot(m.cpu_ms, m.F, marker=marker, color=color, ms=4, lw=1, label=model)
        front = part[part.pareto]
        ax.plot(front.cpu_ms, front.F, "o", ms=10, mfc="none", mec="k", mew=0.8)
        ax.set(xscale="log", yscale="log", xlabel="CPU ms per evaluation",
               title=f"experiment {experiment(n).name}")
    axes[0, 0].set_ylabel("F at the true crack (vs reference FE)")
    axes[0, -1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    fig.tight_layout()
    return fig, r.df


def front_table(r: SimpleNamespace):
    """The Pareto front's settings, styled: F, the strain error and the CPU ms."""
    df = r.df
    table = df[df.pareto].assign(sqrtF=lambda d: 100 * np.sqrt(d.F))[
        ["experiment", "model", "setting", "F", "sqrtF", "cpu_ms"]]
    return (table.rename(columns={"sqrtF": "strain error (%)", "cpu_ms": "CPU ms"})
            .style.hide(axis="index").format({"F": "{:.1e}", "strain error (%)": "{:.3f}",
                                              "CPU ms": "{:.3g}"})
            .set_table_styles([{"selector": "td, th", "props": [("padding", "0.1em 0.9em")]}]))
