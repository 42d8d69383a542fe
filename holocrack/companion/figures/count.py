"""The paper's outlook, the number of cracks: how often the count
(:func:`holocrack.several.count_cracks`) decides the number and kind of cracks right on random
configurations of no crack, one internal, one edge, two internal cracks, an edge crack beside
an internal one and two edge cracks (:mod:`holocrack.count_study`), and how close the cracks
it finds lie; and the count on experiments I-III's own reference data (one internal crack each).

:func:`compute` reads (or computes) the study's records in ``<store>/count``, and the
experiments' counts as page records (:func:`experiment_count`,
:func:`holocrack.companion.page_store.stored`).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ... import count_study as cs
from ...calibration import LAYOUT_LABELS, fraction, layout_problem
from ...cli_count import count_outcome
from ...cracks import segment_distance
from ...experiments import experiment
from ...objective import detection_error
from ...problem import Plate
from ...several import MAX_CRACKS, count_cracks
from ...trefftz_cracks import DEGREE, CracksTrefftz
from ..figure import Figure
from ..page_store import stored
from ..plotting import COLORS
from ..verdicts import LEVEL, interval_text, unresolved

__all__ = ["FIGURE", "LABELS", "NAMES", "RIGHT_BAR", "TOL", "compute", "count_figure", "count_numbers",
           "experiment_count", "experiments_table", "summary_table"]

FIGURE = Figure(
    "count",
    # the configurations per layout and kind the committed store holds (the study resumes:
    # count_study)
    paper={"configurations": {"grid": {"none": 10, "internal": 10, "edge": 10, "two": 10,
                                       "edge_internal": 10, "two_edges": 10},
                              "I": {"none": 9, "internal": 10, "edge": 10, "two": 6, "edge_internal": 3,
                                    "two_edges": 2},
                              "II": {"none": 2, "internal": 2, "edge": 2, "two": 2}},
           "levels": [0.0, 0.05], "max_cracks": MAX_CRACKS, "experiments": [1, 2, 3]},
    # one internal crack, the grid, noisy data: one FE solve and one count of at most one
    # crack (no two-crack searches: 42 s in all, measured, instead of about 500); no
    # experiment (each count of at most one crack about 40 s more)
    quick={"configurations": {"grid": {"internal": 1}}, "levels": [0.05], "max_cracks": 1,
           "experiments": []},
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


def experiment_count(number: int, max_cracks: int) -> dict:
    """The count (:func:`holocrack.several.count_cracks`, seed 0, hypotheses of at most
    ``max_cracks`` cracks) on experiment ``number``'s shipped reference strains (noise free:
    the level :data:`holocrack.count_study.CLEAN_LEVEL` given, as on the study's clean data):
    its JSON (:func:`holocrack.cli_count.count_outcome`), CPU seconds, and ``E`` (eq. (20),
    times L) of a decided single internal crack against the experiment's (else ``None``)."""
    e = experiment(number)
    c0 = time.process_time()
    r = count_cracks(e.problem, e.problem.sensors.strains, cs.CLEAN_LEVEL, max_cracks=max_cracks)
    cpu = time.process_time() - c0
    one = r.decision.best.kinds == ("internal",)
    E = detection_error(r.cracks[0], e.crack) / e.problem.plate.L if one else None
    return {"outcome": count_outcome(r, cs.CLEAN_LEVEL, "assumed"), "cpu_seconds": cpu, "E": E}


