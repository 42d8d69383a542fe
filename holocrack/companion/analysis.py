"""Each figure's science: what a notebook computes from its runs, one function a step.

The notebooks call these and plot; the numbers they return are what the book quotes
(glued by :func:`holocrack.companion.report.publish`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiments import data_path, experiment
from ..models import make_model
from ..objective import fitness
from ..run import Run
from .verdicts import (
    LEVEL,
    clopper_pearson,
    order,
)

__all__ = [
    "accuracy",
    "accuracy_numbers",
    "efficiency_orders",
    "experiment_numbers",
    "sensor_table",
    "efficiency_medians",
    "efficiency_numbers",
    "epoch_means",
    "epoch_numbers",
    "fitness_numbers",
    "refill_generations",
    "reported_numbers",
    "snapshot_generations",
    "snapshot_numbers",
    "fall_after",
    "stagnation",
    "tip_distance",
]

_TIPS = ("tip_plus", "tip_minus")


def _reference_field(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The reference FE strain field of experiment ``n`` on its grid: ``X, Y, z, strains``
    (one row ``(eps_xx, eps_yy, gamma_xy)`` a grid point, NaN inside the crack's cells)."""
    grid = np.load(Path(str(data_path(n, "json"))).with_name(f"experiment{n}_field.npz"))
    X, Y = np.meshgrid(grid["x"], grid["y"])
    return X, Y, (X + 1j * Y).ravel(), grid["strains"].reshape(3, -1).T.astype(float)


def _model_field(name: str, model, crack, states, z: np.ndarray) -> np.ndarray:
    """The strains ``(eps_xx, eps_yy, gamma_xy)`` of an evaluated model at ``z``."""
    if name == "XFEM":
        return model.solve(crack).fields(z)[1]
    f = model.fields([crack], states, z)
    return np.stack([f["eps_xx"][0], f["eps_yy"][0], f["gamma_xy"][0]], axis=-1)


def accuracy(n: int, mesh_size: float, hnn: dict, seed: int) -> tuple[list[dict], dict]:
    """The three models of experiment ``n`` at its true crack against the reference FE.

    Returns one row a model (``F`` at the sensors, its square root: the relative strain
    error, the relative strain error over the plate outside ``0.05L`` of the tips, the SIFs,
    the CPU seconds of the evaluation) and the maps of ``eps_yy`` and of each model's
    absolute error for the figure.
    """
    exp = experiment(n)
    prob, crack = exp.problem, exp.crack
    ref = json.loads(Path(str(data_path(n, "json"))).read_text())
    X, Y, z, eps_ref = _reference_field(n)
    keep = np.isfinite(eps_ref).all(axis=1)
    far = keep & (crack.distance(z) > 0.05 * prob.plate.L)  # outside the tip singularities
    sif = [[ref["sif"][t]["K_I"], ref["sif"][t]["K_II"]] for t in _TIPS]
    rows = [{"experiment": n, "model": "reference FE", "F": 0.0, "sensor_error": 0.0,
             "field_error": 0.0, "K_I+": sif[0][0], "K_II+": sif[0][1], "K_I-": sif[1][0],
             "K_II-": sif[1][1], "cpu_seconds": math.nan}]
    maps = {"reference": eps_ref[:, 1].reshape(X.shape), "X": X, "Y": Y}
    models = {"XFEM": make_model("xfem", prob, mesh_size=mesh_size), "HNN": make_model("hnn", prob, **hnn)}
    import torch  # loaded with the HNN (make_model): the companion imports it only where one is trained

    torch.set_num_threads(1)  # one CPU thread, as every timing of the paper
    for name, model in models.items():
        c0 = time.process_time()
        resp = model.evaluate([crack], seed=seed)
        cpu = time.process_time() - c0
        field = np.full_like(eps_ref, np.nan)
        field[keep] = _model_field(name, model, crack, resp.states, z[keep])
        err = field - eps_ref
        F = float(fitness(resp.strains[0], prob.sensors.strains))
        rows.append({"experiment": n, "model": name, "F": F, "sensor_error": math.sqrt(F),
                     "field_error": float(np.linalg.norm(err[far]) / np.linalg.norm(eps_ref[far])),
                     "K_I+": resp.sif[0, 0, 0], "K_II+": resp.sif[0, 0, 1],
                     "K_I-": resp.sif[0, 1, 0], "K_II-": resp.sif[0, 1, 1], "cpu_seconds": cpu})
        maps[name] = np.abs(err[:, 1]).reshape(X.shape)
    return rows, maps


