"""Every forward model's accuracy against its cost, at every resolution."""

from __future__ import annotations

from ..figure import Figure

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
