"""The science of the pages beyond the paper: accuracy per cost and the generalisation study.

* :func:`accuracy_cost`: the fitness F (eq. (13)) at the true cracks of experiments
  I-III against the CPU milliseconds of one evaluation, for every forward model and a sweep
  of its resolution (FE meshes, XFEM element sizes, HNN epochs with and without the
  least-squares output layer, Trefftz degrees); :func:`pareto` marks the front.
* :func:`generalisation_summary`: convergence rate, detection error and CPU time per
  strategy over the cases of :mod:`holocrack.cases`; :func:`true_crack_fitness` what the
  Trefftz model gives their true cracks.
* :func:`pole_comparison`: the Trefftz model with the polynomials alone and with the
  lightning poles at the tips' images (GA-Trefftz's) on the shipped cases: degree, F
  against the reference FE, CPU milliseconds (issue 23).
* :func:`uncertainty_validation`: the linearised tip uncertainty of
  :mod:`holocrack.refine` against the scatter over noise draws, and
  :func:`scatter_interval` the range that scatter has by chance;
  :func:`visibility_map`: that uncertainty over crack centres for a sensor layout.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.stats import chi2

from ..cases import case
from ..design import tip_spread
from ..executors import parallel_map
from ..experiments import experiment
from ..fem import solve
from ..models import make_model
from ..objective import add_noise, fitness
from ..problem import Crack, Problem
from ..refine import refine
from ..trefftz import TrefftzModel

__all__ = [
    "accuracy_cost",
    "generalisation_summary",
    "pareto",
    "pole_comparison",
    "scatter_interval",
    "true_crack_fitness",
    "uncertainty_validation",
    "visibility_map",
]


def _timed(fn):
    c = time.process_time()
    out = fn()
    return out, time.process_time() - c


def _fe_rows(exp, meshes: Sequence[float]) -> list[dict]:
    rows = []
    for h in meshes:
        sol, cpu = _timed(lambda h=h: solve(exp.problem.plate, exp.crack, h_boundary=h))
        F = fitness(sol.at(exp.problem.sensors.z)[0], exp.problem.sensors.strains)
        rows.append({"model": "FE", "setting": f"h = {h:g}L", "F": F, "cpu_ms": 1e3 * cpu})
    return rows


def _model_rows(exp, name: str, label: str, settings: Sequence[tuple[str, dict]],
                seeds: int = 1) -> list[dict]:
    """Median F over ``seeds`` evaluations of one batch, CPU per evaluation (best of two)."""

    rows = []
    for setting, options in settings:
        model = make_model(name, exp.problem, **options)
        kw = {"seed": list(range(seeds))} if name == "hnn" else {}
        cracks = [exp.crack] * seeds
        model.evaluate(cracks, **kw)  # builds kernels, warms caches
        (r, c1), (_, c2) = (_timed(lambda m=model, c=cracks, k=kw: m.evaluate(c, **k))
                            for _ in range(2))
        F = float(np.median(fitness(r.strains, exp.problem.sensors.strains)))
        rows.append({"model": label, "setting": setting, "F": F,
                     "cpu_ms": 1e3 * min(c1, c2) / seeds})
    return rows


def accuracy_cost(experiments: Sequence[int], fe_meshes: Sequence[float],
                  xfem_sizes: Sequence[float], hnn_epochs: Sequence[int], hnn_seeds: int,
                  trefftz_degrees: Sequence[int]) -> pd.DataFrame:
    """One row per experiment, model and setting: F at the true crack against the shipped
    reference FE, and the CPU milliseconds of one evaluation (one thread).

    The FE rows are coarser meshes than the reference (``h_boundary``); the HNN rows the
    median of ``hnn_seeds`` seeds, trained in one batch, with the paper's Adam output layer
    and with ``output="lstsq"``.
    """
    rows = []
    for n in experiments:
        exp = experiment(n)
        part = _fe_rows(exp, fe_meshes)
        part += _model_rows(exp, "xfem", "XFEM", [(f"h = {h:g}L", {"mesh_size": h})
                                                  for h in xfem_sizes])  # fmt: skip
        for out, label in (("adam", "HNN"), ("lstsq", "HNN + least-squares output")):
            part += _model_rows(exp, "hnn", label, [
                (f"{e} epochs", {"epochs": e, "output": out}) for e in hnn_epochs
            ], seeds=hnn_seeds)  # fmt: skip
        part += _model_rows(exp, "trefftz", "Trefftz", [(f"K = {k}", {"degree": k})
                                                         for k in trefftz_degrees])  # fmt: skip
        rows += [{"experiment": n, **r} for r in part]
    return pareto(pd.DataFrame(rows))


def pareto(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with a column ``pareto``: no other row of the experiment is both cheaper and
    more accurate."""
    front = []
    for _, row in df.iterrows():
        same = df[df.experiment == row.experiment]
        dominated = ((same.cpu_ms <= row.cpu_ms) & (same.F <= row.F)
                     & ((same.cpu_ms < row.cpu_ms) | (same.F < row.F))).any()
        front.append(not dominated)
    return df.assign(pareto=front)


