"""The science of the pages beyond the paper: accuracy per cost and the generalisation study.

* :func:`accuracy_cost`: the fitness F (eq. obj_function) at the true cracks of experiments
  I-III against the CPU milliseconds of one evaluation, for every forward model and a sweep
  of its resolution (FE meshes, XFEM element sizes, HNN epochs with and without the
  least-squares output layer, Trefftz degrees); :func:`pareto` marks the front.
* :func:`generalisation_summary`: convergence rate, detection error and CPU time per
  strategy over the cases of :mod:`holocrack.cases`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..experiments import experiment
from ..objective import fitness

__all__ = ["accuracy_cost", "generalisation_summary", "pareto"]


def _timed(fn):
    c = time.process_time()
    out = fn()
    return out, time.process_time() - c


def _fe_rows(exp, meshes: Sequence[float]) -> list[dict]:
    from ..fem import solve

    rows = []
    for h in meshes:
        sol, cpu = _timed(lambda h=h: solve(exp.problem.plate, exp.crack, h_boundary=h))
        F = fitness(sol.at(exp.problem.sensors.z)[0], exp.problem.sensors.strains)
        rows.append({"model": "FE", "setting": f"h = {h:g}L", "F": F, "cpu_ms": 1e3 * cpu})
    return rows


def _model_rows(exp, name: str, label: str, settings: Sequence[tuple[str, dict]],
                seeds: int = 1) -> list[dict]:
    """Median F over ``seeds`` evaluations of one batch, CPU per evaluation (best of two)."""
    from ..models import make_model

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
