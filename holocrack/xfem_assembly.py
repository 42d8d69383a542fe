"""The XFEM linear system: the fixed mesh's standard part once, a crack's enriched blocks each time.

Paper, sections "XFEM-based genetic optimization" and "Efficiency comparison"; the model is
:mod:`holocrack.xfem`. The mesh is ``nx x ny`` bilinear squares of side ``h`` over
``[-L, L] x [-H, H]`` (node ``k = j (nx+1) + i``, element ``e = j nx + i``). Its standard
stiffness ``K0`` (plane elasticity, eq. (1)), the loads (each edge's uniform traction,
:mod:`holocrack.loads`) and the grips are assembled once; per crack only the enriched rows and
columns (standard-enriched and enriched-enriched blocks; the crack has zero measure, so the
standard-standard block is ``K0`` exactly) are integrated.

Constraints (:func:`constraints`). Without grips the tractions are self-equilibrated and three
standard dofs are pinned (no reactions arise). In grips the gripped edges' dofs are held
(``fixed``: 0; ``clamped``: 0 along the edge; the normal displacement where a jaw's is given;
a corner shared by two gripped edges takes the first edge's rule in the order of
:data:`holocrack.loads.EDGES`, as the reference FE) or tied to one unknown per jaw of given
force, its uniform outward normal displacement ``V``: ``u = s V`` on its normal dofs (``s``
the outward normal's component), the jaw's force the load conjugate to ``V``. A held or tied
dof keeps a unit diagonal and no coupling (its value is set after the solve); each jaw's
``V`` is one more unknown after the standard dofs.

The solver numbers the standard dofs by nested dissection of the node grid (less fill in the
LU); the jaws' unknowns follow them, then the enriched dofs, two per enriched pair.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from .loads import NORMALS, Grip, Traction
from .problem import Plate
from .xfem_geometry import CrackGeometry
from .xfem_quadrature import gauss01, q4_shape

if TYPE_CHECKING:
    from .xfem import XFEMModel  # annotations only: xfem imports this module (a cycle)

__all__ = [
    "Constraints",
    "JawDofs",
    "StandardSystem",
    "constraints",
    "edge_nodes",
    "elasticity_matrix",
    "element_stiffness",
    "enriched_blocks",
    "enriched_load",
    "grid",
    "nested_dissection",
    "rigid_moments",
    "standard_system",
    "traction_load",
]


def grid(L: float, H: float, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (complex, ((nx+1)(ny+1),)) and counter-clockwise connectivity (nx ny, 4) of the
    mesh of squares of side ``h = 2L / nx`` from the corner ``(-L, -H)``."""
    h = 2.0 * L / nx
    gx, gy = -L + h * np.arange(nx + 1), -H + h * np.arange(ny + 1)
    xy = (gx[None, :] + 1j * gy[:, None]).ravel()  # node k = j (nx+1) + i
    jj, ii = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    b = (jj * (nx + 1) + ii).ravel()
    return xy, np.stack([b, b + 1, b + nx + 2, b + nx + 1], axis=1)  # element e = j nx + i


def edge_nodes(edge: str, nx: int, ny: int) -> np.ndarray:
    """The nodes on ``edge`` (one of :data:`holocrack.loads.EDGES`), in increasing x or y."""
    return {"top": ny * (nx + 1) + np.arange(nx + 1), "bottom": np.arange(nx + 1),
            "left": np.arange(ny + 1) * (nx + 1), "right": np.arange(ny + 1) * (nx + 1) + nx}[edge]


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


