"""The book's drawings: the paper's Fig. 1 (the cracked solid and its frames) and the two
flowcharts of Figs. 2 and 3, written as SVG with text as paths (no font needed to read them).

``make figures`` writes them into ``book/images`` (:func:`write_flowcharts`).
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyBboxPatch

from ..experiments import experiment
from .numbering import ref
from .plotting import COLORS, style

__all__ = ["Step", "draw_body_with_crack", "draw_flowchart", "write_flowcharts"]

_FILL = {"start": "#dbe9f6", "step": "white", "decision": "#fff2cc", "end": "#d9ead3"}


@dataclass(frozen=True)
class Step:
    """One box of a flowchart: its text and kind (start, step or decision)."""

    text: str
    kind: str = "step"


def _box(ax, x: float, y: float, w: float, h: float, text: str, kind: str) -> None:
    """A box centred at ``(x, y)`` with ``text``; rounded for start and end."""

    style_ = "round,pad=0,rounding_size=0.12" if kind in ("start", "end") else "square,pad=0"
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle=style_,
                                fc=_FILL[kind], ec="k", lw=0.9))
    ax.text(x, y, text, ha="center", va="center", fontsize=8)


def _arrow(ax, start: tuple[float, float], end: tuple[float, float]) -> None:
    ax.annotate("", end, start, arrowprops={"arrowstyle": "-|>", "lw": 0.9, "color": "k",
                                            "shrinkA": 0, "shrinkB": 0})


def draw_flowchart(steps: list[Step], loop_to: int):
    """A flowchart: ``steps`` top to bottom; the decision's "yes" leads right to the
    detected crack, its "no" down; the last step loops back to ``steps[loop_to]``."""

    w, h, gap = 5.6, 0.62, 0.38
    fig, ax = plt.subplots(figsize=(6.6, 0.55 + (h + gap) * len(steps) * 0.8))
    ys = [-(h + gap) * k for k in range(len(steps))]
    for k, (step, y) in enumerate(zip(steps, ys)):
        _box(ax, 0.0, y, w, h, step.text, step.kind)
        if k + 1 < len(steps):
            _arrow(ax, (0.0, y - h / 2), (0.0, ys[k + 1] + h / 2))
        if step.kind == "decision":
            _box(ax, w / 2 + 1.05, y, 1.1, h, "detected\ncrack", "end")
            _arrow(ax, (w / 2, y), (w / 2 + 0.5, y))
            ax.text(w / 2 + 0.25, y + 0.08, "yes", ha="center", va="bottom", fontsize=8,
                    style="italic")
            ax.text(-0.12, y - h / 2 - gap / 2, "no", ha="right", va="center", fontsize=8,
                    style="italic")
    x_loop = -w / 2 - 0.35
    ax.plot([-w / 2, x_loop, x_loop], [ys[-1], ys[-1], ys[loop_to]], "k-", lw=0.9)
    _arrow(ax, (x_loop, ys[loop_to]), (-w / 2, ys[loop_to]))
    ax.text(x_loop - 0.1, (ys[-1] + ys[loop_to]) / 2, "next generation", rotation=90,
            ha="right", va="center", fontsize=8, style="italic")
    ax.set_xlim(-w / 2 - 0.8, w / 2 + 1.75)
    ax.set_ylim(ys[-1] - h, h)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig


def _ga_xfem_steps() -> list[Step]:
    return [
        Step(r"initial population: $N_I$ random cracks in $\mathcal{P}$", "start"),
        Step("model response at the sensors (XFEM)\n"
             rf"fitness $\mathcal{{F}}$ ({ref('eq:obj_function')})"),
        Step(r"$\mathcal{F} < \mathcal{F}_t$, tips within the radius," "\nor max. generations?",
             "decision"),
        Step(r"remove the $N_R$ worst; the $N_P$ fittest are parents"),
        Step(rf"$N_O$ offspring by arithmetic crossover ({ref('eq:crossover')})"),
        Step(rf"mutation with probability $P_M$ ({ref('eq:mutation')})"),
        Step(r"every $T$ generations: random cracks refill to $N_I$"),
    ]


def _short_range_steps() -> list[Step]:
    return [
        Step(r"$N_S$ cracks with $\mathcal{F} < \mathcal{F}_s$ from the long-range search", "start"),
        Step(rf"$N_D$ duplicates of each, mutated with probability 1 ({ref('eq:mutation')})"),
        Step("HNN response of the duplicates by transfer learning\n"
             "from the parent's networks (50 epochs)"),
        Step("population: the inputs and their mutated duplicates"),
        Step(r"$\mathcal{F} < \mathcal{F}_t$, tips within the radius," "\nor max. generations?",
             "decision"),
        Step(r"keep the $N_S$ fittest, discard the others"),
    ]


def _label(ax, z: complex, text: str, fontsize: float = 10) -> None:
    ax.text(z.real, z.imag, text, ha="center", va="center", fontsize=fontsize)


def draw_body_with_crack():
    """Fig. 1 of the paper: the plate of experiment III with its crack, tips ``z+`` and
    ``z-``, half length ``a``, centre ``z_c``, angle ``alpha``, the global frame ``(x, y)``
    and the crack frame ``(x^, y^)``, the traction ``t_0`` on the loaded edges."""

    exp = experiment(3, load_data=False)
    L, c = exp.problem.plate.L, exp.crack
    e = cmath.exp(1j * c.alpha)
    fig, ax = plt.subplots(figsize=(4.4, 4.4))
    ax.fill([-L, L, L, -L], [-L, -L, L, L], color="#f3f3f3", ec="k", lw=1.2)
    for x in np.linspace(-0.8, 0.8, 5) * L:
        for sign in (1, -1):
            _arrow(ax, (x, sign * 1.02 * L), (x, sign * 1.22 * L))
    _label(ax, complex(0.93 * L, 1.14 * L), r"$\boldsymbol{t}_0$")
    _label(ax, complex(-0.75 * L, 0.8 * L), r"$\Omega$", fontsize=13)
    ax.plot([c.tip_plus.real, c.tip_minus.real], [c.tip_plus.imag, c.tip_minus.imag], "-",
            color=COLORS["sensor"], lw=2.5, solid_capstyle="butt")
    for tip, name, side in ((c.tip_plus, "z^+", 1), (c.tip_minus, "z^-", -1)):
        ax.plot(tip.real, tip.imag, "o", color="k", ms=3.5)
        _label(ax, tip + side * 0.06 * L * e + side * 0.1j * L * e, f"${name}$")
    o = complex(-0.85 * L, -0.85 * L)  # the global frame, drawn in a corner
    _arrow(ax, (o.real, o.imag), (o.real + 0.35 * L, o.imag))
    _arrow(ax, (o.real, o.imag), (o.real, o.imag + 0.35 * L))
    _label(ax, o + complex(0.42 * L, 0), "$x$")
    _label(ax, o + complex(0, 0.42 * L), "$y$")
    zc = c.z_c
    for axis, name in ((e, r"$\hat{x}$"), (1j * e, r"$\hat{y}$")):
        tip = zc + 0.65 * L * axis
        _arrow(ax, (zc.real, zc.imag), (tip.real, tip.imag))
        _label(ax, tip + 0.07 * L * axis, name)
    ax.plot([zc.real, zc.real + 0.65 * L], [zc.imag, zc.imag], "k:", lw=0.9)
    arc = np.linspace(0.0, c.alpha, 30)
    ax.plot(zc.real + 0.5 * L * np.cos(arc), zc.imag + 0.5 * L * np.sin(arc), "k-", lw=0.8)
    _label(ax, zc + 0.57 * L * cmath.exp(0.5j * c.alpha), r"$\alpha$")
    ax.plot(zc.real, zc.imag, "ko", ms=3.5)
    _label(ax, zc - 0.1j * L * e - 0.1 * L * e, "$z_c$")
    mid = zc + 0.5 * c.a * e - 0.15j * L * e
    half = [zc - 0.08j * L * e, zc + c.a * e - 0.08j * L * e]
    ax.annotate("", (half[1].real, half[1].imag), (half[0].real, half[0].imag),
                arrowprops={"arrowstyle": "<->", "lw": 0.8})
    _label(ax, mid, "$a$")
    ax.set_xlim(-1.1 * L, 1.1 * L)
    ax.set_ylim(-1.3 * L, 1.3 * L)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig


def write_flowcharts(out: Path) -> list[Path]:
    """Write Fig. 1 (``body_with_crack.svg``) and the flowcharts of Figs. 2 and 3
    (``ga_xfem.svg``, ``short_range.svg``) into ``out``; text as paths."""

    style()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = {
        "body_with_crack": draw_body_with_crack(),
        "ga_xfem": draw_flowchart(_ga_xfem_steps(), loop_to=1),
        "short_range": draw_flowchart(_short_range_steps(), loop_to=1),
    }
    paths = []
    for name, fig in figures.items():
        path = out / f"{name}.svg"
        fig.savefig(path, metadata={"Date": None, "Creator": None})
        plt.close(fig)
        paths.append(path)
    return paths

