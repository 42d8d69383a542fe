"""Beyond the paper: GA-Trefftz beside the paper's strategies, on the experiments, with
noise and on 18 new cracks."""

from __future__ import annotations

from ...cases import CASES
from ..figure import Figure
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

FIGURE = Figure(
    "beyond",
    paper={
        "experiments": [1, 2, 3],
        "runs": 5,
        "ga": {},
        "noise_experiment": 2,
        "levels": [0.0, 0.05, 0.10, 0.15],
        "noise_runs": 10,
        "generations": 50,
        "cases": list(CASES),
        "seeds": {"ga-trefftz": 5, "ga-xfem": 3, "ga-xfem-modified": 3, "ga-hnn": 1},
        "case_ga": {"max_generations": 100},
        "trefftz_ga": {"max_generations": 300},
        "hnn": HNN_PAPER,
        "xfem": XFEM,
    },
    quick={"experiments": [1], "runs": 1, "ga": GA_QUICK, "levels": [0.0, 0.15],
           "noise_runs": 1, "generations": 3,
           "cases": ["r01"], "seeds": {"ga-trefftz": 1, "ga-xfem": 1},
           "case_ga": GA_QUICK, "trefftz_ga": {**GA_QUICK, "max_generations": 12},
           "hnn": HNN_QUICK},
    fresh_s=2245,
    files=("beyond_efficiency", "beyond_noise", "generalisation"),
    numbers="beyond",
    book_figures=("beyond_efficiency", "beyond_noise", "generalisation"),
)
