"""The plate's outer boundary by Gauss-Legendre quadrature: nodes, normals, weights, tractions.

The nodes (:func:`boundary_nodes`) are Gauss-Legendre points on each edge of ``[-L, L]^2``,
clustered toward the corners, where the solution is weakly singular; with their weights a
sum over them is the boundary integral. The Trefftz model fits on them (eq. (9) as an
integral), and so does the HNN's least-squares output layer. :func:`plate_rows` gives the
same nodes on a rectangle ``[-L, L] x [-H, H]`` with what each edge prescribes
(:mod:`holocrack.loads`): a traction, or a grip's displacements and force.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .loads import EDGES, NORMALS, Grip, edge_length
from .problem import Plate

__all__ = ["BoundaryRows", "Jaw", "boundary_nodes", "gauss_legendre", "plate_rows"]


@functools.lru_cache(maxsize=128)
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[-1, 1]`` (cached, read-only)."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    x.flags.writeable = w.flags.writeable = False
    return x, w


def boundary_nodes(
    L: float, n_edge: int, traction: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes on the four edges of ``[-L, L]^2``.

    Returns ``z`` (4 n_edge,) complex (order: top, bottom, left, right), outward normals
    ``nx, ny``, arc-length weights ``w`` (summing to the perimeter ``8 L``) and the prescribed
    tractions ``tx, ty`` (``(0, +T)`` on top, ``(0, -T)`` on the bottom, free sides).
    """
    x, wg = gauss_legendre(int(n_edge))
    s, ws = x * L, wg * L
    z = np.concatenate([s + 1j * L, s - 1j * L, -L + 1j * s, L + 1j * s])
    nx = np.repeat([0.0, 0.0, -1.0, 1.0], n_edge)
    ny = np.repeat([1.0, -1.0, 0.0, 0.0], n_edge)
    ty = np.repeat([traction, -traction, 0.0, 0.0], n_edge)
    return z, nx, ny, np.tile(ws, 4), np.zeros_like(ty), ty


@dataclass(frozen=True)
class Jaw:
    """A grip's jaw of given force: its rows and its force (per unit thickness)."""

    edge: str
    #: (2M,) bool: the rows of the normal displacement along the jaw (they equal its unknown
    #: uniform displacement ``V`` times the normal's component ``sign``).
    rows: np.ndarray
    #: (2M,) the outward normal's component of each row (0 off the jaw).
    sign: np.ndarray
    #: the resultant normal force the jaw pulls with (stress x length).
    force: float
    #: the edge's length.
    length: float


@dataclass(frozen=True)
class BoundaryRows:
    """What the boundary nodes prescribe, two rows a node (``x`` components of the M nodes,
    then ``y``): ``target`` (2M,) a traction (stress) or a displacement (length) where
    ``displacement`` (2M,) is True; ``jaws`` the grips of given force (:class:`Jaw`)."""

    z: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    w: np.ndarray
    target: np.ndarray
    displacement: np.ndarray
    jaws: tuple[Jaw, ...]

    @property
    def gripped(self) -> bool:
        """Whether any row prescribes a displacement (then no rigid motion is left free)."""
        return bool(np.any(self.displacement))


def plate_rows(plate: Plate, n_edge: int) -> BoundaryRows:
    """Gauss-Legendre nodes (``n_edge`` an edge, order top, bottom, left, right) on the
    plate ``[-L, L] x [-H, H]`` and what its loads (:attr:`Plate.edge_loads`) prescribe
    there. The paper's plate gives :func:`boundary_nodes`'s nodes and tractions."""
    x, wg = gauss_legendre(int(n_edge))
    L, H = plate.L, plate.H
    sx, wx, sy, wy = x * L, wg * L, x * H, wg * H
    z = np.concatenate([sx + 1j * H, sx - 1j * H, -L + 1j * sy, L + 1j * sy])
    w = np.concatenate([wx, wx, wy, wy])
    M = z.size
    nx = np.repeat([NORMALS[e][0] for e in EDGES], n_edge)
    ny = np.repeat([NORMALS[e][1] for e in EDGES], n_edge)
    target, displacement, jaws = np.zeros(2 * M), np.zeros(2 * M, dtype=bool), []
    for k, (edge, load) in enumerate(plate.edge_loads.items()):
        rows = np.zeros(2 * M, dtype=bool)
        rows[k * n_edge:(k + 1) * n_edge] = True
        x_rows, y_rows = rows & (np.arange(2 * M) < M), np.roll(rows, M)
        if not isinstance(load, Grip):
            tx, ty = load.vector(edge)
            target[x_rows], target[y_rows] = tx, ty
            continue
        n_comp = np.where(x_rows, NORMALS[edge][0], 0.0) + np.where(y_rows, NORMALS[edge][1], 0.0)
        normal = (x_rows | y_rows) & (n_comp != 0.0)
        along = (x_rows | y_rows) & ~normal
        displacement[normal] = True
        displacement[along] = load.holds_along  # sliding: no shear traction (target 0)
        if load.force is not None:
            jaws.append(Jaw(edge, normal, n_comp, load.force, edge_length(edge, L, H)))
        elif load.displacement is not None:
            target[normal] = load.displacement * n_comp[normal]
    return BoundaryRows(z, nx, ny, w, target, displacement, tuple(jaws))
