"""``make bench``: timing and accuracy tables (printed figures, not pass/fail tests).

CPU seconds (``time.process_time``) on one thread, as the paper's single-CPU comparison; the
best of a few repetitions, so that a busy machine disturbs them less. Ratios are taken
between rows of the same run. Every row is built here; the physics modules only compute.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
import torch

from .cases import case
from .detection import detect
from .edge_study import random_edge_cracks
from .experiments import experiment
from .fem import solve
from .fullfield import MAX_SENSORS
from .ga import random_cracks
from .hnn import HNNModel
from .models import make_model
from .objective import add_noise, fitness
from .posterior import posterior
from .problem import Crack
from .strategies import STRATEGIES
from .trefftz import TrefftzModel
from .trefftz_edge import N_POLES, EdgeTrefftzModel
from .xfem import XFEMModel

__all__ = ["accuracy_rows", "cost_rows", "detection_rows", "map_rows", "near_rows", "posterior_rows",
           "run_bench", "several_rows"]

Row = tuple[str, float, str]
#: The seeds of GA-Trefftz's runs on short_corner (its narrow basin: a seed may miss it).
SHORT_CORNER_SEEDS = (0, 1, 2)


def _best(fn: Callable[[], object], reps: int) -> float:
    best = math.inf
    for _ in range(reps):
        c = time.process_time()
        fn()
        best = min(best, time.process_time() - c)
    return best


def _per_eval(model, cracks: list[Crack], reps: int, **kw) -> float:
    """CPU seconds per crack of ``model.evaluate(cracks)``, after one untimed call."""
    model.evaluate(cracks, **kw)
    return _best(lambda: model.evaluate(cracks, **kw), reps) / len(cracks)


def _hnn_rows(reps: int) -> list[Row]:
    exp = experiment(1, load_data=False)
    rows: list[Row] = []
    for kernel, sizes in (("c", (1, 9, 27)), ("torch", (9,))):
        model = HNNModel(exp.problem, kernel=kernel, compile=kernel == "torch")
        for n in sizes:
            t = _per_eval(model, [exp.crack] * n, reps, seed=list(range(n)))
            rows.append((f"hnn {kernel} kernel, fresh 200 epochs, population {n}", 1e3 * t, "ms"))
        states = model.evaluate([exp.crack] * 9, seed=list(range(9))).states
        t = _per_eval(model, [exp.crack] * 9, reps, warm_start=states, seed=list(range(9)))
        rows.append((f"hnn {kernel} kernel, transferred 50 epochs, population 9", 1e3 * t, "ms"))
    return rows


def _trefftz_rows(reps: int) -> list[Row]:
    exp = experiment(1, load_data=False)
    model = TrefftzModel(exp.problem)
    rand = random_cracks(9, exp.problem.search, np.random.default_rng(0))
    rows: list[Row] = []
    for label, cracks in (("experiment I's crack", [exp.crack] * 9),
                          ("random admissible cracks, seed 0", rand)):
        rows.append((f"trefftz, population 9 ({label})", 1e3 * _per_eval(model, cracks, reps), "ms"))
        rows.append((f"trefftz, population 9 ({label}), strains only (as the search)",
                     1e3 * _per_eval(model, cracks, reps, outputs=("strains",)), "ms"))
    poles = TrefftzModel(exp.problem, poles=True)  # as GA-Trefftz takes it
    pops = [random_cracks(9, exp.problem.search, np.random.default_rng(s)) for s in range(6)]
    for label, m in (("polynomials", model), ("poles", poles)):
        t = np.mean([_per_eval(m, p, reps, outputs=("strains",)) for p in pops])
        rows.append((f"trefftz with {label}, population 9 (6 x 9 random cracks, seeds 0-5), "
                     f"strains only", 1e3 * t, "ms"))  # fmt: skip
    rows.append(("trefftz with poles, population 9 (experiment I's crack), strains only",
                 1e3 * _per_eval(poles, [exp.crack] * 9, reps, outputs=("strains",)), "ms"))
    edges = random_edge_cracks(9, 0)
    for n in (N_POLES, 0):
        rows.append((f"edge-crack trefftz, {n} mouth poles, 9 random edge cracks, strains only",
                     1e3 * _per_eval(EdgeTrefftzModel(exp.problem, n_poles=n), edges, reps,
                                     outputs=("strains",)), "ms"))  # fmt: skip
    return rows


def map_rows(reps: int = 3) -> list[Row]:
    """A full-field map's cost (issue 21): the Trefftz model's CPU per evaluation of
    experiment I's crack at 100, 400 (:data:`holocrack.fullfield.MAX_SENSORS`, what
    ``detect`` thins a map to) and 10,000 points of a grid (those within 0.1 L of the crack
    left out: the degree is judged at the points, and one beside a tip raises it), and their
    ratios to 100."""
    exp = experiment(1, load_data=False)
    model = TrefftzModel(exp.problem)
    rows: list[Row] = []
    per = {}
    for n in (100, MAX_SENSORS, 10_000):
        k = math.isqrt(n)
        g = np.linspace(-0.95, 0.95, k)
        z = (g[None, :] + 1j * g[:, None]).ravel()
        z = z[exp.crack.distance(z) > 0.1]
        per[n] = _best(lambda z=z: model.evaluate([exp.crack], points=z, outputs=("strains",)), reps)
        rows.append((f"trefftz at {z.size} points of a {k} x {k} map grid (experiment I's crack), "
                     f"strains only", 1e3 * per[n], "ms"))  # fmt: skip
    for n in (MAX_SENSORS, 10_000):
        rows.append((f"ratio: trefftz at the {n}-point grid / the 100-point one (detect thins to "
                     f"{MAX_SENSORS})",
                     per[n] / per[100], "x"))  # fmt: skip
    return rows


def _cold_fit(model, cracks, p) -> Callable[[], None]:
    """A fit of ``cracks`` with the several-crack ``model`` at its degree and its strains at
    ``p``'s sensors, from an empty store of kept frames and blocks."""
    from . import trefftz_cracks as tc  # the store of kept values is the module's

    def cold() -> None:
        tc._KEPT.clear()
        model.fit_at(cracks, model.degree).strains(p.sensors.z, p)

    return cold


