"""Each figure's parameters: the paper's scale and a small scale for the tests.

:data:`PAPER` holds the defaults of every notebook's parameter cell, :data:`QUICK` what
replaces them at the small profile, both from each page's module of
:mod:`holocrack.companion.figures`; :func:`settings`
resolves a notebook's parameter cell against a profile. :func:`store_dir` and
:func:`figures_dir` are where a profile keeps its runs and writes its figures.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

from .figures import FIGURES

__all__ = ["PAPER", "PROFILES", "QUICK", "ROOT", "figures_dir", "settings", "store_dir"]

#: The repository root (the folder holding ``holocrack/``, ``notebooks/``, ``book/``).
ROOT = Path(__file__).resolve().parents[2]

#: The profiles a notebook runs at.
PROFILES = ("paper", "quick")

#: Each page's parameters at the paper's scale (its notebook's parameter-cell defaults) and
#: what replaces them at the quick profile (well under a minute a notebook), from the
#: registry :data:`holocrack.companion.figures.FIGURES`.
PAPER: dict[str, dict[str, Any]] = {f.name: f.paper for f in FIGURES}
QUICK: dict[str, dict[str, Any]] = {f.name: f.quick for f in FIGURES}


def settings(figure: str, profile: str = "paper", **given: Any) -> SimpleNamespace:
    """A notebook's parameters resolved against ``profile`` (``"paper"`` or ``"quick"``).

    ``given`` are the values of the notebook's parameter cell, whose defaults are
    :data:`PAPER` ``[figure]``. At the quick profile a value still equal to its paper default
    is replaced by the quick one; a value the reader changed is kept at every profile.
    """
    if figure not in PAPER:
        raise ValueError(f"figure must be one of {tuple(PAPER)}, got {figure!r}")
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    paper = PAPER[figure]
    unknown = sorted(set(given) - set(paper))
    if unknown:
        raise ValueError(f"{figure}: unknown parameters {unknown}; known: {sorted(paper)}")
    out = {k: given.get(k, v) for k, v in paper.items()}
    if profile == "quick":
        for k, v in QUICK[figure].items():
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
