"""``make bench``: timing tables (printed figures, not pass/fail tests).

CPU seconds (``time.process_time``) on one torch thread, as the paper's single-CPU
comparison; the best of a few repetitions, so that a busy machine disturbs them less.
"""

from __future__ import annotations

import argparse
import math
import time

import torch

from .experiments import experiment

__all__ = ["hnn_rows", "run_bench"]


def _best(fn, reps: int) -> float:
    best = math.inf
    for _ in range(reps):
        c = time.process_time()
        fn()
        best = min(best, time.process_time() - c)
    return best


def _kernel_rows(model, sizes: tuple[int, ...], reps: int) -> list[tuple[str, float, str]]:
    exp = experiment(1, load_data=False)
    rows = []
    states = None
    for n in sizes:
        cracks = [exp.crack] * n
        r = model.evaluate(cracks, seed=list(range(n)))  # builds (or loads) the kernel
        if n == 9:
            states = r.states
        t = _best(lambda c=cracks: model.evaluate(c, seed=list(range(len(c)))), reps) / n
        rows.append((f"hnn {model.kernel} kernel, fresh 200 epochs, population {n}", t, "s/eval"))
    if states is not None:
        cracks = [exp.crack] * 9
        t = _best(lambda: model.evaluate(cracks, warm_start=states, seed=list(range(9))), reps) / 9
        rows.append((f"hnn {model.kernel} kernel, transferred 50 epochs, population 9", t, "s/eval"))
    return rows


def hnn_rows(
    reps: int = 3, sizes: tuple[int, ...] = (1, 9, 27), torch_kernel: bool = True
) -> list[tuple[str, float, str]]:
    """Amortised CPU seconds per HNN evaluation, float64: fresh 200 epochs at populations
    ``sizes`` and transferred 50 epochs at 9 with the C kernel; with ``torch_kernel`` the
    same at 9 with the compiled torch kernel, for comparison (kernels built before timing)."""
    from .hnn import HNNModel

    problem = experiment(1, load_data=False).problem
    rows = _kernel_rows(HNNModel(problem, kernel="c"), sizes, reps)
    if torch_kernel:
        rows += _kernel_rows(HNNModel(problem, kernel="torch", compile=True), (9,), reps)
    return rows


def detection_rows(seed: int = 0) -> list[tuple[str, float, str]]:
    """One full experiment-I detection per strategy: CPU seconds, generations, evaluations."""
    from .search import STRATEGIES, detect

    exp = experiment(1)
    rows = []
    for strategy in STRATEGIES:
        run = detect(None, exp.problem, strategy, seed=seed, target=exp.crack)
        o = run.outcome
        rows += [
            (f"{strategy} detection, experiment I, seed {seed}: CPU", o["cpu_seconds"], "s"),
            (f"{strategy}: generations / evaluations / converged",
             float(o["generations"]), f"gen, {o['evaluations']} eval, {o['converged']}"),
        ]
    return rows


def run_bench(args: argparse.Namespace) -> int:
    """Print every table; ``--quick`` skips the full detections."""
    from . import fem, xfem

    torch.set_num_threads(1)
    sections = [("HNN forward model", hnn_rows), ("XFEM", xfem.bench_rows)]
    if not args.quick:
        sections += [("Reference FE", fem.bench_rows), ("Detections", detection_rows)]
    for title, fn in sections:
        print(f"\n## {title}", flush=True)
        for name, value, unit in fn():
            print(f"{name:<78} {value:12.4g} {unit}", flush=True)
    return 0