def accuracy_numbers(acc: pd.DataFrame) -> dict[str, float]:
    """Per experiment: ``F`` and the relative strain errors at the sensors (``sqrt F``) and
    over the plate of both models, their HNN/XFEM ratios and the ``K_I`` errors (%)."""
    numbers: dict[str, float] = {}
    for n in sorted(acc.experiment.unique()):
        a = acc[acc.experiment == n].set_index("model")
        for name in ("XFEM", "HNN"):
            short = name.lower()
            numbers[f"F_{short}_exp{n}"] = a.loc[name, "F"]
            numbers[f"sensor_error_{short}_exp{n}"] = a.loc[name, "sensor_error"]
            numbers[f"field_error_{short}_exp{n}"] = a.loc[name, "field_error"]
            numbers[f"KI_error_percent_{short}_exp{n}"] = \
                100.0 * (a.loc[name, "K_I+"] / a.loc["reference FE", "K_I+"] - 1.0)
        numbers[f"hnn_over_xfem_F_exp{n}"] = a.loc["HNN", "F"] / a.loc["XFEM", "F"]
        numbers[f"hnn_over_xfem_sensor_error_exp{n}"] = \
            a.loc["HNN", "sensor_error"] / a.loc["XFEM", "sensor_error"]
        numbers[f"hnn_over_xfem_field_error_exp{n}"] = \
            a.loc["HNN", "field_error"] / a.loc["XFEM", "field_error"]
    return numbers


def epoch_means(df: pd.DataFrame) -> pd.DataFrame:
    """Per epoch value: how many runs reached the switch, and the mean long-range CPU time
    and generations of those runs only (NaN where none did); the others are shown apart."""
    reached = df[df.reached]
    means = reached.groupby("epochs").agg(cpu=("long_cpu_seconds", "mean"),
                                          generations=("long_generations", "mean"))
    counts = df.groupby("epochs").agg(runs=("reached", "size"), reached=("reached", "sum"))
    return counts.join(means).reset_index()


def epoch_numbers(mean: pd.DataFrame) -> dict[str, float]:
    """The optimum (least mean long-range CPU time where every run reached the switch), the
    smallest epoch value where every run did, the smallest where any did, and the mean
    CPU seconds at the optimum and at the largest epoch value below it."""
    every = mean[mean.reached == mean.runs]
    some = mean[mean.reached > 0]
    optimal = every.epochs[every.cpu.idxmin()] if len(every) else math.nan
    below = some[some.epochs < optimal]
    return {
        "optimal_epochs": optimal,
        "min_converging_epochs": every.epochs.min() if len(every) else math.nan,
        "min_any_converging_epochs": some.epochs.min() if len(some) else math.nan,
        "cpu_at_optimum": every.cpu.min() if len(every) else math.nan,
        "epochs_below_optimum": below.epochs.max() if len(below) else math.nan,
        "cpu_below_optimum": below.cpu.iloc[-1] if len(below) else math.nan,
        "reached_below_optimum": below.reached.iloc[-1] if len(below) else math.nan,
        "runs_per_epoch": mean.runs.max(),
    }


def stagnation(g: pd.DataFrame, stop: str | None = None) -> int:
    """The generation from which the best fitness stays within a factor 2 of its value at the
    end of the search: the first generation at most twice that value.

    A run that met the termination radius (``stop == "radius"``) ends on the generation of
    the crack that met it, and that crack's own step says nothing about a stagnating
    search: the end is then the generation before it (else every run that ends on a large
    step would "refine until its last generation").
    """
    best = g.best_fitness.to_numpy()
    gens = g.generation.to_numpy()
    if stop == "radius" and len(best) > 1:
        best, gens = best[:-1], gens[:-1]
    return int(gens[best <= 2.0 * best[-1]][0])


def fall_after(g: pd.DataFrame, generation: int, stop: str | None = None) -> float:
    """How many times the best fitness still falls after ``generation``, to the end of the
    search as :func:`stagnation` takes it (the generation before a radius hit)."""
    best = g.set_index("generation").best_fitness
    end = best.iloc[-2] if stop == "radius" and len(best) > 1 else best.iloc[-1]
    return float(best.loc[min(generation, best.index.max())] / end)


def _fitness_before(run: Run, generation: int | None) -> float:
    """The best fitness of the generation before ``generation`` (NaN for ``None``)."""
    if generation is None:
        return math.nan
    g = run.generations.set_index("generation")
    return float(g.best_fitness[generation - 1])


