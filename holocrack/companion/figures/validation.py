"""The models validated: the reference FE against the strip formula, the XFEM and the HNN
against the FE, the HNN's training (Sec. 3.2, Tab. 2)."""

from __future__ import annotations

from ..figure import Figure

FIGURE = Figure(
    "validation",
    paper={
        "fe_levels": [[0.04, 2e-4], [0.02, 1e-4], [0.01, 0.002]],
        "strip_mesh": [0.05, 2e-4],
        "xfem_sizes": [0.06, 0.03, 0.015],
        "hnn_settings": [[200, 36], [500, 6], [2000, 6]],
        "loss_epochs": [1000, 3000],
        "loss_seeds": 2,
        "variants": {"the paper's": {}, "learning rate 3e-3": {"lr": 3e-3},
                     "learning rate 1e-3": {"lr": 1e-3}, "20 units a layer": {"width": 20},
                     "four hidden layers": {"depth": 4}},
        "variant_epochs": [3000, 6000],
        "misfit_epochs": [200, 1000],
        "misfit_seeds": 2,
        "transfer_children": 8,
        "transfer_delta": 0.1,
        "kernel_population": 9,
        "kernel_reps": 3,
        "hnn": {},
    },
    quick={"fe_levels": [[0.1, 0.005]], "strip_mesh": None, "xfem_sizes": [0.12],
           "hnn_settings": [[20, 2]], "loss_epochs": [10, 20], "loss_seeds": 1,
           "variants": {"the paper's": {}}, "variant_epochs": [20],
           "misfit_epochs": [20], "misfit_seeds": 1, "transfer_children": 2,
           "kernel_population": 2, "kernel_reps": 1,
           "hnn": {"epochs": 20, "transfer_epochs": 10, "n_boundary": 100}},
    needs=("efficiency",),
    fresh_s=136,
    files=("validation_hnn",),
    numbers="validation",
    book_figures=("validation_hnn",),
)
