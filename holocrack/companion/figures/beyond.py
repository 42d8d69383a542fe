"""Beyond the paper: GA-Trefftz beside the paper's strategies, on the experiments, with
noise and on 18 new cracks.

:func:`compute` reads (or computes) the page's runs and its numbers, :func:`efficiency_figure`,
:func:`noise_figure`, :func:`generalisation_figure` and :func:`summary_table` draw them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ... import search
from ...cases import CASES, edge_cases, random_set
from ...experiments import experiment
from ...ga import GAParameters
from ...strategies import strategy as resolve
from ..beyond import generalisation_summary, pole_comparison, true_crack_fitness
from ..figure import Figure
from ..noise_study import noise_means
from ..page_store import stored
from ..plotting import COLORS, LABELS, strategy_boxes
from ..report import titled
from ..store import load_runs, table
from ..studies import EFFICIENCY_STRATEGIES, NOISE_STRATEGIES, case_specs, efficiency_specs, noise_specs
from ._shared import GA_QUICK, HNN_PAPER, HNN_QUICK, XFEM

__all__ = ["FIGURE", "compute", "efficiency_figure", "generalisation_figure", "noise_figure",
           "poles_table", "summary_table"]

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


#: The four strategies of the efficiency and noise figures.
FOUR = (*EFFICIENCY_STRATEGIES, "ga-trefftz")
#: Our name of each strategy in the page's numbers.
KEYS = {"ga-trefftz": "trefftz", "ga-hnn": "hnn", "ga-xfem": "xfem", "ga-xfem-modified": "modified"}


def _case_runs(p: SimpleNamespace, store: Path, processes: int | None) -> SimpleNamespace:
    """GA-Trefftz's long runs on the cases, and every strategy's at the equal budget (the
    long runs read at that generation, :meth:`holocrack.run.Run.truncated`)."""
    models = {"hnn": p.hnn, "xfem": p.xfem}
    limit = GAParameters(**p.case_ga).max_generations
    long_limit = GAParameters(**p.trefftz_ga).max_generations
    if long_limit < limit:
        raise ValueError(f"trefftz_ga must allow at least case_ga's {limit} generations")
    long_specs = case_specs(p.cases, {"ga-trefftz": p.seeds["ga-trefftz"]}, models, p.trefftz_ga)
    long_runs = load_runs(long_specs, store, processes)
    others = {s: n for s, n in p.seeds.items() if s != "ga-trefftz"}
    gen_specs = long_specs + case_specs(p.cases, others, models, p.case_ga)
    gen_runs = [r.truncated(limit) for r in long_runs] + load_runs(gen_specs[len(long_specs):],
                                                                   store, processes)  # fmt: skip
    gen = table(gen_specs, gen_runs).assign(case=[Path(s.data).stem for s in gen_specs])
    long = table(long_specs, long_runs).assign(case=[Path(s.data).stem for s in long_specs])
    half = {n: c.a for n, c in (random_set() | edge_cases()).items()}
    long["refined_E_over_a"] = [r.outcome["refined"]["detection_error"] / half[c]
                                for c, r in zip(long.case, long_runs)]  # fmt: skip
    return SimpleNamespace(gen=gen, long=long, limit=limit, long_limit=long_limit,
                           summary=generalisation_summary(gen, gen.case.map(half)))


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The page for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"beyond"``), runs read from (or computed into) ``store``: ``eff``, ``noise`` (tables),
    ``means`` (mean E per level), ``gen``, ``long``, ``summary`` (the cases), ``poles``
    (:func:`~holocrack.companion.beyond.pole_comparison`, a page record), ``numbers``
    and ``texts`` (glued). The efficiency and noise runs are read last: ``make figures``
    computes them on those pages meanwhile (two notebooks at once)."""
    r = _case_runs(p, store, processes)
    r.poles = stored(pole_comparison, store, {"cases": p.cases})
    models = {"hnn": p.hnn, "xfem": p.xfem}
    eff_specs = efficiency_specs(p.experiments, p.runs, models, p.ga, FOUR)
    r.eff = table(eff_specs, load_runs(eff_specs, store, processes))
    n_specs = noise_specs(p.noise_experiment, p.levels, p.noise_runs, p.generations, models,
                          (*NOISE_STRATEGIES, "ga-trefftz"))
    n_runs = load_runs(n_specs, store, processes)
    r.noise = table(n_specs, n_runs)
    r.noise["refined_E"] = [r_.outcome["refined"]["detection_error"]
                            if s.strategy == "ga-trefftz" else np.nan
                            for s, r_ in zip(n_specs, n_runs)]  # fmt: skip
    r.means = noise_means(r.noise)
    r.numbers, r.texts = _numbers(p, r)
    return r


