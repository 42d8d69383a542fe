"""The forward models' accuracy: HNN and XFEM strains against the reference FE, over the
plate and at the sensors.

:func:`compute` evaluates both models at the true cracks, the page's numbers and verdicts;
:func:`fields_figure` and :func:`sensors_figure` draw them.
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
from ..page_store import stored
from ..plotting import COLORS, draw_plate
from ..verdicts import verdict

__all__ = ["COMPARABLE_FACTOR", "FIGURE", "compute", "fields_figure", "sensors_figure"]

#: the paper's words for the three ratios
_COMPARABLE = "about 1 (comparable accuracy)"

FIGURE = Figure(
    "accuracy",
    paper={"experiments": [1, 2, 3], "mesh_size": 0.06, "hnn": {}, "seed": 0},
    quick={"hnn": {"epochs": 50}},
    fresh_s=40,
    files=("model_accuracy_fields", "model_accuracy_sensors"),
    numbers="model_accuracy",
    book_figures=("model_accuracy_fields", "model_accuracy_sensors"),
    comparisons=(
        Row("HNN / XFEM relative strain error at the sensors, exp. I",
            "hnn_over_xfem_sensor_error_exp1", "x", ".1f", _COMPARABLE),
        Row("HNN / XFEM relative strain error at the sensors, exp. III",
            "hnn_over_xfem_sensor_error_exp3", "x", ".1f", _COMPARABLE),
        Row("HNN / XFEM relative strain error over the plate, exp. I",
            "hnn_over_xfem_field_error_exp1", "x", ".1f", _COMPARABLE),
    ),
    prose=("F_xfem_exp1", "F_hnn_exp1", "sensor_error_hnn_exp1", "field_error_hnn_exp1"),
)

#: Two models' errors within this factor of each other are "comparable" (the paper's word).
COMPARABLE_FACTOR = 2.0


def compute(p: SimpleNamespace, store: Path) -> SimpleNamespace:
    """Both models at every experiment's true crack for the settings ``p``
    (:func:`holocrack.companion.settings` of ``"accuracy"``), on one CPU thread as every
    timing of the paper, records read from (or computed into) ``store``
    (:mod:`~holocrack.companion.page_store`): ``acc`` (one row a model and experiment),
    ``maps`` (the fields per experiment), ``numbers`` and ``texts`` (the verdicts)."""
    results = {n: stored(analysis.accuracy, store, {"n": n, "mesh_size": p.mesh_size, "hnn": p.hnn,
                                                    "seed": p.seed}) for n in p.experiments}
    acc = pd.DataFrame([row for rows, _ in results.values() for row in rows])
    numbers = analysis.accuracy_numbers(acc) | {"comparable_factor": COMPARABLE_FACTOR}

    def comparable(kind: str) -> bool:
        return all(1 / COMPARABLE_FACTOR < numbers[f"hnn_over_xfem_{kind}_error_exp{n}"] < COMPARABLE_FACTOR
                   for n in p.experiments)

    field, sensors = comparable("field"), comparable("sensor")
    texts = {"verdict": verdict([field, sensors]), "verdict_field": verdict([field]),
             "verdict_sensors": verdict([sensors])}
    return SimpleNamespace(acc=acc, maps={n: m for n, (_, m) in results.items()}, numbers=numbers,
                           texts=texts)


def fields_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """Per experiment: the reference eps_yy, and the XFEM's and HNN's errors (log scale)."""
    fig, axes = plt.subplots(len(p.experiments), 3, figsize=(8.2, 2.55 * len(p.experiments)),
                             squeeze=False)
    for row, n in zip(axes, p.experiments):
        m = r.maps[n]
        im0 = row[0].pcolormesh(m["X"], m["Y"], m["reference"], shading="auto", cmap="viridis",
                                 rasterized=True)
        fig.colorbar(im0, ax=row[0], shrink=0.85, label=r"$\varepsilon_{yy}$")
        for ax, name in zip(row[1:], ("XFEM", "HNN")):
            im = ax.pcolormesh(m["X"], m["Y"], np.log10(np.maximum(m[name], 1e-12)),
                               shading="auto", vmin=-7, vmax=-1, cmap="magma", rasterized=True)
            fig.colorbar(im, ax=ax, shrink=0.85, label=r"$\log_{10}|\Delta\varepsilon_{yy}|$")
        exp = experiment(n)
        for ax, title in zip(row, ("reference FE", f"XFEM h = {p.mesh_size}L", "HNN")):
            draw_plate(ax, exp.problem, search=False)
            ax.set_title(f"exp. {exp.name}: {title}")
            ax.set(xticks=[], yticks=[])
    fig.tight_layout()
    return fig, r.acc


def sensors_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """sqrt(F) at the true crack, XFEM beside HNN, per experiment."""
    fig, ax = plt.subplots(figsize=(5.6, 2.8))
    width = 0.38
    names = [experiment(n).name for n in p.experiments]
    for k, (name, color) in enumerate((("XFEM", COLORS["ga-xfem"]), ("HNN", COLORS["ga-hnn"]))):
        vals = r.acc[r.acc.model == name].sensor_error.to_numpy()
        ax.bar(np.arange(len(names)) + (k - 0.5) * width, vals, width, color=color, label=name)
    ax.set_yscale("log")
    ax.set_xticks(range(len(names)), [f"experiment {s}" for s in names])
    ax.set_ylabel(r"$\sqrt{\mathcal{F}}$ at the true crack")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return fig, r.acc
