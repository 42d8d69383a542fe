"""Crack-conforming triangle meshes of the cracked plate with gmsh.

The plate ``[-L, L] x [-H, H]`` (``H = L`` for the paper's square) is meshed with the crack
(or each of several cracks) embedded as a line; gmsh's ``Crack`` plugin then duplicates the
cracks' interior nodes, so the two faces are separate boundaries that can open (the tips stay
shared). The element size is graded from ``h_tip`` at every tip to ``h_boundary`` away from
them (the paper's section "Numerical experiments": ``0.01L`` at the boundary, ``0.002L`` at
the tips), optionally ``h_sensor`` around given sensor points. The mesh is linear (3-node triangles, straight
edges); :mod:`holocrack.fem` puts second-order (P2) elements on it, which is exact geometry
since every boundary and the crack are straight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gmsh
import numpy as np

from .problem import Crack

__all__ = ["CrackMesh", "mesh_plate"]

_CRACK_GROUP = 101


@dataclass(frozen=True)
class CrackMesh:
    """A triangulation of the cracked plate.

    Attributes
    ----------
    p : (n_vertices, 2) vertex coordinates (length); crack-face vertices appear twice.
    t : (n_triangles, 3) vertex indices, counter-clockwise.
    half_width, half_height : the plate ``[-half_width, half_width] x [-half_height, half_height]``.
    """

    p: np.ndarray
    t: np.ndarray
    half_width: float
    half_height: float


def _threshold(field: Any, points: list[int], size_min: float, size_max: float, radius: float) -> int:
    """A gmsh size field growing linearly from ``size_min`` at ``points`` to ``size_max``."""
    d = field.add("Distance")
    field.setNumbers(d, "PointsList", points)
    th = field.add("Threshold")
    field.setNumber(th, "InField", d)
    field.setNumber(th, "SizeMin", size_min)
    field.setNumber(th, "SizeMax", size_max)
    field.setNumber(th, "DistMin", 0.0)
    field.setNumber(th, "DistMax", radius)
    return th


def mesh_plate(
    crack: Crack | Sequence[Crack],
    half_width: float = 1.0,
    half_height: float | None = None,
    *,
    h_boundary: float = 0.01,
    h_tip: float = 0.002,
    grading: float = 0.1,
    sensors: np.ndarray | None = None,
    h_sensor: float | None = None,
    h_corner: float | None = None,
) -> CrackMesh:
    """Mesh the plate with the straight crack ``crack`` (or each crack of a sequence) as a
    duplicated internal line.

    Parameters
    ----------
    crack : the crack, or several (apart: :func:`holocrack.cracks.check_cracks`); every tip
        strictly inside the plate.
    half_width, half_height : plate half sides (length); ``half_height`` defaults to
        ``half_width``.
    h_boundary : element size at the boundary and in the bulk (length).
    h_tip : element size at the crack tips (length).
    grading : slope of the size growth away from the tips (and sensors), dimensionless:
        the size reaches ``h_boundary`` at distance ``(h_boundary - h_tip) / grading``.
    sensors : complex points around which the size is ``h_sensor`` (optional).
    h_sensor : element size at the sensors (length); ``None`` leaves them at ``h_boundary``.
    h_corner : element size at the plate's four corners (length), graded as at the tips:
        where a grip's edge meets a free one the stresses are singular; ``None``: ``h_boundary``.

    Deterministic: gmsh runs single-threaded with fixed options.
    """
    W = float(half_width)
    H = W if half_height is None else float(half_height)
    if not (0.0 < h_tip <= h_boundary):
        raise ValueError(
            f"need 0 < h_tip <= h_boundary, got h_tip={h_tip}, h_boundary={h_boundary}"
        )
    cracks = [crack] if isinstance(crack, Crack) else list(crack)
    for tip in (t for c in cracks for t in (c.tip_plus, c.tip_minus)):
        if not (abs(tip.real) < W and abs(tip.imag) < H):
            raise ValueError(f"crack tip {tip} is not strictly inside the plate")
    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("holocrack")
        tips, extra, corners = _geometry(cracks, W, H, sensors if h_sensor is not None else None)
        refined = [(extra, h_sensor), (corners if h_corner is not None else [], h_corner)]
        _sizes(tips, h_tip, h_boundary, grading, [(p, h) for p, h in refined if p])
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.mesh.generate(2)

        gmsh.plugin.setNumber("Crack", "Dimension", 1)
        gmsh.plugin.setNumber("Crack", "PhysicalGroup", _CRACK_GROUP)
        gmsh.plugin.run("Crack")

        tags, xyz, _ = gmsh.model.mesh.getNodes()
        types, _, nodes = gmsh.model.mesh.getElements(2)
    finally:
        gmsh.model.remove()
        if owner:
            gmsh.finalize()
    return _triangulation(tags, xyz, types, nodes, W, H)


def _geometry(cracks: Sequence[Crack], W: float, H: float,
              sensors: np.ndarray | None) -> tuple[list[int], list[int], list[int]]:  # fmt: skip
    """The plate, the cracks embedded as one physical group of lines and the ``sensors`` as
    embedded points in the current gmsh model; returns the point tags of the tips, of the
    sensors and of the plate's corners."""
    geo = gmsh.model.geo
    corners = [geo.addPoint(x, y, 0.0) for x, y in ((-W, -H), (W, -H), (W, H), (-W, H))]
    edges = [geo.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    surface = geo.addPlaneSurface([geo.addCurveLoop(edges)])
    tips, lines = _crack_lines(geo, cracks)
    extra = []
    if sensors is not None:
        extra = [geo.addPoint(z.real, z.imag, 0.0) for z in np.atleast_1d(sensors)]
    _embed(surface, lines, extra)
    gmsh.model.addPhysicalGroup(2, [surface], 1)
    return tips, extra, corners


def _crack_lines(geo, cracks: Sequence[Crack]) -> tuple[list[int], list[int]]:
    """The tips (point tags: each crack's ``tip_plus`` then ``tip_minus``) and the lines of
    the internal ``cracks``, added to the gmsh geometry ``geo``."""
    tips = [geo.addPoint(z.real, z.imag, 0.0) for c in cracks for z in (c.tip_plus, c.tip_minus)]
    return tips, [geo.addLine(tips[2 * k], tips[2 * k + 1]) for k in range(len(cracks))]


def _embed(surface: int, lines: list[int], points: list[int]) -> None:
    """Synchronise the current gmsh model, embed the cracks' ``lines`` (their physical
    group) and the ``points`` in ``surface``."""
    gmsh.model.geo.synchronize()
    gmsh.model.mesh.embed(1, lines, 2, surface)
    if points:
        gmsh.model.mesh.embed(0, points, 2, surface)
    gmsh.model.addPhysicalGroup(1, lines, _CRACK_GROUP)


def _sizes(tips: list[int], h_tip: float, h_boundary: float, grading: float,
           refined: list[tuple[list[int], float]]) -> None:
    """The element size of the current gmsh model: graded from the tips (and from each of
    ``refined``'s points, at its size: the sensors, the corners), at most ``h_boundary``,
    from nothing else (see :func:`mesh_plate`)."""
    field = gmsh.model.mesh.field
    fields = [_threshold(field, tips, h_tip, h_boundary, (h_boundary - h_tip) / grading)]
    for points, h in refined:
        r = max(h_boundary - h, 0.0) / grading + h
        fields.append(_threshold(field, points, h, h_boundary, r))
    fmin = field.add("Min")
    field.setNumbers(fmin, "FieldsList", fields)
    field.setAsBackgroundMesh(fmin)
    for opt in (
        "Mesh.MeshSizeExtendFromBoundary",
        "Mesh.MeshSizeFromPoints",
        "Mesh.MeshSizeFromCurvature",
    ):
        gmsh.option.setNumber(opt, 0)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h_boundary)


def _triangulation(tags: np.ndarray, xyz: np.ndarray, types: list[int], nodes: list[np.ndarray],
                   W: float, H: float) -> CrackMesh:
    """The :class:`CrackMesh` of gmsh's nodes and 2-D elements: used vertices only, counter-clockwise."""
    (k,) = [i for i, ty in enumerate(types) if ty == 2]
    tri = np.asarray(nodes[k], dtype=np.int64).reshape(-1, 3)
    used, t = np.unique(tri, return_inverse=True)
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    p = xyz.reshape(-1, 3)[index[used], :2]
    t = t.reshape(-1, 3)
    e1, e2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
    flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    t[flip] = t[flip][:, [0, 2, 1]]
    return CrackMesh(np.ascontiguousarray(p), np.ascontiguousarray(t), W, H)