def generalisation_summary(df: pd.DataFrame, a: pd.Series) -> pd.DataFrame:
    """Per strategy: runs, converged fraction, median and largest E / a (``a`` the target's
    half length per run), median CPU seconds and generations."""
    df = df.assign(E_over_a=df.detection_error / a)
    g = df.groupby("strategy", sort=False)
    return pd.DataFrame({
        "runs": g.size(),
        "converged": g.converged.mean(),
        "median E/a": g.E_over_a.median(),
        "largest E/a": g.E_over_a.max(),
        "median CPU (s)": g.cpu_seconds.median(),
        "median generations": g.generations.median(),
    })


def _case(name: str) -> tuple[Problem, Crack]:
    """Problem and target crack of ``"exp1"``..``"exp3"`` or a case of :mod:`holocrack.cases`."""

    if name.startswith("exp"):
        exp = experiment(int(name[3:]))
        return exp.problem, exp.crack
    return case(name)


def _validation_rows(name: str, m: float, draws: int, entropy: tuple[int, ...]) -> list[dict]:
    """One case and noise level of :func:`uncertainty_validation` (a picklable task)."""

    problem, crack = _case(name)
    model = TrefftzModel(problem).frozen(crack)  # refine's own freezing, done once
    rng = np.random.default_rng(entropy)
    refs = [refine(problem, add_noise(problem.sensors.strains, m, rng), crack, model, noise=m)
            for _ in range(draws)]  # fmt: skip
    tips = np.array([r.crack.as_array() for r in refs])
    pred = np.median([r.uncertainty.std for r in refs], axis=0)
    emp = tips.std(axis=0, ddof=1)
    return [{"case": name, "noise": m, "coordinate": coord, "empirical": emp[k],
             "predicted": pred[k], "ratio": emp[k] / pred[k]}
            for k, coord in enumerate(("x+", "y+", "x-", "y-"))]  # fmt: skip


def pole_comparison(cases: Sequence[str], reps: int = 3) -> pd.DataFrame:
    """Per case of :mod:`holocrack.cases` and basis (``polynomials``, ``poles``): the degree
    the automatic choice takes, whether it converged, F (eq. (13)) against the shipped
    reference-FE strains, and the CPU milliseconds of one evaluation (strains at the case's
    sensors, the best of ``reps``, after one untimed call)."""
    rows = []
    for name in cases:
        problem, crack = case(name)
        for basis, poles in (("polynomials", False), ("poles", True)):
            model = TrefftzModel(problem, poles=poles)
            r = model.evaluate([crack], outputs=("strains",))
            cpu = min(_timed(lambda m=model, c=crack: m.evaluate([c], outputs=("strains",)))[1]
                      for _ in range(reps))  # fmt: skip
            rows.append({"case": name, "basis": basis, "degree": r.states[0].degree,
                         "converged": bool(r.converged[0]),
                         "F": fitness(r.strains[0], problem.sensors.strains), "cpu_ms": 1e3 * cpu})
    return pd.DataFrame(rows)