def fitness_numbers(run_hnn: Run, run_xfem: Run, xfem_runs: Sequence[Run] = (),
                    paper_generation: int = 15, near: int = 5) -> dict[str, float]:
    """Generations, switch and final fitness of the two runs of Fig. 6, where GA-XFEM's
    best fitness stagnates (:func:`stagnation`), how far it still falls after the paper's
    stagnation generation (:func:`fall_after`), its last generation with a lower best
    fitness before the end, and the stagnation generations of ``xfem_runs`` (the same
    experiment's GA-XFEM runs at other seeds: smallest, median, largest, how many, how many
    within ``near`` generations of ``paper_generation``)."""
    o_h, o_x = run_hnn.outcome, run_xfem.outcome
    g = run_xfem.generations
    end = g.iloc[:-1] if o_x["stop"] == "radius" and len(g) > 1 else g
    improved = end.generation[end.best_fitness.diff() < 0]
    seeds = [stagnation(r.generations, r.outcome["stop"]) for r in xfem_runs]
    return {
        "xfem_fall_after_paper": fall_after(g, paper_generation, o_x["stop"]),
        "xfem_last_improvement": int(improved.iloc[-1]) if len(improved) else 0,
        "xfem_seeds": len(seeds),
        "xfem_seeds_stagnation_min": min(seeds) if seeds else math.nan,
        "xfem_seeds_stagnation_median": float(np.median(seeds)) if seeds else math.nan,
        "xfem_seeds_stagnation_max": max(seeds) if seeds else math.nan,
        "xfem_seeds_near_paper": sum(abs(s - paper_generation) <= near for s in seeds),
        "near_paper": near,
        "paper_stagnation_generation": paper_generation,
        "hnn_generations": o_h["generations"],
        "hnn_switch_generation": o_h["switch_generation"],
        "hnn_switch_fitness": _fitness_before(run_hnn, o_h["switch_generation"]),
        "hnn_final_fitness": o_h["best_fitness"],
        "hnn_switch_over_final": _fitness_before(run_hnn, o_h["switch_generation"])
        / o_h["best_fitness"],
        "xfem_generations": o_x["generations"],
        "xfem_final_fitness": o_x["best_fitness"],
        "xfem_stagnation_generation": stagnation(g, o_x["stop"]),
    }


def snapshot_generations(pop: pd.DataFrame, wanted: list[int]) -> list[int]:
    """The generations to draw: those of ``wanted`` the run reached and its last two."""
    last = int(pop.generation.max())
    return sorted({g for g in wanted if g <= last} | {max(last - 1, 0), last})


def refill_generations(pop: pd.DataFrame) -> list[int]:
    """The generations whose population is larger than the previous one (the refills)."""
    size = pop.groupby("generation").size()
    return [int(g) for g in size.index[1:] if size[g] > size[g - 1]]


def snapshot_numbers(run: Run) -> dict[str, float]:
    """The last generation, the switch, the first refill and the final detection error."""
    refills = refill_generations(run.population)
    return {
        "last_generation": int(run.population.generation.max()),
        "switch_generation": run.outcome["switch_generation"],
        "first_refill_generation": refills[0] if refills else math.nan,
        "detection_error": run.outcome["detection_error"],
    }


def efficiency_medians(df: pd.DataFrame) -> pd.DataFrame:
    """Median CPU seconds and generations and the converged fraction per experiment and
    strategy (columns ``(quantity, strategy)``)."""
    return df.groupby(["experiment", "strategy"]).agg(
        cpu=("cpu_seconds", "median"), generations=("generations", "median"),
        converged=("converged", "mean")).unstack("strategy")


def efficiency_numbers(med: pd.DataFrame, strategies: tuple[str, ...]) -> dict[str, float]:
    """Per experiment: each strategy's median CPU time and generations, every strategy's
    CPU time over GA-HNN's, and the fraction of converged runs."""
    short = {s: s.removeprefix("ga-").replace("xfem-modified", "modified") for s in strategies}
    numbers: dict[str, float] = {}
    for n in med.index:
        m = med.loc[n]
        for s in strategies:
            numbers[f"{short[s]}_median_cpu_exp{n}"] = m["cpu", s]
            numbers[f"{short[s]}_median_generations_exp{n}"] = m["generations", s]
            if s != "ga-hnn":
                numbers[f"{short[s]}_over_hnn_cpu_exp{n}"] = m["cpu", s] / m["cpu", "ga-hnn"]
    numbers["converged_fraction"] = float(med["converged"].to_numpy().mean())
    return numbers


def tip_distance(row, crack) -> float:
    """The larger distance of a reported crack's two tips (``row``: ``x_plus, y_plus,
    x_minus, y_minus``) to ``crack``'s, the smaller over the two tip orders."""
    f = (complex(row.x_plus, row.y_plus), complex(row.x_minus, row.y_minus))
    t = (crack.tip_plus, crack.tip_minus)
    return float(min(max(abs(t[0] - f[0]), abs(t[1] - f[1])),
                     max(abs(t[0] - f[1]), abs(t[1] - f[0]))))


