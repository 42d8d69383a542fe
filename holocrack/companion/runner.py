"""Executing the notebooks with papermill: what ``make figures`` runs
(``python -m holocrack.companion``)."""

from __future__ import annotations

import argparse
import logging
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .drawings import write_flowcharts
from .profiles import NOTEBOOKS, PROFILES, ROOT, figures_dir, store_dir

__all__ = ["execute", "main", "notebook_parameters"]


def notebook_parameters(name: str) -> dict[str, str]:
    """The parameters of ``notebooks/<name>.ipynb``: name to its default (source text)."""
    import papermill

    found = papermill.inspect_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"))
    return {k: v["default"] for k, v in found.items()}


def _fold_injected_parameters(target: Path) -> None:
    """Fold the parameter cell papermill injected, as every code cell of the book."""
    import nbformat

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
    import papermill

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


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m holocrack.companion",
                                     description="Execute the figure notebooks with papermill.")
    parser.add_argument("--profile", choices=PROFILES, default="paper")
    parser.add_argument("--out", default=str(ROOT / "book" / "results"),
                        help="where the executed notebooks go (the book reads book/results)")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the profile's run store first: recompute every run")
    parser.add_argument("--only", nargs="+", choices=NOTEBOOKS, help="these notebooks only")
    parser.add_argument("--processes", type=int, default=None, help="study worker processes")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the book's flowcharts, execute the notebooks (``make figures``)."""
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="    %(message)s")  # the notebooks' output
    write_flowcharts(ROOT / "book" / "images")
    store = store_dir(args.profile)
    if args.fresh and store.is_dir():
        print(f"FRESH: removing the run store {store}", flush=True)
        shutil.rmtree(store)
    names = args.only or NOTEBOOKS
    t0 = time.perf_counter()
    for i, name in enumerate(names, 1):
        t = time.perf_counter()
        print(f"[{i}/{len(names)}] {name} (profile {args.profile})", flush=True)
        params: dict[str, Any] = {"profile": args.profile}
        if args.processes is not None and "processes" in notebook_parameters(name):
            params["processes"] = args.processes
        execute(name, Path(args.out), params)
        print(f"[{i}/{len(names)}] {name} done in {time.perf_counter() - t:.0f} s", flush=True)
    print(f"{len(names)} notebooks in {time.perf_counter() - t0:.0f} s; figures in "
          f"{figures_dir(args.profile)}", flush=True)
    return 0
