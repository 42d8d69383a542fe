"""Resumable parallel studies: many independent detection runs, each saved as it completes.

A study is a list of :class:`RunSpec` (experiment or user case, strategy, seed, noise, GA
parameters, model options). Each run is keyed by its *full* parameter set: the SHA-256 of a
canonical JSON (sorted keys, exact floats) of the strategy, seed, noise, every
:class:`~holocrack.search.GAParameters` field after defaults, the model options, and the
case itself (plate, search space, sensor positions, measured values, target) -- not file
names, so a moved file is the same run and an edited one is a new run. Model defaults are
not part of the key: each record carries its provenance instead (:mod:`holocrack.provenance`:
version, a hash of the sources, kernel, CPU), and reading a store back reports the runs
that other code computed, or whose provenance is unknown; they are kept, not recomputed
(use a new study directory, or ``make figures FRESH=1``).

The result of a run is written atomically to ``<directory>/<key>.json`` (the whole
:class:`~holocrack.run.Run`, mode ``0o666`` less the umask) the moment its worker returns
it; a study that is killed resumes where it stopped, and a finished one is read back instead
of recomputed. A stored record that cannot be read (truncated, not JSON) or whose content is
another run than its name says is named on stderr, moved aside to ``<key>.json.corrupt`` and
recomputed.

Runs are pure functions of their spec (one seed fixes everything, see
:mod:`holocrack.search`), so the results depend neither on the process count nor on the
executor; only the timing columns do. The default executor is a pool of ``spawn`` processes
with torch and BLAS on one thread each (the paper's single-CPU timings). Any
:class:`concurrent.futures.Executor` may replace it, e.g. a Dask cluster's
``distributed.Client(address).get_executor()``; with the environment variable
``HOLOCRACK_SCHEDULER=tcp://host:8786`` the default becomes that scheduler's cluster (what
``make figures SCHEDULER=...`` sets).

Faults: a run that raises is reported as failed. A worker process that dies (killed, out of
memory) is detected; the run it was computing is retried once, alone in a fresh worker, and
reported as failed when its worker dies again; workers that die before starting any run
(a broken environment) end the study after a second try. The other runs complete and are
saved, then :class:`StudyError` lists every failed run with its spec.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import pandas as pd

from .io import atomic_write_text
from .problem import Crack, Problem
from .provenance import differences, provenance
from .run import Run
from .search import (
    STRATEGIES,
    GAParameters,
    StopRules,
    check_noise,
    check_seed,
    detect,
    model_name,
)

__all__ = [
    "SCHEDULER_ENV",
    "Failure",
    "RunSpec",
    "StudyError",
    "load_spec_case",
    "outcomes",
    "run_key",
    "run_study",
    "single_threaded_env",
]

#: The environment variable naming a Dask scheduler that :func:`run_study` uses by default.
SCHEDULER_ENV = "HOLOCRACK_SCHEDULER"
#: Thread-count variables set to 1 for the default pool's workers (read when they start).
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Consecutive pools whose workers all die before starting a run, before the study gives up.
STARTUP_TRIES = 2
#: Suffix of a stored record moved aside as unreadable or not its key's run.
ASIDE = ".corrupt"
#: At most this many records moved aside per key (``.corrupt``, ``.corrupt.1``, ...).
MAX_ASIDE = 100
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 30


@dataclass(frozen=True)
class RunSpec:
    """One detection run of a study.

    The case is ``experiment`` (1, 2 or 3, the shipped data) or the pair ``data`` (sensor
    CSV) and ``problem`` (problem JSON, see :mod:`holocrack.problem_io`). ``ga`` overrides
    :class:`GAParameters` fields; ``model`` goes to the strategy's model constructor;
    ``stops`` (beyond the paper) the fields of :class:`~holocrack.search.StopRules`, the
    target-free stops (``None``: :func:`~holocrack.search.detect`'s default; part of the
    run's key only when given, so the paper's runs keep theirs).
    """

    strategy: str = "ga-hnn"
    seed: int = 0
    experiment: int | None = 1
    data: str | None = None
    problem: str | None = None
    noise: float = 0.0
    ga: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)
    stops: dict | None = None

    def __post_init__(self) -> None:
        if self.stops is not None:
            try:
                StopRules(**self.stops)
            except TypeError as e:
                raise ValueError(f"RunSpec.stops: {e}") from None
        if self.strategy not in STRATEGIES:
            raise ValueError(f"RunSpec.strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if (self.experiment is None) == (self.data is None and self.problem is None):
            raise ValueError("RunSpec needs either experiment or both data and problem")
        if self.experiment is None and (self.data is None or self.problem is None):
            raise ValueError("RunSpec needs both data (CSV) and problem (JSON)")
        check_seed(self.seed, "RunSpec.seed")
        check_noise(self.noise, "RunSpec.noise")
        try:
            _parameters(self)
        except TypeError as e:
            raise ValueError(f"RunSpec.ga: {e}") from None


@dataclass(frozen=True)
class Failure:
    """A run of a study that produced no saved record: its spec, key and why."""

    spec: RunSpec
    key: str
    reason: str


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


def _parameters(spec: RunSpec) -> GAParameters:
    """The run's GA parameters: its strategy's defaults with the spec's overrides."""
    return replace(GAParameters.defaults(spec.strategy), **spec.ga)


