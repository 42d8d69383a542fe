"""Resumable parallel studies: many independent detection runs, each saved as it completes.

A study is a list of :class:`~holocrack.spec.RunSpec` (experiment or user case, strategy,
seed, noise, GA parameters, model options), each keyed by its full parameter set
(:mod:`holocrack.spec`). Each run is saved the moment it completes (:mod:`holocrack.records`),
so a killed study resumes where it stopped; stored runs are read back, and those that other
code computed are reported, kept, not recomputed (use a new study directory, or
``make figures FRESH=1``). The runs execute on a pool of fresh processes, any
:class:`concurrent.futures.Executor`, or the Dask cluster that ``HOLOCRACK_SCHEDULER``
names (:mod:`holocrack.executors`, which also says what happens when a worker dies, and to
SIGTERM). Failed runs raise :class:`StudyError` once every other run is done and saved.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from .executors import (
    SCHEDULER_ENV,
    Job,
    StudyInterrupted,
    run_executor,
    run_pool,
    scheduler_executor,
    single_threaded_env,
)
from .records import Collector, Failure, check_writable, read_record, report_provenance
from .run import Run
from .spec import RunSpec, load_spec_case, run_key, spec_key

__all__ = [
    "SCHEDULER_ENV",
    "Failure",
    "RunSpec",
    "StudyError",
    "StudyInterrupted",
    "load_spec_case",
    "outcomes",
    "run_key",
    "run_study",
    "single_threaded_env",
]


class StudyError(RuntimeError):
    """Some runs of a study failed; every other run is saved.

    ``failures``: the :class:`Failure` of each; ``runs``: the runs in the order of the
    specs, ``None`` where none was computed (a run computed but not saved is here).
    """

    def __init__(self, directory: Path, failures: list[Failure], runs: list[Run | None]):
        self.failures, self.runs = failures, runs
        lines = [f"  {f.spec} (key {f.key[:12]}): {f.reason}" for f in failures]
        ok = sum(r is not None for r in runs)
        super().__init__(
            f"{len(failures)} run(s) of the study in {directory} failed; {ok} of {len(runs)} "
            f"are done and saved:\n" + "\n".join(lines)
        )


def _check_arguments(processes, executor, retries) -> None:
    if executor is not None and processes is not None:
        raise ValueError("run_study: give processes (the default pool) or executor, not both")
    if processes is not None and (isinstance(processes, bool) or not isinstance(processes, int)
                                  or processes < 1):
        raise ValueError(f"run_study: processes must be a positive integer, got {processes!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"run_study: retries must be a non-negative integer, got {retries!r}")


def run_study(
    specs: Sequence[RunSpec],
    directory,
    processes: int | None = None,
    progress: bool = True,
    executor: Executor | None = None,
    retries: int = 1,
) -> list[Run]:
    """The runs of ``specs`` (in order): read back when saved, computed in parallel otherwise.

    ``processes``: worker processes of the default pool (default: the CPU count, at most the
    missing runs). Workers are fresh ``spawn`` processes with torch, OpenMP and BLAS on one
    thread (set before they import numpy; a BLAS pool spinning on idle cores inflates
    ``time.process_time`` up to threefold), so CPU seconds mean one core. As with every
    ``spawn`` pool, a script calling this needs the ``if __name__ == "__main__":`` guard.

    ``executor``: any :class:`concurrent.futures.Executor` instead of the default pool (not
    with ``processes``), e.g. ``distributed.Client(address).get_executor()`` (start its
    workers with one thread each and ``OMP_NUM_THREADS=1`` for comparable CPU seconds).
    Without one, ``$HOLOCRACK_SCHEDULER`` (a Dask scheduler address, what ``make figures
    SCHEDULER=...`` sets) picks that cluster, and the cluster wins: ``processes`` sizes only
    the default pool, which is then not used, so it is ignored (one line on stderr says so;
    the notebooks pass it for their other parallel work).

    SIGTERM (or Ctrl-C) during the default pool stops its workers at once and raises
    :class:`StudyInterrupted` (``KeyboardInterrupt`` for Ctrl-C), naming the store: the runs
    saved so far are kept and the study resumes where it stopped.

    ``retries``: how often a run whose worker died is tried again. Each run is saved as it
    completes, so a killed study resumes where it stopped; failed runs raise
    :class:`StudyError` once every other run is done and saved.
    """
    _check_arguments(processes, executor, retries)
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ValueError(f"{directory}: the run store must be a directory")
    keys, runs, jobs, stored = [], {}, {}, []
    for spec in specs:
        problem, target = load_spec_case(spec)
        key = spec_key(problem, target, spec)
        keys.append(key)
        if key in runs or key in jobs:
            continue
        path = directory / f"{key}.json"
        run = read_record(path, key, spec) if path.is_file() else None
        if run is None:
            jobs[key] = Job(spec, key, problem, target)
        else:
            runs[key] = run
            stored.append((spec, run))
    report_provenance(directory, stored)
    failures: list[Failure] = []
    t0 = time.perf_counter()
    if jobs:
        check_writable(directory)
        failures = _compute_jobs(jobs, directory, runs, processes, progress, executor, retries)
    if progress:
        print(f"{len(specs)} runs: {len(stored)} from the store {directory.name}/, {len(jobs)} "
              f"computed in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    if failures:
        raise StudyError(directory, failures, [runs.get(k) for k in keys])
    return [runs[k] for k in keys]


def _compute_jobs(
    jobs: dict[str, Job], directory: Path, runs: dict[str, Run], processes: int | None,
    progress: bool, executor: Executor | None, retries: int,
) -> list[Failure]:
    """Compute ``jobs`` into ``runs`` (and the store); returns the failures."""
    bar = tqdm(total=len(jobs), file=sys.stderr, unit="run", disable=not progress)
    c = Collector(directory, jobs, runs, bar)
    close = None
    try:
        address = os.environ.get(SCHEDULER_ENV)
        if executor is None and address:
            if processes is not None:
                print(f"run_study: {SCHEDULER_ENV}={address}: the Dask cluster computes the "
                      f"{len(jobs)} missing run(s); processes={processes} (the default pool's) is "
                      f"ignored", file=sys.stderr)
            executor, close = scheduler_executor(address)
        if executor is None:
            run_pool(jobs, min(processes or os.cpu_count() or 1, len(jobs)), retries, c)
        else:
            run_executor(executor, jobs, retries, c)
    except StudyInterrupted as e:
        failed = {f.key for f in c.failures}
        saved = sum(k in runs and k not in failed for k in jobs)
        raise StudyInterrupted(f"run_study: {e}; {saved} of the {len(jobs)} missing runs are saved "
                               f"in {directory}, the same study resumes there") from None
    finally:
        bar.close()
        if close is not None:
            close()
    return c.failures


def outcomes(runs: Sequence[Run]) -> pd.DataFrame:
    """One row per run: the outcome fields (GA parameters flattened as ``ga.<name>``;
    the provenance left out)."""
    rows = []
    for run in runs:
        o = dict(run.outcome)
        for name, value in o.pop("parameters").items():
            o[f"ga.{name}"] = value
        o.pop("target")
        o.pop("provenance", None)
        rows.append(o)
    return pd.DataFrame(rows)
