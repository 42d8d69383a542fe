"""The XFEM linear system: the fixed mesh's standard part once, a crack's enriched blocks each time.

Paper, sections "XFEM-based genetic optimization" and "Efficiency comparison"; the model is
:mod:`holocrack.xfem`. The mesh is ``n x n`` bilinear squares of side ``h`` over ``[-L, L]^2``
(node ``k = j (n+1) + i``, element ``e = j n + i``). Its standard stiffness ``K0`` (plane
elasticity, eq. (1)) and the load (traction ``(0, +-T)`` on ``y = +-L``) are assembled once;
per crack only the enriched rows and columns (standard-enriched and enriched-enriched blocks;
the crack has zero measure, so the standard-standard block is ``K0`` exactly) are integrated.
Three standard dofs are pinned (the load is self-equilibrated, so no reactions arise). The
solver numbers the standard dofs by nested dissection of the node grid (less fill in the LU);
the enriched dofs follow them, two per enriched pair.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from .problem import Plate
from .xfem_geometry import CrackGeometry
from .xfem_quadrature import gauss01, q4_shape

if TYPE_CHECKING:
    from .xfem import XFEMModel  # annotations only: xfem imports this module (a cycle)

__all__ = [
    "elasticity_matrix",
    "element_stiffness",
    "enriched_blocks",
    "enriched_load",
    "grid",
    "nested_dissection",
    "rigid_moments",
    "standard_stiffness",
    "traction_load",
]


def grid(L: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (complex, ((n+1)^2,)) and counter-clockwise connectivity (n^2, 4) of the mesh."""
    h = 2.0 * L / n
    g = -L + h * np.arange(n + 1)
    xy = (g[None, :] + 1j * g[:, None]).ravel()  # node k = j (n+1) + i
    jj, ii = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    b = (jj * (n + 1) + ii).ravel()
    return xy, np.stack([b, b + 1, b + n + 2, b + n + 1], axis=1)  # element e = j n + i


def elasticity_matrix(plate: Plate) -> np.ndarray:
    """Plane elasticity ``D`` (3, 3) of eq. (1): ``sigma = D eps``, Voigt, engineering shear."""
    lt, mu = plate.lam_tilde, plate.mu
    return np.array([[lt + 2 * mu, lt, 0.0], [lt, lt + 2 * mu, 0.0], [0.0, 0.0, mu]])


