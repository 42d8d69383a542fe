"""The paper's outlook, the number of cracks: how often the count
(:func:`holocrack.several.count_cracks`) decides the number and kind of cracks right on random
configurations of no crack, one internal, one edge, two internal cracks, an edge crack beside
an internal one and two edge cracks (:mod:`holocrack.count_study`), and how close the cracks
it finds lie.

:func:`compute` reads (or computes) the study's records in ``<store>/count``.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ... import count_study as cs
from ...calibration import LAYOUT_LABELS, fraction, layout_problem
from ...cracks import segment_distance
from ...problem import Plate
from ...several import MAX_CRACKS
from ...trefftz_cracks import DEGREE, CracksTrefftz
from ..figure import Figure
from ..plotting import COLORS
from ..verdicts import LEVEL, interval_text, unresolved

__all__ = ["FIGURE", "LABELS", "NAMES", "RIGHT_BAR", "TOL", "compute", "count_figure", "count_numbers",
           "summary_table"]

FIGURE = Figure(
    "count",
    # the configurations per layout and kind the committed store holds (the study resumes:
    # count_study)
    paper={"configurations": {"grid": {"none": 10, "internal": 10, "edge": 10, "two": 10,
                                       "edge_internal": 9, "two_edges": 8},
                              "I": {"none": 6, "internal": 6, "edge": 6, "two": 6, "edge_internal": 1,
                                    "two_edges": 1},
                              "II": {"none": 1, "internal": 1, "edge": 1, "two": 1}},
           "levels": [0.0, 0.05], "max_cracks": MAX_CRACKS},
    # one internal crack, the grid, noisy data: one FE solve and one count of at most one
    # crack (no two-crack searches: 42 s in all, measured, instead of about 500)
    quick={"configurations": {"grid": {"internal": 1}}, "levels": [0.05], "max_cracks": 1},
    # the paper profile's 160 counts (some 100-1200 CPU-s each, six hypotheses) and their FE
    # solves, two processes: about 13 hours
    fresh_s=48000,
    files=("count",),
    numbers="count",
    book_figures=("count",),
)

#: The issue's bars: ``E`` per crack at most this (times L) on clean data, and the count right
#: in at least this fraction of the runs at 5 % noise.
TOL, RIGHT_BAR = 0.01, 0.9
#: The configurations' kinds (:data:`holocrack.count_study.KINDS`) in words.
NAMES = {"none": "no crack", "internal": "one internal crack", "edge": "one edge crack",
         "two": "two internal cracks", "edge_internal": "an edge crack and an internal one",
         "two_edges": "two edge cracks"}

#: The kinds' short labels on the figure's axes.
LABELS = {"none": "none", "internal": "internal", "edge": "edge", "two": "2 internal",
          "edge_internal": "edge +\ninternal", "two_edges": "2 edge"}


def _number(decided: str) -> int:
    """The number of cracks of a decision by its kinds (``"edge+internal"`` is two)."""
    return 0 if decided == "none" else len(decided.split("+"))


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of ``"count"``):
    ``runs`` (:func:`holocrack.count_study.count_table`; ``p.configurations[layout][kind]``
    configurations of each kind per layout, hypotheses of at most ``p.max_cracks`` cracks),
    ``table``, ``numbers``, ``texts``."""
    per = p.configurations
    if not per or not set(per) <= set(LAYOUT_LABELS) or not all(
            isinstance(v, dict) and v and set(v) <= set(cs.KINDS) for v in per.values()):  # fmt: skip
        raise ValueError(f"configurations must map layouts of {list(LAYOUT_LABELS)} to "
                         f"{{kind: number of configurations}}, kinds of {list(cs.KINDS)}, "
                         f"got {per!r}")  # fmt: skip
    runs = pd.concat([cs.count_study([kind], n, [lay], p.levels, Path(store) / "count", processes,
                                     max_cracks=p.max_cracks)
                      for lay, kinds in per.items() for kind, n in kinds.items()], ignore_index=True)
    for pre in ("", "bic_"):
        runs[f"{pre}count_right"] = [_number(d) == len(cs.KINDS[k])
                                     for d, k in zip(runs[f"{pre}decided_kinds"], runs.kind)]  # fmt: skip
    runs["hypotheses"] = runs.filter(like="log_evidence_").notna().sum(axis=1)
    numbers, texts = count_numbers(runs, p)
    return SimpleNamespace(runs=runs, table=summary_table(runs), numbers=numbers, texts=texts)


