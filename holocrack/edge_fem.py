"""Reference finite elements of a plate with an edge crack (beyond the paper, issue 23).

The reference FE of :mod:`holocrack.fem` (P2 triangles on a crack-conforming gmsh mesh,
traction ``(0, +-T)`` on the top and bottom edges, free sides and crack faces, rigid motion
removed) with an :class:`holocrack.edge.EdgeCrack`: the mouth splits its edge of the plate's
boundary, the crack is embedded from the mouth to the tip, and gmsh's ``Crack`` plugin
duplicates the crack's nodes *and the mouth's* (its ``OpenBoundaryPhysicalGroup``), so the
mouth opens. The mesh is graded from ``h_tip`` at the tip and at the mouth (whose two corners,
between the free edge and the free crack face, are weakly singular) to ``h_boundary``.

Other cracks beside it (``others``): edge cracks as it is (every mouth splits its edge and
opens), internal cracks (:class:`holocrack.problem.Crack`) as in :func:`holocrack.mesh.mesh_plate`
(their tips not duplicated), all in the same physical group; the internal cracks' SIFs are
:mod:`holocrack.fem`'s.

``K_I, K_II`` at the tip by the same interaction integral (:func:`tip_sif`, the domain form of
:mod:`holocrack.fracture` over an annulus about the tip of outer radius ``0.8 min(a/2, gap)``,
``gap`` the tip's distance to the boundary). The check of ``tests/test_edge.py``: a tall
strip against the single-edge-notch formula of Tada, Paris and Irwin (:func:`tada_sen`).

``fem._sif``'s loop body is :func:`tip_sif` for each of two tips: written twice until the
next recompute of the run store (``fem.py`` is in every stored run's provenance), when
``fem._sif`` should call it; ``mesh_edge_plate`` uses :mod:`holocrack.mesh`'s size field and
triangulation.
"""

from __future__ import annotations

import dataclasses
import math
import time

import gmsh
import numpy as np
import skfem
from skfem.models.elasticity import linear_elasticity

from .edge import EdgeCrack
from .fem import (
    GRADING,
    H_BOUNDARY,
    H_TIP,
    FESolution,
    _gap,
    _remove_rigid_motion,
    _sif,
    _solve_supported,
)
from .fem_loads import load_vector
from .fracture import interaction_density, sif_from_interaction
from .mesh import _CRACK_GROUP, CrackMesh, _crack_lines, _embed, _sizes, _triangulation
from .problem import Crack, Plate

__all__ = ["TADA_ACCURACY", "mesh_edge_plate", "solve_edge", "tada_sen", "tip_sif"]

_MOUTH_GROUP = 102
#: The stated accuracy of :func:`tada_sen` (relative).
TADA_ACCURACY = 0.005


def tada_sen(a_over_b: float) -> float:
    """The geometry factor ``F = K_I / (sigma sqrt(pi a))`` of a single edge crack of depth
    ``a`` in a strip of width ``b`` under remote tension, ends free to rotate (Tada, Paris and
    Irwin, *The Stress Analysis of Cracks Handbook*, 3rd ed., 2000, p. 52; within
    :data:`TADA_ACCURACY` for any ``a/b`` where the strip's half-height ``h`` is at least its
    width, ``h/b >= 1``: the paper's square, ``h/b = 1/2``, is outside that range)::

        F = sqrt(2 / (pi s) tan(pi s / 2)) (0.752 + 2.02 s + 0.37 (1 - sin(pi s / 2))^3)
            / cos(pi s / 2),   s = a / b.
    """
    s = float(a_over_b)
    if not 0.0 < s < 1.0:
        raise ValueError(f"a/b must be in (0, 1), got {a_over_b!r}")
    h = math.pi * s / 2.0
    return (math.sqrt(math.tan(h) / h) * (0.752 + 2.02 * s + 0.37 * (1.0 - math.sin(h)) ** 3)
            / math.cos(h))  # fmt: skip


def _outline(cracks: list[EdgeCrack], W: float, H: float) -> list[tuple[float, float]]:
    """The plate's corners counter-clockwise from ``(-W, -H)``, every crack's mouth inserted
    on its edge (in order along it)."""
    corners = [(-W, -H), (W, -H), (W, H), (-W, H)]
    out = []
    for k, name in enumerate(("bottom", "right", "top", "left")):
        out.append(corners[k])
        start = complex(*corners[k])
        mouths = sorted((c.mouth for c in cracks if c.edge(W, H) == name), key=lambda m: abs(m - start))
        out += [(m.real, m.imag) for m in mouths]
    return out


