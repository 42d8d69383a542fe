"""The searched box of the count's hypotheses (issue 23, part 3): a hypothesis's unknowns,
their bounds, and the cracks they stand for.

A hypothesis is the kinds of its cracks (``"internal"``, ``"edge"``); its unknowns are, per
crack, concatenated:

* an internal crack's tips ``(x+, y+, x-, y-)``, each in the problem's search space;
* an edge crack's ``(s, depth, angle)`` (:func:`holocrack.edge_search.edge_parameters`): its
  mouth's arc length on the boundary in ``[0, 8 L)``, its depth in
  :data:`holocrack.edge_search.DEPTHS` (times L) and its direction within
  :data:`~holocrack.edge_search.SPREAD` of the inward normal.

That box is what the searches cover (:mod:`holocrack.several`, :mod:`holocrack.several_edge`)
and the prior's support of the count's evidence (:mod:`holocrack.evidence`). The refinement's
**tip form** (:func:`tip_form`) takes an edge crack's mouth arc length and its tip ``(x, y)``
instead (the tip bounded by the plate less :data:`holocrack.problem.MIN_GAP`), the internal
cracks' tips as they are.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .cracks import check_cracks
from .edge import EdgeCrack, arc_length, boundary_point
from .edge_search import DEPTHS, SPREAD, admissible, edge_crack, edge_parameters
from .hypotheses import KINDS
from .problem import MIN_GAP, Crack, Problem

__all__ = ["admitted", "bounds", "configuration", "cracks_of", "from_tip_form", "tip_form",
           "unknowns", "widths"]


def unknowns(cracks: Sequence[Crack | EdgeCrack], L: float) -> np.ndarray:
    """The unknowns of ``cracks`` (module notes), concatenated: (4 or 3 per crack,)."""
    return np.concatenate([edge_parameters(c, L) if isinstance(c, EdgeCrack) else c.as_array()
                           for c in cracks]) if cracks else np.zeros(0)  # fmt: skip


def _pieces(kinds: Sequence[str], p: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Each crack's kind and its unknowns (:data:`holocrack.hypotheses.KINDS`) of unknowns ``p``, in order."""
    ends = np.cumsum([KINDS[k] for k in kinds], dtype=int)
    return [(k, np.asarray(p[e - KINDS[k] : e], dtype=float)) for k, e in zip(kinds, ends, strict=True)]


def cracks_of(kinds: Sequence[str], p: np.ndarray, L: float) -> list[Crack | EdgeCrack]:
    """The cracks of ``kinds`` of unknowns ``p`` (the inverse of :func:`unknowns`), unchecked."""
    return [edge_crack(q, L) if k == "edge" else Crack.from_array(q) for k, q in _pieces(kinds, p)]


def bounds(problem: Problem, kinds: Sequence[str], tip: bool = False) -> list[tuple[float, float]]:
    """Each unknown's bounds (module notes), in the tip form where ``tip``."""
    s, L = problem.search, problem.plate.L
    inner = (1.0 - MIN_GAP) * L
    edge = [(-inner, inner)] * 2 if tip else [(DEPTHS[0] * L, DEPTHS[1] * L), (-SPREAD, SPREAD)]
    per = {"internal": [(s.x_min, s.x_max), (s.y_min, s.y_max)] * 2, "edge": [(0.0, 8.0 * L), *edge]}
    return [b for k in kinds for b in per[k]]


def widths(problem: Problem, kinds: Sequence[str]) -> np.ndarray:
    """The box's width in each unknown of cracks of ``kinds`` (module notes)."""
    return np.array([hi - lo for lo, hi in bounds(problem, kinds)], dtype=float)


def admitted(problem: Problem, genes: np.ndarray, fixed: tuple = ()) -> tuple[Crack, ...] | None:
    """The internal cracks of ``genes`` (4 k,) where the searches admit them beside the cracks
    ``fixed`` (each crack of ``genes`` in the search space and off every sensor, the rules
    of :func:`holocrack.cracks.check_cracks` for all), else ``None``: a crack shorter than
    the search space's minimum too, a zero-length one included (an evolution's step clipped
    to its bounds can put both tips in one corner)."""
    g = np.asarray(genes, dtype=float).reshape(-1, 4)
    if np.any(np.hypot(g[:, 0] - g[:, 2], g[:, 1] - g[:, 3]) < problem.search.min_length):
        return None
    cracks = tuple(Crack.from_array(x) for x in g)
    try:
        check_cracks(problem, (*fixed, *cracks))
    except ValueError:
        return None
    clear = all(problem.search.admits(c) and not np.any(problem.on_crack(c)) for c in cracks)
    return cracks if clear else None


def configuration(problem: Problem, kinds: Sequence[str], p: np.ndarray,
                  fixed: tuple = ()) -> tuple | None:  # fmt: skip
    """The cracks of ``kinds`` of unknowns ``p`` after the cracks ``fixed``, where the
    searches admit them all (an edge crack: :func:`holocrack.edge_search.admissible`; an
    internal one: :func:`admitted`), else ``None``."""
    out = list(fixed)
    for k, q in _pieces(kinds, p):
        if k == "edge":
            if not admissible(problem, q):
                return None
            out.append(edge_crack(q, problem.plate.L))
        else:
            c = admitted(problem, q, tuple(out))
            if c is None:
                return None
            out.append(c[0])
    try:
        check_cracks(problem, out)
    except ValueError:
        return None
    return tuple(out)


def tip_form(cracks: Sequence[Crack | EdgeCrack], L: float) -> np.ndarray:
    """The tip form's unknowns of ``cracks`` (module notes): an edge crack's mouth (arc
    length ``s``) and tip ``(x, y)``, an internal crack's tips."""
    return np.concatenate([[arc_length(c.mouth, L), c.tip.real, c.tip.imag] if isinstance(c, EdgeCrack)
                           else c.as_array() for c in cracks])  # fmt: skip


def from_tip_form(problem: Problem, kinds: Sequence[str], q: np.ndarray) -> np.ndarray | None:
    """The unknowns (:func:`unknowns`) of tip-form unknowns ``q``, ``None`` where an edge
    crack's depth or direction leaves the box's (:func:`bounds`)."""
    L, out = problem.plate.L, []
    for k, x in _pieces(kinds, q):
        if k == "edge":
            mouth, tip = boundary_point(float(x[0]) % (8.0 * L), L)[0], complex(x[1], x[2])
            if not DEPTHS[0] * L <= abs(tip - mouth) <= DEPTHS[1] * L:
                return None
            e = edge_parameters(EdgeCrack(mouth, tip), L)
            if abs(e[2]) > SPREAD:
                return None
            out.append(e)
        else:
            out.append(x)
    return np.concatenate(out)
