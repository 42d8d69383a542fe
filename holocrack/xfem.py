"""Our own XFEM on a fixed regular mesh: the model response of the GA-XFEM baseline.

Paper, sections "XFEM-based genetic optimization" and "Efficiency comparison": every
candidate crack is evaluated by XFEM on one regular mesh of element size ``h = 0.06 L``
whose geometry never changes; only the crack's enrichment does.

* ``n x n`` bilinear quadrilaterals (Q4) over ``[-L, L]^2``, ``n = round(2 / mesh_size)``, so
  ``h = 2L / n`` is the nearest size to ``mesh_size * L`` that tiles the plate.
* The crack on that mesh -- Heaviside and Williams near-tip enrichment (the Rice factor of
  eq. (6)), sub-triangulation with collapsed Gauss rules at the tips --
  :mod:`holocrack.xfem_geometry`; the quadrature rules and the Q4 element
  :mod:`holocrack.xfem_quadrature`.
* The linear system -- the standard stiffness ``K0`` of the fixed mesh assembled once, per
  crack only the enriched rows and columns -- :mod:`holocrack.xfem_assembly`. The augmented
  symmetric system is solved by a sparse direct LU. The load (traction ``(0, +-T)`` on
  ``y = +-L``, free sides and crack faces) is self-equilibrated: three standard dofs are
  pinned (no reactions arise).
* Displacements (rigid motion removed), recovered strains and the interaction-integral stress
  intensity factors: :mod:`holocrack.xfem_solution`.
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
from .problem import Crack, Problem
from .responses import Responses, check_outputs
from .xfem_assembly import (
    elasticity_matrix,
    element_stiffness,
    enriched_blocks,
    enriched_load,
    grid,
    rigid_moments,
    standard_stiffness,
    traction_load,
)
from .xfem_geometry import CrackGeometry
from .xfem_solution import XFEMSolution

__all__ = ["BYTES_PER_DOF", "MAX_MESH_SIZE", "XFEMModel", "XFEMSolution", "memory_estimate"]

#: Largest element size (units of L): at least 8 elements per side of the plate.
MAX_MESH_SIZE = 0.25
#: Memory of a solve ~ BYTES_PER_DOF * N * log2(N) for N dofs (measured: 0.02L 48 MB, 0.01L 231 MB).
BYTES_PER_DOF = 190.0


def memory_estimate(mesh_size: float) -> float:
    """Bytes the sparse factorisation of one XFEM solve needs at ``mesh_size`` (units of L)."""
    n = max(2, round(2.0 / mesh_size))
    dofs = 2 * (n + 1) ** 2
    return BYTES_PER_DOF * dofs * math.log2(dofs)


def _check_options(mesh_size: float, tip_radius: float, j_radius: float) -> None:
    """``ValueError`` for a mesh size out of range or too large for the memory, or bad radii."""
    if (isinstance(mesh_size, bool) or not isinstance(mesh_size, int | float)
            or not 0.0 < mesh_size <= MAX_MESH_SIZE):
        raise ValueError(f"XFEM mesh_size must be in (0, {MAX_MESH_SIZE}] (units of L, at least "
                         f"{round(2 / MAX_MESH_SIZE)} elements per side), got {mesh_size!r}")
    n = round(2.0 / mesh_size)
    check_memory(memory_estimate(mesh_size), f"XFEM mesh_size {mesh_size!r}: the sparse solve of "
                 f"{n} x {n} elements", "choose a coarser mesh_size")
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
    n, h : elements per side and their size (length); ``xy`` ((n+1)^2,) the nodes (complex),
        ``conn`` (n^2, 4) the elements' nodes, ``n_nodes = (n+1)^2``.
    D : (3, 3) plane elasticity matrix (eq. (1)); ``moments`` ((n+1)^2, 3) the integrals
        ``int N``, ``int x N``, ``int y N`` of the standard shape functions.
    pinned : the three pinned standard dofs; ``k0`` the standard stiffness and
        ``solver_dof`` the solver's numbering of the standard dofs
        (:func:`holocrack.xfem_assembly.standard_stiffness`); ``f0`` the standard load.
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
        self.n = n = max(2, round(2.0 / mesh_size))
        self.h = h = 2.0 * plate.L / n
        self.tip_radius, self.j_radius = float(tip_radius), float(j_radius)
        self.tip_order, self.blend_order, self.area_tol = tip_order, blend_order, area_tol
        self.xy, self.conn = grid(plate.L, n)
        self.n_nodes = (n + 1) ** 2
        self.D = elasticity_matrix(plate)
        self.moments = rigid_moments(self.conn, plate.L, h, n)
        # pin u at the bottom-left corner and u_y at the bottom-right one (no reactions arise)
        self.pinned = np.array([0, 1, 2 * n + 1])
        self.k0, self.solver_dof = standard_stiffness(
            self.conn, element_stiffness(self.D, h), self.pinned, n
        )
        self.f0 = traction_load(n, h, plate.traction, self.pinned)

    def frozen(self, crack: Crack) -> XFEMModel:
        """This model: its mesh and options do not depend on ``crack``, nothing to fix."""
        return self

    def origin(self, elem: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower-left corners ``(x0, y0)`` of elements ``elem``."""
        L, h, n = self.plate.L, self.h, self.n
        return -L + (elem % n) * h, -L + (elem // n) * h

    def locate(self, z: np.ndarray) -> np.ndarray:
        """Element containing each complex point (points on edges go to the lower/left one)."""
        L, h, n = self.plate.L, self.h, self.n
        i = np.clip(np.floor((z.real + L) / h).astype(int), 0, n - 1)
        j = np.clip(np.floor((z.imag + L) / h).astype(int), 0, n - 1)
        return j * n + i

    def solve(self, crack: Crack) -> XFEMSolution:
        """Assemble the enriched blocks for ``crack``, solve, and return the solution."""
        self.problem.check_crack(crack)
        geo = CrackGeometry(self, crack)
        nstd = 2 * self.n_nodes
        ndof = nstd + 2 * geo.n_pairs
        C, A, moments = enriched_blocks(self, geo)
        f = np.zeros(ndof)
        f[self.solver_dof] = self.f0
        enriched_load(self, geo, f)
        K = sp.bmat([[self.k0, C], [C.T, A]], format="csc")
        try:
            lu = splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        except RuntimeError as err:
            raise RuntimeError(f"XFEM system is singular for {crack}: {err}") from None
        x = lu.solve(f)
        dofs = np.concatenate([x[self.solver_dof], x[nstd:]])
        return XFEMSolution(geo, dofs, moments)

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

