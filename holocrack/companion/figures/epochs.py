"""Fig. 5: the HNN's training epochs against GA-HNN's CPU time and convergence."""

from __future__ import annotations

from ..figure import Figure, Row
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK

FIGURE = Figure(
    "epochs",
    paper={
        "experiment": 1,
        "epochs": [25, 50, 100, 150, 200, 300, 400],
        "runs": 5,
        "hnn": HNN_PAPER,
        "ga": {"long_only": True, "max_generations": 100},
    },
    quick={"epochs": [10, 30], "runs": 1, "hnn": HNN_QUICK, "ga": {**GA_QUICK, "long_only": True}},
    fresh_s=600,
    files=("impact_n_epochs",),
    numbers="impact_n_epochs",
    comparisons=(
        Row("optimal number of epochs", "optimal_epochs", "epochs", ".0f"),
        Row("fewest epochs at which some run converges", "min_any_converging_epochs", "epochs", ".0f"),
        Row("mean long-range CPU time below the optimum", "cpu_below_optimum", "s", ".1f",
            "rises sharply below 100 epochs"),
    ),
)