def _gauss2x2(h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2 x 2 Gauss rule of a square element of side ``h``: reference ``xi, eta`` (4,) and
    weights (4,) summing to ``h^2``."""
    x, wg = gauss01(2)
    XI, ETA = np.meshgrid(2 * x - 1, 2 * x - 1, indexing="ij")
    return XI.ravel(), ETA.ravel(), np.outer(wg, wg).ravel() * h * h


def _bmat(g: np.ndarray) -> np.ndarray:
    """Strain-displacement matrices (P, 3, 2m) from shape gradients (P, m, 2); engineering shear."""
    P, m, _ = g.shape
    B = np.zeros((P, 3, 2 * m))
    B[:, 0, 0::2] = g[..., 0]
    B[:, 1, 1::2] = g[..., 1]
    B[:, 2, 0::2] = g[..., 1]
    B[:, 2, 1::2] = g[..., 0]
    return B


def element_stiffness(D: np.ndarray, h: float) -> np.ndarray:
    """Stiffness (8, 8) of the (identical) square elements of side ``h``, 2 x 2 Gauss (exact);
    dofs ``(u_x, u_y)`` node by node."""
    xi, eta, wq = _gauss2x2(h)
    _, dN = q4_shape(xi, eta)
    B = _bmat(dN * (2.0 / h))
    return np.einsum("p,pki,kl,plj->ij", wq, B, D, B)


def rigid_moments(conn: np.ndarray, L: float, h: float, n: int) -> np.ndarray:
    """``int N_I, int x N_I, int y N_I`` over the plate, ((n+1)^2, 3) (2 x 2 Gauss is exact):
    what the removal of the rigid-body motion needs."""
    xi, eta, wq = _gauss2x2(h)
    Nq, _ = q4_shape(xi, eta)
    ex0, ey0 = -L + h * (np.arange(n * n) % n), -L + h * (np.arange(n * n) // n)
    xq, yq = ex0[:, None] + h * (xi + 1) / 2, ey0[:, None] + h * (eta + 1) / 2
    moments = np.zeros(((n + 1) ** 2, 3))
    for k, g in enumerate((1.0, xq, yq)):
        contrib = np.einsum("q,eq,qa->ea", wq, np.broadcast_to(g, xq.shape), Nq)
        np.add.at(moments[:, k], conn, contrib)
    return moments


def nested_dissection(n1: int) -> np.ndarray:
    """Nested-dissection order of the nodes of an ``n1 x n1`` grid (node ``j n1 + i``)."""
    out: list[np.ndarray] = []

    def rec(i0: int, i1: int, j0: int, j1: int) -> None:
        if (i1 - i0) * (j1 - j0) <= 16:
            out.append((np.arange(j0, j1)[:, None] * n1 + np.arange(i0, i1)[None, :]).ravel())
        elif i1 - i0 >= j1 - j0:
            im = (i0 + i1) // 2
            rec(i0, im, j0, j1)
            rec(im + 1, i1, j0, j1)
            out.append(np.arange(j0, j1) * n1 + im)
        else:
            jm = (j0 + j1) // 2
            rec(i0, i1, j0, jm)
            rec(i0, i1, jm + 1, j1)
            out.append(jm * n1 + np.arange(i0, i1))

    rec(0, n1, 0, n1)
    return np.concatenate(out)


def standard_stiffness(
    conn: np.ndarray, Ke: np.ndarray, pinned: np.ndarray, n: int
) -> tuple[sp.csc_matrix, np.ndarray]:
    """``K0`` (2 (n+1)^2 square) in the solver numbering and that numbering (natural dof ->
    solver dof). The ``pinned`` dofs (natural numbers) get a unit diagonal, nothing else."""
    n_dofs = 2 * (n + 1) ** 2
    edofs = np.stack([2 * conn, 2 * conn + 1], axis=-1).reshape(-1, 8)
    rows = np.repeat(edofs, 8, axis=1).ravel()
    cols = np.tile(edofs, (1, 8)).ravel()
    vals = np.tile(Ke.ravel(), n * n)
    is_pinned = np.zeros(n_dofs, bool)
    is_pinned[pinned] = True
    keep = ~(is_pinned[rows] | is_pinned[cols])
    order = nested_dissection(n + 1)
    solver_dof = np.empty(n_dofs, dtype=int)
    solver_dof[np.stack([2 * order, 2 * order + 1], -1).ravel()] = np.arange(n_dofs)
    k0 = sp.csc_matrix(
        (
            np.concatenate([vals[keep], np.ones(pinned.size)]),
            (solver_dof[np.concatenate([rows[keep], pinned])],
             solver_dof[np.concatenate([cols[keep], pinned])]),
        ),
        shape=(n_dofs,) * 2,
    )
    return k0, solver_dof


def traction_load(n: int, h: float, traction: float, pinned: np.ndarray) -> np.ndarray:
    """Consistent nodal loads (2 (n+1)^2,) of the traction ``(0, +-T)`` on ``y = +-L``, natural
    numbering, zero at the ``pinned`` dofs."""
    f = np.zeros(2 * (n + 1) ** 2)
    wts = np.full(n + 1, h)
    wts[[0, -1]] = h / 2
    f[2 * (n * (n + 1) + np.arange(n + 1)) + 1] += traction * wts
    f[2 * np.arange(n + 1) + 1] -= traction * wts
    f[pinned] = 0.0
    return f


def enriched_blocks(
    model: XFEMModel, geo: CrackGeometry
) -> tuple[sp.csc_matrix, sp.csc_matrix, np.ndarray]:
    """Standard-enriched ``C`` (2 n_nodes, m) and enriched-enriched ``A`` (m, m) blocks, and
    the enriched moments ``int N, int x N, int y N`` (n_pairs, 3) for the rigid motion.

    Per element ``K_ab = int lam (g_a x g_b) + mu (g_b x g_a) + mu (g_a . g_b) I`` over the
    used slots (eq. (1)), rows in the solver numbering.
    """
    nstd, m = 2 * model.n_nodes, 2 * geo.n_pairs
    lt, mu = model.plate.lam_tilde, model.plate.mu
    e, x, y, w, side = geo.quadrature(geo.active)
    N, G, pair = geo.shape(e, x, y, side)
    moments = np.zeros((geo.n_pairs, 3))
    idx = pair[:, 4:]
    for k, g in enumerate((1.0, x, y)):
        contrib = (w * g)[:, None] * N[:, 4:]
        moments[:, k] = np.bincount(idx[idx >= 0], contrib[idx >= 0], geo.n_pairs)
    G = G * np.sqrt(w)[:, None, None]
    starts = np.flatnonzero(np.r_[True, e[1:] != e[:-1]])
    ends = np.r_[starts[1:], e.size]
    X = G.transpose(0, 2, 1).reshape(e.size, 64)  # columns (i, slot)
    M = np.stack([X[s0:s1].T @ X[s0:s1] for s0, s1 in zip(starts, ends, strict=True)])
    M = M.reshape(-1, 2, 32, 2, 32)  # M[e, i, a, j, b] = sum_p w g_a,i g_b,j
    tr = M[:, 0, :, 0] + M[:, 1, :, 1]
    Ke = np.empty_like(M)
    Ke[:, 0, :, 0] = (lt + mu) * M[:, 0, :, 0] + mu * tr
    Ke[:, 1, :, 1] = (lt + mu) * M[:, 1, :, 1] + mu * tr
    Ke[:, 0, :, 1] = lt * M[:, 0, :, 1] + mu * M[:, 1, :, 0]
    Ke[:, 1, :, 0] = Ke[:, 0, :, 1].transpose(0, 2, 1)
    pr = pair[starts]  # (E, 32): node (slots 0-3) or pair index (-1: unused)
    std = np.arange(32) < 4
    sd = model.solver_dof
    d = np.stack([
        np.where(std, sd[2 * pr * std], nstd + 2 * pr),
        np.where(std, sd[(2 * pr + 1) * std], nstd + 2 * pr + 1),
    ], axis=1).reshape(-1, 64)
    used = np.tile(pr >= 0, 2)
    keep = used[:, :, None] & (used & (d >= nstd))[:, None, :]  # enriched columns
    rows = np.broadcast_to(d[:, :, None], keep.shape)[keep]
    cols = np.broadcast_to(d[:, None, :], keep.shape)[keep]
    vals = Ke.reshape(-1, 64, 64)[keep]
    pinned = np.zeros(nstd + m, bool)
    pinned[sd[model.pinned]] = True
    c_part = (rows < nstd) & ~pinned[rows]
    a_part = rows >= nstd
    C = sp.csc_matrix((vals[c_part], (rows[c_part], cols[c_part] - nstd)), shape=(nstd, m))
    A = sp.csc_matrix(
        (vals[a_part], (rows[a_part] - nstd, cols[a_part] - nstd)), shape=(m, m)
    )
    return C, A, moments


def enriched_load(model: XFEMModel, geo: CrackGeometry, f: np.ndarray) -> None:
    """Add the traction's work on enriched dofs of nodes on ``y = +-L`` to ``f`` (in place,
    solver numbering: the enriched dofs follow the standard ones)."""
    n, L, T = model.n, model.plate.L, model.plate.traction
    on_edge = geo.pair_node[(geo.pair_node < n + 1) | (geo.pair_node >= n * (n + 1))]
    if on_edge.size == 0:
        return
    x, wg = gauss01(6)
    nstd = 2 * model.n_nodes
    for e in geo.active.tolist():
        j = e // n
        if j not in (0, n - 1):
            continue
        ex0, _ = model.origin(np.array([e]))
        yy = -L if j == 0 else L
        px = ex0[0] + model.h * x
        N, _, pair = geo.shape(np.full(x.size, e), px, np.full(x.size, yy),
                               np.zeros(x.size, int))
        load = (T if j else -T) * model.h * wg @ N[:, 4:]
        pr = pair[0, 4:]
        f[nstd + 2 * pr[pr >= 0] + 1] += load[pr >= 0]  # enriched dofs: same numbering