def true_crack_fitness(cases: Sequence[str]) -> float:
    """The largest fitness F (eq. (13)) that the Trefftz model gives the true crack of
    ``cases`` against their shipped reference-FE strains: how well the model could tell
    each true crack apart; NaN for no case."""

    values = []
    for name in cases:
        problem, crack = _case(name)
        strains = TrefftzModel(problem).evaluate([crack], outputs=("strains",)).strains[0]
        values.append(fitness(strains, problem.sensors.strains))
    return float(max(values)) if values else float("nan")


def uncertainty_validation(cases: Sequence[str], levels: Sequence[float], draws: int,
                           seed: int = 0, processes: int | None = None) -> pd.DataFrame:
    """Predicted against empirical standard deviations of the refined tips.

    For every case (``"exp1"``, ``"exp3"`` or a name of :mod:`holocrack.cases`) and noise
    level ``m``: ``draws`` noisy copies of its reference-FE strains (eq. (19)), each refined
    by least squares from the true crack with the Trefftz model (:func:`holocrack.refine.refine`);
    one row per tip coordinate with the empirical scatter of the refined values, the median
    predicted standard deviation and their ratio. Every case and level draws its own noise
    (seeded by ``seed`` and its position), so that no two share a draw; they are spread
    over ``processes`` worker processes (default: one per CPU). :func:`scatter_interval`
    gives the range a correct prediction's ratio falls in by chance.
    """
    tasks = [(name, float(m), int(draws), (int(seed), i, j))
             for i, name in enumerate(cases) for j, m in enumerate(levels)]  # fmt: skip
    parts = parallel_map(_validation_rows, tasks, processes)
    return pd.DataFrame([row for part in parts for row in part])


def scatter_interval(draws: int, level: float = 0.99) -> tuple[float, float]:
    """The central ``level`` interval of ``s / sigma`` for the sample standard deviation
    ``s`` of ``draws`` Gaussian values of standard deviation ``sigma``
    (``(draws - 1) s^2 / sigma^2`` is chi-square with ``draws - 1`` degrees of freedom):
    where the ratio empirical / predicted of a correct prediction lies by chance."""

    if draws < 2 or not 0.0 < level < 1.0:
        raise ValueError(f"scatter_interval: draws must be at least 2 and level in (0, 1), "
                         f"got draws={draws}, level={level}")
    nu = draws - 1
    lo, hi = chi2.ppf([(1 - level) / 2, (1 + level) / 2], nu)
    return float(np.sqrt(lo / nu)), float(np.sqrt(hi / nu))


def visibility_map(experiments: Sequence[int], centres: int, angles_deg: Sequence[float],
                   a: float, noise: float) -> pd.DataFrame:
    """What a sensor layout can see: the predicted tip uncertainty over crack centres.

    For each experiment's sensors, cracks of half length ``a`` centred on a ``centres`` x
    ``centres`` grid of the search box (shrunk by ``a``) at each angle: the linearised
    standard deviation of the tips at noise level ``noise``
    (:func:`holocrack.design.tip_spread`: the uncertainty of noise-free data, so no fit is
    needed, as the root mean square of the two tips' position deviations); NaN where the
    crack is not identifiable or lies on a sensor. One row per experiment, angle and centre.
    """

    rows = []
    for n in experiments:
        problem = experiment(n, load_data=False).problem
        s = problem.search
        xs = np.linspace(s.x_min + a, s.x_max - a, centres)
        ys = np.linspace(s.y_min + a, s.y_max - a, centres)
        for ang in angles_deg:
            centred = [(x, y) for x in xs for y in ys]
            cracks = [Crack.from_center(complex(x, y), a, np.radians(ang)) for x, y in centred]
            spread = tip_spread(problem.plate, s, problem.sensors.z, cracks, noise)
            rows += [{"experiment": n, "angle": ang, "x_c": x, "y_c": y, "tip_std": float(v)}
                     for (x, y), v in zip(centred, spread, strict=True)]
    return pd.DataFrame(rows)
