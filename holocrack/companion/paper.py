"""The paper's own values, and the rows of each results page's table "paper beside ours".

:data:`PAPER_NUMBERS` are the numbers the paper states (figure texts of Secs. 4.1-4.3); each
page's ``comparisons`` (:mod:`holocrack.companion.figures`) say which of our numbers stands
beside which of the paper's. Only what the paper gives is compared, so no table has an empty
"paper" cell.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from . import figures  # the registry, read when called (its pages import this module)

__all__ = ["AUTHORS_CODE", "PAPER_NUMBERS", "PAPER_VALUES", "paper_vs_ours"]

#: The numbers the paper states: name -> (value, unit, where in the paper).
PAPER_NUMBERS: dict[str, tuple[float, str, str]] = {
    "sensors_exp1": (10, "sensors", "Sec. 3.4, Fig. 4a"),
    "sensors_exp2": (16, "sensors", "Sec. 3.4, Fig. 4b"),
    "sensors_exp3": (10, "sensors", "Sec. 3.4, Fig. 4c"),
    "a_over_L": (0.3, "", "Sec. 3.4"),
    "angle_exp3": (30, "deg", "Sec. 3.4, Fig. 4c"),
    "offset_exp3": (0.2, "", "Sec. 3.4: d = L/5"),
    "optimal_epochs": (200, "epochs", "Sec. 4.1, Fig. 5"),
    "min_any_converging_epochs": (50, "epochs", "Sec. 4.1: no convergence below 50 epochs"),
    "xfem_stagnation_generation": (15, "generation", "Sec. 4.1, Fig. 6"),
    "last_generation": (55, "generation", "Fig. 7f"),
    "first_refill_generation": (6, "generation", "Sec. 4.1, Fig. 7"),
    "hnn_median_cpu_exp1": (527, "s", "Sec. 4.2, Fig. 8"),
    "hnn_median_cpu_exp3": (1339, "s", "Sec. 4.2, Fig. 8"),
    "xfem_over_hnn_cpu_exp1": (23, "x", "Sec. 4.2, Fig. 8"),
    "xfem_over_hnn_cpu_exp3": (7, "x", "Sec. 4.2, Fig. 8"),
    "xfem_median_cpu_exp1": (23 * 527, "s", "implied: 23 x 527 s, Sec. 4.2"),
    "xfem_median_cpu_exp3": (7 * 1339, "s", "implied: 7 x 1339 s, Sec. 4.2"),
    "noise15_hnn_increase": (210, "%", "Sec. 4.3, Fig. 10"),
    "noise15_xfem_increase": (270, "%", "Sec. 4.3, Fig. 10"),
}

#: Every value the paper itself gives that the book's prose may quote as typed text
#: (parameters of Tab. 1 and 2, the experiments of Fig. 4, the results of Secs. 4.1-4.3,
#: the paper's year of Waisman et al., the paper's own year of publication in its citation).
#: The number test allows these and nothing else.
PAPER_VALUES: frozenset[float] = frozenset({
    0, 1, 2, 3, 5, 6, 7, 9, 10, 15, 16, 20, 23, 30, 50, 54, 55, 100, 200, 210, 270, 300,
    527, 1339, 2010, 2026, 0.002, 0.007, 0.01, 0.05, 0.06, 0.1, 0.2, 0.3, 0.4, 0.5, 0.8,
})


#: Values of the authors' code (github.com/jonashund/holomorphic_crack_detection) where it
#: differs from the paper's text: mutation magnitude in the long and the short range (/L),
#: the termination radius as a fraction of the crack length 2a.
AUTHORS_CODE: dict[str, float] = {"delta_long": 0.2, "delta_short": 0.03, "radius_factor": 0.05,
                                 "max_generations": 60}


def paper_vs_ours(numbers_dir: str | Path) -> pd.DataFrame:
    """Every number of :data:`PAPER_NUMBERS` beside ours from ``<numbers_dir>/*_numbers.json``
    (quantity as the pages name it, paper, ours, unit, where); a number no notebook computed
    is left out."""
    ours: dict = {}
    for path in sorted(Path(numbers_dir).glob("*_numbers.json")):
        ours.update(json.loads(path.read_text()))
    names = {row.key: row.quantity for f in figures.FIGURES for row in f.comparisons}
    rows = [{"quantity": names.get(key, key), "paper": value, "ours": float(ours[key]),
             "unit": unit, "where": where}
            for key, (value, unit, where) in PAPER_NUMBERS.items()
            if isinstance(ours.get(key), (int, float)) and ours[key] == ours[key]]
    return pd.DataFrame(rows)
