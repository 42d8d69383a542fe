"""The edge crack: a straight crack whose mouth lies on the plate's boundary (beyond the paper).

The paper's conclusions (sec. 5) name the edge crack as the next case: fatigue cracks start at
edges. :class:`EdgeCrack` sits beside :class:`holocrack.problem.Crack` (the internal crack of
the paper, both tips inside) rather than giving ``Crack`` a kind: the two have different
unknowns (an edge crack has one tip and a mouth that slides along an edge, so three degrees of
freedom against four) and every stored run of the paper's strategies keeps its meaning.

Conventions, as ``Crack``'s: complex points in length units. The tip frame
(:meth:`EdgeCrack.to_local`) puts the tip at the origin and the crack on the negative real
axis, ``z_hat = exp(-i alpha) (z - tip)`` with ``alpha = arg(tip - mouth)``, so the mouth is
at ``z_hat = -a``; ``a`` is the crack's *depth* ``|tip - mouth|`` (the whole length: the ``a``
of the single-edge-notch formulas, where an internal crack's ``a`` is its half length).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .responses import check_outputs

__all__ = ["MOUTH_TOL", "EdgeCrack", "arc_length", "boundary_point", "checked_evaluation"]

#: A mouth closer than this to the boundary (times the plate's half width) is on it.
MOUTH_TOL = 1e-9


def boundary_point(s: float, L: float) -> tuple[complex, complex]:
    """The point at arc length ``s`` in [0, 8L) along the boundary of ``[-L, L]^2``
    counter-clockwise from ``(-L, -L)``, and the inward normal there."""
    side, t = divmod(s, 2.0 * L)
    start = (complex(-L, -L), complex(L, -L), complex(L, L), complex(-L, L))[int(side)]
    step = (1, 1j, -1, -1j)[int(side)]
    return start + step * t, step * 1j


def arc_length(z: complex, L: float) -> float:
    """The inverse of :func:`boundary_point`: the arc length in [0, 8L) of the boundary
    point ``z`` of ``[-L, L]^2`` (``ValueError`` off the boundary, or at a corner)."""
    side = EdgeCrack(z, 0j).edge(L, L)
    return {"bottom": z.real + L, "right": 3.0 * L + z.imag, "top": 5.0 * L - z.real,
            "left": 7.0 * L - z.imag}[side]  # fmt: skip


@dataclass(frozen=True)
class EdgeCrack:
    """A straight edge crack from its ``mouth`` (on the plate's boundary) to its ``tip``
    (inside the plate), complex, length units. :meth:`check_in` checks both against a plate
    ``[-W, W] x [-H, H]``."""

    mouth: complex
    tip: complex

    def __post_init__(self) -> None:
        for name in ("mouth", "tip"):
            v = complex(getattr(self, name))
            object.__setattr__(self, name, v)
            if not (math.isfinite(v.real) and math.isfinite(v.imag)):
                raise ValueError(f"EdgeCrack.{name} must be finite, got {v!r}")
        if self.tip == self.mouth:
            raise ValueError(f"EdgeCrack has zero depth: mouth == tip == {self.tip}")

    @classmethod
    def from_array(cls, p: np.ndarray | list[float]) -> EdgeCrack:
        """The edge crack of ``[x_mouth, y_mouth, x_tip, y_tip]`` (the mouth first)."""
        xm, ym, xt, yt = (float(v) for v in p)
        return cls(complex(xm, ym), complex(xt, yt))

    def as_array(self) -> np.ndarray:
        """``[x_mouth, y_mouth, x_tip, y_tip]``, shape (4,)."""
        return np.array([self.mouth.real, self.mouth.imag, self.tip.real, self.tip.imag])

    @property
    def a(self) -> float:
        """Depth ``|tip - mouth|`` (length)."""
        return abs(self.tip - self.mouth)

    @property
    def alpha(self) -> float:
        """Direction (rad) of ``tip - mouth`` with the x axis."""
        d = self.tip - self.mouth
        return math.atan2(d.imag, d.real)

    def to_local(self, z: np.ndarray) -> np.ndarray:
        """Tip-frame coordinate ``exp(-i alpha) (z - tip)``: the crack is ``[-a, 0]``."""
        return np.exp(-1j * self.alpha) * (np.asarray(z) - self.tip)

    def distance(self, z: np.ndarray) -> np.ndarray:
        """Euclidean distance of points ``z`` to the crack segment."""
        zh = self.to_local(z)
        return np.abs(zh - np.clip(zh.real, -self.a, 0.0))

    def edge(self, W: float, H: float) -> str:
        """The plate edge the mouth lies on: ``"left"``, ``"right"``, ``"bottom"`` or ``"top"``;
        ``ValueError`` unless it lies on exactly one (a corner is refused)."""
        tol = MOUTH_TOL * W
        m = self.mouth
        on = {"left": abs(m.real + W) <= tol and abs(m.imag) < H - tol,
              "right": abs(m.real - W) <= tol and abs(m.imag) < H - tol,
              "bottom": abs(m.imag + H) <= tol and abs(m.real) < W - tol,
              "top": abs(m.imag - H) <= tol and abs(m.real) < W - tol}  # fmt: skip
        edges = [k for k, v in on.items() if v]
        if len(edges) == 1:
            return edges[0]
        corner = abs(abs(m.real) - W) <= tol and abs(abs(m.imag) - H) <= tol
        raise ValueError(
            f"EdgeCrack.mouth {m} is a corner of the plate [-{W}, {W}] x [-{H}, {H}]: a mouth "
            f"must lie inside one edge" if corner else
            f"EdgeCrack.mouth {m} must lie on one edge of the plate [-{W}, {W}] x [-{H}, {H}] "
            f"(within {tol:g})")

    def check_in(self, W: float, H: float, margin: float = 0.0) -> str:
        """Raise ``ValueError`` unless the mouth is on one edge of ``[-W, W] x [-H, H]`` and
        the tip more than ``margin`` inside it; returns the mouth's edge (:meth:`edge`)."""
        edge = self.edge(W, H)
        gap = min(W - abs(self.tip.real), H - abs(self.tip.imag))
        if gap <= margin:
            raise ValueError(
                f"EdgeCrack.tip {self.tip} must lie inside the plate [-{W}, {W}] x [-{H}, {H}]"
                + (f", more than {margin:.3g} from its boundary" if margin else "")
                + f" (it is {gap:.3g} from it)"
            )
        return edge

    def __str__(self) -> str:
        return f"EdgeCrack(mouth={self.mouth:.6g}, tip={self.tip:.6g})"


def checked_evaluation(model: str, L: float, sensors: np.ndarray, cracks, points, outputs
                       ) -> tuple[frozenset, list[EdgeCrack], np.ndarray]:  # fmt: skip
    """What an edge-crack model's ``evaluate`` is asked, checked (``model`` names it in the
    messages): the outputs (:func:`holocrack.responses.check_outputs`; displacements, not
    computed by the edge models, refused when asked for by name), the cracks (at least one,
    each on the plate ``[-L, L]^2``, :meth:`EdgeCrack.check_in`) and the points (``points``,
    default the ``sensors``; none on a crack)."""
    asked = check_outputs(outputs)
    if "displacements" in asked and outputs is not None:
        raise ValueError(f"the edge-crack {model} gives strains and sif, not displacements")
    cracks = list(cracks)
    if not cracks:
        raise ValueError("evaluate needs at least one crack")
    z = sensors if points is None else np.atleast_1d(np.asarray(points, complex))
    for k, c in enumerate(cracks):
        c.check_in(L, L)
        if np.any(c.distance(z) <= 1e-9 * L):
            raise ValueError(f"a point lies on the edge crack {k} {c}: the strains jump there")
    return frozenset(asked), cracks, z