def experiments_table(records: list[dict], numbers: list[int]) -> pd.DataFrame:
    """One row per experiment's count (:func:`experiment_count`): the decided kinds, whether
    one internal crack is decided (the truth), decisive, explained, ``E`` (times L), the CPU
    seconds and the hypotheses weighed."""
    rows = []
    for n, rec in zip(numbers, records, strict=True):
        out = rec["outcome"]
        kinds = [c["kind"] for c in out["cracks"]]
        rows.append({"experiment": "I" * n, "decided": "+".join(kinds) or "none",
                     "right": kinds == ["internal"], "decisive": out["decision"]["decided"],
                     "explained": out["adequacy"]["adequate"],
                     "E": math.nan if rec["E"] is None else rec["E"],
                     "CPU s": round(rec["cpu_seconds"]), "hyp.": len(out["hypotheses"])})
    return pd.DataFrame(rows)


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of ``"count"``):
    ``runs`` (:func:`holocrack.count_study.count_table`; ``p.configurations[layout][kind]``
    configurations of each kind per layout, hypotheses of at most ``p.max_cracks`` cracks),
    ``table``, the counts on ``p.experiments``' reference data (``experiments``,
    :func:`experiments_table`), ``numbers``, ``texts``."""
    per = p.configurations
    if not per or not set(per) <= set(LAYOUT_LABELS) or not all(
            isinstance(v, dict) and v and set(v) <= set(cs.KINDS) for v in per.values()):  # fmt: skip
        raise ValueError(f"configurations must map layouts of {list(LAYOUT_LABELS)} to "
                         f"{{kind: number of configurations}}, kinds of {list(cs.KINDS)}, "
                         f"got {per!r}")  # fmt: skip
    if not isinstance(p.experiments, list) or not all(
            type(n) is int and n in (1, 2, 3) for n in p.experiments):  # fmt: skip
        raise ValueError(f"experiments must be a list of 1, 2 and 3, got {p.experiments!r}")
    runs = pd.concat([cs.count_study([kind], n, [lay], p.levels, Path(store) / "count", processes,
                                     max_cracks=p.max_cracks)
                      for lay, kinds in per.items() for kind, n in kinds.items()], ignore_index=True)
    for pre in ("", "bic_"):
        runs[f"{pre}count_right"] = [_number(d) == len(cs.KINDS[k])
                                     for d, k in zip(runs[f"{pre}decided_kinds"], runs.kind)]  # fmt: skip
    runs["hypotheses"] = runs.filter(like="log_evidence_").notna().sum(axis=1)
    exps = experiments_table([stored(experiment_count, store, {"number": n, "max_cracks": p.max_cracks})
                              for n in p.experiments], p.experiments)  # fmt: skip
    numbers, texts = count_numbers(runs, p, exps)
    return SimpleNamespace(runs=runs, table=summary_table(runs), experiments=exps, numbers=numbers,
                           texts=texts)  # fmt: skip


def _bar_word(f: dict, bar: float) -> str:
    """Whether the fraction ``f`` (:func:`holocrack.calibration.fraction`) is at least ``bar``,
    by its interval."""
    if f["n"] == 0:
        return "not run"
    if f["low"] >= bar:
        return "met"
    return "not met" if f["high"] < bar else unresolved(f["n"])


def _run_name(r) -> str:
    """A run of the table by its kind, configuration, layout and noise level."""
    where = "the 6 x 6 grid" if r.layout == "grid" else LAYOUT_LABELS[r.layout]
    return f"{NAMES[r.kind]}, configuration {r.index + 1} on {where}'s sensors at {100 * r.noise:g} %"


def _two(single: pd.DataFrame, pre: str) -> pd.Series:
    """Which one-crack runs of ``single`` have a best hypothesis of two cracks, by the Laplace
    evidence (``pre`` empty) or by Schwarz's criterion (``"bic_"``)."""
    return single[f"{pre}decided_kinds"].map(_number) >= 2


def _as_two(single: pd.DataFrame, pre: str) -> str:
    """The runs of :func:`_two`, each by name, with the kinds it leans to and whether that is
    decisive."""
    two = single[_two(single, pre)]
    return "; ".join(f"{_run_name(r)} ({getattr(r, f'{pre}decided_kinds')}, "
                     f"{'decisive' if getattr(r, f'{pre}decided') else 'not decisive'})"
                     for r in two.itertuples()) or "none"


