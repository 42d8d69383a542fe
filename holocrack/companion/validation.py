"""The science of the validation page: every number of ``book/validation.md``, computed.

* :func:`fe_convergence`, :func:`fe_checks`: the reference finite elements under mesh
  refinement, against the authors' Abaqus strains, Tada's strip and the shipped SIFs;
* :func:`xfem_table`: the XFEM per element size (CPU, fitness against the reference, K_I);
* :func:`hnn_accuracy` (per seed) and :func:`hnn_summary`: the HNN at experiment I's crack
  against epochs and seeds; :func:`hnn_loss`: the training loss (eq. (9)) at several epoch
  counts, per crack and model options; :func:`misfit_at`: the fitness (eq. (13)) the
  search sees at given cracks, HNN and XFEM;
* :func:`transfer`: the sensor misfit of mutated cracks after transferred training, with
  and without Adam's state, against the Trefftz model at the same cracks;
* :func:`kernel_checks`: the HNN's C and torch kernels, CPU per evaluation and agreement.

Lengths are in units of the plate's half side ``L`` (the default plate has ``L = 1``),
CPU times are ``time.process_time`` on one thread, F is eq. (13) (dimensionless).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiments import data_path, experiment
from ..fem import solve
from ..ga import MAX_DRAWS, mutate
from ..hnn_c import KernelUnavailable
from ..models import make_model
from ..objective import fitness
from ..problem import Crack, Plate, Problem
from ..trefftz import TrefftzModel

__all__ = [
    "ABAQUS_EXP1",
    "POSITIONS",
    "fe_checks",
    "fe_convergence",
    "hnn_accuracy",
    "hnn_loss",
    "hnn_summary",
    "kernel_checks",
    "misfit_at",
    "tada_strip",
    "transfer",
    "xfem_table",
]

#: The authors' published Abaqus sensor strains of experiment I, shipped with holocrack
#: (``holocrack/data/validation``: their source and licence in its README and NOTICE).
ABAQUS_EXP1 = Path(str(resources.files("holocrack") / "data" / "validation"
                       / "exp1_abaqus_sensor_strains.txt"))

#: The cracks of the loss table: label -> (centre, half length, angle in degrees), on
#: experiment I's plate and load; the last is experiment III's crack.
POSITIONS: dict[str, tuple[complex, float, float]] = {
    "centred, horizontal (experiment I)": (0j, 0.3, 0.0),
    "centred, 45 deg": (0j, 0.3, 45.0),
    "centred, 30 deg": (0j, 0.3, 30.0),
    "horizontal, centre (0, -0.3L)": (-0.3j, 0.3, 0.0),
    "experiment III (30 deg, centre (0.2L, -0.2L))": (0.2 - 0.2j, 0.3, 30.0),
}


def _cpu(fn: Callable[[], object]) -> tuple[object, float]:
    """``fn()`` and the CPU seconds it took."""
    c = time.process_time()
    out = fn()
    return out, time.process_time() - c


def _best_cpu(fn: Callable[[], object], reps: int) -> float:
    """The smallest CPU seconds of ``reps`` calls of ``fn`` (after one untimed call)."""
    fn()
    return min(_cpu(fn)[1] for _ in range(max(1, reps)))


def _record(n: int) -> dict:
    """The shipped reference record of experiment ``n`` (``holocrack/data``)."""
    return json.loads(data_path(n, "json").read_text())


def _abaqus(path: Path | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The Abaqus points (complex) and strains (n, 3), or ``None`` when the file is absent."""
    path = ABAQUS_EXP1 if path is None else Path(path)
    if not path.is_file():
        return None
    ab = np.loadtxt(path, skiprows=1)
    return ab[:, 1] + 1j * ab[:, 2], ab[:, 3:6]


