"""Executing a study's runs: worker pools of fresh processes, any Executor, a Dask cluster.

Runs are pure functions of their spec, so the results depend neither on the process count
nor on the executor; only the timing columns do. The default executor is a pool of ``spawn``
processes with torch and BLAS on one thread each (the paper's single-CPU timings).

Faults: a run that raises is reported as failed. A worker process that dies (killed, out of
memory) is detected; the run it was computing is retried once, alone in a fresh worker, and
reported as failed when its worker dies again; workers that die before starting any run
(a broken environment) end the study after a second try. Every attempt of a run is submitted
with its attempt number (:func:`compute`'s ``attempt``), so an executor that keys its tasks
by their arguments (Dask: ``client.submit`` is pure by default) gives a retry a fresh key
instead of the failed task's result.

Signals: while a default pool runs (:func:`spawn_pool`, in the main thread), SIGTERM raises
:class:`StudyInterrupted`; that, Ctrl-C (``KeyboardInterrupt``) or any other error leaving the
pool cancels its queued runs and terminates its workers at once, so that no worker (nor the
resource tracker, which exits with the last of them) outlives the study's process. The runs
saved so far are kept; the study resumes where it stopped. The old SIGTERM handler is
restored after the pool. A process that ends with no chance to stop its pool (SIGKILL, out of
memory) leaves workers that notice within :data:`PARENT_POLL` seconds and exit.
"""

from __future__ import annotations

import copy
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass

from .detection import detect
from .models import built_models, make_model, warm_up
from .problem import Crack, Problem
from .provenance import provenance
from .records import Collector
from .spec import RunSpec

__all__ = ["CONNECT_TIMEOUT", "PARENT_POLL", "SCHEDULER_ENV", "STARTUP_TRIES", "STOP_TIMEOUT",
           "THREAD_ENV", "Job",
           "StudyInterrupted", "compute", "parallel_map", "run_executor", "run_pool",
           "scheduler_executor", "single_threaded_env", "spawn_pool"]

#: The environment variable naming a Dask scheduler that ``run_study`` uses by default.
SCHEDULER_ENV = "HOLOCRACK_SCHEDULER"
#: Thread-count variables set to 1 for the default pool's workers (read when they start).
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Consecutive pools whose workers all die before starting a run, before the study gives up.
STARTUP_TRIES = 2
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 30
#: Seconds a terminated pool worker may take to exit before it is killed.
STOP_TIMEOUT = 5
#: Seconds between a default-pool worker's looks at whether its study's process still lives.
PARENT_POLL = 1.0


class StudyInterrupted(BaseException):
    """SIGTERM ended a study's pool (its workers are terminated; saved runs are kept).

    Like ``KeyboardInterrupt`` not an ``Exception``: no handler of a run's own errors takes it
    for the run's failure.
    """


@dataclass(frozen=True)
class Job:
    """What a worker needs for one run: no file is read on the worker's machine."""

    spec: RunSpec
    key: str
    problem: Problem
    target: Crack | None


_STARTED = None  # the default pool's queue of started keys (set by _init_worker)
_WARM: set = set()


def _init_worker(started=None, torch_threads: bool = False) -> None:
    """Default-pool worker start: the queue of started runs and, for the HNN's runs, torch on
    one thread.

    A worker that cannot start says why in one line and exits (the pool sees it die); one
    whose study's process is gone exits (:func:`_watch_parent`).
    """
    global _STARTED
    _watch_parent(os.getppid())
    try:
        if torch_threads:
            import torch  # the HNN's alone: a pool of other models loads no torch (3 s)

            torch.set_num_threads(1)
    except BaseException as e:  # noqa: BLE001 - any start-up failure ends this worker
        print(f"holocrack study worker {os.getpid()}: cannot start: {type(e).__name__}: {e}",
              file=sys.stderr, flush=True)
        os._exit(3)
    _STARTED = started


def compute(job: Job, attempt: int = 0) -> str:
    """Compute one run (in a worker): its record, the JSON of :class:`~holocrack.run.Run`,
    with key and provenance (the modules of the models the run built, measured).

    ``attempt`` (0 for the first) changes nothing in the run: it makes each attempt's
    arguments, hence its key on an executor that keys tasks by them (Dask), its own.

    The run computes on a deep copy of ``job``: a job unpickled from a Dask message may hold
    its arrays at any byte offset of the message, and torch's complex kernels (the HNN's)
    end the worker with a segmentation fault on a misaligned array; numpy allocates the
    copy's arrays aligned.
    """
    job = copy.deepcopy(job)
    if _STARTED is not None:
        _STARTED.put(job.key)
    spec, s = job.spec, job.spec.resolved
    if s.model not in _WARM:  # the kernel's build or compile before the first timed run
        warm_up(s.model, **spec.model)
        _WARM.add(s.model)
    with built_models() as modules:
        model = make_model(s.model, job.problem, **s.options(spec.model))
        if "torch" in sys.modules:  # loaded by the model (the HNN): one thread, any executor
            sys.modules["torch"].set_num_threads(1)
        run = detect(None, job.problem, s, spec.seed, model=model, target=job.target,
                     noise=spec.noise, parameters=spec.parameters(), stops=spec.stop_rules())
    run.outcome["key"] = job.key
    run.outcome["provenance"] = provenance(s.model, modules, getattr(model, "kernel", None))
    return run.to_json()