def _canonical(problem: Problem, target: Crack | None, spec: RunSpec) -> dict:
    s = problem.sensors
    return {
        "strategy": spec.strategy,
        "seed": int(spec.seed),
        "noise": float(spec.noise),
        "ga": _parameters(spec).record(),
        "model": {"name": model_name(spec.strategy), **spec.model},
        "plate": problem.plate.to_dict(),
        "search": problem.search.to_dict(),
        "sensors": [[z.real, z.imag] for z in s.z.tolist()],
        "strains": None if s.strains is None else s.strains.tolist(),
        "displacements": None if s.displacements is None else s.displacements.tolist(),
        "target": None if target is None else target.as_array().tolist(),
    } | ({} if spec.stops is None else {"stops": asdict(StopRules(**spec.stops))})


def _key(problem: Problem, target: Crack | None, spec: RunSpec) -> str:
    text = json.dumps(_canonical(problem, target, spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def run_key(spec: RunSpec) -> str:
    """The hex SHA-256 of the canonical JSON of the spec's full parameter set."""
    return _key(*load_spec_case(spec), spec)


# -- the worker side ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Job:
    """What a worker needs for one run: no file is read on the worker's machine."""

    spec: RunSpec
    key: str
    problem: Problem
    target: Crack | None


_STARTED = None  # the default pool's queue of started keys (set by _init_worker)
_WARM: set = set()


def _init_worker(started) -> None:
    """Default-pool worker start: torch on one thread, the queue of started runs.

    A worker that cannot start says why in one line and exits (the pool sees it die).
    """
    global _STARTED
    try:
        import torch

        torch.set_num_threads(1)
    except BaseException as e:  # noqa: BLE001 - any start-up failure ends this worker
        print(f"holocrack study worker {os.getpid()}: cannot start: {type(e).__name__}: {e}",
              file=sys.stderr, flush=True)
        os._exit(3)
    _STARTED = started


def _warm_up(spec: RunSpec) -> None:
    """Build (or compile) the HNN's training kernel once per worker, before the first timed run."""
    from .hnn import warm_up

    if spec.strategy == "ga-hnn" and "hnn" not in _WARM:
        warm_up(**{k: spec.model[k] for k in ("kernel", "compile") if k in spec.model})
        _WARM.add("hnn")


def _compute(job: _Job) -> str:
    """Compute one run (in a worker): its record, the JSON of :class:`Run`, with key and provenance."""
    import torch

    from .models import make_model

    if _STARTED is not None:
        _STARTED.put(job.key)
    torch.set_num_threads(1)
    spec = job.spec
    _warm_up(spec)
    name = model_name(spec.strategy)
    model = make_model(name, job.problem, **spec.model)
    stops = None if spec.stops is None else StopRules(**spec.stops)
    run = detect(None, job.problem, spec.strategy, spec.seed, model=model, target=job.target,
                 noise=spec.noise, parameters=_parameters(spec), stops=stops)
    run.outcome["key"] = job.key
    run.outcome["provenance"] = provenance(name, getattr(model, "kernel", None))
    return run.to_json()


# -- the store ---------------------------------------------------------------------------------


def _mismatch(outcome, key: str, spec: RunSpec) -> str | None:
    """Why a stored outcome is not the run of ``key`` and ``spec``; ``None`` when it is."""
    if not isinstance(outcome, dict):
        return "not a run record (no outcome object)"
    if outcome.get("key") != key:
        return f"holds the run {outcome.get('key')!r}, not {key} (a record copied or renamed?)"
    expected = {"strategy": spec.strategy, "seed": int(spec.seed), "noise": float(spec.noise),
                "parameters": _parameters(spec).record()}
    wrong = [k for k, v in expected.items() if outcome.get(k) != v]
    if wrong:
        return f"its {', '.join(wrong)} differ from the run of its key (an edited record?)"
    return None


def _move_aside(path: Path) -> Path:
    """Rename ``path`` to the first free ``<name>.corrupt[.n]``; returns the new path."""
    for n in range(MAX_ASIDE):
        aside = path.with_name(path.name + ASIDE + (f".{n}" if n else ""))
        if not aside.exists():
            os.replace(path, aside)
            return aside
    raise ValueError(f"{path}: {MAX_ASIDE} records are already moved aside; clean up {path.parent}")


def _read_record(path: Path, key: str, spec: RunSpec) -> Run | None:
    """The stored run at ``path``; ``None`` (moved aside, named on stderr) when it is not valid."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        why = f"cannot be read ({getattr(e, 'strerror', None) or e})"
    else:
        try:
            run = Run.from_json(text)
        except json.JSONDecodeError as e:
            why = f"truncated or not JSON ({e.msg} at line {e.lineno}, column {e.colno})"
        except (KeyError, TypeError, ValueError) as e:
            why = f"not a run record ({type(e).__name__}: {e})"
        else:
            why = _mismatch(run.outcome, key, spec)
            if why is None:
                return run
    try:
        aside = _move_aside(path)
    except OSError as e:
        raise ValueError(f"{path}: {why}; it cannot be moved aside ({e.strerror})") from None
    print(f"{path}: {why}; moved aside to {aside.name}, recomputing the run", file=sys.stderr)
    return None


def _report_provenance(directory: Path, stored: list[tuple[RunSpec, Run]]) -> None:
    """Print (stderr) how many stored runs other code computed, or have no provenance."""
    counts: Counter[str] = Counter()
    for spec, run in stored:
        for d in differences(run.outcome.get("provenance"), model_name(spec.strategy)):
            counts[d] += 1
    for d, n in sorted(counts.items()):
        what = "provenance unknown (recorded without one)" if d == "unknown" else f"other code: {d}"
        print(f"run store {directory}: {n} of {len(stored)} stored runs, {what}; kept, not "
              f"recomputed (make figures FRESH=1, or a new store, recomputes them)", file=sys.stderr)


def _check_writable(directory: Path) -> None:
    """Raise ``ValueError`` naming ``directory`` unless a record can be written there."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".write-test.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise ValueError(f"{directory}: cannot write the run store ({e.strerror or e})") from None


class _Collector:
    """Saves each returned run the moment it arrives; collects the failures."""

    def __init__(self, directory: Path, jobs: dict[str, _Job], runs: dict[str, Run], bar):
        self.directory, self.jobs, self.runs, self.bar = directory, jobs, runs, bar
        self.failures: list[Failure] = []
        self.settled: set[str] = set()

    def done(self, key: str, text: str) -> None:
        self.runs[key] = Run.from_json(text)
        path = self.directory / f"{key}.json"
        try:
            atomic_write_text(path, text + "\n")
        except OSError as e:
            self.failed(key, f"computed, but {path} cannot be written ({e.strerror}); "
                             f"the run is in StudyError.runs")
            return
        self.settled.add(key)
        self.bar.update(1)

    def failed(self, key: str, reason: str) -> None:
        self.failures.append(Failure(self.jobs[key].spec, key, reason))
        self.settled.add(key)
        self.bar.update(1)


def _describe(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}"


# -- executing the runs ------------------------------------------------------------------------


@contextmanager
def single_threaded_env() -> Iterator[None]:
    """``THREAD_ENV`` set to 1 meanwhile: read by the workers' BLAS when they start."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update({k: "1" for k in THREAD_ENV})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _ignore_sigpipe() -> None:
    """Ignore SIGPIPE again (Python's default), so that a task sent to a worker that just died
    raises in the pool instead of killing this process: ``gmsh.initialize()`` (the reference
    FE) resets it to the C default, terminate."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)


def _pool_round(keys: list[str], width: int, c: _Collector) -> tuple[set[str], str | None]:
    """Run ``keys`` on a fresh default pool of ``width`` workers.

    Returns the keys whose run had started but not finished when the pool broke (a worker
    died) and the pool's message; ``(set(), None)`` when it did not break.
    """
    _ignore_sigpipe()
    ctx = multiprocessing.get_context("spawn")
    started = ctx.SimpleQueue()
    broken = None
    with single_threaded_env(), ProcessPoolExecutor(
        width, mp_context=ctx, initializer=_init_worker, initargs=(started,)
    ) as pool:
        futures = {pool.submit(_compute, c.jobs[k]): k for k in keys}
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                text = fut.result()
            except BrokenExecutor as e:
                broken = str(e)
            except Exception as e:  # noqa: BLE001 - the run's own error, reported with its spec
                c.failed(k, _describe(e))
            else:
                c.done(k, text)
    got = set()
    while not started.empty():
        got.add(started.get())
    return ({k for k in got if k not in c.settled} if broken else set()), broken


def _run_pool(jobs: dict[str, _Job], processes: int, retries: int, c: _Collector) -> None:
    """All ``jobs`` on default pools; a pool that breaks is replaced (module notes, Faults)."""
    pending, alone = list(jobs), []  # alone: runs to retry in a pool of their own
    deaths: Counter[str] = Counter()
    startup_failures = 0
    for _ in range(len(jobs) * (retries + 3) + STARTUP_TRIES):
        if alone:
            keys, width = [alone.pop(0)], 1
        elif pending:
            keys, width, pending = pending, min(processes, len(pending)), []
        else:
            return
        unfinished, broken = _pool_round(keys, width, c)
        left = [k for k in keys if k not in c.settled and k not in unfinished]
        if broken is None:
            startup_failures = 0
            continue
        if not unfinished:
            startup_failures += 1
            if startup_failures >= STARTUP_TRIES:
                for k in left + pending + alone:
                    c.failed(k, f"the worker processes die before they start a run ({broken}); "
                                f"their stderr says why")
                return
        else:
            startup_failures = 0
        if len(unfinished) == 1:
            (k,) = unfinished
            deaths[k] += 1
            if deaths[k] > retries:
                c.failed(k, f"its worker process died {deaths[k]} times (killed, out of memory or "
                            f"crashed): {broken}")
            else:
                alone.append(k)
        else:  # several runs were in flight: retry each alone to find the one that kills
            alone.extend(sorted(unfinished))
        if width == 1 and keys[0] in left:
            alone.insert(0, keys[0])
        else:
            pending = left + pending
    raise RuntimeError("run_study: the pool loop did not end within its bound (a bug)")


def _is_death(e: BaseException) -> bool:
    """A dead worker: a broken executor, or Dask's ``KilledWorker``."""
    return isinstance(e, BrokenExecutor) or type(e).__name__ == "KilledWorker"


def _run_executor(executor: Executor, jobs: dict[str, _Job], retries: int, c: _Collector) -> None:
    """All ``jobs`` on a given executor; a run whose worker died is resubmitted ``retries`` times."""
    tries: Counter[str] = Counter()
    pending = list(jobs)
    for _ in range(retries + 1):
        futures = {}
        for k in pending:
            try:
                futures[executor.submit(_compute, jobs[k])] = k
            except Exception as e:  # noqa: BLE001 - e.g. a broken or shut-down executor
                c.failed(k, f"the executor refused the run ({_describe(e)})")
        pending = []
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                text = fut.result()
            except Exception as e:  # noqa: BLE001 - the run's own error or a dead worker
                if _is_death(e) and tries[k] < retries:
                    tries[k] += 1
                    pending.append(k)
                else:
                    died = " (its worker died)" if _is_death(e) else ""
                    c.failed(k, f"{_describe(e)}{died}")
            else:
                c.done(k, text)
    for k in pending:
        c.failed(k, f"its worker died {tries[k] + 1} times")


def _scheduler_executor(address: str) -> tuple[Executor, Callable[[], None]]:
    """The executor of the Dask cluster at ``address`` and how to close its client."""
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(f"{SCHEDULER_ENV}={address}: the Dask client needs the package "
                         f"'distributed' (pinned in environment-pip.txt)") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        raise ValueError(f"{SCHEDULER_ENV}={address}: cannot reach the Dask scheduler "
                         f"({_describe(e)})") from None
    return client.get_executor(), client.close


def _positive_int(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"run_study: {name} must be a positive integer, got {value!r}")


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
    Without one, ``$HOLOCRACK_SCHEDULER`` (a Dask scheduler address) picks that cluster.

    ``retries``: how often a run whose worker died is tried again. Each run is saved as it
    completes, so a killed study resumes where it stopped; failed runs raise
    :class:`StudyError` once every other run is done and saved.
    """
    if executor is not None and processes is not None:
        raise ValueError("run_study: give processes (the default pool) or executor, not both")
    if processes is not None:
        _positive_int("processes", processes)
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"run_study: retries must be a non-negative integer, got {retries!r}")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ValueError(f"{directory}: the run store must be a directory")
    keys, runs, jobs, stored = [], {}, {}, []
    for spec in specs:
        problem, target = load_spec_case(spec)
        key = _key(problem, target, spec)
        keys.append(key)
        if key in runs or key in jobs:
            continue
        path = directory / f"{key}.json"
        run = _read_record(path, key, spec) if path.is_file() else None
        if run is None:
            jobs[key] = _Job(spec, key, problem, target)
        else:
            runs[key] = run
            stored.append((spec, run))
    _report_provenance(directory, stored)
    failures: list[Failure] = []
    if jobs:
        _check_writable(directory)
        failures = _compute_jobs(jobs, directory, runs, processes, progress, executor, retries)
    if failures:
        raise StudyError(directory, failures, [runs.get(k) for k in keys])
    return [runs[k] for k in keys]


def _compute_jobs(
    jobs: dict[str, _Job], directory: Path, runs: dict[str, Run], processes: int | None,
    progress: bool, executor: Executor | None, retries: int,
) -> list[Failure]:
    """Compute ``jobs`` into ``runs`` (and the store); returns the failures."""
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), file=sys.stderr, unit="run", disable=not progress)
    c = _Collector(directory, jobs, runs, bar)
    close = None
    try:
        address = os.environ.get(SCHEDULER_ENV)
        if executor is None and address:
            if processes is not None:
                raise ValueError(f"run_study: processes={processes} and {SCHEDULER_ENV}={address}: "
                                 f"give one (the default pool or the Dask cluster)")
            executor, close = _scheduler_executor(address)
        if executor is None:
            _run_pool(jobs, min(processes or os.cpu_count() or 1, len(jobs)), retries, c)
        else:
            _run_executor(executor, jobs, retries, c)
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