def rigid_moments(conn: np.ndarray, L: float, H: float, h: float, nx: int, ny: int) -> np.ndarray:
    """``int N_I, int x N_I, int y N_I`` over the plate, ((nx+1)(ny+1), 3) (2 x 2 Gauss is
    exact): what the removal of the rigid-body motion needs."""
    xi, eta, wq = _gauss2x2(h)
    Nq, _ = q4_shape(xi, eta)
    e = np.arange(nx * ny)
    ex0, ey0 = -L + h * (e % nx), -H + h * (e // nx)
    xq, yq = ex0[:, None] + h * (xi + 1) / 2, ey0[:, None] + h * (eta + 1) / 2
    moments = np.zeros(((nx + 1) * (ny + 1), 3))
    for k, g in enumerate((1.0, xq, yq)):
        contrib = np.einsum("q,eq,qa->ea", wq, np.broadcast_to(g, xq.shape), Nq)
        np.add.at(moments[:, k], conn, contrib)
    return moments


def nested_dissection(n1x: int, n1y: int) -> np.ndarray:
    """Nested-dissection order of the nodes of an ``n1x x n1y`` grid (node ``j n1x + i``)."""
    out: list[np.ndarray] = []

    def rec(i0: int, i1: int, j0: int, j1: int) -> None:
        if (i1 - i0) * (j1 - j0) <= 16:
            out.append((np.arange(j0, j1)[:, None] * n1x + np.arange(i0, i1)[None, :]).ravel())
        elif i1 - i0 >= j1 - j0:
            im = (i0 + i1) // 2
            rec(i0, im, j0, j1)
            rec(im + 1, i1, j0, j1)
            out.append(np.arange(j0, j1) * n1x + im)
        else:
            jm = (j0 + j1) // 2
            rec(i0, i1, j0, jm)
            rec(i0, i1, jm + 1, j1)
            out.append(jm * n1x + np.arange(i0, i1))

    rec(0, n1x, 0, n1y)
    return np.concatenate(out)


@dataclass(frozen=True)
class JawDofs:
    """A jaw of given force on ``edge``: its normal dofs (natural numbers), the outward
    normal's component ``sign`` (+-1) along them, its ``force`` (per unit thickness)."""

    edge: str
    dofs: np.ndarray
    sign: float
    force: float


@dataclass(frozen=True)
class Constraints:
    """The standard dofs held at given values: ``dofs`` (P,) natural numbers, ascending, and
    their ``values`` (P,) (length); the ``jaws`` of given force; ``gripped``: held by grips
    (else ``dofs`` are the three pins of a free plate)."""

    dofs: np.ndarray
    values: np.ndarray
    jaws: tuple[JawDofs, ...]
    gripped: bool


def constraints(plate: Plate, nx: int, ny: int) -> Constraints:
    """The constraints of the mesh's standard dofs under ``plate``'s grips (module docstring);
    without grips, ``u`` at the bottom-left corner and ``u_y`` at the bottom-right one."""
    grips = plate.edge_loads.grips
    if not grips:
        return Constraints(np.array([0, 1, 2 * nx + 1]), np.zeros(3), (), False)
    taken = np.zeros(2 * (nx + 1) * (ny + 1), dtype=bool)
    values: dict[int, float] = {}
    jaws = []
    for edge, grip in grips.items():
        nodes, (cx, cy) = edge_nodes(edge, nx, ny), NORMALS[edge]
        normal, along = (2 * nodes, 2 * nodes + 1) if cx else (2 * nodes + 1, 2 * nodes)
        normal, along, sign = normal[~taken[normal]], along[~taken[along]], cx + cy
        if grip.holds_along:
            values.update(dict.fromkeys(along.tolist(), 0.0))
            taken[along] = True
        if grip.kind == "fixed":
            values.update(dict.fromkeys(normal.tolist(), 0.0))
        elif grip.displacement is not None:
            values.update(dict.fromkeys(normal.tolist(), grip.displacement * sign))
        else:
            jaws.append(JawDofs(edge, normal, sign, float(grip.force)))
        taken[normal] = True
    dofs = np.array(sorted(values), dtype=int)
    return Constraints(dofs, np.array([values[i] for i in dofs.tolist()]), tuple(jaws), True)


@dataclass(frozen=True)
class StandardSystem:
    """The fixed mesh's standard part of the system, solver numbering (``ns = 2 n_nodes + J``
    unknowns for ``J`` jaws of given force, their ``V`` last).

    ``k0`` (ns, ns) the stiffness (held and tied dofs: a unit diagonal); ``f0`` (ns,) the load
    (held dofs: their values; tied: 0; a jaw: its force plus its dofs' loads); ``solver_dof``
    (2 n_nodes,) natural dof -> solver dof. In the solver numbering of the standard dofs
    (2 n_nodes,): ``out`` held or tied, ``jaw`` the jaw a dof is tied to (-1: none) and
    ``sign`` its outward normal's component, ``u0`` the held values (0 elsewhere).
    """

    k0: sp.csc_matrix
    f0: np.ndarray
    solver_dof: np.ndarray
    out: np.ndarray
    jaw: np.ndarray
    sign: np.ndarray
    u0: np.ndarray


def standard_system(
    conn: np.ndarray, Ke: np.ndarray, cons: Constraints, nx: int, ny: int, load: np.ndarray
) -> StandardSystem:
    """The standard system (:class:`StandardSystem`) of the mesh ``conn`` of identical elements
    of stiffness ``Ke`` (8, 8) under ``cons`` and the nodal ``load`` (2 n_nodes,) natural."""
    n_dofs = 2 * (nx + 1) * (ny + 1)
    edofs = np.stack([2 * conn, 2 * conn + 1], axis=-1).reshape(-1, 8)
    rows = np.repeat(edofs, 8, axis=1).ravel()
    cols = np.tile(edofs, (1, 8)).ravel()
    vals = np.tile(Ke.ravel(), nx * ny)
    jaw, sign = -np.ones(n_dofs, dtype=int), np.zeros(n_dofs)
    for k, j in enumerate(cons.jaws):
        jaw[j.dofs], sign[j.dofs] = k, j.sign
    held = np.zeros(n_dofs, bool)
    held[cons.dofs] = True
    out = held | (jaw >= 0)
    keep = ~(out[rows] | out[cols])
    order = nested_dissection(nx + 1, ny + 1)
    solver_dof = np.empty(n_dofs, dtype=int)
    solver_dof[np.stack([2 * order, 2 * order + 1], -1).ravel()] = np.arange(n_dofs)
    f = load.copy()
    u0 = np.zeros(n_dofs)
    u0[cons.dofs] = cons.values
    if np.any(u0):  # lift: the held displacements' load on the other dofs
        f -= sp.csr_matrix((vals, (rows, cols)), shape=(n_dofs,) * 2) @ u0
    f[cons.dofs] = cons.values
    data = [vals[keep], np.ones(cons.dofs.size)]
    r, c = [solver_dof[rows[keep]], solver_dof[cons.dofs]], [solver_dof[cols[keep]], solver_dof[cons.dofs]]
    ns = n_dofs + len(cons.jaws)
    f0 = np.zeros(ns)
    if cons.jaws:  # the tied dofs' couplings move to their jaw's V: u = s V
        tie = ~(held[rows] | held[cols]) & ((jaw[rows] >= 0) | (jaw[cols] >= 0))
        tr, tc = rows[tie], cols[tie]
        sr, sc = np.where(jaw[tr] >= 0, sign[tr], 1.0), np.where(jaw[tc] >= 0, sign[tc], 1.0)
        tied = np.flatnonzero(jaw >= 0)
        data += [vals[tie] * sr * sc, np.ones(tied.size)]
        r += [np.where(jaw[tr] >= 0, n_dofs + jaw[tr], solver_dof[tr]), solver_dof[tied]]
        c += [np.where(jaw[tc] >= 0, n_dofs + jaw[tc], solver_dof[tc]), solver_dof[tied]]
        f0[n_dofs:] = [j.sign * f[j.dofs].sum() + j.force for j in cons.jaws]
        f[tied] = 0.0
    f0[solver_dof] = f
    k0 = sp.csc_matrix((np.concatenate(data), (np.concatenate(r), np.concatenate(c))),
                       shape=(ns, ns))
    perm = np.empty(n_dofs, dtype=int)
    perm[solver_dof] = np.arange(n_dofs)  # solver dof -> natural dof
    return StandardSystem(k0, f0, solver_dof, out[perm], jaw[perm], sign[perm], u0[perm])


def traction_load(plate: Plate, nx: int, ny: int, h: float) -> np.ndarray:
    """Consistent nodal loads (2 n_nodes,) of the uniform tractions on the plate's edges
    (:meth:`holocrack.loads.Traction.vector`, stress), natural numbering."""
    f = np.zeros(2 * (nx + 1) * (ny + 1))
    for edge, load in plate.edge_loads.items():
        if not isinstance(load, Traction):
            continue
        nodes = edge_nodes(edge, nx, ny)
        wts = np.full(nodes.size, h)
        wts[[0, -1]] = h / 2
        for comp, t in enumerate(load.vector(edge)):
            if t:
                f[2 * nodes + comp] += t * wts
    return f


def enriched_blocks(
    model: XFEMModel, geo: CrackGeometry
) -> tuple[sp.csc_matrix, sp.csc_matrix, np.ndarray, np.ndarray | None]:
    """Standard-enriched ``C`` (ns, m) and enriched-enriched ``A`` (m, m) blocks, the enriched
    moments ``int N, int x N, int y N`` (n_pairs, 3) for the rigid motion, and the load (m,)
    of the held nonzero displacements on the enriched dofs (``None`` where none is).

    Per element ``K_ab = int lam (g_a x g_b) + mu (g_b x g_a) + mu (g_a . g_b) I`` over the
    used slots (eq. (1)), rows in the solver numbering; the rows of held dofs are dropped and
    those of tied dofs move to their jaw's ``V`` (:class:`StandardSystem`).
    """
    system = model.system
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
    sd = system.solver_dof
    d = np.stack([
        np.where(std, sd[2 * pr * std], nstd + 2 * pr),
        np.where(std, sd[(2 * pr + 1) * std], nstd + 2 * pr + 1),
    ], axis=1).reshape(-1, 64)
    used = np.tile(pr >= 0, 2)
    keep = used[:, :, None] & (used & (d >= nstd))[:, None, :]  # enriched columns
    rows = np.broadcast_to(d[:, :, None], keep.shape)[keep]
    cols = np.broadcast_to(d[:, None, :], keep.shape)[keep]
    vals = Ke.reshape(-1, 64, 64)[keep]
    out = np.zeros(nstd + m, bool)
    out[:nstd] = system.out
    c_part = (rows < nstd) & ~out[rows]
    a_part = rows >= nstd
    c_rows, c_cols, c_vals = rows[c_part], cols[c_part] - nstd, vals[c_part]
    lift = None
    if model.constraints.jaws:
        jaw = np.r_[system.jaw, -np.ones(m, int)]
        t = (rows < nstd) & (jaw[rows] >= 0)
        c_rows = np.r_[c_rows, nstd + jaw[rows[t]]]
        c_cols = np.r_[c_cols, cols[t] - nstd]
        c_vals = np.r_[c_vals, vals[t] * system.sign[rows[t]]]
    if np.any(system.u0):
        u0 = np.r_[system.u0, np.zeros(m)]
        p = u0[rows] != 0.0
        lift = -np.bincount(cols[p] - nstd, vals[p] * u0[rows[p]], m)
    C = sp.csc_matrix((c_vals, (c_rows, c_cols)), shape=(system.k0.shape[0], m))
    A = sp.csc_matrix(
        (vals[a_part], (rows[a_part] - nstd, cols[a_part] - nstd)), shape=(m, m)
    )
    return C, A, moments, lift


def enriched_load(model: XFEMModel, geo: CrackGeometry) -> np.ndarray:
    """The tractions' work (2 n_pairs,) on the enriched dofs of nodes on the loaded edges
    (6-point Gauss along each element edge)."""
    nx, ny, h = model.nx, model.ny, model.h
    L, H = model.plate.L, model.plate.H
    out = np.zeros(2 * geo.n_pairs)
    x, wg = gauss01(6)
    i, j = geo.active % nx, geo.active // nx
    for edge, load in model.plate.edge_loads.items():
        if (isinstance(load, Grip) or not (load.normal or load.shear)
                or not np.isin(geo.pair_node, edge_nodes(edge, nx, ny)).any()):
            continue
        row = {"top": j == ny - 1, "bottom": j == 0, "left": i == 0, "right": i == nx - 1}[edge]
        cx, cy = NORMALS[edge]
        for e in geo.active[row].tolist():
            ex0, ey0 = model.origin(np.array([e]))
            if cx == 0.0:
                px, py = ex0[0] + h * x, np.full(x.size, cy * H)
            else:
                px, py = np.full(x.size, cx * L), ey0[0] + h * x
            N, _, pair = geo.shape(np.full(x.size, e), px, py, np.zeros(x.size, int))
            pr = pair[0, 4:]
            for comp, t in enumerate(load.vector(edge)):
                if t:
                    load_e = t * h * wg @ N[:, 4:]
                    out[2 * pr[pr >= 0] + comp] += load_e[pr >= 0]
    return out