def _fewer(runs: pd.DataFrame, most: int) -> str:
    """Whether a bar's ``runs`` all weighed ``most`` hypotheses, and what those that weighed
    fewer leave open."""
    n = int((runs.hypotheses < most).sum())
    if runs.empty:
        return "no run"
    if not n:
        return f"every one of these runs weighed all {most} hypotheses"
    return (f"on the stored runs: {n} of these {len(runs)} were counted before the two hypotheses "
            f"with edge cracks among two existed and weighed {int(runs.hypotheses.min())}, so the "
            f"verdict holds for all {most} only once they are recounted")


def count_numbers(runs: pd.DataFrame, p: SimpleNamespace, exps: pd.DataFrame) -> tuple[dict, dict]:
    """The page's numbers and texts: on the grid, clean data's runs right and their largest
    ``E``, noisy data's count right with its interval and the bars' words (and the runs that
    weighed fewer hypotheses); one-crack data reported as two, by Laplace's evidence and by
    Schwarz's criterion, on the random set and on the experiments (``exps``,
    :func:`experiments_table`); the two-crack configurations taken for other cracks; CPU
    seconds."""
    grid = runs[runs.layout == "grid"]
    clean, noisy = grid[grid.noise == 0.0], grid[grid.noise > 0.0]
    c, m = fraction(clean.right), fraction(noisy.count_right)
    e_max = float(clean.E_max.max()) if clean.E_max.notna().any() else math.nan
    single = runs[runs.kind.map(lambda k: len(cs.KINDS[k]) == 1)]
    as_two = fraction(_two(single, ""))
    exp_two = int((exps.decided.map(_number) >= 2).sum()) if len(exps) else 0
    pairs = runs[runs.kind.map(lambda k: len(cs.KINDS[k]) == 2) & ~runs.right]
    most = int(runs.hypotheses.max())
    numbers = {"clean_right": c["k"], "clean_runs": c["n"],
               "clean_E_max": e_max, "noisy_right": m["k"], "noisy_runs": m["n"],
               "noisy_low": 100 * m["low"], "noisy_high": 100 * m["high"], "tol": TOL,
               "right_bar": 100 * RIGHT_BAR, "clean_level": 100 * cs.CLEAN_LEVEL, "level": 100 * LEVEL,
               "one_as_two": as_two["k"], "one_runs": as_two["n"],
               "bic_one_as_two": int(_two(single, "bic_").sum()),
               "experiments_as_two": exp_two, "experiments_counted": len(exps),
               "median_cpu": float(runs.cpu_seconds.median()), "max_cpu": float(runs.cpu_seconds.max()),
               "runs": len(runs), "hypotheses_max": int(runs.hypotheses.max()),
               "runs_all_hypotheses": int((runs.hypotheses == runs.hypotheses.max()).sum()),
               "hypotheses_min": int(runs.hypotheses.min()), **_schwarz(runs, noisy)}
    clean_ok = c["n"] > 0 and c["k"] == c["n"] and not e_max > TOL
    texts = {"clean_bar": "not run" if not c["n"] else "met" if clean_ok else "not met",
             "noisy_bar": _bar_word(m, RIGHT_BAR), "clean_fewer": _fewer(clean, most),
             "noisy_fewer": _fewer(noisy, most),
             "noisy_interval": interval_text(100 * m["low"], 100 * m["high"], ".0f") + " %",
             "pairs_as_one": "; ".join(f"{_run_name(r)} (decided {r.decided_kinds}; Schwarz's criterion "
                                       f"from the same fits: {r.bic_decided_kinds})"
                                       for r in pairs.itertuples()) or "none",
             "one_as_two_runs": _as_two(single, ""), "bic_one_as_two_runs": _as_two(single, "bic_"),
             "experiments_decided": "; ".join(f"experiment {r.experiment}: {r.decided}"
                                      f"{'' if r.decisive else ' (not decisive)'}"
                                      f"{'' if r.explained else ' (its fit does not explain the data)'}"
                                      f"{f', E {r.E:.2g} L' if r.right else ''}"
                                      for r in exps.itertuples()) or "none counted",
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