def _bar_word(f: dict, bar: float) -> str:
    """Whether the fraction ``f`` (:func:`holocrack.calibration.fraction`) is at least ``bar``,
    by its interval."""
    if f["n"] == 0:
        return "not run"
    if f["low"] >= bar:
        return "met"
    return "not met" if f["high"] < bar else unresolved(f["n"])


def count_numbers(runs: pd.DataFrame, p: SimpleNamespace) -> tuple[dict, dict]:
    """The page's numbers and texts: on the grid, clean data's runs right and their largest
    ``E``, noisy data's count right with its interval and the bars' words; one internal crack
    reported as two; the two-crack configurations taken for one; CPU seconds."""
    grid = runs[runs.layout == "grid"]
    clean, noisy = grid[grid.noise == 0.0], grid[grid.noise > 0.0]
    c, m = fraction(clean.right), fraction(noisy.count_right)
    e_max = float(clean.E_max.max()) if clean.E_max.notna().any() else math.nan
    single = runs[runs.kind == "internal"]
    as_two = fraction(single.decided_kinds == "internal+internal")
    pairs = runs[runs.kind.map(lambda k: len(cs.KINDS[k]) == 2) & ~runs.right]
    numbers = {"clean_right": c["k"], "clean_runs": c["n"],
               "clean_E_max": e_max, "noisy_right": m["k"], "noisy_runs": m["n"],
               "noisy_low": 100 * m["low"], "noisy_high": 100 * m["high"], "tol": TOL,
               "right_bar": 100 * RIGHT_BAR, "clean_level": 100 * cs.CLEAN_LEVEL, "level": 100 * LEVEL,
               "one_as_two": as_two["k"], "one_runs": as_two["n"],
               "median_cpu": float(runs.cpu_seconds.median()), "max_cpu": float(runs.cpu_seconds.max()),
               "runs": len(runs), "hypotheses_max": int(runs.hypotheses.max()),
               "runs_all_hypotheses": int((runs.hypotheses == runs.hypotheses.max()).sum()),
               "hypotheses_min": int(runs.hypotheses.min()), **_schwarz(runs, noisy)}
    clean_ok = c["n"] > 0 and c["k"] == c["n"] and not e_max > TOL
    texts = {"clean_bar": "not run" if not c["n"] else "met" if clean_ok else "not met",
             "noisy_bar": _bar_word(m, RIGHT_BAR),
             "noisy_interval": interval_text(100 * m["low"], 100 * m["high"], ".0f") + " %",
             "pairs_as_one": ", ".join(f"{NAMES[r.kind]}, configuration {r.index + 1} at "
                                       f"{100 * r.noise:g} % ({r.decided_kinds})"
                                       for r in pairs.itertuples()) or "none",
             "configurations": "; ".join(
                 f"{LAYOUT_LABELS[lay]}: " + ", ".join(f"{n} of {NAMES[k]}" for k, n in kinds.items())
                 for lay, kinds in p.configurations.items()),
             "other_layouts": _other_layouts(runs),
             "clean_misses": _clean_misses(clean, p),
             "kinds": ", ".join(NAMES[k] for k in dict.fromkeys(
                 k for kinds in p.configurations.values() for k in kinds))}
    return numbers, texts


def _schwarz(runs: pd.DataFrame, noisy: pd.DataFrame) -> dict:
    """The decisions by the Laplace evidence beside Schwarz's criterion alone: on the grid's
    noisy runs the count right and decisive, and on every run the decisive wrong ones."""
    out = {}
    for name, pre in (("laplace", ""), ("bic", "bic_")):
        out[f"{name}_noisy_right"] = int(noisy[f"{pre}count_right"].sum())
        out[f"{name}_noisy_decided"] = int(noisy[f"{pre}decided"].sum())
        out[f"{name}_decided_wrong"] = int((runs[f"{pre}decided"] & ~runs[f"{pre}right"]).sum())
    return out


def _clean_misses(clean: pd.DataFrame, p: SimpleNamespace) -> str:
    """Per clean run right in number and kinds but with ``E`` above :data:`TOL`: its kind,
    ``E``, whether its fit is explained, and for two cracks the gap between the true ones
    (:func:`holocrack.cracks.segment_distance`) and the rms traction misfit of the
    several-crack model on the plate's edges and the cracks' faces there (its ``residual`` at
    :data:`holocrack.trefftz_cracks.DEGREE`, times the load)."""
    out, problem = [], layout_problem("grid", Plate())
    misses = clean[clean.E_max > TOL]
    truths = {k: cs.configurations(k, p.configurations["grid"][k]) for k in set(misses.kind)
              if len(cs.KINDS[k]) == 2}  # fmt: skip
    for r in misses.itertuples():
        why = "" if r.explained else ", its fit not explained"
        if r.kind in truths:
            truth = truths[r.kind][r.index]
            misfit = CracksTrefftz(problem).fit_at(truth, DEGREE).residual
            why += (f"; the true cracks {segment_distance(*truth) / problem.plate.L:.2g} L apart, the "
                    f"model's traction misfit there {100 * misfit:.2g} % of the load")
        out.append(f"{NAMES[r.kind]}, configuration {r.index + 1} (E {r.E_max:.4f} L{why})")
    return "; ".join(out) or "none"


