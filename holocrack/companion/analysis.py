"""Each figure's science: what a notebook computes from its runs, one function a step.

The notebooks call these and plot; the numbers they return are what the book quotes
(glued by :func:`holocrack.companion.report.publish`).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiments import data_path, experiment
from ..hnn import HNNModel
from ..objective import fitness
from ..run import Run
from ..xfem import XFEMModel
from .verdicts import order

__all__ = [
    "accuracy",
    "accuracy_numbers",
    "efficiency_orders",
    "noise_ranking",
    "experiment_numbers",
    "sensor_table",
    "efficiency_medians",
    "efficiency_numbers",
    "epoch_means",
    "epoch_numbers",
    "fitness_numbers",
    "noise_means",
    "noise_numbers",
    "refill_generations",
    "snapshot_generations",
    "snapshot_numbers",
    "stagnation",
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
    models = {"XFEM": XFEMModel(prob, mesh_size=mesh_size), "HNN": HNNModel(prob, **hnn)}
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


def stagnation(g: pd.DataFrame) -> int:
    """First generation whose best fitness is within a factor 2 of the run's final best."""
    final = g.best_fitness.iloc[-1]
    return int(g.generation[g.best_fitness <= 2.0 * final].iloc[0])


def _fitness_before(run: Run, generation: int | None) -> float:
    """The best fitness of the generation before ``generation`` (NaN for ``None``)."""
    if generation is None:
        return math.nan
    g = run.generations.set_index("generation")
    return float(g.best_fitness[generation - 1])


def fitness_numbers(run_hnn: Run, run_xfem: Run) -> dict[str, float]:
    """Generations, switch and final fitness of the two runs of Fig. 6, and where GA-XFEM's
    best fitness comes within a factor 2 of its final value (:func:`stagnation`)."""
    o_h, o_x = run_hnn.outcome, run_xfem.outcome
    return {
        "hnn_generations": o_h["generations"],
        "hnn_switch_generation": o_h["switch_generation"],
        "hnn_switch_fitness": _fitness_before(run_hnn, o_h["switch_generation"]),
        "hnn_final_fitness": o_h["best_fitness"],
        "hnn_switch_over_final": _fitness_before(run_hnn, o_h["switch_generation"])
        / o_h["best_fitness"],
        "xfem_generations": o_x["generations"],
        "xfem_final_fitness": o_x["best_fitness"],
        "xfem_stagnation_generation": stagnation(run_xfem.generations),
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


def noise_means(df: pd.DataFrame) -> pd.DataFrame:
    """Mean detection error per noise level (rows) and strategy (columns), and the same
    normalised by the noise-free mean (columns ``("mean E" | "normalised", strategy)``)."""
    mean = df.groupby(["strategy", "noise"]).detection_error.mean().unstack("strategy")
    return pd.concat({"mean E": mean, "normalised": mean / mean.loc[0.0]}, axis=1)


def noise_numbers(means: pd.DataFrame) -> dict[str, float]:
    """The increase (%) of each strategy's error at the largest noise level, its noise-free
    error, and at how many noisy levels GA-HNN's normalised error is the smaller."""
    norm, mean = means["normalised"], means["mean E"]
    top = float(norm.index.max())
    tag = round(100 * top)
    numbers = {f"noise{tag}_{s.removeprefix('ga-')}_increase": 100 * (norm.loc[top, s] - 1)
               for s in norm.columns}
    numbers.update({f"{s.removeprefix('ga-')}_noise_free_error": mean.loc[0.0, s]
                    for s in mean.columns})
    noisy = norm.index[norm.index > 0]
    numbers["noise_levels"] = len(noisy)
    less = norm.loc[noisy, "ga-hnn"] < norm.loc[noisy, "ga-xfem"]
    numbers["levels_hnn_less_affected"] = int(less.sum())
    return numbers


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


def noise_ranking(numbers: dict[str, float], tag: int) -> tuple[str, bool]:
    """Which strategy is less affected by noise at the largest level ``tag`` (%), and at how
    many noisy levels; and whether that is GA-HNN, as in the paper."""
    hnn_less = numbers[f"noise{tag}_hnn_increase"] < numbers[f"noise{tag}_xfem_increase"]
    levels = numbers["levels_hnn_less_affected"]
    if not hnn_less:
        levels = numbers["noise_levels"] - levels
    name = "GA-HNN" if hnn_less else "GA-XFEM"
    return f"{name}, at {levels:.0f} of {numbers['noise_levels']:.0f} levels", hnn_less
