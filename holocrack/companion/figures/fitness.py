"""Fig. 6: the best fitness against the generation, GA-HNN beside GA-XFEM.

:func:`compute` reads the runs, the page's numbers and verdict; :func:`fitness_figure`
draws them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import pandas as pd

from ..analysis import fitness_numbers
from ..figure import Figure, Row
from ..paper import PAPER_NUMBERS
from ..plotting import COLORS, LABELS
from ..profiles import settings
from ..store import load_runs
from ..studies import efficiency_specs, single_spec
from ..verdicts import verdict
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

__all__ = ["FIGURE", "compute", "fitness_figure"]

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

#: How a run ended, in the page's words.
ENDS = {"radius": "a crack meets the termination radius",
        "max_generations": "the run reaches the generation limit"}


def compute(p: SimpleNamespace, profile: str, store: Path,
            processes: int | None = None) -> SimpleNamespace:  # fmt: skip
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"fitness"``), runs read from (or computed into) ``store``: ``hnn`` and ``xfem`` (the two
    runs), ``numbers`` and ``texts`` (the verdict, how each run ended). GA-XFEM's stagnation
    is measured over its runs of the same experiment at every seed of the efficiency page
    (stored there, at ``profile``'s settings)."""
    specs = [single_spec("ga-hnn", p.experiment, p.seed, p.hnn, p.ga),
             single_spec("ga-xfem", p.experiment, p.seed, p.xfem, p.ga)]
    run_hnn, run_xfem = load_runs(specs, store, processes)
    e = settings("efficiency", profile)
    others = efficiency_specs([p.experiment], e.runs, {"hnn": e.hnn, "xfem": e.xfem}, e.ga, ("ga-xfem",))
    paper_generation = PAPER_NUMBERS["xfem_stagnation_generation"][0]
    numbers = fitness_numbers(run_hnn, run_xfem, load_runs(others, store, processes), paper_generation)
    checks = [numbers["hnn_final_fitness"] < numbers["hnn_switch_fitness"] / 2,
              abs(numbers["xfem_stagnation_generation"] - paper_generation) <= numbers["near_paper"]]
    texts = {"verdict": verdict(checks), "hnn_end": ENDS.get(run_hnn.outcome["stop"], "the run ends"),
             "xfem_end": ENDS.get(run_xfem.outcome["stop"], "the run ends")}
    return SimpleNamespace(hnn=run_hnn, xfem=run_xfem, numbers=numbers, texts=texts)


def fitness_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The best fitness per generation of both runs, GA-HNN's switch to the short range
    marked at the fitness it starts from."""
    fig, ax = plt.subplots(figsize=(4.8, 3.0))
    for run, s in ((r.hnn, "ga-hnn"), (r.xfem, "ga-xfem")):
        g = run.generations
        ax.step(g.generation, g.best_fitness, where="post", color=COLORS[s], label=LABELS[s])
    switch = r.hnn.outcome["switch_generation"]
    if switch is not None:
        ax.plot([switch], [r.numbers["hnn_switch_fitness"]], "kv", ms=8,
                label=f"short range from generation {switch}")
    ax.set(yscale="log", xlabel="generation", ylabel=r"best fitness $\mathcal{F}$")
    ax.legend()
    fig.tight_layout()
    curves = pd.concat([run.generations.assign(strategy=s)
                        for run, s in ((r.hnn, "ga-hnn"), (r.xfem, "ga-xfem"))])
    return fig, curves