def fe_convergence(levels: Sequence[tuple[float, float]], n: int = 1) -> pd.DataFrame:
    """Experiment ``n``'s reference FE at coarser meshes than the shipped one.

    ``levels``: pairs ``(h_boundary, h_tip)`` in ``L``. One row per level: the degrees of
    freedom, the CPU seconds of the solve, the relative change of the sensor strains
    ``||eps - eps_ref|| / ||eps_ref||`` and of ``K_I`` at ``tip_plus`` against the shipped
    reference (``h_boundary = 0.01L``, ``h_tip = 5e-5L``).
    """

    exp = experiment(n)
    ref = exp.problem.sensors.strains
    k_ref = _record(n)["sif"]["tip_plus"]["K_I"]
    rows = []
    for hb, ht in levels:
        sol, cpu = _cpu(lambda hb=hb, ht=ht: solve(exp.problem.plate, exp.crack,
                                                   h_boundary=hb, h_tip=ht))
        eps = sol.at(exp.problem.sensors.z)[0]
        rows.append({"h_boundary": hb, "h_tip": ht, "n_dofs": sol.n_dofs, "cpu_s": cpu,
                     "strain_change": float(np.linalg.norm(eps - ref) / np.linalg.norm(ref)),
                     "K_I_change": float(abs(sol.sif[0, 0] - k_ref) / k_ref)})
    return pd.DataFrame(rows)


def tada_strip(mesh: tuple[float, float] | None) -> tuple[float, float]:
    """Central crack ``a = L/2`` in a strip of half height ``3L``: ``F = K_I / (T sqrt(pi a))``
    of our FE (mean of the two tips; NaN when ``mesh`` is ``None``) and of Tada's formula
    ``(1 - 0.025 l^2 + 0.06 l^4) sqrt(sec(pi l / 2))``, ``l = a / L``.
    ``mesh``: ``(h_boundary, h_tip)`` in ``L``."""
    lam = 0.5
    tada = (1 - 0.025 * lam**2 + 0.06 * lam**4) * math.sqrt(1 / math.cos(math.pi * lam / 2))
    if mesh is None:
        return float("nan"), tada

    sol = solve(Plate(H=3.0), Crack(0.5, -0.5), h_boundary=mesh[0], h_tip=mesh[1])
    return float(np.mean(sol.sif[:, 0]) / math.sqrt(math.pi * 0.5)), tada


def fe_checks(abaqus: Path | None = None) -> dict[str, float]:
    """What the shipped reference data state, without a solve.

    ``F_abaqus``: eq. (13) between the shipped sensor strains of experiment I and the
    authors' Abaqus strains (NaN when their file is absent); the reference mesh (``h_*`` in
    ``L``, ``n_dofs``); ``K_I`` (and ``F_I = K_I / (T sqrt(pi a))``) of experiment I and
    ``K_I``, ``K_II`` at both tips of experiment III (stress x sqrt(length)); the plate's
    ``lam``, ``mu``, ``E``, ``nu``.
    """
    out: dict[str, float] = {"F_abaqus": float("nan")}
    ab = _abaqus(abaqus)
    exp = experiment(1)
    if ab is not None:
        z, strains = ab
        order = [int(np.argmin(np.abs(exp.problem.sensors.z - p))) for p in z]
        out["F_abaqus"] = float(fitness(exp.problem.sensors.strains[order], strains))
    r1, r3 = _record(1), _record(3)
    out |= {"n_dofs": r1["mesh"]["n_dofs"], "h_boundary": r1["mesh"]["h_boundary"],
            "h_tip": r1["mesh"]["h_tip"], "grading": r1["mesh"]["grading"],
            "K_I_exp1": r1["sif"]["tip_plus"]["K_I"], "F_I_exp1": r1["sif"]["tip_plus"]["F_I"]}
    for tip, name in (("tip_plus", "plus"), ("tip_minus", "minus")):
        out[f"K_I_exp3_{name}"] = r3["sif"][tip]["K_I"]
        out[f"K_II_exp3_{name}"] = r3["sif"][tip]["K_II"]
    for key in ("lam", "mu", "E", "nu"):
        out[key] = r1["material"][key]
    return out