def several_rows(reps: int = 3) -> list[Row]:
    """The Trefftz model of several cracks (issue 23): CPU per fit at its default degree on
    each shipped configuration, from an empty store of kept frames and blocks
    (:mod:`holocrack.trefftz_cracks`' notes); and a finite-difference Jacobian as the count's
    least squares take it (the far pair, each of its 8 unknowns moved by 1e-4 L in turn: 9
    fits) with the store and with its bound at 0, and their ratio; then :func:`near_rows`."""
    from . import trefftz_cracks as tc  # the store of kept values is the module's
    from .multi_cases import CONFIGURATIONS, load, problem

    rows: list[Row] = []
    for name in CONFIGURATIONS:
        cracks, strains, _ = load(name)
        p = problem("grid", strains["grid"])
        rows.append((f"several-crack trefftz, {name} ({len(cracks)} cracks), one fit",
                     1e3 * _best(_cold_fit(tc.CracksTrefftz(p), cracks, p), reps), "ms"))  # fmt: skip
    cracks, strains, _ = load("far_pair")
    p = problem("grid", strains["grid"])
    model, x = tc.CracksTrefftz(p), np.concatenate([c.as_array() for c in cracks])
    steps = [x] + [x + 1e-4 * e for e in np.eye(x.size)]

    def jacobian() -> None:
        for y in steps:
            pair = [Crack.from_array(y[i : i + 4]) for i in (0, 4)]
            model.fit_at(pair, model.degree).strains(p.sensors.z, p)

    t = {}
    for label, limit in (("kept", tc.CACHE_BYTES), ("none kept", 0)):
        tc._KEPT.clear()
        tc._KEPT.limit = limit
        t[label] = _best(jacobian, reps)
        rows.append((f"several-crack trefftz, the far pair's finite-difference Jacobian (9 fits), {label}",
                     1e3 * t[label], "ms"))  # fmt: skip
    tc._KEPT.limit = tc.CACHE_BYTES
    rows.append(("ratio: that Jacobian with none kept / kept", t["none kept"] / t["kept"], "x"))
    return rows + near_rows(reps)


def near_rows(reps: int = 3) -> list[Row]:
    """CPU per fit (from an empty store) of the shipped ``near_tip`` (a tip 0.027 L from the
    other crack's face) with the near-tip poles (:mod:`holocrack.trefftz_near`) and without
    (their gap at 0), and their ratio."""
    from . import trefftz_cracks as tc
    from .multi_cases import load, problem

    cracks, p, t = load("near_tip")[0], problem("grid"), {}
    for label, gap in (("with", tc.NEAR_GAP), ("without", 0.0)):
        t[label] = _best(_cold_fit(tc.CracksTrefftz(p, near_gap=gap), cracks, p), reps)
    rows = [(f"several-crack trefftz, near_tip, one fit {k} the near-tip poles", 1e3 * v, "ms")
            for k, v in t.items()]  # fmt: skip
    return rows + [("ratio: that fit with the poles / without", t["with"] / t["without"], "x")]


