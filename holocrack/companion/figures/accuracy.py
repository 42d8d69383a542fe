"""The forward models' accuracy: HNN and XFEM strains against the reference FE, over the
plate and at the sensors."""

from __future__ import annotations

from ..figure import Figure, Row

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