def _efficiency_numbers(p: SimpleNamespace, eff: pd.DataFrame) -> dict[str, float]:
    med = eff.groupby(["strategy", "experiment"]).cpu_seconds.median()
    numbers = {f"{k}_cpu_exp{n}": float("nan") for k in KEYS.values() for n in (1, 2, 3)}
    numbers |= {f"trefftz_converged_exp{n}": float("nan") for n in (1, 2, 3)}
    for n in p.experiments:
        numbers |= {f"{key}_cpu_exp{n}": med[(s, n)] for s, key in KEYS.items()}
        numbers[f"trefftz_converged_exp{n}"] = eff[(eff.experiment == n)
                                                   & (eff.strategy == "ga-trefftz")].converged.mean()
    for s in ("ga-trefftz", "ga-xfem-modified"):
        g = eff[eff.strategy == s].groupby("experiment").generations.median()
        numbers |= {f"{KEYS[s]}_generations_exp{n}": g.get(n, float("nan")) for n in (1, 2, 3)}
    return numbers


def _noise_numbers(p: SimpleNamespace, r: SimpleNamespace) -> dict[str, float]:
    top, mean = max(p.levels), r.means["mean E"]
    numbers = {"noise_top": 100 * top, "noise_generations": p.generations}
    for s in ("ga-trefftz", "ga-hnn", "ga-xfem"):
        numbers |= {f"noise_top_{KEYS[s]}": mean[s].loc[top], f"noise_free_{KEYS[s]}": mean[s].loc[0.0],
                    f"noise5_{KEYS[s]}": mean[s].loc[0.05] if 0.05 in mean.index else float("nan")}
    tref = r.noise[r.noise.strategy == "ga-trefftz"]
    for m in (0.05, top):
        at = np.isclose(tref.noise, m)
        numbers[f"noise_refined_{100 * m:.0f}"] = tref[at].refined_E.mean() if at.any() else float("nan")
    return numbers


def _case_numbers(p: SimpleNamespace, r: SimpleNamespace) -> tuple[dict[str, float], dict[str, str]]:
    numbers = {f"gen_{q}_{k}": float("nan") for q in ("rate", "runs", "E", "cpu") for k in KEYS.values()}
    for s, key in KEYS.items():
        if s in r.summary.index:
            row = r.summary.loc[s]
            numbers |= {f"gen_rate_{key}": 100 * row["converged"], f"gen_runs_{key}": row["runs"],
                        f"gen_E_{key}": row["median E/a"], f"gen_cpu_{key}": row["median CPU (s)"]}
    radius = float(r.gen["ga.radius"].iloc[0])  # the termination radius / the target's a
    long = r.long
    miss = long[long.refined_E_over_a > radius]
    numbers |= {"case_max_generations": r.limit, "gen_radius": radius,
                "long_generations": r.long_limit,
                "long_rate": 100 * float(long.converged.mean()), "long_runs": len(long),
                "long_refined_within": 100 * float((long.refined_E_over_a <= radius).mean()),
                "long_cpu": float(long.cpu_seconds.median()), "long_missed_runs": len(miss),
                "long_missed_best_F": float(miss.best_fitness.min()) if len(miss) else float("nan"),
                "long_missed_true_F": true_crack_fitness(sorted(set(miss.case)))}
    random_cases = long.case.isin(list(random_set()))
    for key, rows in (("long_rate_random", random_cases), ("long_rate_edge", ~random_cases)):
        numbers[key] = 100 * float(long[rows].converged.mean()) if rows.any() else float("nan")
    texts = {"long_missed": ", ".join(sorted(set(miss.case))) if len(miss) else "none",
             "long_unmet": ", ".join(sorted(set(long.case[~long.converged]))) or "none"}
    return numbers, texts


def _pole_numbers(poles: pd.DataFrame) -> dict[str, float]:
    """Per basis: the largest F, the cases at or below the bar 1e-6 and converged, the
    median and largest degree, the median CPU milliseconds; their ratio."""
    numbers = {"pole_cases": poles.case.nunique()}
    for basis, g in poles.groupby("basis"):
        met = int(((g.F <= 1e-6) & g.converged).sum())
        numbers |= {f"{basis}_F_max": g.F.max(), f"{basis}_below_bar": met,
                    f"{basis}_degree_median": g.degree.median(), f"{basis}_degree_max": g.degree.max(),
                    f"{basis}_ms_median": g.cpu_ms.median()}  # fmt: skip
    numbers["pole_speedup"] = numbers["polynomials_ms_median"] / numbers["poles_ms_median"]
    return numbers