def reported_numbers(df: pd.DataFrame, strategies: Sequence[str]) -> dict[str, float]:
    """Where the crack each run reports lies: its fittest crack, what a user without a
    target gets, against the termination radius (``ga.radius`` times the target's half
    length). A run stops when *some* crack of its population meets the radius, which need
    not be the fittest.

    Per strategy (short name ``s``): ``s_converged_runs`` of its runs met the radius, and
    ``s_reported_within`` of ``s_reported_runs`` runs
    report a crack with both tips within the radius, with the Clopper-Pearson interval
    ``s_reported_low``, ``s_reported_high`` (fractions); per experiment ``n`` the same count
    (``s_reported_within_exp<n>``, ``s_reported_runs_exp<n>``) and the smallest and largest
    farther-tip distance of the reported cracks (``s_reported_dmin_exp<n>``,
    ``s_reported_dmax_exp<n>``, in ``L``); ``reported_radius`` the radius over ``a``,
    ``reported_level`` the intervals' probability (%).
    """
    d = df.assign(distance=[tip_distance(r, experiment(r.experiment).crack)
                            for r in df.itertuples()])
    d["limit"] = d["ga.radius"] * [experiment(n).crack.a for n in d.experiment]
    d["within"] = d.distance <= d.limit
    numbers: dict[str, float] = {"reported_radius": float(d["ga.radius"].iloc[0]),
                                 "reported_level": 100 * LEVEL}
    for s in strategies:
        short = s.removeprefix("ga-").replace("xfem-modified", "modified")
        g = d[d.strategy == s]
        k, n = int(g.within.sum()), len(g)
        low, high = clopper_pearson(k, n)
        numbers |= {f"{short}_converged_runs": int(g.converged.sum()),
                    f"{short}_reported_within": k, f"{short}_reported_runs": n,
                    f"{short}_reported_low": low, f"{short}_reported_high": high}
        for e, h in g.groupby("experiment"):
            numbers |= {f"{short}_reported_within_exp{e}": int(h.within.sum()),
                        f"{short}_reported_runs_exp{e}": len(h),
                        f"{short}_reported_dmin_exp{e}": float(h.distance.min()),
                        f"{short}_reported_dmax_exp{e}": float(h.distance.max())}
    return numbers


def unconverged_text(df: pd.DataFrame, labels: dict[str, str]) -> str:
    """Which runs of a :func:`~.store.table` did not converge, in words: ``"every one of the
    45 runs converges"`` or ``"all but 1 of the 45 runs converge (not: GA-XFEM on experiment
    III, seed 2, stopped at 300 generations)"``."""
    bad = df[~df.converged.astype(bool)]
    if bad.empty:
        return f"every one of the {len(df)} runs converges"
    which = "; ".join(f"{labels[r.strategy]} on experiment {experiment(r.experiment).name}, "
                      f"seed {r.seed}, stopped at {r.generations} generations"
                      for r in bad.itertuples())
    return f"all but {len(bad)} of the {len(df)} runs converge (not: {which})"


def experiment_numbers(experiments: list[int]) -> dict[str, float]:
    """The sensors of each experiment and the geometry of experiment III's crack (when
    drawn): half length over L, angle (degrees), centre offset ``d / L``."""
    numbers: dict[str, float] = {f"sensors_exp{n}": experiment(n).problem.sensors.n
                                 for n in experiments}
    first = experiment(experiments[0])
    numbers["a_over_L"] = first.crack.a / first.problem.plate.L
    if 3 in experiments:
        c3 = experiment(3).crack
        numbers["angle_exp3"] = math.degrees(c3.alpha)
        numbers["offset_exp3"] = c3.z_c.real / experiment(3).problem.plate.L
    return numbers


def sensor_table(experiments: list[int]) -> pd.DataFrame:
    """One row a sensor: experiment, position and its measured (reference FE) strains."""
    rows = []
    for n in experiments:
        sensors = experiment(n).problem.sensors
        for k, (z, e) in enumerate(zip(sensors.z, sensors.strains)):
            rows.append({"experiment": n, "sensor": k + 1, "x": z.real, "y": z.imag,
                         "eps_xx": e[0], "eps_yy": e[1], "gamma_xy": e[2]})
    return pd.DataFrame(rows)


def efficiency_orders(med: pd.DataFrame, labels: dict[str, str]) -> dict[str, str]:
    """The strategies ordered by median CPU time per experiment (``cpu_order``) and by median
    generations on the first experiment and the others (``generations_order_exp1``,
    ``generations_order_exp23``), as ``"a < b = c"`` (:func:`~.verdicts.order`)."""
    names = {n: experiment(n).name for n in med.index}

    def orders(quantity: str, ns) -> str:
        return "; ".join(f"{names[n]}: " + order({labels[s]: med.loc[n, (quantity, s)]
                                                  for s in med[quantity].columns}) for n in ns)

    first, rest = list(med.index[:1]), list(med.index[1:])
    return {"cpu_order": orders("cpu", med.index),
            "generations_order_exp1": orders("generations", first),
            "generations_order_exp23": orders("generations", rest)}
