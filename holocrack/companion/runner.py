"""Executing the notebooks with papermill: what ``make figures`` runs
(``python -m holocrack.companion``).

SIGTERM (what ``kill``, ``timeout`` and batch schedulers send) and SIGINT (Ctrl-C) end every
process the runner started -- the kernels first (each stops its study's workers, which have
saved every run they completed), then the notebook workers, which return as their kernel
dies -- and print one line: the same command resumes from the run store.

``make figures SCHEDULER=tcp://host:8786`` sets ``$HOLOCRACK_SCHEDULER``: each notebook's
studies then compute their missing runs on that Dask cluster, which wins over the
``processes`` every notebook is given (:func:`holocrack.study.run_study`: that count sizes
only the default pool and the notebooks' other parallel work, on this machine).
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing
import os
import shutil
import signal
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import psutil

from ..executors import SCHEDULER_ENV
from .drawings import write_flowcharts
from .figures import NEEDS, NOTEBOOKS, START_ORDER
from .profiles import PROFILES, ROOT, figures_dir, store_dir

# jsonschema imports its optional IRI format check, rfc3987_syntax, which compiles a grammar:
# 1.6 s in every process that imports nbformat. A notebook's schema has no IRI: leave it out.
sys.modules.setdefault("rfc3987_syntax", None)
import nbformat  # noqa: E402
import papermill  # noqa: E402

__all__ = ["Interrupted", "describe_failure", "execute", "execute_all", "main",
           "notebook_parameters"]

#: Seconds the runner's processes have to end after SIGTERM before SIGKILL.
GRACE = 10.0


class Interrupted(Exception):
    """The runner got ``signal`` (SIGTERM or SIGINT); every process it started has ended."""

    def __init__(self, sig: signal.Signals) -> None:
        super().__init__(sig.name)
        self.signal = sig


def _end_kernels() -> None:
    """SIGTERM to the kernels among this process's descendants (each stops its study's pool
    itself, :mod:`holocrack.executors`, whose workers and resource trackers end with it),
    SIGKILL to those left after :data:`GRACE` seconds. The notebook workers then see their
    kernel die and return, so that their pool shuts down in order: signalling the workers or
    the trackers directly races multiprocessing's own cleanup (a tracker then prints a
    traceback)."""
    kernels = [p for p in psutil.Process().children(recursive=True) if _is_kernel(p)]
    for p in kernels:
        try:
            p.terminate()
        except psutil.NoSuchProcess:
            pass
    _, alive = psutil.wait_procs(kernels, timeout=GRACE)
    for p in alive:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass


def _is_kernel(p: psutil.Process) -> bool:
    try:
        return any("ipykernel" in part for part in p.cmdline())
    except psutil.Error:
        return False


def _ignore_sigint() -> None:
    """A notebook worker leaves Ctrl-C to the runner (a terminal sends it to the whole
    process group), which ends the workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _on_signal(signum: int, frame: Any) -> None:
    for sig in (signal.SIGTERM, signal.SIGINT):  # a second Ctrl-C must not cut the ending short
        signal.signal(sig, signal.SIG_IGN)
    _end_kernels()
    raise Interrupted(signal.Signals(signum))

def notebook_parameters(name: str) -> dict[str, str]:
    """The parameters of ``notebooks/<name>.ipynb``: name to its default (source text)."""

    found = papermill.inspect_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"))
    return {k: v["default"] for k, v in found.items()}


def _fold_injected_parameters(target: Path) -> None:
    """Fold the parameter cell papermill injected, as every code cell of the book."""

    nb = nbformat.read(target, as_version=4)
    for cell in nb.cells:
        tags = cell.metadata.setdefault("tags", [])
        if "injected-parameters" in tags and "hide-input" not in tags:
            tags.append("hide-input")
    nbformat.write(nb, target)


