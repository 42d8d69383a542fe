"""The companion's figures: profiles, study definitions, the run store, one plotting style.

Every result figure of the paper is drawn by one notebook in ``notebooks/`` (executed by
papermill, published by the jupyter-book in ``book/``). What more than one notebook needs
lives here:

* :data:`PAPER` and :data:`QUICK`: each figure's parameters at the paper's scale and at a
  small scale for the tests (well under a minute per notebook); :func:`settings` resolves a
  notebook's parameter cell against a profile;
* the study definitions (:func:`epoch_specs`, :func:`efficiency_specs`, :func:`noise_specs`,
  :func:`single_spec`): which :class:`~holocrack.study.RunSpec` each figure needs;
* the run store (:func:`store_dir`, :func:`load_runs`, :func:`table`): the resumable
  :func:`~holocrack.study.run_study` directory, one JSON per run, read into DataFrames;
* the style (:func:`style`, :data:`COLORS`, :func:`draw_plate`, :func:`draw_crack`) and the
  outputs (:func:`save`: PNG + PDF + CSV; :func:`report`: the numbers the book quotes);
* :func:`execute` and ``python -m holocrack.figures``: run the notebooks with papermill
  (what ``make figures`` calls).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd

from .problem import Crack, Problem
from .search import Run
from .study import RunSpec, outcomes, run_study

__all__ = [
    "COLORS",
    "LABELS",
    "NOTEBOOKS",
    "PAPER",
    "PAPER_NUMBERS",
    "QUICK",
    "ROOT",
    "draw_crack",
    "draw_plate",
    "efficiency_specs",
    "epoch_specs",
    "execute",
    "figures_dir",
    "load_runs",
    "long_range",
    "main",
    "noise_specs",
    "notebook_parameters",
    "report",
    "save",
    "settings",
    "single_spec",
    "store_dir",
    "style",
    "table",
]

#: The repository root (the folder holding ``holocrack/``, ``notebooks/``, ``book/``).
ROOT = Path(__file__).resolve().parents[1]

#: The notebooks, in the book's order (``notebooks/<name>.ipynb``).
NOTEBOOKS = (
    "experiments",
    "accuracy",
    "epochs",
    "fitness",
    "snapshots",
    "efficiency",
    "noise",
    "differences",
)

#: One colour per strategy, and the paper's colours of fig. pop_snapshots.
COLORS = {
    "ga-hnn": "#0072b2",
    "ga-xfem": "#d55e00",
    "ga-xfem-modified": "#e69f00",
    "target": "#7fc8f8",
    "fittest": "#f2b705",
    "population": "#9a9a9a",
    "sensor": "#d62728",
}
#: Display names of the strategies.
LABELS = {"ga-hnn": "GA-HNN", "ga-xfem": "GA-XFEM", "ga-xfem-modified": "GA-XFEM (modified)"}

_HNN_PAPER = {"kernel": "c"}
_HNN_QUICK = {"epochs": 20, "n_boundary": 100}
_XFEM = {"mesh_size": 0.06}

#: Each figure's parameters at the paper's scale (the notebooks' parameter-cell defaults).
PAPER: dict[str, dict[str, Any]] = {
    "experiments": {"experiments": [1, 2, 3]},
    "accuracy": {"experiments": [1, 2, 3], "mesh_size": 0.06, "hnn": {}, "seed": 0},
    "epochs": {
        "experiment": 1,
        "epochs": [25, 50, 100, 150, 200, 300, 400],
        "runs": 5,
        "hnn": _HNN_PAPER,
        "ga": {"long_only": True, "max_generations": 100},
    },
    "fitness": {"experiment": 1, "seed": 0, "hnn": _HNN_PAPER, "xfem": _XFEM, "ga": {}},
    "snapshots": {
        "experiment": 1,
        "seed": 0,
        "generations": [0, 1, 5, 20],
        "hnn": _HNN_PAPER,
        "ga": {},
    },
    "efficiency": {
        "experiments": [1, 2, 3],
        "runs": 5,
        "hnn": _HNN_PAPER,
        "xfem": _XFEM,
        "ga": {},
    },
    "noise": {
        "experiment": 2,
        "levels": [0.0, 0.05, 0.10, 0.15],
        "runs": 10,
        "generations": 50,
        "hnn": _HNN_PAPER,
        "xfem": _XFEM,
    },
    "differences": {},
}

#: The small profile: what replaces a paper value that the reader left at its default.
_GA_QUICK = {"max_generations": 6, "f_switch": 0.05}
QUICK: dict[str, dict[str, Any]] = {
    "experiments": {},
    "accuracy": {"hnn": {"epochs": 50}},
    "epochs": {"epochs": [10, 30], "runs": 1, "hnn": _HNN_QUICK, "ga": {**_GA_QUICK, "long_only": True}},
    "fitness": {"hnn": _HNN_QUICK, "ga": _GA_QUICK},
    "snapshots": {"hnn": _HNN_QUICK, "ga": _GA_QUICK},
    "efficiency": {"runs": 1, "hnn": _HNN_QUICK, "ga": _GA_QUICK},
    "noise": {"levels": [0.0, 0.15], "runs": 1, "generations": 3, "hnn": _HNN_QUICK},
    "differences": {},
}

#: The paper's numbers that the book compares with ours (name: (value, unit, where)).
PAPER_NUMBERS: dict[str, tuple[float, str, str]] = {
    "optimal_epochs": (200, "epochs", "sec. convergence, fig. impact_n_epochs"),
    "min_converging_epochs": (50, "epochs", "no convergence below 50 epochs"),
    "xfem_stagnation_generation": (15, "generation", "fig. fitness_vs_n_gen"),
    "hnn_median_cpu_exp1": (527, "s", "fig. box_plot_computation_time"),
    "hnn_median_cpu_exp3": (1339, "s", "fig. box_plot_computation_time"),
    "xfem_over_hnn_cpu_exp1": (23, "x", "fig. box_plot_computation_time"),
    "xfem_over_hnn_cpu_exp3": (7, "x", "fig. box_plot_computation_time"),
    "noise15_hnn_increase": (210, "%", "fig. noise_sensitivity"),
    "noise15_xfem_increase": (270, "%", "fig. noise_sensitivity"),
}


def settings(figure: str, profile: str = "paper", **given: Any) -> SimpleNamespace:
    """A notebook's parameters resolved against ``profile`` (``"paper"`` or ``"quick"``).

    ``given`` are the values of the notebook's parameter cell, whose defaults are
    :data:`PAPER` ``[figure]``. At the quick profile a value still equal to its paper default
    is replaced by the quick one; a value the reader changed is kept at every profile.
    """
    if figure not in PAPER:
        raise ValueError(f"figure must be one of {tuple(PAPER)}, got {figure!r}")
    if profile not in ("paper", "quick"):
        raise ValueError(f"profile must be 'paper' or 'quick', got {profile!r}")
    paper = PAPER[figure]
    unknown = sorted(set(given) - set(paper))
    if unknown:
        raise ValueError(f"{figure}: unknown parameters {unknown}; known: {sorted(paper)}")
    out = {k: given.get(k, v) for k, v in paper.items()}
    if profile == "quick":
        for k, v in QUICK[figure].items():
            if out[k] == paper[k]:
                out[k] = v
    return SimpleNamespace(**out)


def store_dir(profile: str, store: str | Path | None = None) -> Path:
    """The run store: ``store`` when given, else ``results/<profile>`` (committed for paper)."""
    return Path(store) if store is not None else ROOT / "results" / profile


def figures_dir(profile: str, out: str | Path | None = None) -> Path:
    """The figures folder: ``out`` when given, else ``figures/<profile>`` (created)."""
    path = Path(out) if out is not None else ROOT / "figures" / profile
    path.mkdir(parents=True, exist_ok=True)
    return path


# -- study definitions -------------------------------------------------------------------------


def single_spec(
    strategy: str, experiment: int, seed: int, model: dict, ga: dict, noise: float = 0.0
) -> RunSpec:
    """One run: ``strategy`` on ``experiment`` at ``seed``, model options and GA overrides."""
    return RunSpec(strategy=strategy, seed=int(seed), experiment=int(experiment),
                   noise=float(noise), ga=dict(ga), model=dict(model))


def epoch_specs(
    experiment: int, epochs: Sequence[int], runs: int, hnn: dict, ga: dict
) -> list[RunSpec]:
    """Fig. impact_n_epochs: GA-HNN runs at each fresh-training epoch count.

    Seeds ``0 .. runs-1`` at every epoch value, so each value sees the same ``runs``
    initial populations (the population is drawn from the seed alone).
    """
    return [
        single_spec("ga-hnn", experiment, s, {**hnn, "epochs": int(e)}, ga)
        for e in epochs for s in range(runs)
    ]


def efficiency_specs(
    experiments: Sequence[int], runs: int, hnn: dict, xfem: dict, ga: dict
) -> list[RunSpec]:
    """Figs. box_plot_computation_time and box_plot_num_generations: three strategies,
    ``runs`` seeds per experiment, the same seeds (initial populations) for every strategy."""
    return [
        single_spec(strategy, n, s, hnn if strategy == "ga-hnn" else xfem, ga)
        for n in experiments
        for strategy in ("ga-hnn", "ga-xfem", "ga-xfem-modified")
        for s in range(runs)
    ]


def noise_specs(
    experiment: int, levels: Sequence[float], runs: int, generations: int, hnn: dict, xfem: dict
) -> list[RunSpec]:
    """Fig. noise_sensitivity: GA-HNN and GA-XFEM for a fixed number of generations
    (the radius criterion off), ``runs`` seeds per noise level ``m``."""
    ga = {"radius": None, "max_generations": int(generations)}
    return [
        single_spec(strategy, experiment, s, hnn if strategy == "ga-hnn" else xfem, ga, m)
        for strategy in ("ga-hnn", "ga-xfem")
        for m in levels
        for s in range(runs)
    ]


# -- the run store -----------------------------------------------------------------------------


def load_runs(specs: Sequence[RunSpec], store: Path, processes: int | None = None) -> list[Run]:
    """The runs of ``specs``: read from ``store``, the missing ones computed (and saved).

    Prints how many runs are stored and how many are computed, so a long ``make figures``
    shows its progress (the study's bar goes to stderr).
    """
    store = Path(store)
    before = {p.name for p in store.glob("*.json")} if store.is_dir() else set()
    t0 = time.perf_counter()
    runs = run_study(specs, store, processes=processes)
    new = {p.name for p in store.glob("*.json")} - before
    print(f"{len(specs)} runs: {len(specs) - len(new)} from the store {store.name}/, "
          f"{len(new)} computed in {time.perf_counter() - t0:.0f} s", flush=True)
    return runs


def long_range(run: Run) -> tuple[int, float, bool]:
    """``(generations, CPU seconds, switched)`` of the long-range search of ``run``.

    The long range ends with the last ``long`` generation; a run that never switched to the
    short range (converged or stopped in the long range) is long range throughout.
    """
    g = run.generations
    last = g[g["phase"] == "long"].iloc[-1]
    switched = run.outcome["switch_generation"] is not None
    return int(last["generation"]), float(last["cpu_seconds"]), switched


def table(specs: Sequence[RunSpec], runs: Sequence[Run]) -> pd.DataFrame:
    """One row per run: the spec (experiment, strategy, seed, noise, epochs) and outcome."""
    frame = outcomes(runs)
    frame.insert(0, "experiment", [s.experiment for s in specs])
    frame["epochs"] = [s.model.get("epochs", 200) if s.strategy == "ga-hnn" else np.nan
                       for s in specs]
    lr = [long_range(r) for r in runs]
    frame["long_generations"] = [x[0] for x in lr]
    frame["long_cpu_seconds"] = [x[1] for x in lr]
    frame["switched"] = [x[2] for x in lr]
    return frame


# -- style and outputs -------------------------------------------------------------------------


def style() -> None:
    """The one plotting style of every figure (matplotlib rcParams)."""
    import matplotlib as mpl

    mpl.rcParams.update({
        "figure.dpi": 110,
        "savefig.dpi": 200,
        "savefig.bbox": "tight",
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
    L, s = problem.plate.L, problem.search
    ax.plot([-L, L, L, -L, -L], [-L, -L, L, L, -L], "k-", lw=1.2, zorder=1)
    if search:
        ax.plot([s.x_min, s.x_max, s.x_max, s.x_min, s.x_min],
                [s.y_min, s.y_min, s.y_max, s.y_max, s.y_min], "--", color=COLORS["sensor"],
                lw=0.9, zorder=1)
    if sensors:
        z = problem.sensors.z
        ax.plot(z.real, z.imag, "x", color=COLORS["sensor"], ms=6, mew=1.5, zorder=4)
    ax.set_aspect("equal")
    ax.set_xlim(-1.08 * L, 1.08 * L)
    ax.set_ylim(-1.08 * L, 1.08 * L)
    ax.grid(False)
    for spine in ax.spines.values():
        spine.set_visible(False)


def draw_crack(ax, crack: Crack | Sequence[float], color: str, lw: float = 2.0,
               zorder: int = 3, **kw: Any) -> None:
    """A crack (a :class:`Crack` or the genes ``x+, y+, x-, y-``) as a segment."""
    c = crack if isinstance(crack, Crack) else Crack.from_array(crack)
    ax.plot([c.tip_plus.real, c.tip_minus.real], [c.tip_plus.imag, c.tip_minus.imag], "-",
            color=color, lw=lw, solid_capstyle="round", zorder=zorder, **kw)


def save(fig, name: str, out: Path, data: pd.DataFrame | None = None) -> None:
    """Write ``<out>/<name>.png`` and ``.pdf`` (and ``.csv``, the data behind the figure)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png")
    fig.savefig(out / f"{name}.pdf")
    if data is not None:
        data.to_csv(out / f"{name}.csv", index=False)


def report(name: str, numbers: dict[str, float], out: Path) -> pd.DataFrame:
    """Print the numbers the book quotes, write them to ``<out>/<name>_numbers.json``.

    Returns them as a table beside the paper's value where :data:`PAPER_NUMBERS` has one.
    """
    clean = {k: (float(v) if v is not None else math.nan) for k, v in numbers.items()}
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / f"{name}_numbers.json").write_text(json.dumps(clean, indent=1) + "\n")
    for k, v in clean.items():
        print(f"{k} = {v:.6g}")
    rows = []
    for k, v in clean.items():
        paper = PAPER_NUMBERS.get(k)
        rows.append({"quantity": k, "ours": v,
                     "paper": paper[0] if paper else math.nan,
                     "unit": paper[1] if paper else ""})
    return pd.DataFrame(rows).set_index("quantity")


