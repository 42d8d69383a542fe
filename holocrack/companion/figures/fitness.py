"""Fig. 6: the best fitness against the generation, GA-HNN beside GA-XFEM."""

from __future__ import annotations

from ..figure import Figure, Row
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

FIGURE = Figure(
    "fitness",
    paper={"experiment": 1, "seed": 0, "hnn": HNN_PAPER, "xfem": XFEM, "ga": {}},
    quick={"hnn": HNN_QUICK, "ga": GA_QUICK},
    needs=("efficiency",),
    fresh_s=40,
    files=("fitness_vs_n_gen",),
    numbers="fitness_vs_n_gen",
    comparisons=(
        Row("GA-XFEM stagnates from (best fitness within 2x of where the search ends)",
            "xfem_stagnation_generation", "generation", ".0f"),
    ),
)