def execute(name: str, out_dir: Path, parameters: dict[str, Any], log: bool = True) -> Path:
    """Execute ``notebooks/<name>.ipynb`` with papermill into ``<out_dir>/<name>.ipynb``.

    The kernel is ``python3`` (the venv's), the working directory ``notebooks/``. A
    parameter the notebook does not declare is an error. With ``log`` the notebook's
    output (stderr included: run-store lines, progress) goes to this process's log.
    """

    unknown = sorted(set(parameters) - set(notebook_parameters(name)))
    if unknown:
        raise ValueError(f"notebook {name} has no parameters {unknown}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.ipynb"
    papermill.execute_notebook(
        str(ROOT / "notebooks" / f"{name}.ipynb"), str(target), parameters=parameters,
        kernel_name="python3", cwd=str(ROOT / "notebooks"), progress_bar=False,
        log_output=log, stdout_file=None,
    )
    _fold_injected_parameters(target)
    return target


def describe_failure(e: BaseException) -> str:
    """One line for a failed notebook: a cell's error as its name and the first line of its
    message (not papermill's rule of dashes), any other error as its type and first line."""
    ename, evalue = getattr(e, "ename", None), getattr(e, "evalue", None)
    if ename is not None:
        first = str(evalue or "").strip().splitlines()
        cell = getattr(e, "exec_count", None)
        return f"{ename}: {first[0] if first else ''} (cell In [{cell}])"
    first = str(e).strip().splitlines()
    return f"{type(e).__name__}: {first[0] if first else ''}"


def _execute_task(name: str, out_dir: str, parameters: dict[str, Any]) -> str | None:
    """:func:`execute` in a worker process, its log lines marked with ``name``; the error
    (:func:`describe_failure`) instead of raising, so that a failure never has to cross
    processes."""
    logging.basicConfig(level=logging.INFO, format=f"    {name}: %(message)s", force=True)
    try:
        execute(name, Path(out_dir), parameters)
    except Exception as e:  # reported by name to the parent
        return describe_failure(e)
    return None


def execute_all(names: Sequence[str], out_dir: Path, parameters: Callable[[str], dict],
                jobs: int) -> dict[str, str]:
    """Execute ``names`` (:func:`execute`), up to ``jobs`` at once in worker processes, each
    after the notebooks it :data:`~holocrack.companion.figures.NEEDS` among ``names``, in
    :data:`~holocrack.companion.figures.START_ORDER`. Progress goes to stdout. Returns the
    notebooks that failed, or were
    not run because one they need failed, with the reason; the others still run.
    """
    waiting = [n for n in START_ORDER if n in names]
    running: dict[Future, tuple[str, float]] = {}
    done: set[str] = set()
    failed: dict[str, str] = {}
    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max(1, min(jobs, len(waiting))), mp_context=ctx,
                             initializer=_ignore_sigint) as pool:
        while waiting or running:
            for name in list(waiting):
                needs = [d for d in NEEDS.get(name, ()) if d in names]
                lost = [d for d in needs if d in failed]
                if lost:
                    waiting.remove(name)
                    failed[name] = f"not run: it needs {', '.join(lost)}, which did not run"
                elif len(running) < jobs and all(d in done for d in needs):
                    waiting.remove(name)
                    print(f"[{time.perf_counter() - t0:5.0f} s] {name} starts", flush=True)
                    future = pool.submit(_execute_task, name, str(out_dir), parameters(name))
                    running[future] = (name, time.perf_counter())
            if not running:
                break
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                name, start = running.pop(future)
                error = future.result()
                took = f"{time.perf_counter() - start:.0f} s"
                if error is None:
                    done.add(name)
                    print(f"[{time.perf_counter() - t0:5.0f} s] {name} done in {took}", flush=True)
                else:
                    failed[name] = error
                    print(f"[{time.perf_counter() - t0:5.0f} s] {name} FAILED after {took}: "
                          f"{error}", flush=True)
    return failed


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m holocrack.companion",
                                     description="Execute the figure notebooks with papermill.")
    parser.add_argument("--profile", choices=PROFILES, default="paper")
    parser.add_argument("--out", default=str(ROOT / "book" / "results"),
                        help="where the executed notebooks go (the book reads book/results)")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the profile's run store first: recompute every run")
    parser.add_argument("--store", default=None,
                        help="the run store (default results/<profile>): given to every "
                             "notebook that has a store parameter")
    parser.add_argument("--only", nargs="+", choices=NOTEBOOKS, help="these notebooks only")
    parser.add_argument("--processes", type=int, default=None,
                        help="worker processes of each notebook's studies (default: the CPU "
                             "count shared among the --jobs notebooks, at least 1)")
    parser.add_argument("--jobs", type=int, default=2,
                        help="notebooks executing at once (default 2), each after those it "
                             "needs (figures.NEEDS)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the book's flowcharts, execute the notebooks (``make figures``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    for flag in ("processes", "jobs"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            parser.error(f"--{flag} must be a positive integer, got {value}")
    write_flowcharts(ROOT / "book" / "images")
    store = store_dir(args.profile, args.store)
    if args.fresh and store.is_dir():
        print(f"FRESH: removing the run store {store}", flush=True)
        shutil.rmtree(store)
    names = tuple(dict.fromkeys(args.only or NOTEBOOKS))

    # as many busy processes as CPUs: more only slow each run (cache sharing, switches)
    processes = args.processes or max(1, (os.cpu_count() or 1) // args.jobs)

    def parameters(name: str) -> dict[str, Any]:
        params: dict[str, Any] = {"profile": args.profile}
        declared = notebook_parameters(name)
        if "processes" in declared:
            params["processes"] = processes
        if args.store is not None and "store" in declared:
            params["store"] = str(Path(args.store).resolve())
        return params

    t0 = time.perf_counter()
    address = os.environ.get(SCHEDULER_ENV)
    where = (f"missing runs on the Dask cluster {address} ({SCHEDULER_ENV}), {processes} "
             f"process(es) each for other work" if address else f"{processes} study process(es) each")
    print(f"{len(names)} notebooks (profile {args.profile}), {args.jobs} at once, {where}",
          flush=True)
    handlers = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        failed = execute_all(names, Path(args.out), parameters, args.jobs)
    except Interrupted as e:
        print(f"python -m holocrack.companion: interrupted by {e}; every run completed so far is "
              f"saved in {store}, and the same command resumes there", file=sys.stderr, flush=True)
        return 128 + e.signal
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    print(f"{len(names) - len(failed)} of {len(names)} notebooks in "
          f"{time.perf_counter() - t0:.0f} s; figures in {figures_dir(args.profile)}", flush=True)
    for name, reason in failed.items():
        print(f"FAILED {name}: {reason} (its executed cells: {Path(args.out) / name}.ipynb)",
              flush=True)
    return 1 if failed else 0
