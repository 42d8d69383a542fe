"""Fig. 4: the three numerical experiments, their plates, cracks and sensors.

:func:`compute` reads the experiments' numbers and the verdict; :func:`experiments_figure`
draws them.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import matplotlib.pyplot as plt
import pandas as pd

from ...experiments import experiment
from ..analysis import experiment_numbers, sensor_table
from ..figure import Figure, Row
from ..paper import PAPER_NUMBERS
from ..plotting import draw_crack, draw_plate
from ..verdicts import verdict

__all__ = ["FIGURE", "compute", "experiments_figure"]

FIGURE = Figure(
    "experiments",
    paper={"experiments": [1, 2, 3]},
    fresh_s=40,
    files=("num_exp",),
    numbers="num_exp",
    comparisons=(
        Row("sensors, experiment I", "sensors_exp1", "", ".0f"),
        Row("sensors, experiment II", "sensors_exp2", "", ".0f"),
        Row("sensors, experiment III", "sensors_exp3", "", ".0f"),
        Row("crack half length a / L", "a_over_L", "", ".2f"),
        Row("crack angle, experiment III", "angle_exp3", "deg", ".0f"),
        Row("crack centre offset d / L, experiment III", "offset_exp3", "", ".2f"),
    ),
)


def compute(p: SimpleNamespace) -> SimpleNamespace:
    """The experiments ``p.experiments`` (:func:`holocrack.companion.settings` of
    ``"experiments"``): ``numbers`` (sensors, crack length, angle, offset), ``texts`` (the
    verdict: every number the paper states equal), ``sensors`` (every sensor's position)."""
    numbers = experiment_numbers(p.experiments)
    checks = [math.isclose(numbers[k], v) for k, (v, _, _) in PAPER_NUMBERS.items() if k in numbers]
    return SimpleNamespace(numbers=numbers, texts={"verdict": verdict(checks)},
                           sensors=sensor_table(p.experiments))


def experiments_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """Each experiment's plate, crack, sensors and the traction on the loaded edges."""
    fig, axes = plt.subplots(1, len(p.experiments), figsize=(2.6 * len(p.experiments), 2.9),
                             squeeze=False)
    for ax, n in zip(axes[0], p.experiments):
        exp = experiment(n)
        L = exp.problem.plate.L
        draw_plate(ax, exp.problem)
        draw_crack(ax, exp.crack, "k", lw=2.2)
        for x in (-0.8 * L, -0.4 * L, 0.0, 0.4 * L, 0.8 * L):  # the traction on the loaded edges
            for y0, y1 in ((1.02 * L, 1.25 * L), (-1.02 * L, -1.25 * L)):
                ax.annotate("", (x, y1), (x, y0), arrowprops={"arrowstyle": "->", "lw": 0.8})
        ax.set_ylim(-1.3 * L, 1.3 * L)
        ax.set_title(f"({'abc'[n - 1]}) experiment {exp.name}: {exp.problem.sensors.n} sensors")
        ax.set_xticks([-L, 0, L], ["-L", "0", "L"])
        ax.set_yticks([-L, 0, L], ["-L", "0", "L"])
    fig.tight_layout()
    return fig, r.sensors
