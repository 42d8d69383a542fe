"""The plate's outer boundary by Gauss-Legendre quadrature: nodes, normals, weights, tractions.

The nodes (:func:`boundary_nodes`) are Gauss-Legendre points on each edge of ``[-L, L]^2``,
clustered toward the corners, where the solution is weakly singular; with their weights a
sum over them is the boundary integral. The Trefftz model fits on them (eq. (9) as an
integral), and so does the HNN's least-squares output layer.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["boundary_nodes", "gauss_legendre"]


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