def mesh_edge_plate(crack: EdgeCrack, half_width: float = 1.0, half_height: float | None = None,
                    *, h_boundary: float = 0.01, h_tip: float = 0.002, grading: float = 0.1,
                    sensors: np.ndarray | None = None, h_sensor: float | None = None,
                    others: tuple[Crack | EdgeCrack, ...] = ()) -> CrackMesh:  # fmt: skip
    """Mesh the plate with the edge crack duplicated from the mouth to the tip (the mouth's
    node twice, the tip's once), and ``others``: edge cracks as it, internal cracks as
    duplicated lines (their tips once).
    Parameters as :func:`holocrack.mesh.mesh_plate`; the size is ``h_tip`` at every tip and
    the mouth."""
    W = float(half_width)
    H = W if half_height is None else float(half_height)
    if not 0.0 < h_tip <= h_boundary:
        raise ValueError(f"need 0 < h_tip <= h_boundary, got h_tip={h_tip}, h_boundary={h_boundary}")
    edges = [crack] + [c for c in others if isinstance(c, EdgeCrack)]
    internal = [c for c in others if not isinstance(c, EdgeCrack)]
    for c in edges:
        c.check_in(W, H)
    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("holocrack-edge")
        geo = gmsh.model.geo
        outline = _outline(edges, W, H)
        pts = [geo.addPoint(x, y, 0.0) for x, y in outline]
        loop = geo.addCurveLoop([geo.addLine(pts[i], pts[(i + 1) % len(pts)])
                                 for i in range(len(pts))])  # fmt: skip
        surface = geo.addPlaneSurface([loop])
        mouths = [pts[outline.index((c.mouth.real, c.mouth.imag))] for c in edges]
        tips = [geo.addPoint(c.tip.real, c.tip.imag, 0.0) for c in edges]
        lines = [geo.addLine(m, t) for m, t in zip(mouths, tips)]
        ends, inner = _crack_lines(geo, internal)
        extra = []
        if sensors is not None and h_sensor is not None:
            extra = [geo.addPoint(z.real, z.imag, 0.0) for z in np.atleast_1d(sensors)]
        _embed(surface, lines + inner, extra)
        gmsh.model.addPhysicalGroup(0, mouths, _MOUTH_GROUP)
        gmsh.model.addPhysicalGroup(2, [surface], 1)
        _sizes([*tips, *mouths, *ends], h_tip, h_boundary, grading, [(extra, h_sensor)] if extra else [])
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.mesh.generate(2)
        gmsh.plugin.setNumber("Crack", "Dimension", 1)
        gmsh.plugin.setNumber("Crack", "PhysicalGroup", _CRACK_GROUP)
        gmsh.plugin.setNumber("Crack", "OpenBoundaryPhysicalGroup", _MOUTH_GROUP)
        try:
            gmsh.plugin.run("Crack")
        finally:  # plugin options outlive gmsh.finalize: the internal crack's mesh has no mouth
            gmsh.plugin.setNumber("Crack", "OpenBoundaryPhysicalGroup", 0)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        types, _, nodes = gmsh.model.mesh.getElements(2)
    finally:
        gmsh.model.remove()
        if owner:
            gmsh.finalize()
    return _triangulation(tags, xyz, types, nodes, W, H)


