"""The book's pages of results, one module each, and the one registry of them.

:data:`FIGURES` lists every page's :class:`~holocrack.companion.figure.Figure` in the book's
order (``book/_toc.yml`` is checked against it). Everything else is derived from it: the
notebook list (:data:`NOTEBOOKS`), the parameters at each profile (:data:`PAPER`,
:data:`QUICK`), what each waits for (:data:`NEEDS`), the order they start
in (:data:`START_ORDER`), the book's own figure numbers (:data:`BOOK_FIGURES`) and the tests'
lists. A new page is a new module here and one entry below.
"""

from __future__ import annotations

from ..figure import Figure
from . import (
    accuracy,
    accuracy_cost,
    beyond,
    calibration,
    count,
    differences,
    efficiency,
    epochs,
    experiments,
    fitness,
    noise,
    outlook,
    snapshots,
    specimen,
    uncertainty,
    validation,
)

__all__ = ["BOOK_FIGURES", "FIGURES", "NEEDS", "NOTEBOOKS", "PAPER", "QUICK", "START_ORDER", "figure",
           "start_order"]

#: Every page, in the book's order.
FIGURES: tuple[Figure, ...] = tuple(m.FIGURE for m in (
    experiments, validation, accuracy, epochs, fitness, snapshots, efficiency, noise,
    accuracy_cost, beyond, uncertainty, calibration, outlook, count, specimen, differences))

#: The notebooks (``notebooks/<name>.ipynb``), in the book's order.
NOTEBOOKS: tuple[str, ...] = tuple(f.name for f in FIGURES)

#: Each page's parameters at the paper's scale (its notebook's parameter-cell defaults), and
#: what replaces them at the quick profile (well under a minute a notebook).
PAPER: dict[str, dict] = {f.name: f.paper for f in FIGURES}
QUICK: dict[str, dict] = {f.name: f.quick for f in FIGURES}

#: What each page waits for when several execute at once (``make figures JOBS=2``): the
#: pages whose stored runs it reads (so that two never compute one run at once), and for a
#: ``last`` page every other page.
NEEDS: dict[str, tuple[str, ...]] = {
    f.name: tuple(n for n in NOTEBOOKS if n != f.name) if f.last else f.needs
    for f in FIGURES if f.last or f.needs}


def figure(name: str) -> Figure:
    """The page ``name``; an unknown name is refused with the known ones."""
    for f in FIGURES:
        if f.name == name:
            return f
    raise ValueError(f"figure must be one of {NOTEBOOKS}, got {name!r}")


def start_order(figures: tuple[Figure, ...], needs: dict[str, tuple[str, ...]]) -> tuple[str, ...]:
    """The pages by falling ``fresh_s`` (the longest first, ties in book order), each moved
    after what it needs; raises ``ValueError`` on a page that needs one not listed or on a
    cycle."""
    names = {f.name for f in figures}
    waiting = [f.name for f in sorted(figures, key=lambda f: -f.fresh_s)]
    order: list[str] = []
    for _ in range(len(waiting)):  # one page placed a pass: at most len passes
        ready = next((n for n in waiting if set(needs.get(n, ())) <= set(order)), None)
        if ready is None:
            raise ValueError(f"pages {waiting} need pages not among {sorted(names)} or each other")
        order.append(ready)
        waiting.remove(ready)
    return tuple(order)


#: The order pages start in when several execute at once.
START_ORDER: tuple[str, ...] = start_order(FIGURES, NEEDS)

#: The book's own figures (no counterpart in the paper), "B" apart, numbered in book order.
BOOK_FIGURES: dict[str, str] = {key: f"B{k}" for k, key in enumerate(
    (key for f in FIGURES for key in f.book_figures), start=1)}
