"""What the companion knows of one page of results: :class:`Figure`, and :class:`Row`, one
line of its table of the paper's numbers beside ours.

Every page is one :class:`Figure`, defined in its own module of
:mod:`holocrack.companion.figures`; the registry there lists them in the book's order, and
the notebook list, the profiles, the start order, the book's own figure numbers, the
comparison tables and the tests are derived from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Figure", "Row"]


@dataclass(frozen=True)
class Row:
    """One row of a page's table: ``quantity``, the paper's value (a number of
    :data:`~holocrack.companion.paper.PAPER_NUMBERS` by ``key``, or the paper's words in
    ``paper_text``), ours (``key`` of the page's numbers, or a statement computed on the
    page), the unit."""

    quantity: str
    key: str
    unit: str = ""
    fmt: str = ".3g"
    paper_text: str = ""


@dataclass(frozen=True)
class Figure:
    """One page of results, executed from ``notebooks/<name>.ipynb`` into
    ``book/results/<name>.ipynb``.

    * ``paper``: its parameters at the paper's scale (the notebook's parameter-cell
      defaults); ``quick``: what replaces a value left at its default at the quick profile;
    * ``needs``: the pages whose stored runs it reads (they start before it when several
      execute at once), ``last``: it reads every other page's numbers (it starts after all);
      ``fresh_s``: its wall seconds with an empty store, which sets the start order (the
      longest first);
    * ``files``: the figure files it writes (``<name>.png``, ``.pdf``, ``.csv``); ``numbers``:
      its numbers file (``<numbers>_numbers.json``), ``None`` for none;
    * ``book_figures``: its figures with no counterpart in the paper, numbered "Fig. B<k>"
      in the registry's order; ``comparisons``: its table of the paper's numbers beside
      ours; ``prose``: the numbers its prose quotes that are finite at the quick profile.
    """

    name: str
    paper: dict[str, Any]
    quick: dict[str, Any] = field(default_factory=dict)
    needs: tuple[str, ...] = ()
    last: bool = False
    fresh_s: float = 0.0
    files: tuple[str, ...] = ()
    numbers: str | None = None
    book_figures: tuple[str, ...] = ()
    comparisons: tuple[Row, ...] = ()
    prose: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.quick) - set(self.paper))
        if unknown:
            raise ValueError(f"figure {self.name}: quick parameters {unknown} are not among "
                             f"its paper parameters {sorted(self.paper)}")