def _other_layouts(runs: pd.DataFrame) -> str:
    """Per layout other than the grid: the clean runs right and the noisy runs' count right."""
    out = []
    for lay, g in runs[runs.layout != "grid"].groupby("layout", sort=False):
        c, m = fraction(g[g.noise == 0.0].right), fraction(g[g.noise > 0.0].count_right)
        out.append(f"on {LAYOUT_LABELS[lay]}'s sensors, the number and kinds are right in "
                   f"{c['k']} of {c['n']} clean runs, the number in {m['k']} of {m['n']} noisy ones "
                   f"({interval_text(100 * m['low'], 100 * m['high'], '.0f')} %)")
    return "; ".join(out) or "not run yet"


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per layout, noise level and kind: the runs, the number and kinds right (``k/n``, 95 %
    interval), the evidence decisive, the decided fit explained, the median and largest
    ``E`` per crack where right (times L), the median CPU seconds, the hypotheses the runs
    weighed (``hyp.``: their number, or its range)."""
    rows = []
    for (lay, m, kind), g in runs.groupby(["layout", "noise", "kind"], sort=False):
        f = fraction(g.right)
        rows.append({"layout": LAYOUT_LABELS[lay], "noise": f"{100 * m:g} %", "kind": kind,
                     "right": f"{f['k']}/{f['n']} ({100 * f['low']:.0f}-{100 * f['high']:.0f} %)",
                     "decisive": f"{int(g.decided.sum())}/{len(g)}",
                     "explained": f"{int(g.explained.sum())}/{len(g)}",
                     "median E": f"{g.E_max.median():.2g}" if g.E_max.notna().any() else "-",
                     "max E": f"{g.E_max.max():.2g}" if g.E_max.notna().any() else "-",
                     "CPU s": f"{g.cpu_seconds.median():.0f}",
                     "hyp.": "-".join(map(str, sorted({g.hypotheses.min(), g.hypotheses.max()})))})
    return pd.DataFrame(rows)


def count_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """(a) The runs right (number and kinds), per kind and noise level, with their 95 %
    intervals; (b) the largest ``E`` per crack of each right run with cracks, with the bar."""
    runs = r.runs
    kinds = list(dict.fromkeys(runs.kind))
    levels = sorted(set(runs.noise))
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.4, 3.2))
    width = 0.8 / len(levels)
    for j, m in enumerate(levels):
        fs = [fraction(runs[(runs.kind == k) & (runs.noise == m)].right) for k in kinds]
        x = np.arange(len(kinds)) + (j - (len(levels) - 1) / 2) * width
        y = np.array([f["fraction"] for f in fs])
        err = np.array([[f["fraction"] - f["low"] for f in fs], [f["high"] - f["fraction"] for f in fs]])
        a.bar(x, y, width, color=f"C{j}", label=f"{100 * m:g} % noise")
        a.errorbar(x, y, err, fmt="none", color="k", lw=0.8, capsize=2)
        ok = runs[(runs.noise == m) & runs.E_max.notna()]
        b.semilogy([kinds.index(k) + (j - (len(levels) - 1) / 2) * width for k in ok.kind],
                   np.maximum(ok.E_max, 1e-6), "o", ms=4, color=f"C{j}", mfc="white")
    labels = [LABELS[k] for k in kinds]
    a.set_xticks(range(len(kinds)), labels, fontsize=7)
    a.set(ylim=(0, 1.3), yticks=np.linspace(0, 1, 6), ylabel="number and kind right (fraction)",
          title="(a)")
    a.legend(fontsize=7, loc="upper center", ncol=len(levels))  # above the bars
    b.axhline(TOL, color=COLORS["sensor"], ls="--", lw=0.8, label=f"{TOL:g} L")
    b.set_xticks(range(len(kinds)), labels, fontsize=7)
    b.set(ylabel="largest $E$ per crack (L)", title="(b)")
    b.legend(fontsize=7)
    fig.tight_layout()
    return fig, runs
