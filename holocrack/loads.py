"""What holds and pulls a plate's edges: tractions and grips (beyond the paper, issue 21).

The paper's plate carries a uniform traction ``T`` on its top and bottom edges and nothing
else. A real specimen may carry any uniform traction on each edge, or sit in grips. Each of
the four edges (``top``, ``bottom``, ``left``, ``right`` of the plate ``[-L, L] x [-H, H]``)
takes one :class:`Traction` or one :class:`Grip`:

* ``Traction(normal, shear)``: the stress the edge carries, ``normal`` the normal stress
  (tension positive: ``sigma_yy`` on the top and bottom edges, ``sigma_xx`` on the sides)
  and ``shear`` the shear stress ``sigma_xy``; the traction vector is ``sigma n`` with ``n``
  the outward normal, so a uniform stress state is given by the same numbers on opposite
  edges. ``Traction()`` is a free edge.
* ``Grip(kind, displacement=None, force=None)``, a jaw:

  - ``"fixed"``: ``u = 0`` along the edge;
  - ``"clamped"``: the displacement along the edge is zero and the normal displacement is
    the same all along it (a rigid jaw that does not let the edge slip);
  - ``"sliding"``: no shear traction and a uniform normal displacement (a lubricated jaw).

  ``clamped`` and ``sliding`` take the jaw's outward normal ``displacement`` (length, a
  pull positive) or its ``force``: the resultant normal force the jaw pulls with, per unit
  thickness (stress x length, tension positive); ``fixed`` takes neither.

:class:`Loads` holds the four and refuses, by name, what no model can solve: an unloaded
plate, tractions alone that are not in equilibrium (it gives the resultant force and
moment), and grips that leave the plate free to translate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["EDGES", "GRIPS", "Grip", "Loads", "Traction", "edge_length"]

#: The plate's edges, in the order every model lists them.
EDGES = ("top", "bottom", "left", "right")
#: The jaws a grip can be.
GRIPS = ("fixed", "clamped", "sliding")
#: Outward normal ``(n_x, n_y)`` of each edge.
NORMALS = {"top": (0.0, 1.0), "bottom": (0.0, -1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}
#: Relative size of a resultant force or moment below which tractions are in equilibrium.
EQUILIBRIUM_TOL = 1e-9


def edge_length(edge: str, L: float, H: float) -> float:
    """The length of ``edge`` of the plate ``[-L, L] x [-H, H]``."""
    return 2.0 * (L if edge in ("top", "bottom") else H)


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Traction:
    """A uniform stress on an edge: ``normal`` (tension positive) and ``shear`` ``sigma_xy``
    (stress units); the default is a free edge."""

    normal: float = 0.0
    shear: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "normal", _finite("Traction.normal", self.normal))
        object.__setattr__(self, "shear", _finite("Traction.shear", self.shear))

    def vector(self, edge: str) -> tuple[float, float]:
        """The traction ``(t_x, t_y) = sigma n`` on ``edge`` (stress)."""
        nx, ny = NORMALS[edge]
        if nx == 0.0:
            return self.shear * ny, self.normal * ny
        return self.normal * nx, self.shear * nx

    def to_dict(self) -> dict:
        return {"traction": {"normal": self.normal, "shear": self.shear}}


@dataclass(frozen=True)
class Grip:
    """A jaw on an edge (module docstring): ``kind`` one of :data:`GRIPS`; ``clamped`` and
    ``sliding`` take exactly one of ``displacement`` (length, outward) and ``force`` (per
    unit thickness, outward)."""

    kind: str
    displacement: float | None = None
    force: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in GRIPS:
            raise ValueError(f"Grip.kind must be one of {GRIPS}, got {self.kind!r}")
        given = [k for k in ("displacement", "force") if getattr(self, k) is not None]
        for k in given:
            object.__setattr__(self, k, _finite(f"Grip.{k}", getattr(self, k)))
        if self.kind == "fixed" and given:
            raise ValueError(f"a fixed grip holds the edge at u = 0: it takes no {given[0]}")
        if self.kind != "fixed" and len(given) != 1:
            raise ValueError(f"a {self.kind} grip takes exactly one of displacement and force "
                             f"(the jaw's outward normal displacement or its pulling force), got "
                             f"{' and '.join(given) or 'neither'}")

    @property
    def holds_along(self) -> bool:
        """Whether the jaw holds the displacement along its edge (at zero)."""
        return self.kind in ("fixed", "clamped")

    def to_dict(self) -> dict:
        body = {"kind": self.kind}
        body.update({k: getattr(self, k) for k in ("displacement", "force")
                     if getattr(self, k) is not None})  # fmt: skip
        return {"grip": body}


@dataclass(frozen=True)
class Loads:
    """The load on each edge of the plate ``[-L, L] x [-H, H]`` (default: all free)."""

    top: Traction | Grip = field(default_factory=Traction)
    bottom: Traction | Grip = field(default_factory=Traction)
    left: Traction | Grip = field(default_factory=Traction)
    right: Traction | Grip = field(default_factory=Traction)

    def __post_init__(self) -> None:
        for edge in EDGES:
            if not isinstance(getattr(self, edge), Traction | Grip):
                raise ValueError(f"Loads.{edge} must be a Traction or a Grip, got "
                                 f"{getattr(self, edge)!r}")
        if not self.grips and not any(t.normal or t.shear for _, t in self.items()):
            raise ValueError("Loads: every edge is free, so the plate carries no load and has no "
                             "strain: give a traction or a grip with a displacement or force")
        if self.grips and not any(g.kind != "fixed" for g in self.grips.values()) and not any(
                isinstance(t, Traction) and (t.normal or t.shear) for _, t in self.items()):
            raise ValueError("Loads: the grips are all fixed and no edge carries a traction, so "
                             "the plate has no strain")

    def items(self) -> list[tuple[str, Traction | Grip]]:
        return [(edge, getattr(self, edge)) for edge in EDGES]

    @property
    def grips(self) -> dict[str, Grip]:
        """The gripped edges."""
        return {e: g for e, g in self.items() if isinstance(g, Grip)}

    @classmethod
    def tension(cls, traction: float) -> Loads:
        """The paper's load: ``normal = traction`` on the top and bottom edges."""
        return cls(top=Traction(traction), bottom=Traction(traction))

    def check(self, L: float, H: float) -> None:
        """Refuse loads no model can solve on the plate of half sides ``L, H``: tractions alone
        out of equilibrium, or grips that leave a translation free."""
        if self.grips:
            self._check_corners()
            free = [axis for axis in ("x", "y") if not self._holds(axis)]
            if free:
                raise ValueError(
                    f"Loads: the grips leave the plate free to move in {' and '.join(free)}: "
                    f"hold it there (a fixed edge, a clamped grip on an edge along {free[0]}, "
                    f"or a grip across it given a displacement, not a force)")
            return
        fx, fy, m = self._resultant(L, H)
        scale = max(abs(t.normal) + abs(t.shear) for _, t in self.items()) * max(L, H)
        if max(abs(fx), abs(fy), abs(m) / max(L, H)) > EQUILIBRIUM_TOL * scale:
            raise ValueError(
                f"Loads: the tractions are not in equilibrium (resultant force ({fx:.6g}, {fy:.6g}) "
                f"and moment {m:.6g} per unit thickness): a free plate under them would "
                f"accelerate; balance them, or hold an edge in a grip")

    def _check_corners(self) -> None:
        """Refuse a jaw that moves a corner along its normal where the adjacent edge's grip
        holds that corner there (fixed, or clamped: the displacement along it is zero): the
        displacement would jump at the corner."""
        grips = self.grips
        for edge, g in grips.items():
            moves = g.force is not None or (g.displacement is not None and g.displacement != 0)
            sides = ("left", "right") if edge in ("top", "bottom") else ("top", "bottom")
            for side in sides:
                h = grips.get(side)
                if moves and h is not None and h.holds_along:
                    raise ValueError(
                        f"Loads: the {edge} jaw ({g.kind}) moves its corner with the {side} edge, "
                        f"which the {side} grip ({h.kind}) holds: the displacement would jump at "
                        f"the corner; make the {side} grip sliding, or free that edge")

    def _holds(self, axis: str) -> bool:
        """Whether the grips hold the translation along ``axis``."""
        for edge, g in self.grips.items():
            along = "x" if edge in ("top", "bottom") else "y"
            if g.kind == "fixed" or (g.holds_along and along == axis) or (
                    along != axis and g.displacement is not None):
                return True
        return False

    def _resultant(self, L: float, H: float) -> tuple[float, float, float]:
        """Resultant force and moment about the centre of the tractions (per unit thickness)."""
        fx = fy = m = 0.0
        for edge, t in self.items():
            tx, ty = t.vector(edge)
            nx, ny = NORMALS[edge]
            length = edge_length(edge, L, H)
            fx, fy = fx + tx * length, fy + ty * length
            # a uniform traction's moment: the centre of the edge, (nx L, ny H), times the force
            m += (nx * L * ty - ny * H * tx) * length
        return fx, fy, m

    def stress_scale(self, L: float, H: float, E: float) -> float:
        """A stress (positive) the plate's stresses are of the order of: the largest traction,
        jaw force over its edge, or ``E`` times a jaw's displacement over the plate's span."""
        out = 0.0
        for edge, t in self.items():
            length, span = edge_length(edge, L, H), edge_length(edge, H, L)
            if isinstance(t, Traction):
                out = max(out, abs(t.normal), abs(t.shear))
            elif t.force is not None:
                out = max(out, abs(t.force) / length)
            elif t.displacement is not None:
                out = max(out, E * abs(t.displacement) / span)
        return out

    def to_dict(self) -> dict:
        return {edge: t.to_dict() for edge, t in self.items()}

    @classmethod
    def from_dict(cls, body: dict) -> Loads:
        """The inverse of :meth:`to_dict`."""
        def one(d: dict) -> Traction | Grip:
            return Traction(**d["traction"]) if "traction" in d else Grip(**d["grip"])

        return cls(**{edge: one(d) for edge, d in body.items()})
