"""The companion: what the notebooks of ``notebooks/`` and the book in ``book/`` share.

* :mod:`~holocrack.companion.figures`: every page, one module each, in one registry in the
  book's order (:mod:`~holocrack.companion.figure`: what a page is);
* :mod:`~holocrack.companion.profiles`: each figure's parameters at the paper's scale and a
  quick one (:func:`settings`), where runs and figures go;
* :mod:`~holocrack.companion.studies`: which runs each figure needs;
* :mod:`~holocrack.companion.store`: the run store read into DataFrames;
* :mod:`~holocrack.companion.analysis`: each figure's science, one function a step;
  :mod:`~holocrack.companion.beyond` the same for the pages beyond the paper;
* :mod:`~holocrack.companion.paper`, :mod:`~holocrack.companion.numbering`: the paper's
  values and its figure, equation and table numbers;
* :mod:`~holocrack.companion.report`, :mod:`~holocrack.companion.verdicts`: the numbers a
  page quotes (glued), its table beside the paper's, its verdict;
* :mod:`~holocrack.companion.plotting`, :mod:`~holocrack.companion.drawings`: one plotting
  style, Fig. 1 and the flowcharts;
* :mod:`~holocrack.companion.runner`: papermill, ``python -m holocrack.companion``
  (``make figures``).
"""

from .figures import NEEDS, NOTEBOOKS, PAPER, QUICK
from .plotting import COLORS, LABELS, draw_crack, draw_plate, save, style
from .profiles import ROOT, figures_dir, settings, store_dir
from .report import comparison, publish, titled
from .store import load_runs, table
from .studies import (
    EFFICIENCY_STRATEGIES,
    NOISE_STRATEGIES,
    case_specs,
    efficiency_specs,
    epoch_specs,
    noise_specs,
    single_spec,
    user_specs,
)

__all__ = [
    "COLORS",
    "EFFICIENCY_STRATEGIES",
    "LABELS",
    "NOISE_STRATEGIES",
    "NEEDS",
    "NOTEBOOKS",
    "PAPER",
    "QUICK",
    "ROOT",
    "case_specs",
    "comparison",
    "draw_crack",
    "draw_plate",
    "efficiency_specs",
    "epoch_specs",
    "figures_dir",
    "load_runs",
    "noise_specs",
    "publish",
    "save",
    "settings",
    "single_spec",
    "store_dir",
    "style",
    "table",
    "titled",
    "user_specs",
]
