"""The profiles a page runs at: the paper's scale and a small scale for the tests.

Each page's parameters at both are in its module of :mod:`holocrack.companion.figures`;
:func:`settings` resolves a notebook's parameter cell against a profile. :func:`store_dir` and
:func:`figures_dir` are where a profile keeps its runs and writes its figures.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

from . import figures  # the registry, read when called (its pages import this module)

__all__ = ["PROFILES", "ROOT", "figures_dir", "settings", "store_dir"]

#: The repository root (the folder holding ``holocrack/``, ``notebooks/``, ``book/``).
ROOT = Path(__file__).resolve().parents[2]

#: The profiles a notebook runs at.
PROFILES = ("paper", "quick")

def settings(figure: str, profile: str = "paper", **given: Any) -> SimpleNamespace:
    """A notebook's parameters resolved against ``profile`` (``"paper"`` or ``"quick"``).

    ``given`` are the values of the notebook's parameter cell, whose defaults are the page's
    ``paper`` parameters (:mod:`holocrack.companion.figures`). At the quick profile a value
    still equal to its paper default is replaced by the quick one; a value the reader
    changed is kept at every profile.
    """
    page = figures.figure(figure)
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    paper = page.paper
    unknown = sorted(set(given) - set(paper))
    if unknown:
        raise ValueError(f"{figure}: unknown parameters {unknown}; known: {sorted(paper)}")
    out = {k: given.get(k, v) for k, v in paper.items()}
    if profile == "quick":
        for k, v in page.quick.items():
            if out[k] == paper[k]:
                out[k] = v
    return SimpleNamespace(**out)


def store_dir(profile: str, store: str | Path | None = None) -> Path:
    """The run store: ``store`` when given, else ``results/<profile>`` (committed for paper)."""
    return Path(store) if store is not None else ROOT / "results" / profile


def figures_dir(profile: str, out: str | Path | None = None) -> Path:
    """The figures folder: ``out`` when given, else ``figures/<profile>`` (created)."""
    path = Path(out) if out is not None else ROOT / "figures" / profile
    path.mkdir(parents=True, exist_ok=True)
    return path
