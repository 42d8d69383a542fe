"""Several cracks in one plate: the geometric rules of a configuration (issue 23).

A configuration is a sequence of :class:`~holocrack.problem.Crack` (internal) and
:class:`~holocrack.edge.EdgeCrack` (its mouth on the boundary). It is admissible when every
internal crack lies inside the plate as a single crack must (:meth:`Problem.check_crack
<holocrack.problem.Problem.check_crack>`: each tip at least ``MIN_GAP L`` from the
boundary), every edge crack's mouth lies on one edge and its tip at least ``MIN_GAP L``
inside (:meth:`EdgeCrack.check_in <holocrack.edge.EdgeCrack.check_in>`), no two cracks
cross, and no two come closer than :data:`MIN_GAP` ``L`` (the ligament between them must be
resolved by the models, as the ligament to the boundary is). :func:`check_cracks` raises a
``ValueError`` naming the cracks by their index.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .edge import EdgeCrack
from .problem import MIN_GAP, Crack, Problem

__all__ = ["MIN_GAP", "check_cracks", "ends", "kind", "segment_distance"]


def _cross(a: complex, b: complex) -> float:
    return a.real * b.imag - a.imag * b.real


def kind(c: Crack | EdgeCrack) -> str:
    """The crack's kind as the count and its JSON name it: ``"edge"`` or ``"internal"``."""
    return "edge" if isinstance(c, EdgeCrack) else "internal"


def ends(c: Crack | EdgeCrack) -> tuple[complex, complex]:
    """The segment's two ends: ``(tip_plus, tip_minus)``, an edge crack's ``(mouth, tip)``."""
    return (c.mouth, c.tip) if isinstance(c, EdgeCrack) else (c.tip_plus, c.tip_minus)


def _intersect(p: Crack | EdgeCrack, q: Crack | EdgeCrack) -> bool:
    """Whether the segments ``p`` and ``q`` cross."""
    (a, b), (c, d) = ends(p), ends(q)
    d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
    d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
    return d1 * d2 < 0 and d3 * d4 < 0


def segment_distance(p: Crack | EdgeCrack, q: Crack | EdgeCrack) -> float:
    """The Euclidean distance (length) between the segments of cracks ``p`` and ``q``
    (internal or edge): zero where they cross, else the least distance of an end of one to
    the other segment."""
    if _intersect(p, q):
        return 0.0
    d_p = p.distance(np.array(ends(q)))
    d_q = q.distance(np.array(ends(p)))
    return float(min(d_p.min(), d_q.min()))


def check_cracks(problem: Problem, cracks: Sequence[Crack | EdgeCrack], name: str = "cracks") -> None:
    """Raise ``ValueError`` unless ``cracks`` is an admissible configuration in ``problem``'s
    plate (module notes): at least one crack, each a :class:`Crack` inside the plate or an
    :class:`EdgeCrack` on it, no two crossing or closer than ``MIN_GAP L``."""
    cracks = list(cracks)
    if not cracks:
        raise ValueError(f"{name}: a configuration needs at least one crack")
    for i, c in enumerate(cracks):
        if isinstance(c, EdgeCrack):
            try:
                c.check_in(problem.plate.L, problem.plate.H, MIN_GAP * problem.plate.L)
            except ValueError as e:
                raise ValueError(f"{name}[{i}]: {e}") from None
        elif isinstance(c, Crack):
            problem.check_crack(c, f"{name}[{i}]")
        else:
            raise ValueError(f"{name}[{i}] must be a Crack or an EdgeCrack, got {type(c).__name__}")
    gap = MIN_GAP * problem.plate.L
    for i in range(len(cracks)):
        for j in range(i + 1, len(cracks)):
            d = segment_distance(cracks[i], cracks[j])
            if d == 0.0:
                raise ValueError(f"{name}[{i}] and {name}[{j}] cross: cracks of a configuration "
                                 f"must be apart (a branched crack is not modelled)")
            if d < gap:
                raise ValueError(f"{name}[{i}] and {name}[{j}] are {d:.3g} apart, less than "
                                 f"{MIN_GAP:g} L: no model resolves so thin a ligament")