def xfem_table(sizes: Sequence[float], experiments: Sequence[int] = (1, 3),
               reps: int = 2) -> pd.DataFrame:
    """The XFEM at each element size ``h`` (in ``L``): CPU milliseconds of one evaluation at
    experiment I's crack (best of ``reps`` after one untimed), F against the reference at the
    true crack of each of ``experiments`` (columns ``F_exp<n>``), and the relative error of
    ``K_I`` at experiment I's ``tip_plus`` against the reference, in per cent."""

    k_ref = _record(1)["sif"]["tip_plus"]["K_I"]
    rows = []
    for h in sizes:
        row: dict[str, float] = {"h": h}
        for n in experiments:
            exp = experiment(n)
            model = make_model("xfem", exp.problem, mesh_size=h)
            r = model.evaluate([exp.crack])
            row[f"F_exp{n}"] = float(fitness(r.strains[0], exp.problem.sensors.strains))
            if n == 1:
                row["cpu_ms"] = 1e3 * _best_cpu(lambda m=model, c=exp.crack: m.evaluate([c]), reps)
                row["K_I_error_pct"] = 100 * (r.sif[0, 0, 0] - k_ref) / k_ref
        rows.append(row)
    return pd.DataFrame(rows)


def hnn_accuracy(settings_: Sequence[tuple[int, int]], options: Mapping | None = None,
                 abaqus: Path | None = None) -> pd.DataFrame:
    """The HNN at experiment I's true crack, fresh training: for each ``(epochs, seeds)``
    of ``settings_`` seeds ``0 .. seeds-1`` (one batch). One row per epochs and seed: F
    against the shipped reference (``F_ref``) and against the authors' Abaqus strains
    (``F_abaqus``, NaN without their file), ``K_I`` at ``tip_plus``, the final loss.
    ``options``: :class:`~holocrack.hnn.HNNModel` options (their ``epochs`` is overridden)."""

    exp = experiment(1)
    ab = _abaqus(abaqus)
    opts = {k: v for k, v in dict(options or {}).items() if k != "epochs"}
    model = make_model("hnn", exp.problem, **opts)
    rows = []
    for epochs, seeds in settings_:
        cracks = [exp.crack] * int(seeds)
        r = model.evaluate(cracks, epochs=int(epochs), seed=list(range(int(seeds))))
        F_ref = fitness(r.strains, exp.problem.sensors.strains)
        F_ab = np.full(len(cracks), np.nan)
        if ab is not None:
            z, strains = ab
            f = model.fields(cracks, r.states, z)
            F_ab = fitness(np.stack([f["eps_xx"], f["eps_yy"], f["gamma_xy"]], axis=-1), strains)
        for s in range(int(seeds)):
            rows.append({"epochs": int(epochs), "seed": s, "F_ref": float(F_ref[s]),
                         "F_abaqus": float(F_ab[s]), "K_I": float(r.sif[s, 0, 0]),
                         "loss": float(r.loss[s])})
    return pd.DataFrame(rows)


