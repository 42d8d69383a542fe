"""Figs. 8 and 9: CPU time and generations of GA-HNN, GA-XFEM and the modified GA-XFEM."""

from __future__ import annotations

from ..figure import Figure, Row
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

#: the paper's order of the three strategies
_ORDER = "GA-HNN < modified < GA-XFEM"

FIGURE = Figure(
    "efficiency",
    paper={"experiments": [1, 2, 3], "runs": 5, "hnn": HNN_PAPER, "xfem": XFEM, "ga": {}},
    quick={"runs": 1, "hnn": HNN_QUICK, "ga": GA_QUICK},
    fresh_s=758,
    files=("box_plot_computation_time", "box_plot_num_generations"),
    numbers="efficiency",
    comparisons=(
        Row("GA-HNN median CPU time, experiment I", "hnn_median_cpu_exp1", "s", ".0f"),
        Row("GA-HNN median CPU time, experiment III", "hnn_median_cpu_exp3", "s", ".0f"),
        Row("GA-XFEM median CPU time, experiment I (paper: implied, 23 x 527 s)",
            "xfem_median_cpu_exp1", "s", ".0f"),
        Row("GA-XFEM median CPU time, experiment III (paper: implied, 7 x 1339 s)",
            "xfem_median_cpu_exp3", "s", ".0f"),
        Row("GA-XFEM / GA-HNN CPU time, experiment I", "xfem_over_hnn_cpu_exp1", "x", ".2g"),
        Row("GA-XFEM / GA-HNN CPU time, experiment III", "xfem_over_hnn_cpu_exp3", "x", ".2g"),
        Row("median CPU time, order (I, II, III)", "cpu_order", "", paper_text=_ORDER),
        Row("median generations, order, experiment I", "generations_order_exp1", "",
            paper_text=_ORDER),
        Row("median generations, order, experiments II, III", "generations_order_exp23", "",
            paper_text="GA-HNN = modified < GA-XFEM"),
    ),
    prose=("hnn_median_cpu_exp1", "xfem_over_hnn_cpu_exp3"),
)
