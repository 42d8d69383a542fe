"""A verdict on every result: reproduced, partly, not reproduced or reversed.

Each function takes the numbers a notebook computed and says how they compare with the
paper's; the notebook glues the word, the book prints it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["VERDICTS", "order", "verdict"]

#: The verdicts, from best to worst.
VERDICTS = ("reproduced", "partly", "not reproduced", "reversed")


def verdict(checks: Sequence[bool], reversed_: bool = False) -> str:
    """``"reversed"`` if ``reversed_`` (ours says the opposite of the paper), else
    ``"reproduced"`` when every check holds, ``"not reproduced"`` when none does and
    ``"partly"`` in between."""
    if reversed_:
        return "reversed"
    if all(checks):
        return "reproduced"
    return "not reproduced" if not any(checks) else "partly"


def order(values: Mapping[str, float], rel: float = 0.05) -> str:
    """``values`` (label -> value) in increasing order, ``"a < b = c"``: two values within
    ``rel`` of each other are equal."""
    items = sorted(values.items(), key=lambda kv: kv[1])
    text = items[0][0]
    for (_, prev), (label, value) in zip(items, items[1:]):
        text += (" = " if abs(value - prev) <= rel * max(abs(prev), abs(value)) else " < ") + label
    return text