def hnn_summary(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Per epoch count of :func:`hnn_accuracy`: seeds, median, quartiles, smallest and
    largest F against the reference, the median of seeds 0-2, the median K_I, and the
    largest relative difference of the median F against Abaqus from the one against the
    reference (NaN without the Abaqus file)."""
    rows = []
    for epochs, g in per_seed.groupby("epochs", sort=True):
        med_ab = float(np.median(g.F_abaqus))
        rows.append({"epochs": epochs, "seeds": len(g), "F_median": float(np.median(g.F_ref)),
                     "F_q1": float(np.quantile(g.F_ref, 0.25)),
                     "F_q3": float(np.quantile(g.F_ref, 0.75)),
                     "F_min": float(g.F_ref.min()), "F_max": float(g.F_ref.max()),
                     "F_median_seeds_0_2": float(np.median(g.F_ref[g.seed < 3])),
                     "K_I_median": float(np.median(g.K_I)),
                     "abaqus_vs_ref": abs(med_ab / float(np.median(g.F_ref)) - 1)})
    return pd.DataFrame(rows)


def hnn_loss(cracks: Mapping[str, Crack], epochs: Sequence[int], seeds: int,
             options: Mapping | None = None) -> pd.DataFrame:
    """The training loss (eq. (9)) after each of ``epochs`` (increasing), fresh training on
    experiment I's plate and load, seeds ``0 .. seeds-1``, all cracks in one batch.

    The later counts continue the earlier training (warm start with Adam's state and the
    same boundary points: the same numbers as one uninterrupted training). One row per
    crack label, seed and epoch count; ``options``: :class:`~holocrack.hnn.HNNModel`
    options (their ``epochs`` is overridden).
    """

    problem = experiment(1, load_data=False).problem
    opts = {k: v for k, v in dict(options or {}).items() if k not in ("epochs", "transfer_adam")}
    model = make_model("hnn", problem, transfer_adam=True, **opts)
    labels = [(label, s) for label in cracks for s in range(int(seeds))]
    batch = [cracks[label] for label, _ in labels]
    seed = [s for _, s in labels]
    rows, states, done = [], None, 0
    for n in sorted(int(e) for e in epochs):
        r = model.evaluate(batch, warm_start=states, epochs=n - done, seed=seed)
        states, done = r.states, n
        rows += [{"crack": label, "seed": s, "epochs": n, "loss": float(r.loss[k])}
                 for k, (label, s) in enumerate(labels)]
    return pd.DataFrame(rows)


def _tip_distance(found: Crack, target: Crack) -> float:
    """The larger distance of the two tips to ``target``'s, the smaller over the tip orders."""
    t, f = (target.tip_plus, target.tip_minus), (found.tip_plus, found.tip_minus)
    return float(min(max(abs(t[0] - f[0]), abs(t[1] - f[1])),
                     max(abs(t[0] - f[1]), abs(t[1] - f[0]))))


def misfit_at(n: int, cracks: Mapping[str, Crack], epochs: Sequence[int], seeds: int,
              hnn: Mapping | None = None, xfem_size: float = 0.06) -> pd.DataFrame:
    """The fitness (eq. (13)) the search sees at ``cracks`` on experiment ``n``'s data.

    One row per crack label: the larger tip distance to the true crack (in ``L``), the
    median over seeds ``0 .. seeds-1`` of the HNN's F after each of ``epochs`` (fresh
    training; columns ``hnn_<epochs>``) and the XFEM's F at ``xfem_size`` (``xfem``).
    """

    exp = experiment(n)
    data = exp.problem.sensors.strains
    opts = {k: v for k, v in dict(hnn or {}).items() if k != "epochs"}
    model = make_model("hnn", exp.problem, **opts)
    labels = list(cracks)
    batch = [cracks[k] for k in labels for _ in range(int(seeds))]
    seed = [s for _ in labels for s in range(int(seeds))]
    xr = make_model("xfem", exp.problem, mesh_size=xfem_size).evaluate([cracks[k] for k in labels])
    rows = [{"crack": k, "distance": _tip_distance(cracks[k], exp.crack),
             "xfem": float(fitness(xr.strains[i], data))} for i, k in enumerate(labels)]
    for e in epochs:
        F = fitness(model.evaluate(batch, epochs=int(e), seed=seed).strains, data)
        F = F.reshape(len(labels), int(seeds))
        for i, row in enumerate(rows):
            row[f"hnn_{int(e)}"] = float(np.median(F[i]))
    return pd.DataFrame(rows)


def _mutated(crack: Crack, problem: Problem, count: int, delta: float,
             seed: int) -> list[Crack]:
    """``count`` mutations of ``crack`` by the search's own eq. (17) (redrawn until in the
    search space, :func:`holocrack.ga.mutate`), redrawn again while on a sensor;
    at most ``MAX_DRAWS`` draws a child."""
    rng = np.random.default_rng(seed)
    out: list[Crack] = []
    for _ in range(MAX_DRAWS * count):
        c = Crack.from_array(mutate(crack.as_array(), delta, problem.search, rng))
        if not problem.on_crack(c).any():
            out.append(c)
            if len(out) == count:
                return out
    raise RuntimeError(f"only {len(out)} of {count} mutations of {crack} with delta {delta} "
                       f"clear the sensors in {MAX_DRAWS * count} draws")


def transfer(count: int, delta: float, hnn: Mapping | None = None,
             seed: int = 0) -> tuple[pd.DataFrame, float]:
    """Transfer learning on ``count`` mutations (``delta`` in ``L``) of experiment I's crack.

    The parent, experiment I's crack, trains fresh (seed 0); each child trains
    ``transfer_epochs`` from its weights with the parent's Adam moments and step count
    (``"with Adam state"``), from its weights with fresh moments (``"fresh moments"``), and
    fresh for ``epochs`` (``"fresh"``). F of each child against the Trefftz model at the same
    crack (the reference, as no FE data exist there). Returns one row per child and the
    Trefftz model's own F against the reference FE at experiment I's crack.
    """

    exp = experiment(1)
    opts = {k: v for k, v in dict(hnn or {}).items() if k != "transfer_adam"}
    keep = make_model("hnn", exp.problem, transfer_adam=True, **opts)
    drop = make_model("hnn", exp.problem, transfer_adam=False, **opts)
    parent = keep.evaluate([exp.crack], seed=0).states[0]
    children = _mutated(exp.crack, exp.problem, count, delta, seed)
    trefftz = TrefftzModel(exp.problem)
    ref = trefftz.evaluate(children).strains
    own = float(fitness(trefftz.evaluate([exp.crack]).strains[0], exp.problem.sensors.strains))
    seeds = list(range(1, count + 1))
    runs = {"with Adam state": keep.evaluate(children, warm_start=[parent] * count, seed=seeds),
            "fresh moments": drop.evaluate(children, warm_start=[parent] * count, seed=seeds),
            "fresh": keep.evaluate(children, seed=seeds)}
    rows = [{"child": k, "mode": mode, "F": float(fitness(r.strains[k], ref[k]))}
            for mode, r in runs.items() for k in range(count)]
    return pd.DataFrame(rows), own


def kernel_checks(population: int, reps: int, hnn: Mapping | None = None) -> dict[str, float]:
    """The HNN's training kernels at experiment I's crack, seeds ``0 .. population-1``.

    CPU milliseconds per crack of a fresh evaluation and of a transferred one (from the
    fresh states) with the C kernel (best of ``reps`` after one untimed), and of one fresh
    evaluation with the torch kernel, not compiled (``torch.compile`` costs a minute or two
    on first use); the largest difference of the two kernels' sensor strains relative to the
    largest strain; the same between the population trained at once and its first crack
    trained alone (C kernel). Without a C compiler (:class:`holocrack.hnn_c.KernelUnavailable`)
    every value is NaN, so the notebook still runs.
    """

    import torch  # loaded with the HNN: the companion imports it only where one is trained

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _kernel_checks(population, reps, hnn)
    except KernelUnavailable:
        keys = ("c_fresh_ms", "c_transfer_ms", "torch_fresh_ms", "kernels_differ",
                "population_differs", "epochs", "transfer_epochs")
        return dict.fromkeys(keys, float("nan")) | {"population": population}
    finally:
        torch.set_num_threads(threads)


def _kernel_checks(population: int, reps: int, hnn: Mapping | None) -> dict[str, float]:
    """:func:`kernel_checks` on one thread."""

    exp = experiment(1, load_data=False)
    opts = {k: v for k, v in dict(hnn or {}).items() if k not in ("kernel", "compile")}
    c = make_model("hnn", exp.problem, kernel="c", **opts)
    tk = make_model("hnn", exp.problem, kernel="torch", compile=False, **opts)
    cracks, seeds = [exp.crack] * population, list(range(population))
    fresh = c.evaluate(cracks, seed=seeds)
    t_fresh = _best_cpu(lambda: c.evaluate(cracks, seed=seeds), reps) / population
    t_transfer = _best_cpu(lambda: c.evaluate(cracks, warm_start=fresh.states, seed=seeds),
                           reps) / population
    rt, t_torch = _cpu(lambda: tk.evaluate(cracks, seed=seeds))
    alone = c.evaluate(cracks[:1], seed=seeds[:1])
    scale = float(np.max(np.abs(fresh.strains)))
    return {"c_fresh_ms": 1e3 * t_fresh, "c_transfer_ms": 1e3 * t_transfer,
            "torch_fresh_ms": 1e3 * t_torch / population,
            "kernels_differ": float(np.max(np.abs(rt.strains - fresh.strains))) / scale,
            "population_differs": float(np.max(np.abs(alone.strains[0] - fresh.strains[0]))) / scale,
            "population": population, "epochs": c.epochs, "transfer_epochs": c.transfer_epochs}