def tip_sif(basis: skfem.CellBasis, u: np.ndarray, plate: Plate, tip: complex, beta: float,
            r_out: float) -> np.ndarray:  # fmt: skip
    """``(K_I, K_II)`` at ``tip`` of a crack running in direction ``beta`` (rad, the tip
    ahead) by the interaction integral over the annulus ``r_out / 4 < r < r_out`` (``q`` a
    smooth ramp from 1 inside to 0 outside), in the tip's frame."""
    m = basis.mesh
    r_in = 0.25 * r_out
    centroids = m.p[:, m.t].mean(axis=1)
    hmax = float(np.max(np.linalg.norm(m.p[:, m.t[1]] - m.p[:, m.t[0]], axis=0)))
    r_c = np.abs(centroids[0] + 1j * centroids[1] - tip)
    sel = np.where((r_c > r_in - 2 * hmax) & (r_c < r_out + 2 * hmax))[0]
    cb = skfem.CellBasis(m, basis.elem, intorder=6, elements=sel)
    G = cb.interpolate(u).grad  # (2, 2, ne, nq): du_i/dx_j, global
    X = np.asarray(cb.global_coordinates())
    Q = np.array([[np.cos(beta), np.sin(beta)], [-np.sin(beta), np.cos(beta)]])
    Gl = np.einsum("ai,ijeq,bj->abeq", Q, G, Q)
    epsl = 0.5 * (Gl + Gl.transpose(1, 0, 2, 3))
    sigl = 2.0 * plate.mu * epsl + plate.lam_tilde * (epsl[0, 0] + epsl[1, 1]) * np.eye(2)[
        :, :, None, None]  # fmt: skip
    zl = (X[0] + 1j * X[1] - tip) * np.exp(-1j * beta)
    r = np.abs(zl)
    s = np.clip((r - r_in) / (r_out - r_in), 0.0, 1.0)
    dq = np.where((s > 0) & (s < 1), -0.5 * np.pi * np.sin(np.pi * s), 0.0) / (r_out - r_in)
    qj = np.array([dq * zl.real / r, dq * zl.imag / r])
    sig = np.array([sigl[0, 0], sigl[1, 1], sigl[0, 1]])
    return np.array([sif_from_interaction(plate, np.sum(interaction_density(
        plate, sig, Gl[:, 0], zl.real, zl.imag, qj, mode) * cb.dx)) for mode in (1, 2)])  # fmt: skip


def solve_edge(plate: Plate, crack: EdgeCrack, *, half_height: float | None = None,
               h_boundary: float | None = None, h_tip: float | None = None,
               grading: float = GRADING, sensors: np.ndarray | None = None,
               h_sensor: float | None = None, others: tuple[Crack | EdgeCrack, ...] = (),
               ) -> FESolution:  # fmt: skip
    """Solve the plate with the edge crack ``crack`` and the cracks ``others`` (edge or
    internal; eqs. (1), (2)) with P2 elements.

    As :func:`holocrack.fem.solve` (the same defaults, supports and rigid motion); every tip
    at least ``2 h_tip`` inside the plate, the cracks at least ``2 h_tip`` apart.
    ``FESolution.sif`` is (1, 2): ``(K_I, K_II)`` at the tip, ``FESolution.crack`` the edge
    crack (``at`` refuses points on it); with ``others``, the tuple of all cracks (``crack``
    first) and (n, 2, 2) SIFs as :func:`holocrack.fem.solve`'s, an edge crack's second row
    (its mouth) NaN.
    """
    plate.check_paper("the edge-crack reference FE")
    t0 = time.perf_counter()
    W = plate.L
    H = W if half_height is None else float(half_height)
    h_boundary = H_BOUNDARY * W if h_boundary is None else float(h_boundary)
    h_tip = H_TIP * W if h_tip is None else float(h_tip)
    cracks = (crack, *others)
    gaps = [_gap(k, cracks, W, H, h_tip) for k in range(len(cracks))]
    cm = mesh_edge_plate(crack, W, H, h_boundary=h_boundary, h_tip=h_tip, grading=grading,
                         sensors=sensors, h_sensor=h_sensor, others=tuple(others))  # fmt: skip
    m = skfem.MeshTri(cm.p.T.copy(), cm.t.T.copy())
    basis = skfem.Basis(m, skfem.ElementVector(skfem.ElementTriP2()), intorder=2)
    K = skfem.asm(linear_elasticity(plate.lam_tilde, plate.mu), basis)
    strip = dataclasses.replace(plate, H=H)  # the paper's tension on a plate of height 2H
    u, reaction = _solve_supported(basis, K, load_vector(basis, strip), W, H)
    u = _remove_rigid_motion(basis, u)
    sifs = [np.stack([tip_sif(basis, u, plate, c.tip, c.alpha, 0.8 * min(c.a / 2.0, g)),
                      np.full(2, np.nan)]) if isinstance(c, EdgeCrack) else _sif(basis, u, plate, c, g)
            for c, g in zip(cracks, gaps)]  # fmt: skip
    sif = np.stack(sifs) if others else sifs[0][:1]
    return FESolution(plate, cracks if others else crack, cm, basis, u, reaction, sif,
                      time.perf_counter() - t0)  # fmt: skip

