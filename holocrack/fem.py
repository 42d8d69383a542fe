"""High-fidelity reference finite elements: the open stand-in for the paper's Abaqus "measurements".

A crack-conforming, graded gmsh mesh (:mod:`holocrack.mesh`, the crack faces duplicated) carries
second-order Lagrange triangles (scikit-fem ``ElementTriP2``) for the plane elasticity of eq.
(1): plane stress or plane strain through ``lam_tilde``, traction ``(0, +T)`` on
the top edge and ``(0, -T)`` on the bottom edge, free sides and free crack faces (eq. (2));
beyond the paper, a rectangle with any uniform traction on each edge or grips
(:mod:`holocrack.fem_loads`).

Rigid-body motion. Tractions alone are self-equilibrated, so the three statically determinate
supports used for the solve (``u_x = u_y = 0`` at the bottom-left corner, ``u_y = 0`` at the
bottom-right corner) carry zero reactions (three reactions, three equilibrium equations with
zero resultant and moment; :attr:`FESolution.reaction` reports them, at round-off). The rigid
motion is then removed by the L2 projection: the returned displacement has zero mean,
``int u dA = 0``, and zero mean rotation, ``int (x u_y - y u_x) dA = 0``.

Strains and displacements at arbitrary points are evaluated in the element that contains the
point, from the P2 shape functions (no nodal averaging). The stress intensity factors come
from the domain form of the interaction integral with the Williams auxiliary fields, in each
tip's frame (``x_1`` ahead of the tip, ``x_2`` a quarter turn anticlockwise); ``K_II`` is
positive for the usual sliding mode in that frame.

The paper's mesh (section "Numerical experiments"): element size ``0.01L`` at the boundary,
``0.002L`` at the tips with collapsed quarter-point elements. Here: no quarter-point
elements; ``0.01L`` at the boundary and in the bulk, and a geometric grading (size growing
by ``0.1`` per unit distance) from ``5e-5 L`` at the tips, which converges the sensor strains
to better than 1e-4 relative (see :data:`H_TIP` and ``tests/test_fem.py``). The domain
integral for the SIFs stays away from the tip.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from scipy.spatial import cKDTree
from skfem.models.elasticity import linear_elasticity

from .cracks import segment_distance
from .edge import EdgeCrack
from .fem_loads import load_vector, solve_gripped
from .fracture import interaction_density, sif_from_interaction
from .mesh import CrackMesh, mesh_plate
from .problem import ON_CRACK_TOL, Crack, Plate, Problem
from .responses import Responses, check_outputs

__all__ = [
    "GRADING",
    "H_BOUNDARY",
    "H_CORNER",
    "H_TIP",
    "FEModel",
    "FESolution",
    "solve",
]

#: Default element size at the plate boundary, relative to ``L`` (paper: 0.01L).
H_BOUNDARY = 0.01
#: Default element size at the crack tips, relative to ``L``. The paper's Abaqus mesh has
#: 0.002L there *with* quarter-point elements; plain P2 needs a geometric grading (size
#: proportional to the distance, ``GRADING``) down to 5e-5 L for the same accuracy: with
#: 0.002L the sensor strains move by 2e-4 relative under tip refinement, with 5e-5 L by 5e-6.
H_TIP = 5e-5
#: Default size growth per unit distance from the tips (dimensionless).
GRADING = 0.1
#: Default element size at the plate's corners of a plate in grips, relative to ``L``: a
#: jaw's edge meeting a free edge makes the stresses singular there.
H_CORNER = 1e-4


@dataclass
class FESolution:
    """A solved reference FE problem.

    Attributes
    ----------
    plate, crack : what was solved: a crack (an :class:`~holocrack.edge.EdgeCrack` for
        :mod:`holocrack.edge_fem`), or a tuple of several (:attr:`cracks`).
    mesh : the gmsh triangulation.
    basis : the scikit-fem vector P2 basis on it.
    u : (n_dofs,) displacement coefficients, rigid motion removed (see module docstring;
        in grips, none is: the grips hold it).
    reaction : largest absolute reaction at the three supports (force), round-off; 0 in
        grips.
    sif : (2, 2) ``sif[t] = (K_I, K_II)`` at tip ``t`` (0: ``tip_plus``, 1: ``tip_minus``),
        stress x sqrt(length); (n, 2, 2), one per crack, for a tuple of ``n`` cracks.
    seconds : wall time of mesh, assembly, solve and SIFs.
    jaws : each grip's :class:`~holocrack.fem_loads.JawResult` (displacement and force), by
        edge; empty without grips.
    """

    plate: Plate
    crack: Crack | tuple[Crack, ...] | Any
    mesh: CrackMesh
    basis: skfem.CellBasis
    u: np.ndarray
    reaction: float
    sif: np.ndarray
    seconds: float
    jaws: dict = field(default_factory=dict)

    @property
    def cracks(self) -> tuple:
        """The cracks solved, as a tuple (of one for a single crack, internal or edge)."""
        return self.crack if isinstance(self.crack, tuple) else (self.crack,)

    def distance(self, z: np.ndarray) -> np.ndarray:
        """Distance (length) of points ``z`` to the nearest crack."""
        return np.min([c.distance(z) for c in self.cracks], axis=0)

    @property
    def n_dofs(self) -> int:
        return int(self.u.size)

    @property
    def n_nodes(self) -> int:
        """P2 nodes: vertices plus edge midpoints."""
        m = self.basis.mesh
        return int(m.p.shape[1] + m.facets.shape[1])

    @property
    def n_elements(self) -> int:
        return int(self.basis.mesh.t.shape[1])

    def element_values(self) -> np.ndarray:
        """(n_elements, 6, 2) P2 nodal displacements: 3 vertices, edges (01, 12, 02)."""
        b = self.basis
        m = b.mesh
        nd, fd = b.nodal_dofs, b.facet_dofs
        dofs = np.concatenate([nd[:, m.t], fd[:, m.t2f]], axis=1)  # (2, 6, n_el)
        return self.u[dofs].transpose(2, 1, 0)

    def at(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Strains and displacements at complex ``points``, in their containing elements.

        Returns ``(strains, displacements)``: (n, 3) ``eps_xx, eps_yy, gamma_xy`` (engineering
        shear) and (n, 2) ``u_x, u_y``. Raises ``ValueError`` for a point on the crack (where
        the field is two-valued) or outside the plate.
        """
        z = np.atleast_1d(np.asarray(points, dtype=complex))
        d = self.distance(z)
        on = d <= ON_CRACK_TOL * self.plate.L
        if np.any(on):
            i = int(np.argmax(on))
            raise ValueError(
                f"point {i} at {z[i]} lies on a crack of {self.crack} (distance {d[i]:.3g}); "
                "the displacement jumps there, so its strain is undefined"
            )
        elem, lam = _locate(self.basis.mesh, z)
        m = self.basis.mesh
        x = m.p[:, m.t[:, elem]]  # (2, 3, n)
        J = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=-1)  # (2, n, 2)
        Jinv = np.linalg.inv(J.transpose(1, 0, 2))  # (n, 2, 2): rows grad xi1, grad xi2
        g = np.stack([-Jinv[:, 0] - Jinv[:, 1], Jinv[:, 0], Jinv[:, 1]], axis=1)  # (n, 3, 2)
        l0, l1, l2 = lam.T
        phi = np.stack(
            [l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2,
             4 * l0 * l2],
            axis=1,
        )
        L = lam[:, :, None]
        dphi = np.stack(
            [
                (4 * L[:, 0] - 1) * g[:, 0],
                (4 * L[:, 1] - 1) * g[:, 1],
                (4 * L[:, 2] - 1) * g[:, 2],
                4 * (L[:, 1] * g[:, 0] + L[:, 0] * g[:, 1]),
                4 * (L[:, 2] * g[:, 1] + L[:, 1] * g[:, 2]),
                4 * (L[:, 2] * g[:, 0] + L[:, 0] * g[:, 2]),
            ],
            axis=1,
        )  # (n, 6, 2)
        U = self.element_values()[elem]  # (n, 6, 2)
        disp = np.einsum("nk,nkc->nc", phi, U)
        grad = np.einsum("nkc,nkj->ncj", U, dphi)  # grad[n, i, j] = du_i/dx_j
        strains = np.stack(
            [grad[:, 0, 0], grad[:, 1, 1], grad[:, 0, 1] + grad[:, 1, 0]], axis=1
        )
        return strains, disp


