"""Quadrature rules and the bilinear quadrilateral (Q4) shared by the XFEM modules.

Paper, section "XFEM-based genetic optimization"; see :mod:`holocrack.xfem`. Tensor Gauss rules
integrate the smooth elements; the collapsed (Duffy) triangle rule integrates the pieces of cut
and tip elements, its collapsed vertex at the crack tip so that the ``1/r`` tip integrands
become smooth.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["collapsed_rule", "gauss01", "q4_shape", "triangle_points"]


@functools.cache
def gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points (n,) and weights (n,) of order ``n`` on ``[0, 1]``."""
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1.0) / 2.0, w / 2.0


@functools.cache
def collapsed_rule(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collapsed (Duffy) ``n x n`` rule on a triangle: ``(u, v, weight)`` (n*n,) each, on the
    unit square, the weights including the Jacobian ``u``."""
    x, w = gauss01(n)
    u, v = np.meshgrid(x, x, indexing="ij")
    return u.ravel(), v.ravel(), (np.outer(w, w) * u).ravel()


def triangle_points(tri: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature on triangles ``tri`` (T, 3, 2), collapsed at vertex 0 (the fan apex).

    ``x = A (1 - u) + u ((1 - v) B + v C)``; the weight is ``2 |ABC| u w_u w_v``, so an
    integrand ``~ 1/r`` at ``A`` becomes smooth. Returns points (T*n*n, 2), weights (T*n*n,).
    """
    u, v, wr = collapsed_rule(n)
    A, B, C = tri[:, 0, None, :], tri[:, 1, None, :], tri[:, 2, None, :]
    U, V = u[None, :, None], v[None, :, None]
    pts = A * (1.0 - U) + U * ((1.0 - V) * B + V * C)
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return pts.reshape(-1, 2), (cross[:, None] * wr[None, :]).ravel()


def q4_shape(xi: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Q4 shape functions (P, 4) and their ``(d/dxi, d/deta)`` (P, 4, 2) at reference points
    ``(xi, eta)`` (P,) of ``[-1, 1]^2``; nodes counter-clockwise from ``(-1, -1)``."""
    xm, xp, em, ep = 1.0 - xi, 1.0 + xi, 1.0 - eta, 1.0 + eta
    N = 0.25 * np.stack([xm * em, xp * em, xp * ep, xm * ep], axis=-1)
    dxi = 0.25 * np.stack([-em, em, ep, -ep], axis=-1)
    deta = 0.25 * np.stack([-xm, -xp, xp, xm], axis=-1)
    return N, np.stack([dxi, deta], axis=-1)