def _watch_parent(parent: int) -> None:
    """Exit this worker (status 4) once its parent ``parent`` is gone: a study killed with
    SIGKILL cannot stop its pool, and an orphan would compute its run for nobody."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(4)

    threading.Thread(target=watch, name="holocrack-parent-watch", daemon=True).start()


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


@contextmanager
def spawn_pool(width: int, started=None, torch_threads: bool = False) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``width`` fresh ``spawn`` workers, OpenMP and BLAS on one thread each
    (``started``: a queue that receives each run's key as it starts; ``torch_threads``:
    torch loaded and on one thread at the start, for the HNN)."""
    _ignore_sigpipe()
    ctx = multiprocessing.get_context("spawn")
    with single_threaded_env(), ProcessPoolExecutor(
        width, mp_context=ctx, initializer=_init_worker, initargs=(started, torch_threads)
    ) as pool, _sigterm_raises():
        try:
            yield pool
        except BaseException:
            _stop(pool)
            raise


@contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Meanwhile SIGTERM raises :class:`StudyInterrupted` (once) in the main thread; the old
    handler is restored after. Elsewhere than in the main thread, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raised = []

    def handler(signum, frame):
        if not raised:  # a second SIGTERM while the pool stops changes nothing
            raised.append(signum)
            raise StudyInterrupted("terminated by SIGTERM: the study's worker processes are "
                                   "stopped")

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued runs of ``pool`` and terminate its workers (killed after
    :data:`STOP_TIMEOUT` seconds), so that leaving the pool waits for no run."""
    workers = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in workers:
        if p.is_alive():
            p.terminate()
    for p in workers:
        p.join(STOP_TIMEOUT)
        if p.is_alive():
            p.kill()
            p.join(STOP_TIMEOUT)


def parallel_map(fn: Callable, tasks: Sequence[tuple], processes: int | None = None) -> list:
    """``[fn(*t) for t in tasks]`` on a :func:`spawn_pool` of ``processes`` workers (default:
    one per CPU, at most one per task; in this process when that is one)."""
    width = min(processes or os.cpu_count() or 1, len(tasks))
    if width <= 1:
        return [fn(*t) for t in tasks]
    with spawn_pool(width) as pool:
        return list(pool.map(fn, *zip(*tasks)))


def _ignore_sigpipe() -> None:
    """Ignore SIGPIPE again (Python's default), so that a task sent to a worker that just died
    raises in the pool instead of killing this process: ``gmsh.initialize()`` (the reference
    FE) resets it to the C default, terminate."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)


def _describe(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}"


def _pool_round(keys: list[str], width: int, c: Collector) -> tuple[set[str], str | None]:
    """Run ``keys`` on a fresh default pool of ``width`` workers.

    Returns the keys whose run had started but not finished when the pool broke (a worker
    died) and the pool's message; ``(set(), None)`` when it did not break.
    """
    started = multiprocessing.get_context("spawn").SimpleQueue()
    broken = None
    hnn = any(c.jobs[k].spec.resolved.model == "hnn" for k in keys)
    with spawn_pool(width, started, torch_threads=hnn) as pool:
        futures = {pool.submit(compute, c.jobs[k]): k for k in keys}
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


def run_pool(jobs: dict[str, Job], processes: int, retries: int, c: Collector) -> None:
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
        startup_failures = 0 if unfinished else startup_failures + 1
        if startup_failures >= STARTUP_TRIES:
            for k in left + pending + alone:
                c.failed(k, f"the worker processes die before they start a run ({broken}); "
                            f"their stderr says why")
            return
        alone.extend(_deaths(unfinished, deaths, retries, broken, c))
        if width == 1 and keys[0] in left:
            alone.insert(0, keys[0])
        else:
            pending = left + pending
    raise RuntimeError("run_study: the pool loop did not end within its bound (a bug)")


def _deaths(unfinished: set[str], deaths: Counter, retries: int, broken: str,
            c: Collector) -> list[str]:
    """The runs to retry alone after a pool broke with ``unfinished`` in flight: the one run
    that was, unless its worker died more than ``retries`` times (then it failed); each of
    several, to find the one that kills."""
    if len(unfinished) != 1:
        return sorted(unfinished)
    (k,) = unfinished
    deaths[k] += 1
    if deaths[k] > retries:
        c.failed(k, f"its worker process died {deaths[k]} times (killed, out of memory or "
                    f"crashed): {broken}")
        return []
    return [k]


def _is_death(e: BaseException) -> bool:
    """A dead worker: a broken executor, or Dask's ``KilledWorker``."""
    return isinstance(e, BrokenExecutor) or type(e).__name__ == "KilledWorker"


def run_executor(executor: Executor, jobs: dict[str, Job], retries: int, c: Collector) -> None:
    """All ``jobs`` on a given executor; a run whose worker died is resubmitted ``retries``
    times, each attempt with its number (a fresh Dask key: the module notes)."""
    tries: Counter[str] = Counter()
    pending = list(jobs)
    for _ in range(retries + 1):
        futures = {}
        for k in pending:
            try:
                futures[executor.submit(compute, jobs[k], tries[k])] = k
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


def scheduler_executor(address: str) -> tuple[Executor, Callable[[], None]]:
    """The executor of the Dask cluster at ``address`` and how to close its client."""
    try:
        from distributed import Client  # optional: only a study given a scheduler needs Dask
    except ImportError:
        raise ValueError(f"{SCHEDULER_ENV}={address}: the Dask client needs the package "
                         f"'distributed' (pinned in environment-pip.txt)") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        raise ValueError(f"{SCHEDULER_ENV}={address}: cannot reach the Dask scheduler "
                         f"({_describe(e)})") from None
    return client.get_executor(), client.close
