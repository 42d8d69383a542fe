"""Crack detection: the entrance that resolves a strategy and runs its genetic search.

Paper, section "Crack detection problem": the genes of a crack are its tips (eq. (12)); the
fitness is eq. (13) on the sensor strains (or displacements). The search calls only the
:class:`~holocrack.responses.Model` protocol, so the same code drives every forward model.
Seeds: one ``numpy.random.SeedSequence(seed)`` per run, spawned into three generators: the
initial population (the same for every strategy at a seed, as the paper's comparison), the
GA (parents, ``beta``, mutation, refill and the per-crack seeds handed to the model) and the
measurement noise (eq. (19)). A run is a pure function of its inputs.

Thread counts are left as they are; the paper's single-CPU timings need
``torch.set_num_threads(1)`` and ``OMP_NUM_THREADS=1`` before numpy is imported (an idle
OpenBLAS pool inflates the XFEM's ``time.process_time`` about threefold); the study's
workers (:mod:`holocrack.executors`) do both, the command line sets torch's.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict

import numpy as np
import pandas as pd

from .checks import check_noise, check_scale, check_searchable, check_seed, measured_values
from .evaluation import Evaluator
from .ga import GAParameters
from .models import make_model
from .objective import add_noise, detection_error
from .problem import Crack, Problem, Sensors
from .refine import refine as least_squares
from .responses import Model
from .run import GENES, Run
from .search import Search, distinct
from .stops import PAPER_STOPS, StopRules
from .strategies import Strategy
from .strategies import strategy as resolve

__all__ = ["detect"]


def detect(
    measurements: np.ndarray | Sensors | None,
    problem: Problem,
    strategy: str | Strategy = "ga-hnn",
    seed: int = 0,
    *,
    model: Model | None = None,
    model_options: dict | None = None,
    target: Crack | None = None,
    noise: float = 0.0,
    parameters: GAParameters | None = None,
    stops: StopRules | None = None,
    refine: bool | None = None,
    callback: Callable[[dict], None] | None = None,
    **overrides,
) -> Run:
    """Detect the crack whose model response best matches ``measurements`` (thread counts:
    module notes).

    Parameters
    ----------
    measurements : measured strains (n_s, 3) (or displacements (n_s, 2) with
        ``data="displacements"``) at ``problem.sensors``; or a :class:`Sensors`, or ``None``.
    problem : plate, sensor positions and search space.
    strategy : a name of :data:`holocrack.strategies.STRATEGIES`, or a :class:`Strategy`.
    seed : fixes everything random (module notes).
    model : the forward model; by default the strategy's, with ``model_options``.
    target : the true crack, when known: the radius termination and E.
    noise : level ``m`` of eq. (19) added to the measurements (0.05 is 5 %).
    parameters, overrides : :class:`GAParameters` (default: the strategy's), with
        keyword overrides, e.g. ``max_generations=50``.
    stops : the stops that need no target (:class:`StopRules`); by default
        :data:`PAPER_STOPS` with a target (the paper's benchmarks are unchanged) and
        ``StopRules(noise=noise or None)`` without one.
    refine : refine the best crack by least squares and give its uncertainty
        (:mod:`holocrack.refine`, with the search's model where it supports least squares,
        else the Trefftz model; strains only); by default the strategy's ``refine``. The
        record is ``outcome["refined"]``; the search's own fields are unchanged.
    callback : called with each generation's record (a dict) as it completes.
    """
    s, par, refine = _settings(strategy, parameters, overrides, refine)
    seed, noise = check_seed(seed), check_noise(noise)
    check_searchable(problem, s.deltas(par), target, par.radius)
    if stops is None:
        stops = PAPER_STOPS if target is not None else StopRules(noise=noise or None)
    clocks = time.process_time(), time.perf_counter()
    init_rng, rng, noise_rng = (np.random.default_rng(q) for q in np.random.SeedSequence(seed).spawn(3))
    measured = measured_values(measurements, problem, par.data)
    if par.data == "strains":
        check_scale(problem, measured, "detect: measurements")
    measured = add_noise(measured, noise, noise_rng) if noise else measured
    model = _model(s, par, problem, model, model_options)
    ga = Search(s, problem, par, Evaluator(model, measured, par.data, rng), rng, target=target,
                rules=stops, clocks=clocks, callback=callback)
    ga.start(init_rng)
    outcome = _outcome(ga, ga.run(), seed, noise, clocks)
    if refine:
        known = stops.noise if stops.noise is not None else (noise or None)
        outcome["refined"] = _refined(problem, measured, Crack.from_array(ga.best().genes), model,
                                      known, target)  # fmt: skip
    return Run(outcome, pd.DataFrame(ga.gen_rows), pd.DataFrame(ga.pop_rows))


def _settings(strategy, parameters, overrides, refine) -> tuple[Strategy, GAParameters, bool]:
    """The strategy resolved, its GA parameters with the overrides, and whether to refine;
    the polish and the refinement fit strains, so they are refused on displacements."""
    s = resolve(strategy)
    try:
        par = s.parameters(parameters, **overrides)
    except ValueError as e:
        raise ValueError(f"detect: {e}") from None
    if not (refine is None or isinstance(refine, bool | np.bool_)):
        raise ValueError(f"detect: refine must be True, False or None (the strategy's), "
                         f"got {refine!r}")
    refine = s.refine if refine is None else bool(refine)
    if par.polish and par.data != "strains":
        raise ValueError("detect: GAParameters.polish refines on strains; use polish=False "
                         "with data='displacements'")
    if refine and par.data != "strains":
        raise ValueError("detect: the refinement fits strains; use refine=False with "
                         "data='displacements'")
    return s, par, refine


def _model(s: Strategy, par: GAParameters, problem: Problem, model: Model | None,
           options: dict | None) -> Model:
    """The search's model: ``model``, or the strategy's built with ``options``; the polish
    needs one that supports least squares."""
    if model is None:
        model = make_model(s.model, problem, **s.options(options))
    if par.polish and not getattr(model, "supports_least_squares", False):
        raise ValueError(f"detect: GAParameters.polish refines by least squares through the "
                         f"search's model, which needs one that supports it (the Trefftz model), "
                         f"not {type(model).__name__}; use polish=False or ga-trefftz")
    return model


def _outcome(ga: Search, stop: str, seed: int, noise: float, clocks: tuple[float, float]) -> dict:
    """The run's outcome record (:class:`~holocrack.run.Run`) from its finished search."""
    best, evaluate, par, target = ga.best(), ga.evaluate, ga.par, ga.target
    if not math.isfinite(best.fitness):
        raise RuntimeError(
            f"no crack of {evaluate.evaluations} evaluated in {ga.generation} generations has a "
            f"finite fitness (the model failed on every one): no detection to report"
        )
    return {
        "strategy": ga.strategy.name,
        "seed": int(seed),
        "noise": float(noise),
        **dict(zip(GENES, best.genes, strict=True)),
        "best_fitness": best.fitness,
        "converged": stop != "max_generations",
        "stop": stop,
        "generations": ga.generation,
        "evaluations": evaluate.evaluations,
        "unconverged_evaluations": evaluate.unconverged,
        "cpu_seconds": time.process_time() - clocks[0],
        "wall_seconds": time.perf_counter() - clocks[1],
        "switch_generation": ga.switch,
        **({"restarts": ga.restarts} if par.restart is not None else {}),
        "detection_error": None if target is None else detection_error(
            Crack.from_array(best.genes), target
        ),
        "target": None if target is None else target.as_array().tolist(),
        "hit": None if ga.hit is None else list(ga.hit.genes),
        "parameters": par.record(),
    } | ({} if ga.rules == PAPER_STOPS else {"stops": asdict(ga.rules),
                                               "candidates": _candidates(ga)})


def _candidates(ga: Search) -> list[dict]:
    """The distinct cracks the starts of a target-free search ended at, best first: the
    basins a posterior sampler starts from."""
    return [{**dict(zip(GENES, m.genes, strict=True)), "fitness": m.fitness}
            for m in distinct([*ga.minima, ga.best()])]


def _refined(problem: Problem, measured: np.ndarray, best: Crack, model: Model,
             noise: float | None, target: Crack | None) -> dict:
    """The :func:`holocrack.refine.refine` of the search's best crack, as a record."""
    c0 = time.process_time()
    if not getattr(model, "supports_least_squares", False):
        model = make_model("trefftz", problem)
    ref = least_squares(problem, measured, best, model, noise=noise)
    return {
        **dict(zip(GENES, ref.crack.as_array().tolist(), strict=True)),
        "fitness": ref.fitness, "iterations": ref.iterations, "status": ref.status,
        "uncertainty": ref.uncertainty.to_dict(),
        "detection_error": None if target is None else detection_error(ref.crack, target),
        "cpu_seconds": time.process_time() - c0,
    }  # fmt: skip
