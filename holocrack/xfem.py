"""Our own XFEM on a fixed regular mesh: the model response of the GA-XFEM baseline.

Paper, sections "XFEM-based genetic optimization" and "Efficiency comparison": every
candidate crack is evaluated by XFEM on one regular mesh of element size ``h = 0.06 L``
whose geometry never changes; only the crack's enrichment does.

* ``nx x ny`` bilinear squares (Q4) over the plate ``[-L, L] x [-H, H]`` (:func:`tiling`):
  ``h = 2L / nx`` the size nearest to ``mesh_size * L`` with ``2H / h = ny`` whole, so for the
  paper's square ``nx = ny = round(2 / mesh_size)``; a rectangle no square size within a third
  of ``mesh_size * L`` tiles is refused.
* The crack on that mesh -- Heaviside and Williams near-tip enrichment (the Rice factor of
  eq. (6)), sub-triangulation with collapsed Gauss rules at the tips --
  :mod:`holocrack.xfem_geometry`; the quadrature rules and the Q4 element
  :mod:`holocrack.xfem_quadrature`.
* The linear system -- the standard stiffness ``K0`` of the fixed mesh assembled once, per
  crack only the enriched rows and columns -- :mod:`holocrack.xfem_assembly`. The augmented
  symmetric system is solved by a sparse direct LU. The loads (:attr:`Plate.edge_loads`:
  the paper's traction ``(0, +-T)`` on ``y = +-L``, beyond it any uniform traction on each
  edge or grips, :mod:`holocrack.loads`; free crack faces): tractions alone are
  self-equilibrated and three standard dofs are pinned (no reactions arise); in grips the
  gripped edges' dofs are held or tied to their jaw's displacement and nothing is pinned. A
  crack whose enrichment reaches a gripped edge's nodes is refused.
* Displacements (without grips the rigid motion removed), recovered strains and the
  interaction-integral stress intensity factors: :mod:`holocrack.xfem_solution`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .checks import check_memory
from .problem import Crack, Plate, Problem
from .responses import Responses, check_outputs
from .xfem_assembly import (
    constraints,
    edge_nodes,
    elasticity_matrix,
    element_stiffness,
    enriched_blocks,
    enriched_load,
    grid,
    rigid_moments,
    standard_system,
    traction_load,
)
from .xfem_geometry import CrackGeometry
from .xfem_solution import XFEMSolution

__all__ = [
    "BYTES_PER_DOF",
    "MAX_MESH_SIZE",
    "TILE_SPAN",
    "TILE_TOL",
    "XFEMModel",
    "XFEMSolution",
    "memory_estimate",
    "tiling",
]

#: Largest element size (units of L): at least 8 elements across the plate's width.
MAX_MESH_SIZE = 0.25
#: Memory of a solve ~ BYTES_PER_DOF * N * log2(N) for N dofs (measured: 0.02L 48 MB, 0.01L 231 MB).
BYTES_PER_DOF = 190.0
#: The element sizes that may tile a rectangle: within this fraction of ``mesh_size * L``.
TILE_SPAN = 1.0 / 3.0
#: ``2H / h`` is a whole number of elements to within this fraction of an element.
TILE_TOL = 1e-6


def memory_estimate(nx: int, ny: int) -> float:
    """Bytes the sparse factorisation of one XFEM solve needs on ``nx x ny`` elements."""
    dofs = 2 * (nx + 1) * (ny + 1)
    return BYTES_PER_DOF * dofs * math.log2(dofs)


def tiling(plate: Plate, mesh_size: float) -> tuple[int, int]:
    """Elements ``(nx, ny)`` across and up ``plate``: squares of side ``h = 2L / nx`` with
    ``2H / h = ny`` whole (to :data:`TILE_TOL`), ``nx`` the nearest to ``2 / mesh_size``
    (``round(2 / mesh_size)`` where it tiles, as always on a square) among the sizes within
    :data:`TILE_SPAN` of ``mesh_size * L``; ``ValueError`` naming the plate where none does."""
    target, aspect = 2.0 / mesh_size, plate.H / plate.L
    first = max(2, round(target))
    lo, hi = math.ceil(target / (1.0 + TILE_SPAN)), math.floor(target / (1.0 - TILE_SPAN))
    for nx in sorted(range(max(2, lo), hi + 1), key=lambda k: (k != first, abs(k - target))):
        ny = nx * aspect
        if abs(ny - round(ny)) <= TILE_TOL and round(ny) >= 2:
            return nx, round(ny)
    raise ValueError(
        f"XFEM mesh_size {mesh_size!r}: no square element of a size within a third of it "
        f"({2.0 / hi:.4g} L to {2.0 / lo:.4g} L) tiles the plate [-{plate.L:g}, {plate.L:g}] x "
        f"[-{plate.H:g}, {plate.H:g}] (H / L = {aspect:.6g}: 2L / h and 2H / h must both be "
        f"whole numbers); choose a mesh_size 2 / k with k H / L a whole number, or a plate "
        f"whose H / L is a ratio of small whole numbers")


def _check_options(mesh_size: float, tip_radius: float, j_radius: float) -> None:
    """``ValueError`` for a mesh size out of range, or bad radii."""
    if (isinstance(mesh_size, bool) or not isinstance(mesh_size, int | float)
            or not 0.0 < mesh_size <= MAX_MESH_SIZE):
        raise ValueError(f"XFEM mesh_size must be in (0, {MAX_MESH_SIZE}] (units of L, at least "
                         f"{round(2 / MAX_MESH_SIZE)} elements across), got {mesh_size!r}")
    if not tip_radius >= 0.0:
        raise ValueError(f"tip_radius must be >= 0, got {tip_radius!r}")
    if not j_radius > 0.0:
        raise ValueError(f"j_radius must be positive, got {j_radius!r}")


class XFEMModel:
    """XFEM forward model on a fixed regular Q4 mesh (see the module docstring).

    Parameters
    ----------
    problem : plate, sensors, search space.
    mesh_size : target element size in units of ``L`` (0.06, the paper's choice).
    tip_radius : geometric tip-enrichment radius (length); 0 enriches the tip elements only.
    j_radius : interaction-integral domain radius in elements.
    tip_order, blend_order : collapsed Gauss order at tip apexes / tensor and collapsed order in
        tip-enriched elements.
    area_tol : smallest support fraction on either crack side for Heaviside enrichment.

    Attributes
    ----------
    nx, ny, h : elements across and up the plate (:func:`tiling`) and their size (length);
        ``xy`` (n_nodes,) the nodes (complex), ``conn`` (nx ny, 4) the elements' nodes,
        ``n_nodes = (nx+1)(ny+1)``.
    D : (3, 3) plane elasticity matrix (eq. (1)); ``moments`` (n_nodes, 3) the integrals
        ``int N``, ``int x N``, ``int y N`` of the standard shape functions.
    constraints : the held standard dofs (the three pins of a free plate, or the grips) and
        the jaws of given force (:func:`holocrack.xfem_assembly.constraints`); ``system`` the
        standard stiffness and load in the solver numbering and that numbering
        (:func:`holocrack.xfem_assembly.standard_system`).
    """

    supports_transfer = False
    #: The least-squares refinement needs the smooth, deterministic Trefftz model.
    supports_least_squares = False

    def __init__(
        self,
        problem: Problem,
        mesh_size: float = 0.06,
        *,
        tip_radius: float = 0.0,
        j_radius: float = 2.5,
        tip_order: int = 7,
        blend_order: int = 7,
        area_tol: float = 1e-4,
    ):
        _check_options(mesh_size, tip_radius, j_radius)
        self.problem = problem
        self.plate = plate = problem.plate
        self.nx, self.ny = nx, ny = tiling(plate, mesh_size)
        check_memory(memory_estimate(nx, ny), f"XFEM mesh_size {mesh_size!r}: the sparse solve "
                     f"of {nx} x {ny} elements", "choose a coarser mesh_size")
        self.h = h = 2.0 * plate.L / nx
        self.tip_radius, self.j_radius = float(tip_radius), float(j_radius)
        self.tip_order, self.blend_order, self.area_tol = tip_order, blend_order, area_tol
        self.xy, self.conn = grid(plate.L, plate.H, nx, ny)
        self.n_nodes = (nx + 1) * (ny + 1)
        self.D = elasticity_matrix(plate)
        self.moments = rigid_moments(self.conn, plate.L, plate.H, h, nx, ny)
        self.constraints = constraints(plate, nx, ny)
        self.system = standard_system(self.conn, element_stiffness(self.D, h), self.constraints,
                                      nx, ny, traction_load(plate, nx, ny, h))

    def frozen(self, crack: Crack) -> XFEMModel:
        """This model: its mesh and options do not depend on ``crack``, nothing to fix."""
        return self

    def origin(self, elem: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower-left corners ``(x0, y0)`` (length) of elements ``elem`` (E,)."""
        L, H, h, nx = self.plate.L, self.plate.H, self.h, self.nx
        return -L + (elem % nx) * h, -H + (elem // nx) * h

    def locate(self, z: np.ndarray) -> np.ndarray:
        """Element containing each complex point (points on edges go to the lower/left one)."""
        L, H, h = self.plate.L, self.plate.H, self.h
        i = np.clip(np.floor((z.real + L) / h).astype(int), 0, self.nx - 1)
        j = np.clip(np.floor((z.imag + H) / h).astype(int), 0, self.ny - 1)
        return j * self.nx + i

    def _check_jaws(self, geo: CrackGeometry) -> None:
        """Refuse a crack whose enriched nodes lie on a gripped edge: its enriched dofs would
        need the jaw's constraint, and only standard dofs are held."""
        for edge, grip in self.plate.edge_loads.grips.items():
            if np.isin(geo.pair_node, edge_nodes(edge, self.nx, self.ny)).any():
                raise ValueError(
                    f"XFEM: the enrichment of the crack {geo.crack} reaches the nodes of the "
                    f"{grip.kind} jaw on the {edge} edge (the crack is within about an element, "
                    f"h = {self.h:.3g}, of it), where the XFEM holds only standard dofs: move "
                    f"the crack away from the jaw or choose a finer mesh_size")

    def solve(self, crack: Crack) -> XFEMSolution:
        """Assemble the enriched blocks for ``crack``, solve, and return the solution."""
        self.problem.check_crack(crack)
        geo = CrackGeometry(self, crack)
        self._check_jaws(geo)
        system, nstd = self.system, 2 * self.n_nodes
        ns = system.k0.shape[0]
        C, A, moments, lift = enriched_blocks(self, geo)
        f = np.zeros(ns + 2 * geo.n_pairs)
        f[:ns] = system.f0
        f[ns:] = enriched_load(self, geo)
        if lift is not None:
            f[ns:] += lift
        K = sp.bmat([[system.k0, C], [C.T, A]], format="csc")
        try:
            lu = splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        except RuntimeError as err:
            raise RuntimeError(f"XFEM system is singular for {crack}: {err}") from None
        x = lu.solve(f)
        std = x[system.solver_dof]
        jaws = {}
        for k, jaw in enumerate(self.constraints.jaws):
            std[jaw.dofs] = jaw.sign * x[nstd + k]
            jaws[jaw.edge] = float(x[nstd + k])
        return XFEMSolution(geo, np.concatenate([std, x[ns:]]), moments, jaws)

    def evaluate(
        self,
        cracks: Sequence[Crack],
        *,
        points: np.ndarray | None = None,
        warm_start: Sequence[Any] | None = None,
        epochs: int | None = None,
        seed: int | Sequence[int] = 0,
        outputs: Collection[str] | None = None,
    ) -> Responses:
        """Responses of each crack at ``points`` (default: the sensors); see :class:`Model`.

        ``warm_start``, ``epochs`` and ``seed`` are accepted and ignored (deterministic).
        The SIFs (an interaction integral, a fifth of the cost) are computed only when
        ``outputs`` asks for them.
        """
        t0, c0 = time.perf_counter(), time.process_time()
        asked = check_outputs(outputs)
        z = self.problem.sensors.z if points is None else np.asarray(points, complex).ravel()
        N = len(cracks)
        strains, disp = np.zeros((N, z.size, 3)), np.zeros((N, z.size, 2))
        sif = np.zeros((N, 2, 2))
        for k, crack in enumerate(cracks):
            self.problem.check_off_crack(crack, None if points is None else z, f"crack {k}")
        for k, crack in enumerate(cracks):
            sol = self.solve(crack)
            disp[k], strains[k] = sol.fields(z)
            if "sif" in asked:
                sif[k] = sol.sif()
        return Responses(
            strains=strains,
            displacements=disp,
            sif=sif,
            loss=np.full(N, np.nan),
            states=[None] * N,
            wall_seconds=time.perf_counter() - t0,
            cpu_seconds=time.process_time() - c0,
        ).keep(asked)

