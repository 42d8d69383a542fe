"""Fig. 10: the detection error against the noise level, GA-HNN beside GA-XFEM."""

from __future__ import annotations

from ..figure import Figure, Row
from ._shared import HNN_PAPER, HNN_QUICK, XFEM

FIGURE = Figure(
    "noise",
    paper={"experiment": 2, "levels": [0.0, 0.05, 0.10, 0.15], "runs": 10, "generations": 50,
           "hnn": HNN_PAPER, "xfem": XFEM},
    quick={"levels": [0.0, 0.15], "runs": 1, "generations": 3, "hnn": HNN_QUICK},
    fresh_s=1171,
    files=("noise_sensitivity",),
    numbers="noise_sensitivity",
    comparisons=(
        Row("GA-HNN error increase at 15 % noise", "noise15_hnn_increase", "%", ".0f"),
        Row("GA-XFEM error increase at 15 % noise", "noise15_xfem_increase", "%", ".0f"),
        Row("less affected by noise", "noise_ranking", "", paper_text="GA-HNN, at every level"),
    ),
    prose=("noise15_hnn_increase", "noise15_xfem_increase"),
)