# -- executing the notebooks -------------------------------------------------------------------


def notebook_parameters(name: str) -> dict[str, str]:
    """The parameters of ``notebooks/<name>.ipynb``: name to its default (source text)."""
    import papermill

    found = papermill.inspect_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"))
    return {k: v["default"] for k, v in found.items()}


def execute(name: str, out_dir: Path, parameters: dict[str, Any], log: bool = True) -> Path:
    """Execute ``notebooks/<name>.ipynb`` with papermill into ``<out_dir>/<name>.ipynb``.

    The kernel is ``python3`` (the venv's), the working directory ``notebooks/``; the
    parameter cell papermill injects is folded in the book like every code cell. A parameter
    the notebook does not declare is an error.
    """
    import nbformat
    import papermill

    unknown = sorted(set(parameters) - set(notebook_parameters(name)))
    if unknown:
        raise ValueError(f"notebook {name} has no parameters {unknown}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.ipynb"
    papermill.execute_notebook(
        str(ROOT / "notebooks" / f"{name}.ipynb"), str(target), parameters=parameters,
        kernel_name="python3", cwd=str(ROOT / "notebooks"), progress_bar=False,
        log_output=log, stdout_file=None,
    )
    nb = nbformat.read(target, as_version=4)
    for cell in nb.cells:
        tags = cell.metadata.setdefault("tags", [])
        if "injected-parameters" in tags and "hide-input" not in tags:
            tags.append("hide-input")
    nbformat.write(nb, target)
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m holocrack.figures``: execute the notebooks (``make figures``)."""
    parser = argparse.ArgumentParser(prog="python -m holocrack.figures",
                                     description="Execute the figure notebooks with papermill.")
    parser.add_argument("--profile", choices=("paper", "quick"), default="paper")
    parser.add_argument("--out", default=str(ROOT / "book" / "results"),
                        help="where the executed notebooks go (the book reads book/results)")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the profile's run store first: recompute every run")
    parser.add_argument("--only", nargs="+", choices=NOTEBOOKS, help="these notebooks only")
    parser.add_argument("--processes", type=int, default=None, help="study worker processes")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="    %(message)s")  # the notebooks' output
    store = store_dir(args.profile)
    if args.fresh and store.is_dir():
        print(f"FRESH: removing the run store {store}", flush=True)
        shutil.rmtree(store)
    names = args.only or NOTEBOOKS
    t0 = time.perf_counter()
    for i, name in enumerate(names, 1):
        t = time.perf_counter()
        print(f"[{i}/{len(names)}] {name} (profile {args.profile})", flush=True)
        params: dict[str, Any] = {"profile": args.profile}
        if args.processes is not None and "processes" in notebook_parameters(name):
            params["processes"] = args.processes
        execute(name, Path(args.out), params)
        print(f"[{i}/{len(names)}] {name} done in {time.perf_counter() - t:.0f} s", flush=True)
    print(f"{len(names)} notebooks in {time.perf_counter() - t0:.0f} s; figures in "
          f"{figures_dir(args.profile)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
