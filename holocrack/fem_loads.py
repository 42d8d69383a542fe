"""The reference FE's loads: tractions on any edge and grips (beyond the paper, issue 21).

:func:`load_vector` assembles the consistent nodal loads of every edge's uniform traction
(:mod:`holocrack.loads`). :func:`solve_gripped` solves a plate in grips: each gripped
edge's degrees of freedom (vertices and P2 midpoints on it) are prescribed (``fixed``: 0;
``clamped``: 0 along the edge; a jaw's normal displacement where it is given) or tied to
one unknown per jaw of given force (its uniform normal displacement ``V``), by the map
``u = P v + u_0``; the jaw's force is the load conjugate to ``V``. A corner shared by two
gripped edges takes the first edge's rule in the order of :data:`holocrack.loads.EDGES`.
No rigid motion is removed: the grips hold it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem

from .loads import NORMALS, Grip, Traction
from .problem import Plate

__all__ = ["JawResult", "load_vector", "solve_gripped"]


@dataclass(frozen=True)
class JawResult:
    """A jaw's normal displacement (length, outward) and the force it pulls with (per unit
    thickness, outward): one given, the other solved."""

    displacement: float
    force: float


def _on_edge(x: np.ndarray, plate: Plate, edge: str) -> np.ndarray:
    """Mask of points ``x`` (2, n) on ``edge``."""
    nx, ny = NORMALS[edge]
    coord, half = (x[1], plate.H) if nx == 0.0 else (x[0], plate.L)
    return np.abs(coord - (ny + nx) * half) < 1e-9 * half


def load_vector(basis: skfem.CellBasis, plate: Plate) -> np.ndarray:
    """Consistent load vector (n_dofs,) of the uniform tractions on the plate's edges."""
    m = basis.mesh
    mid = m.p[:, m.facets].mean(axis=1)
    f = np.zeros(basis.N)
    bf = m.boundary_facets()
    for edge, load in plate.edge_loads.items():
        if not isinstance(load, Traction) or not (load.normal or load.shear):
            continue
        tx, ty = load.vector(edge)
        fb = skfem.FacetBasis(m, basis.elem, facets=bf[_on_edge(mid[:, bf], plate, edge)],
                              intorder=2)

        @skfem.LinearForm
        def traction(v, w, tx=tx, ty=ty):
            return tx * v[0] + ty * v[1]

        f += skfem.asm(traction, fb)
    return f


def _normal_component(basis: skfem.CellBasis, edge: str) -> np.ndarray:
    """(n_dofs,) the outward normal's component of ``edge`` along each dof's direction."""
    is_x = np.zeros(basis.N, dtype=bool)
    is_x[basis.nodal_dofs[0]] = True
    is_x[basis.facet_dofs[0]] = True
    return np.where(is_x, NORMALS[edge][0], NORMALS[edge][1])


def _constraints(basis: skfem.CellBasis, plate: Plate):
    """Prescribed dofs and values, and the dofs tied to each jaw of given force with their
    normal's component: ``(fixed, values, [(edge, dofs, signs, force)])``."""
    xd = basis.doflocs
    taken = np.zeros(basis.N, dtype=bool)
    values, jaws = {}, []
    for edge, grip in plate.edge_loads.items():
        if not isinstance(grip, Grip):
            continue
        on = _on_edge(xd, plate, edge) & ~taken
        n_comp = _normal_component(basis, edge)
        normal, along = on & (n_comp != 0.0), on & (n_comp == 0.0)
        if grip.holds_along:
            values.update(dict.fromkeys(np.where(along)[0], 0.0))
        if grip.kind == "fixed":
            values.update(dict.fromkeys(np.where(normal)[0], 0.0))
        elif grip.displacement is not None:
            values.update({i: grip.displacement * n_comp[i] for i in np.where(normal)[0]})
        else:
            dofs = np.where(normal)[0]
            jaws.append((edge, dofs, n_comp[dofs], grip.force))
        taken |= normal | (along & grip.holds_along)
    fixed = np.array(sorted(values), dtype=np.int64)
    return fixed, np.array([values[i] for i in fixed]), jaws


def solve_gripped(basis: skfem.CellBasis, K: sp.spmatrix, f: np.ndarray,
                  plate: Plate) -> tuple[np.ndarray, dict[str, JawResult]]:
    """``K u = f`` under the plate's grips (module docstring): the displacement (n_dofs,)
    and each jaw's :class:`JawResult`, by edge."""
    fixed, values, jaws = _constraints(basis, plate)
    tied = np.concatenate([j[1] for j in jaws]) if jaws else np.zeros(0, np.int64)
    free = np.setdiff1d(np.arange(basis.N), np.concatenate([fixed, tied]))
    n = free.size
    rows = np.concatenate([free, tied])
    cols = np.concatenate([np.arange(n)] + [np.full(j[1].size, n + k) for k, j in enumerate(jaws)])
    vals = np.concatenate([np.ones(n)] + [j[2] for j in jaws])
    P = sp.csc_matrix((vals, (rows, cols)), shape=(basis.N, n + len(jaws)))
    u0 = np.zeros(basis.N)
    u0[fixed] = values
    rhs = P.T @ (f - K @ u0) + np.concatenate([np.zeros(n), [j[3] for j in jaws]])
    lu = spla.splu((P.T @ K @ P).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    v = lu.solve(rhs)
    u = P @ v + u0
    reaction = K @ u - f
    out = {edge: JawResult(float(v[n + k]), float(force))
           for k, (edge, _, _, force) in enumerate(jaws)}
    for edge, grip in plate.edge_loads.items():
        if isinstance(grip, Grip) and edge not in out:
            on = _on_edge(basis.doflocs, plate, edge)
            pull = float(np.sum((reaction * _normal_component(basis, edge))[on]))
            out[edge] = JawResult(float(grip.displacement or 0.0), pull)
    return u, out