def _locate(m: skfem.MeshTri, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Containing element and barycentric coordinates (n, 3) of each complex point."""
    tree = getattr(m, "_holocrack_tree", None)
    if tree is None:
        tree = cKDTree(m.p[:, m.t].mean(axis=1).T)
        m._holocrack_tree = tree
    xy = np.stack([z.real, z.imag], axis=1)

    def bary(e: np.ndarray, q: np.ndarray) -> np.ndarray:
        x = m.p[:, m.t[:, e]]  # (2, 3, ...)
        a, b, c = x[:, 0], x[:, 1], x[:, 2]
        det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (q[1] - a[1]) * (c[0] - a[0])) / det
        l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) / det
        return np.stack([1.0 - l1 - l2, l1, l2], axis=-1)

    k = min(16, m.t.shape[1])
    _, cand = tree.query(xy, k)
    lam = bary(cand, xy.T[:, :, None])  # (n, k, 3)
    score = lam.min(axis=-1)
    best = np.argmax(score, axis=1)
    rows = np.arange(len(z))
    elem, lam_b, ok = cand[rows, best], lam[rows, best], score[rows, best] >= -1e-12
    for i in np.where(~ok)[0]:  # rare: a point far from the nearest centroids
        lam_all = bary(np.arange(m.t.shape[1]), xy[i][:, None])
        j = int(np.argmax(lam_all.min(axis=-1)))
        if lam_all[j].min() < -1e-12:
            raise ValueError(f"point {z[i]} is outside the plate mesh")
        elem[i], lam_b[i] = j, lam_all[j]
    return elem, lam_b


def _sif(
    basis: skfem.CellBasis, u: np.ndarray, plate: Plate, crack: Crack, gap: float
) -> np.ndarray:
    """(K_I, K_II) at both tips, (2, 2), by the interaction integral over an annulus around each tip.

    The domain form of :mod:`holocrack.fracture` with ``q`` a smooth ramp from 1
    (``r < r_in``) to 0 (``r > r_out``), ``r_out = 0.8 min(a, gap)``, ``r_in = r_out / 4``.
    """
    m = basis.mesh
    mu, lt = plate.mu, plate.lam_tilde
    r_out = 0.8 * min(crack.a, gap)
    r_in = 0.25 * r_out
    centroids = m.p[:, m.t].mean(axis=1)
    hmax = float(np.max(np.linalg.norm(m.p[:, m.t[1]] - m.p[:, m.t[0]], axis=0)))  # ~ size
    out = np.zeros((2, 2))
    for k, (tip, other) in enumerate(
        ((crack.tip_plus, crack.tip_minus), (crack.tip_minus, crack.tip_plus))
    ):
        beta = np.angle(tip - other)
        r_c = np.abs(centroids[0] + 1j * centroids[1] - tip)
        sel = np.where((r_c > r_in - 2 * hmax) & (r_c < r_out + 2 * hmax))[0]
        cb = skfem.CellBasis(m, basis.elem, intorder=6, elements=sel)
        G = cb.interpolate(u).grad  # (2, 2, ne, nq): du_i/dx_j, global
        X = np.asarray(cb.global_coordinates())
        Q = np.array([[np.cos(beta), np.sin(beta)], [-np.sin(beta), np.cos(beta)]])
        Gl = np.einsum("ai,ijeq,bj->abeq", Q, G, Q)
        epsl = 0.5 * (Gl + Gl.transpose(1, 0, 2, 3))
        sigl = 2.0 * mu * epsl + lt * (epsl[0, 0] + epsl[1, 1]) * np.eye(2)[:, :, None, None]
        zl = (X[0] + 1j * X[1] - tip) * np.exp(-1j * beta)
        r = np.abs(zl)
        sarg = np.clip((r - r_in) / (r_out - r_in), 0.0, 1.0)
        dq = np.where((sarg > 0) & (sarg < 1), -0.5 * np.pi * np.sin(np.pi * sarg), 0.0)
        dq = dq / (r_out - r_in)
        qj = np.array([dq * zl.real / r, dq * zl.imag / r])  # dq/dx_j, local
        sig = np.array([sigl[0, 0], sigl[1, 1], sigl[0, 1]])  # Voigt (s11, s22, s12)
        for mode in (1, 2):
            density = interaction_density(plate, sig, Gl[:, 0], zl.real, zl.imag, qj, mode)
            out[k, mode - 1] = sif_from_interaction(plate, np.sum(density * cb.dx))
    return out


def solve(
    plate: Plate,
    crack: Crack | Sequence[Crack],
    *,
    h_boundary: float | None = None,
    h_tip: float | None = None,
    grading: float = GRADING,
    sensors: np.ndarray | None = None,
    h_sensor: float | None = None,
    h_corner: float | None = None,
) -> FESolution:
    """Solve the cracked plate (eqs. (1), (2)) with P2 finite elements.

    Parameters
    ----------
    plate : material, plane, the loads on its edges (tractions, grips:
        :mod:`holocrack.fem_loads`), half sides ``L`` and ``H``.
    crack : the crack, or a sequence of several (their faces all traction free; the SIFs
        then one (2, 2) per crack); every tip inside the plate at least ``2 h_tip`` from its
        boundary, and the cracks at least ``2 h_tip`` apart.
    h_boundary, h_tip : element sizes (length), default ``H_BOUNDARY L`` and ``H_TIP L``.
    grading, sensors, h_sensor : see :func:`holocrack.mesh.mesh_plate`.
    h_corner : element size at the plate's corners (length), default ``H_CORNER L`` in grips
        (else none: the corners of a plate under tractions are not singular).
    """
    t0 = time.perf_counter()
    W, H = plate.L, plate.H
    h_boundary = H_BOUNDARY * W if h_boundary is None else float(h_boundary)
    h_tip = H_TIP * W if h_tip is None else float(h_tip)
    if h_corner is None and plate.edge_loads.grips:
        h_corner = H_CORNER * W
    cracks = [crack] if isinstance(crack, Crack) else list(crack)
    gaps = [_gap(k, cracks, W, H, h_tip) for k in range(len(cracks))]
    cm = mesh_plate(
        cracks, W, H, h_boundary=h_boundary, h_tip=h_tip, grading=grading, sensors=sensors,
        h_sensor=h_sensor, h_corner=h_corner,
    )
    m = skfem.MeshTri(cm.p.T.copy(), cm.t.T.copy())
    # intorder 2: exact for the P2 stiffness on straight triangles
    basis = skfem.Basis(m, skfem.ElementVector(skfem.ElementTriP2()), intorder=2)
    K = skfem.asm(linear_elasticity(plate.lam_tilde, plate.mu), basis)
    f = load_vector(basis, plate)
    if plate.edge_loads.grips:
        (u, jaws), reaction = solve_gripped(basis, K, f, plate), 0.0
    else:
        (u, reaction), jaws = _solve_supported(basis, K, f, W, H), {}
        u = _remove_rigid_motion(basis, u)
    sif = np.stack([_sif(basis, u, plate, c, g) for c, g in zip(cracks, gaps)])
    solved = crack if isinstance(crack, Crack) else tuple(cracks)
    return FESolution(plate, solved, cm, basis, u, reaction,
                      sif[0] if isinstance(crack, Crack) else sif, time.perf_counter() - t0, jaws)


def _gap(k: int, cracks: Sequence, W: float, H: float, h_tip: float) -> float:
    """The room (length) around crack ``k``'s tips for its SIF's annulus: the least distance
    of its tips (an :class:`~holocrack.edge.EdgeCrack`'s one tip) to the plate's boundary
    and of the crack to the other cracks; raises ``ValueError`` below ``2 h_tip``."""
    c = cracks[k]
    if isinstance(c, EdgeCrack):
        c.check_in(W, H, margin=2.0 * h_tip)
    tips = (c.tip,) if isinstance(c, EdgeCrack) else (c.tip_plus, c.tip_minus)
    gap = min(min(W - abs(z.real), H - abs(z.imag)) for z in tips)
    if gap < 2.0 * h_tip:
        raise ValueError(
            f"crack {c} touches the plate boundary (a tip is {gap:.3g} from it, need at "
            f"least 2 h_tip = {2 * h_tip:.3g}); the reference FE needs an internal crack"
        )
    for j, other in enumerate(cracks):
        if j != k:
            d = segment_distance(c, other)
            if d < 2.0 * h_tip:
                raise ValueError(f"cracks {min(j, k)} and {max(j, k)} are {d:.3g} apart, less "
                                 f"than 2 h_tip = {2 * h_tip:.3g}: the mesh cannot part them")
            gap = min(gap, d)
    return gap


def _solve_supported(
    basis: skfem.CellBasis, K: sp.spmatrix, f: np.ndarray, W: float, H: float
) -> tuple[np.ndarray, float]:
    """``K u = f`` with ``u_x = u_y = 0`` at the corner ``(-W, -H)`` and ``u_y = 0`` at
    ``(W, -H)``: the displacement (n_dofs,) and the largest absolute support reaction."""
    m = basis.mesh
    corner = [int(np.argmin(np.abs(m.p[0] - s * W) + np.abs(m.p[1] + H))) for s in (-1, 1)]
    fixed = np.array([basis.nodal_dofs[0, corner[0]], basis.nodal_dofs[1, corner[0]],
                      basis.nodal_dofs[1, corner[1]]])
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    lu = spla.splu(
        K[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    u = np.zeros(K.shape[0])
    u[free] = lu.solve(f[free])
    return u, float(np.max(np.abs((K @ u - f)[fixed])))


def _remove_rigid_motion(basis: skfem.CellBasis, u: np.ndarray) -> np.ndarray:
    """``u`` minus its L2 projection on rigid motions ``(c_x - th y, c_y + th x)``."""
    X = np.asarray(basis.global_coordinates())  # (2, ne, nq)
    uh = np.asarray(basis.interpolate(u))
    dx = basis.dx
    x, y = X
    A, Sx, Sy = np.sum(dx), np.sum(x * dx), np.sum(y * dx)
    Ip = np.sum((x**2 + y**2) * dx)
    M = np.array([[A, 0.0, -Sy], [0.0, A, Sx], [-Sy, Sx, Ip]])
    rhs = np.array([np.sum(uh[0] * dx), np.sum(uh[1] * dx), np.sum((x * uh[1] - y * uh[0]) * dx)])
    cx, cy, th = np.linalg.solve(M, rhs)
    xd, yd = basis.doflocs
    is_y = np.zeros(u.size, dtype=bool)
    is_y[basis.nodal_dofs[1]] = True
    is_y[basis.facet_dofs[1]] = True
    return u - np.where(is_y, cy + th * xd, cx - th * yd)


class FEModel:
    """The reference FE behind the :class:`holocrack.responses.Model` protocol.

    Remeshes and solves once per crack: slow but exact up to discretisation, useful as the
    yardstick of the HNN and XFEM models and to check a search. ``options`` are the mesh
    options of :func:`solve` (``h_boundary``, ``h_tip``, ``grading``, ``h_sensor``).
    """

    supports_transfer = False
    #: The least-squares refinement needs the smooth, deterministic Trefftz model.
    supports_least_squares = False

    def __init__(self, problem: Problem, **options: Any) -> None:
        allowed = {"h_boundary", "h_tip", "grading", "h_sensor", "h_corner"}
        bad = set(options) - allowed
        if bad:
            raise ValueError(f"FEModel: unknown option(s) {sorted(bad)}; allowed {sorted(allowed)}")
        self.problem = problem
        self.options = options

    def frozen(self, crack: Crack) -> FEModel:
        """This model: it meshes every crack by the same rules, nothing to fix."""
        return self

    def solve(self, crack: Crack) -> FESolution:
        """The full solution for one crack (sensors refined when ``h_sensor`` is given)."""
        self.problem.check_crack(crack)
        return solve(self.problem.plate, crack, sensors=self.problem.sensors.z, **self.options)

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
        """Strains (N, n, 3), displacements (N, n, 2), SIFs (N, 2, 2) at ``points``
        (complex, default the sensors), those of ``outputs`` (default all: a solve gives
        them all); ``warm_start``, ``epochs``, ``seed`` are ignored."""
        t0, c0 = time.perf_counter(), time.process_time()
        asked = check_outputs(outputs)
        z = self.problem.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        for k, c in enumerate(cracks):
            self.problem.check_crack(c, f"crack {k}")
            self.problem.check_off_crack(c, None if points is None else z, f"crack {k}")
        n = len(cracks)
        strains, disp, sif = np.zeros((n, z.size, 3)), np.zeros((n, z.size, 2)), np.zeros((n, 2, 2))
        for k, c in enumerate(cracks):
            sol = self.solve(c)
            strains[k], disp[k] = sol.at(z)
            sif[k] = sol.sif
        return Responses(
            strains, disp, sif, np.full(n, np.nan), [None] * n,
            time.perf_counter() - t0, time.process_time() - c0,
        ).keep(asked)
