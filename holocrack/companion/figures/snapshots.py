"""Fig. 7: snapshots of GA-HNN's population over the generations."""

from __future__ import annotations

from ..figure import Figure, Row
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK

FIGURE = Figure(
    "snapshots",
    paper={"experiment": 1, "seed": 0, "generations": [0, 1, 5, 20], "hnn": HNN_PAPER, "ga": {}},
    quick={"hnn": HNN_QUICK, "ga": GA_QUICK},
    needs=("efficiency",),
    fresh_s=40,
    files=("pop_snapshots",),
    numbers="pop_snapshots",
    comparisons=(
        Row("last generation of the run", "last_generation", "generation", ".0f"),
        Row("first refill of the population", "first_refill_generation", "generation", ".0f"),
        Row("switch to the short range", "switch_generation", "generation", ".0f",
            "before generation 20"),
    ),
)
