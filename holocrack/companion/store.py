"""The run store: the resumable :func:`~holocrack.study.run_study` directory, one JSON a run,
read into DataFrames."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..run import Run
from ..study import RunSpec, outcomes, run_study

__all__ = ["load_runs", "long_range", "table"]


def load_runs(specs: Sequence[RunSpec], store: Path, processes: int | None = None) -> list[Run]:
    """The runs of ``specs``: read from ``store``, the missing ones computed (and saved).

    How many runs were stored and how many computed goes to stderr
    (:func:`~holocrack.study.run_study`): the ``make figures`` log shows it, the book (which
    drops stderr) does not.
    """
    return run_study(specs, Path(store), processes=processes)


def long_range(run: Run) -> tuple[int, float, bool]:
    """``(generations, CPU seconds, switched)`` of the long-range search of ``run``.

    The long range ends with the last ``long`` generation; a run that never switched to the
    short range (converged or stopped in the long range) is long range throughout.
    """
    g = run.generations
    last = g[g["phase"] == "long"].iloc[-1]
    switched = run.outcome["switch_generation"] is not None
    return int(last["generation"]), float(last["cpu_seconds"]), switched


def table(specs: Sequence[RunSpec], runs: Sequence[Run]) -> pd.DataFrame:
    """One row per run: the spec (experiment, strategy, seed, noise, epochs) and outcome."""
    frame = outcomes(runs)
    frame.insert(0, "experiment", [s.experiment for s in specs])
    frame["epochs"] = [s.model.get("epochs", 200) if s.strategy == "ga-hnn" else np.nan
                       for s in specs]
    lr = [long_range(r) for r in runs]
    frame["long_generations"] = [x[0] for x in lr]
    frame["long_cpu_seconds"] = [x[1] for x in lr]
    frame["switched"] = [x[2] for x in lr]
    return frame
