"""Resumable parallel studies: many independent detection runs, each saved as it completes.

A study is a list of :class:`RunSpec` (experiment or user case, strategy, seed, noise, GA
parameters, model options). Each run is keyed by its *full* parameter set: the SHA-256 of a
canonical JSON (sorted keys, exact floats) of the strategy, seed, noise, every
:class:`~holocrack.search.GAParameters` field after defaults, the model options, and the
case itself (plate, search space, sensor positions, measured values, target) -- not file
names, so a moved file is the same run and an edited one is a new run. Model defaults are
not part of the key: after changing a model's code, use a new study directory.

The result of a run is written atomically to ``<directory>/<key>.json`` (the whole
:class:`~holocrack.search.Run`) by the worker that computed it, the moment it completes;
a study that is killed resumes where it stopped, and a finished one is read back instead
of recomputed. Runs are pure functions of their spec (one seed fixes everything, see
:mod:`holocrack.search`), computed in ``spawn`` processes with torch and BLAS on one thread each
(the paper's single-CPU timings), so the results do not depend on the process count;
only the timing columns do.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pandas as pd

from .problem import Crack, Problem
from .search import STRATEGIES, GAParameters, Run, detect, model_name

__all__ = ["RunSpec", "load_spec_case", "outcomes", "run_key", "run_study"]


@dataclass(frozen=True)
class RunSpec:
    """One detection run of a study.

    The case is ``experiment`` (1, 2 or 3, the shipped data) or the pair ``data`` (sensor
    CSV) and ``problem`` (problem JSON, see :mod:`holocrack.problem_io`). ``ga`` overrides
    :class:`GAParameters` fields; ``model`` goes to the strategy's model constructor.
    """

    strategy: str = "ga-hnn"
    seed: int = 0
    experiment: int | None = 1
    data: str | None = None
    problem: str | None = None
    noise: float = 0.0
    ga: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"RunSpec.strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if (self.experiment is None) == (self.data is None and self.problem is None):
            raise ValueError("RunSpec needs either experiment or both data and problem")
        if self.experiment is None and (self.data is None or self.problem is None):
            raise ValueError("RunSpec needs both data (CSV) and problem (JSON)")
        GAParameters(**self.ga)


def load_spec_case(spec: RunSpec) -> tuple[Problem, Crack | None]:
    """The problem (with measured data) and target of a spec's case."""
    if spec.experiment is not None:
        from .experiments import experiment

        exp = experiment(spec.experiment)
        if exp.problem.sensors.strains is None:
            raise ValueError(f"experiment {spec.experiment} has no measured data (make reference)")
        return exp.problem, exp.crack
    from .problem_io import load_case

    return load_case(spec.data, spec.problem)


def _canonical(problem: Problem, target: Crack | None, spec: RunSpec) -> dict:
    s = problem.sensors
    return {
        "strategy": spec.strategy,
        "seed": int(spec.seed),
        "noise": float(spec.noise),
        "ga": asdict(GAParameters(**spec.ga)),
        "model": {"name": model_name(spec.strategy), **spec.model},
        "plate": problem.plate.to_dict(),
        "search": problem.search.to_dict(),
        "sensors": [[z.real, z.imag] for z in s.z.tolist()],
        "strains": None if s.strains is None else s.strains.tolist(),
        "displacements": None if s.displacements is None else s.displacements.tolist(),
        "target": None if target is None else target.as_array().tolist(),
    }


def run_key(spec: RunSpec) -> str:
    """The hex SHA-256 of the canonical JSON of the spec's full parameter set."""
    problem, target = load_spec_case(spec)
    text = json.dumps(_canonical(problem, target, spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)


_WARM: set = set()


def _warm_up(spec: RunSpec) -> None:
    """Build (or compile) the HNN's training kernel once per worker, before the first timed run."""
    from .hnn import warm_up

    if spec.strategy == "ga-hnn" and "hnn" not in _WARM:
        warm_up(**{k: spec.model[k] for k in ("kernel", "compile") if k in spec.model})
        _WARM.add("hnn")


def _compute(job: tuple[RunSpec, str, str]) -> str:
    spec, key, directory = job
    _warm_up(spec)
    problem, target = load_spec_case(spec)
    run = detect(None, problem, spec.strategy, spec.seed, target=target, noise=spec.noise,
                 parameters=GAParameters(**spec.ga), model_options=spec.model)
    run.outcome["key"] = key
    run.save(Path(directory) / f"{key}.json")
    return key


def run_study(
    specs: Sequence[RunSpec], directory, processes: int | None = None, progress: bool = True
) -> list[Run]:
    """The runs of ``specs`` (in order): read back when saved, computed in parallel otherwise.

    ``processes``: worker processes (default: the CPU count, at most the missing runs).
    Workers are always fresh ``spawn`` processes with torch, OpenMP and BLAS on one thread
    (set before they import numpy; a BLAS pool spinning on idle cores inflates
    ``time.process_time`` up to threefold), so CPU seconds mean one core. Each run is
    saved as it completes, so a killed study resumes where it stopped. As with every
    ``spawn`` pool, a script calling this needs the ``if __name__ == "__main__":`` guard.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    keys = [run_key(s) for s in specs]
    todo: dict[str, RunSpec] = {}
    for spec, key in zip(specs, keys, strict=True):
        if not (directory / f"{key}.json").is_file():
            todo.setdefault(key, spec)
    jobs = [(spec, key, str(directory)) for key, spec in todo.items()]
    if jobs:
        from tqdm import tqdm

        n = min(processes or os.cpu_count() or 1, len(jobs))
        bar = tqdm(total=len(jobs), file=sys.stderr, unit="run", disable=not progress)
        saved = {k: os.environ.get(k) for k in THREAD_ENV}
        os.environ.update({k: "1" for k in THREAD_ENV})  # read by the workers' BLAS at start
        try:
            ctx = multiprocessing.get_context("spawn")
            with ctx.Pool(n, initializer=_init_worker) as pool:
                for _ in pool.imap_unordered(_compute, jobs):
                    bar.update(1)
        finally:
            bar.close()
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return [Run.from_json((directory / f"{key}.json").read_text()) for key in keys]


def outcomes(runs: Sequence[Run]) -> pd.DataFrame:
    """One row per run: the outcome fields (GA parameters flattened as ``ga.<name>``)."""
    rows = []
    for run in runs:
        o = dict(run.outcome)
        for name, value in o.pop("parameters").items():
            o[f"ga.{name}"] = value
        o.pop("target")
        rows.append(o)
    return pd.DataFrame(rows)
