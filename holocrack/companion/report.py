"""The numbers a page quotes: written to JSON, glued for the book, tabled beside the paper's.

Every number the prose of a page shows is glued here (myst-nb ``glue``) by the notebook that
computed it and pasted by ``{glue:text}`` roles, so no number is typed by hand. Nothing is
printed: the page shows the table of :func:`comparison` and its figure, and stdout stays free
of ``key = value`` dumps.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from IPython.core.formatters import format_display_data
from IPython.display import display

from . import figures  # the registry, read when a table is drawn (its pages import this module)
from .paper import PAPER_NUMBERS

__all__ = ["CAPTION", "CAPTION_STYLE", "GLUE_PREFIX", "comparison", "comparison_frame", "glue",
           "publish", "titled"]

#: The MIME prefix of a value glued without being shown, as myst-nb reads it.
GLUE_PREFIX = "application/papermill.record/"


def _clean(value) -> float:
    """A plain float (``None`` is NaN), as JSON and glue write it."""
    return float(value) if value is not None else math.nan


def publish(name: str, numbers: Mapping[str, float], out: Path,
            texts: Mapping[str, str] | None = None) -> dict[str, float]:
    """Write ``<out>/<name>_numbers.json`` and glue every number and text under its key.

    ``texts`` are statements computed on the page (a verdict, an ordering); they are glued
    and written to the JSON beside the numbers. Returns the numbers as plain floats.
    """

    clean = {k: _clean(v) for k, v in numbers.items()}
    words = dict(texts or {})
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / f"{name}_numbers.json").write_text(json.dumps({**clean, **words}, indent=1) + "\n")
    for key, value in {**clean, **words}.items():
        glue(key, value)
    return clean


def glue(name: str, value) -> None:
    """Glue ``value`` under ``name`` for ``{glue:text}``, not shown: the output that myst-nb's
    ``glue(name, value, display=False)`` writes, without importing myst-nb's notebook reader
    in the kernel (nbformat's validator: about 2 s a notebook)."""
    bundle, metadata = format_display_data(value)
    display({GLUE_PREFIX + k: v for k, v in bundle.items()}, raw=True,
            metadata=metadata | {"scrapbook": {"name": name, "mime_prefix": GLUE_PREFIX}})


def _paper_value(key: str, fmt: str) -> str:
    """The paper's value of ``key`` from :data:`PAPER_NUMBERS`, formatted."""
    return format(PAPER_NUMBERS[key][0], fmt)


def comparison_frame(figure: str, numbers: Mapping[str, float],
                     texts: Mapping[str, str] | None = None) -> pd.DataFrame:
    """The rows of page ``figure``'s ``comparisons`` (:mod:`holocrack.companion.figures`)
    as text: quantity, paper, ours, unit.

    A row's "ours" is ``numbers[key]`` formatted, or ``texts[key]``, followed by its interval
    ``texts[key + "_interval"]`` in parentheses where the page computed one; its "paper" is
    the paper's number of the same key or the paper's words. A row whose value is missing is
    an error, so the table has no empty cell.
    """
    texts = texts or {}
    rows = []
    for row in figures.figure(figure).comparisons:
        if row.key in texts:
            ours = texts[row.key]
        elif math.isfinite(_clean(numbers[row.key])):
            ours = format(_clean(numbers[row.key]), row.fmt)
        else:
            ours = "none"
        if f"{row.key}_interval" in texts:
            ours += f" ({texts[row.key + '_interval']})"
        paper = row.paper_text or _paper_value(row.key, row.fmt)
        rows.append({"quantity": row.quantity, "paper": paper, "ours": ours, "unit": row.unit})
    return pd.DataFrame(rows)


#: The title of every page's table of the paper's numbers beside ours.
CAPTION = "The paper beside ours (computed on this page)"

#: How a table's title reads: above it, left, bold (pandas' ``Styler.set_caption``).
CAPTION_STYLE = {"selector": "caption", "props": [("caption-side", "top"), ("text-align", "left"),
                                                  ("font-weight", "bold"),
                                                  ("padding", "0.3em 0")]}


def comparison(figure: str, numbers: Mapping[str, float], texts: Mapping[str, str] | None = None,
               caption: str = CAPTION):
    """:func:`comparison_frame` styled for the page (titled ``caption``, no index,
    left-aligned text)."""
    frame = comparison_frame(figure, numbers, texts)
    return (frame.style.hide(axis="index").set_caption(caption)
            .set_properties(**{"text-align": "left"})
            .set_table_styles([{"selector": "th", "props": [("text-align", "left"),
                                                            ("padding", "0.2em 0.8em")]},
                               {"selector": "td", "props": [("padding", "0.2em 0.8em")]},
                               CAPTION_STYLE]))


def titled(styler, caption: str):
    """A page's computed table (a pandas ``Styler``) with its title ``caption`` above it."""
    return styler.set_caption(caption).set_table_styles([CAPTION_STYLE], overwrite=False)