def poles_table(r: SimpleNamespace):
    """Degree, F and CPU per shipped case, with the polynomials alone and with the poles."""
    wide = r.poles.pivot(index="case", columns="basis", values=["degree", "F", "cpu_ms"])
    wide = wide.reindex(r.poles.case.unique())
    wide.columns = [f"{q} ({b})" for q, b in wide.columns]
    styled = wide.style.format({c: "{:.1e}" if c.startswith("F") else "{:.1f}" if c.startswith("cpu")
                                else "{:.0f}" for c in wide.columns})  # fmt: skip
    return titled(styled, "The Trefftz model on the shipped cases, with the polynomials alone and "
                          "with the lightning poles (GA-Trefftz's): the degree it takes, F against "
                          "the reference FE, CPU ms of one evaluation (strains at the sensors)")


def _numbers(p: SimpleNamespace, r: SimpleNamespace) -> tuple[dict[str, float], dict[str, str]]:
    case_numbers, texts = _case_numbers(p, r)
    par = resolve("ga-trefftz").defaults
    numbers = {**_efficiency_numbers(p, r.eff), **_noise_numbers(p, r), **case_numbers,
               **_pole_numbers(r.poles),
               "hnn_seeds": p.seeds.get("ga-hnn", 0), "trefftz_seeds": p.seeds.get("ga-trefftz", 0),
               "xfem_seeds": p.seeds.get("ga-xfem", 0), "restart_window": par.restart,
               "restart_tol": 100 * search.RESTART_TOL, "n_initial": par.n_initial,
               "screen_size": search.SCREEN * par.n_initial, "fresh_polished": search.FRESH_POLISHED}
    return numbers, texts


def _without_ga(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` without its GA-parameter columns (the figure's CSV)."""
    return df.drop(columns=[c for c in df if c.startswith("ga.")])


def efficiency_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """CPU time and generations per experiment, one box per strategy; the CSV's table."""
    fig, axes = plt.subplots(1, 2, figsize=(7.4, 3.0))
    for k_ax, (ax, column, label) in enumerate(zip(axes, ("cpu_seconds", "generations"),
                                                   ("CPU time (s)", "generations"))):  # fmt: skip
        strategy_boxes(ax, r.eff, column, FOUR, p.experiments)
        ax.set_xticks(range(len(p.experiments)), [experiment(n).name for n in p.experiments])
        ax.set(xlabel="experiment", ylabel=label)
        ax.set_title(f"({'ab'[k_ax]}) {label.split(' (')[0]}", loc="left", fontsize=9)
    axes[0].set_yscale("log")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    fig.tight_layout()
    return fig, _without_ga(r.eff)


def noise_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The mean detection error against the noise level, one line per strategy."""
    fig, ax = plt.subplots(figsize=(4.6, 3.0))
    for s in r.means["mean E"].columns:
        ax.plot(100 * r.means.index, r.means["mean E"][s], "o-", color=COLORS[s], label=LABELS[s])
    ax.set(xlabel="noise level m (%)", ylabel=f"mean E after {p.generations} generations (L)",
           yscale="log")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, r.means.reset_index()


def generalisation_figure(r: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The converged fraction per case and strategy."""
    rate = r.gen.pivot_table(index="case", columns="strategy", values="converged",
                             aggfunc="mean", sort=False)  # fmt: skip
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    im = ax.imshow(rate.T.to_numpy(dtype=float), vmin=0, vmax=1, cmap="Greens", aspect="auto")
    ax.set_xticks(range(len(rate.index)), rate.index, rotation=70, fontsize=7)
    ax.set_yticks(range(len(rate.columns)), [LABELS[s] for s in rate.columns], fontsize=8)
    fig.colorbar(im, ax=ax, label="converged fraction")
    fig.tight_layout()
    return fig, _without_ga(r.gen)


def summary_table(r: SimpleNamespace):
    """The generalisation study per strategy, styled for the page."""
    styled = r.summary.rename(index=LABELS).style.format(
        {"converged": "{:.0%}", "median E/a": "{:.3f}", "largest E/a": "{:.3f}",
         "median CPU (s)": "{:.1f}", "median generations": "{:.0f}"}).set_table_styles(
        [{"selector": "td, th", "props": [("padding", "0.1em 0.4em")]}])
    return titled(styled, "The generalisation study per strategy (E/a: the detection error of "
                          "the search's best crack over the target's half length)")
