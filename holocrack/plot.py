"""Plots of the core: one style (rcParams, colours), the plate, a crack, a detection.

The companion's figures use the same pieces (:mod:`holocrack.companion.plotting`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse

from .problem import Crack, Problem
from .run import GENES
from .strategies import STRATEGIES

__all__ = ["COLORS", "LABELS", "MODE_COLORS", "draw_crack", "draw_plate", "plot_detection",
           "plot_posterior", "plot_types", "style"]

#: The paper's colours of Fig. 7 (population snapshots) and the sensors' (the strategies'
#: are theirs, :attr:`holocrack.strategies.Strategy.colour`; :data:`COLORS` has both).
_OWN = {
    "target": "#7fc8f8",
    "fittest": "#f2b705",
    "population": "#9a9a9a",
    "sensor": "#d62728",
}



class _ByStrategy(Mapping):
    """A field of every registered strategy by name (read from the registry at each access,
    so a strategy registered later is in it), and fixed entries."""

    def __init__(self, field: str, fixed: dict[str, str]):
        self.field, self.fixed = field, fixed

    def __getitem__(self, name: str) -> str:
        if name in STRATEGIES:
            return getattr(STRATEGIES[name], self.field)
        return self.fixed[name]

    def __iter__(self) -> Iterator[str]:
        return iter([*STRATEGIES, *self.fixed])

    def __len__(self) -> int:
        return len(STRATEGIES) + len(self.fixed)


#: The colour of each registered strategy, of the target, fittest, population and sensors.
COLORS: Mapping[str, str] = _ByStrategy("colour", _OWN)
#: Display names of the registered strategies.
LABELS: Mapping[str, str] = _ByStrategy("label", {})


def style() -> None:
    """The one plotting style of every figure (matplotlib rcParams); SVG text as paths."""
    mpl.rcParams.update({
        "figure.dpi": 110,
        "savefig.dpi": 200,
        "savefig.bbox": "tight",
        "svg.fonttype": "path",
        "svg.hashsalt": "holocrack",
        "font.size": 9,
        "axes.titlesize": 9,
        "axes.labelsize": 9,
        "legend.fontsize": 8,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "image.cmap": "viridis",
    })


def draw_plate(ax, problem: Problem, *, sensors: bool = True, search: bool = True) -> None:
    """Plate outline, the search space (red dashed box) and the sensors (red crosses)."""
    L, H, s = problem.plate.L, problem.plate.H, problem.search
    ax.plot([-L, L, L, -L, -L], [-H, -H, H, H, -H], "k-", lw=1.2, zorder=1)
    if search:
        ax.plot([s.x_min, s.x_max, s.x_max, s.x_min, s.x_min],
                [s.y_min, s.y_min, s.y_max, s.y_max, s.y_min], "--", color=COLORS["sensor"],
                lw=0.9, zorder=1)
    if sensors:
        z = problem.sensors.z
        ax.plot(z.real, z.imag, "x", color=COLORS["sensor"], ms=6, mew=1.5, zorder=4)
    ax.set_aspect("equal")
    ax.set_xlim(-1.08 * L, 1.08 * L)
    ax.set_ylim(-H - 0.08 * L, H + 0.08 * L)
    ax.grid(False)
    for spine in ax.spines.values():
        spine.set_visible(False)


def draw_crack(ax, crack: Crack | Sequence[float], color: str, lw: float = 2.0,
               zorder: int = 3, **kw: Any) -> None:
    """A crack (a :class:`Crack` or the genes ``x+, y+, x-, y-``) as a segment."""
    c = crack if isinstance(crack, Crack) else Crack.from_array(crack)
    ax.plot([c.tip_plus.real, c.tip_minus.real], [c.tip_plus.imag, c.tip_minus.imag], "-",
            color=color, lw=lw, solid_capstyle="round", zorder=zorder, **kw)


def plot_types() -> tuple[str, ...]:
    """The file types (extensions) :func:`plot_detection` can write."""
    return tuple(sorted(FigureCanvasAgg.get_supported_filetypes()))


def _figure(size: tuple[float, float]) -> Figure:
    """A figure drawn by the Agg canvas (no pyplot state), in the one style."""
    style()
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def plot_detection(path, run, problem: Problem, target: Crack | None = None) -> None:
    """The plate, search space, sensors, the target, the detected crack of a
    :class:`~holocrack.run.Run` and, when it was refined, the refined crack with the 95 %
    ellipse of each tip (:mod:`holocrack.refine`), written to ``path``."""
    fig = _figure((5, 5.4))
    _draw_detection(fig.subplots(), run, problem, target)
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def _draw_detection(ax, run, problem: Problem, target: Crack | None) -> None:
    L, o = problem.plate.L, run.outcome
    draw_plate(ax, problem)
    ax.plot([], [], "x", color=COLORS["sensor"], label="sensors")
    if target is not None:
        draw_crack(ax, target, COLORS["target"], lw=6, zorder=2, label="target")
    draw_crack(ax, run.best, COLORS["fittest"], lw=2.5,
               label=f"genetic search (F = {o['best_fitness']:.2e})")
    ref = o.get("refined")
    if ref is not None:
        genes = [ref[g] for g in GENES]
        draw_crack(ax, genes, "k", lw=1.2, zorder=5, label=f"refined (F = {ref['fitness']:.2e})")
        unc = ref["uncertainty"]
        for tip, (major, minor, angle) in zip((genes[:2], genes[2:]), unc["ellipses_95"]):
            if unc["identifiable"]:
                ax.add_patch(Ellipse(tip, 2 * major, 2 * minor, angle=math.degrees(angle),
                                     fill=False, color="k", lw=0.8, zorder=6))
        ax.plot([], [], "o", mfc="none", mec="k", label="95 % region of each tip"
                if unc["identifiable"] else "tips not identifiable (no ellipse)")
    ax.set_xlim(-1.08 * L, 1.08 * L)
    ax.set_ylim(-problem.plate.H - 0.08 * L, problem.plate.H + 0.08 * L)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, fontsize=7)
    ax.set_title(f"{o['strategy']}, seed {o['seed']}, {o['generations']} generations "
                 f"({o['stop']})", fontsize=9)


#: Colours of the posterior's modes, in order of probability.
MODE_COLORS = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9")


def plot_posterior(path, corner_path, run, post, problem: Problem,
                   target: Crack | None = None) -> None:
    """The detection (:func:`plot_detection`) with the posterior's samples: both tips of
    every sample as a cloud coloured by its mode, written to ``path``; and the corner plot of
    the four tip coordinates (``corner``), the modes' samples together, to ``corner_path``."""
    import corner  # 1.3 s to import, dynesty's modules too: only the posterior's plots need them

    from .nested import fold
    from .posterior import TIP_SWAP

    fig = _figure((5, 5.6))
    ax = fig.subplots()
    _draw_detection(ax, run, problem, target)
    for k, m in enumerate(post.modes):
        pts = m.mode.points
        colour = MODE_COLORS[k % len(MODE_COLORS)]
        ax.plot(np.r_[pts[:, 0], pts[:, 2]], np.r_[pts[:, 1], pts[:, 3]], ".", ms=1.5,
                color=colour, alpha=0.3, zorder=4,
                label=f"posterior mode {k + 1} (p = {m.mode.probability:.2f})")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    fig = _figure((6, 6))
    corner.corner(post.samples, fig=fig, labels=["$x^+$", "$y^+$", "$x^-$", "$y^-$"],
                  truths=None if target is None else fold(target.as_array(), TIP_SWAP,
                                                         post.modes[0].mode.mean)[0],
                  quantiles=[0.025, 0.5, 0.975], show_titles=True, title_fmt=".3f")
    fig.savefig(corner_path, dpi=150)