def cost_rows(quick: bool = False) -> list[Row]:
    """CPU milliseconds per evaluation of every forward model, and the HNN/Trefftz ratio."""

    reps = 2 if quick else 3
    exp = experiment(1, load_data=False)
    rows = _hnn_rows(reps) + _trefftz_rows(reps)
    for h in (0.12, 0.06, 0.03):
        t = _per_eval(XFEMModel(exp.problem, mesh_size=h), [exp.crack] * 3, reps)
        rows.append((f"xfem, h = {h}L (experiment I's crack)", 1e3 * t, "ms"))
    t = _per_eval(XFEMModel(exp.problem, mesh_size=0.06), [exp.crack] * 3, reps,
                  outputs=("strains",))
    rows.append(("xfem, h = 0.06L (experiment I's crack), strains only (as the search)", 1e3 * t,
                 "ms"))
    if not quick:
        sol = solve(exp.problem.plate, exp.crack)
        rows.append(("reference fe solve (mesh, assemble, solve, SIFs), experiment I",
                     1e3 * sol.seconds, f"ms wall, {sol.n_dofs} dofs"))  # fmt: skip
    value = dict((name, v) for name, v, _ in rows)
    ratio = value["hnn c kernel, fresh 200 epochs, population 9"] / value[
        "trefftz, population 9 (experiment I's crack)"
    ]
    rows.append(("ratio: hnn fresh (c, population 9) / trefftz (population 9)", ratio, "x"))
    return rows


def accuracy_rows() -> list[Row]:
    """F (eq. (13)) at the true cracks against the shipped reference FE."""

    rows: list[Row] = []
    for n in (1, 2, 3):
        exp = experiment(n)
        for name, options in (("hnn", {}), ("xfem", {"mesh_size": 0.06}), ("trefftz", {})):
            r = make_model(name, exp.problem, **options).evaluate([exp.crack])
            F = float(fitness(r.strains[0], exp.problem.sensors.strains))
            label = {"hnn": "hnn 200 epochs, seed 0", "xfem": "xfem h = 0.06L"}.get(name, name)
            rows.append((f"experiment {exp.name}: {label}", F, "F vs reference FE"))
    return rows


def detection_rows(seed: int = 0) -> list[Row]:
    """One full experiment-I detection per strategy, and GA-Trefftz on the shipped case
    short_corner (0.1 L long, centred 0.3 L from two edges) with and without the poles on
    :data:`SHORT_CORNER_SEEDS`: CPU seconds, generations, evaluations, converged (and E
    there; on short_corner the seeds converged and the median)."""
    exp = experiment(1)
    rows: list[Row] = []
    for strategy in STRATEGIES:
        o = detect(None, exp.problem, strategy, seed=seed, target=exp.crack).outcome
        rows += [
            (f"{strategy} detection, experiment I, seed {seed}: CPU", o["cpu_seconds"], "s"),
            (f"{strategy}: generations / evaluations / converged",
             float(o["generations"]), f"gen, {o['evaluations']} eval, {o['converged']}"),
        ]  # fmt: skip
    problem, crack = case("short_corner")
    for label, poles in (("poles (its default)", "auto"), ("polynomials alone", False)):
        model = TrefftzModel(problem, poles=poles)
        outs = [detect(None, problem, "ga-trefftz", seed=s, target=crack, model=model).outcome
              for s in SHORT_CORNER_SEEDS]
        hits = sum(o["stop"] == "radius" for o in outs)
        rows += [
            (f"ga-trefftz, {label}, short_corner, seeds {SHORT_CORNER_SEEDS}: median CPU",
             float(np.median([o["cpu_seconds"] for o in outs])), "s"),
            (f"ga-trefftz, {label}, short_corner: seeds converged / median E",
             float(hits), f"of {len(outs)}, E {np.median([o['detection_error'] for o in outs]):.2g} L"),
        ]  # fmt: skip
    return rows


def posterior_rows(draws: int = 3, noise: float = 0.05) -> list[Row]:
    """The posterior of experiment I's crack from its data with ``noise`` (eq. (19)), the
    noise level given, for ``draws`` noise draws: CPU seconds, evaluations, identifiable and
    the truth inside the 95 % region."""
    exp = experiment(1)
    rows: list[Row] = []
    for d in range(draws):
        measured = add_noise(exp.problem.sensors.strains, noise, np.random.default_rng(d))
        p = posterior(exp.problem, measured, noise=noise, seed=d)
        rows += [
            (f"posterior, experiment I, {noise:.0%} noise, draw {d}: CPU", p.cpu_seconds, "s"),
            (f"posterior, draw {d}: evaluations / identifiable / truth inside",
             float(p.evaluations), f"eval, {p.identifiable}, {p.contains(exp.crack)}"),
        ]  # fmt: skip
    return rows


def run_bench(args: argparse.Namespace) -> int:
    """Print every table; ``--quick`` takes fewer repetitions and skips the FE and detections."""
    torch.set_num_threads(1)
    sections = [
        ("Forward models: CPU per evaluation", lambda: cost_rows(args.quick)),
        ("Forward models: accuracy at the true cracks", accuracy_rows),
        ("A full-field map", map_rows),
        ("Several cracks", several_rows),
    ]
    if not args.quick:
        sections.append(("Detections", detection_rows))
        sections.append(("The posterior of the crack (nested sampling, Trefftz model)",
                         posterior_rows))
    for title, fn in sections:
        print(f"\n## {title}", flush=True)
        for name, value, unit in fn():
            print(f"{name:<72} {value:12.4g} {unit}", flush=True)
    return 0
