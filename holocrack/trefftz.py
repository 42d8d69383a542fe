"""The Trefftz model: Rice's representation with polynomial ``chi, gamma`` fitted by least squares.

Paper, eq. (6): ``phi_hat = chi R + gamma``, ``omega_hat = chi_chk R - gamma_chk`` makes
the crack faces traction free for *any* ``chi, gamma`` holomorphic across the crack line, so
only the outer boundary conditions remain. The HNN fits them by training two networks with
Adam; here ``chi`` and ``gamma`` are polynomials of degree ``K`` in the crack frame,

    chi = sum_k c_k q_k(z_hat),   gamma = sum_k d_k q_k(z_hat),   c_k, d_k complex,

and because ``g_chk = sum_k conj(c_k) q_chk_k`` the stresses are *R-linear* in the coefficients:
the boundary traction misfit (eq. (9), a boundary integral) is a linear least-squares problem
in the ``4 (K + 1)`` real unknowns ``Re c_k, Im c_k, Re d_k, Im d_k`` (less the three that
only add a rigid motion: ``d_0`` and ``Im d_1``). This is the classical Trefftz method.

The basis ``q_k`` is the Vandermonde-with-Arnoldi basis (Brubeck, Nakatsukasa and Trefethen,
SIAM Review 2021; :mod:`holocrack.trefftz_basis`): the polynomials orthonormal on the
boundary nodes of each crack's frame, evaluated anywhere by the Arnoldi recurrence. The
boundary nodes (:mod:`holocrack.boundary`) are Gauss-Legendre points on each edge (clustered
toward the plate corners, where the solution is weakly singular), and the rows carry the
square roots of the Gauss weights, so that the residual norm is the boundary integral of the
squared traction misfit; the columns are those of Rice's representation
(:func:`holocrack.potentials.traction_columns`).

Degree. One QR factorisation of the column-scaled system at the largest degree, with the
right-hand side appended, gives the residual of every smaller degree (the columns are ordered
by degree) without cancellation. ``degree="auto"`` (default) takes the smallest degree whose
relative boundary residual ``sqrt(loss) / traction`` is at most ``tol``; where none is, the
degree of the smallest residual, and the crack is reported as not converged
(:attr:`holocrack.responses.Responses.converged`), never silently.

Poles (``poles=True``, issue 23; :mod:`holocrack.trefftz_poles`). A tip near an edge puts
the continued field's singularity at its mirror image, outside the boundary, where the
polynomials converge slowly; lightning poles on the tips' images, paired so that
``omega_hat`` stays holomorphic in the plate, lead the columns at every degree, each crack's
nodes graded toward its tips' feet on the edges (the automatic degree's stages
:data:`POLE_STAGES`; their cost: ``make bench``). ``poles="auto"`` is GA-Trefftz's.

Outputs (:meth:`TrefftzModel.evaluate`): strains and displacements at the points, the rigid
motion removed the way the reference FE removes it (zero mean displacement and zero mean
rotation over the plate, by a quadrature of the two half plates on either side of the crack
line, fanned from the tips with a square-root change of variable for the ``sqrt(r)`` tip
field), ``K_I, K_II`` from ``chi`` at the tips as the HNN (``K_I - i K_II = 2 sqrt(pi a)
chi(+-a)``), and ``loss``, the mean squared traction misfit over the boundary (the HNN's
eq. (9) in expectation).
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .boundary import BoundaryRows, boundary_nodes, gauss_legendre, plate_rows
from .checks import check_memory
from .potentials import (
    crack_frames,
    displacements_from_potentials,
    stresses_from_potentials,
    traction_columns,
)
from .problem import Crack, Problem, strain_from_stress
from .responses import Responses, check_outputs
from .trefftz_basis import (
    arnoldi,
    basis_at,
    basis_columns,
    basis_potentials,
    derivative_matrix,
    gripped_system,
    point_basis,
    prefix_coefficients,
    solve_prefixes,
    stacked,
)
from .trefftz_poles import (
    POLE_TERMS,
    graded_nodes,
    image_poles,
    pole_columns,
    states_chi,
    states_functions,
    tip_signs,
    with_poles,
)

__all__ = [
    "GRIP_STAGES",
    "MAX_DEGREE",
    "POLE_STAGES",
    "STAGES",
    "TOL",
    "TrefftzModel",
    "TrefftzState",
    "boundary_nodes",
    "traction_columns",
]

#: The degrees ``degree="auto"`` tries, in stages: one factorisation per stage, at its
#: largest degree, for the cracks that the earlier stages left unconverged.
STAGES = ((12, 16, 20), (24, 28, 32), (40, 48))
#: The stages of a plate in grips: a jaw's edge meets a free edge in a singular corner, and
#: the polynomials converge there slowly (measured against the reference FE at 6 x 6 sensors
#: reaching 0.9 of the plate: F 1.8e-6 at degree 48, 3.5e-7 at 64; the first stage stopped at
#: degree 20, where 28 was needed).
GRIP_STAGES = ((24, 28, 32), (40, 48), (56, 64))
#: The stages with the lightning poles at the tips' images (``poles=True``,
#: :mod:`holocrack.trefftz_poles`), which carry what made the polynomials slow (measured on 54
#: random admissible cracks: 45 take degree 8, 9 degree 14, none unconverged).
POLE_STAGES = ((6, 8), (12, 14), (20, 24, 28), (40, 48))
#: The largest degree a model accepts (the automatic stages end at 48, 64 in grips).
MAX_DEGREE = 96
#: Default tolerance on the change of the responses between the last two degrees.
TOL = 1e-6
#: Bytes an evaluation holds per crack, point and basis term (measured: 2170 bytes per
#: crack and point at degree 20, in tracemalloc's peak).
BYTES_PER_TERM = 110


def _n_edge(K: int) -> int:
    """Default Gauss nodes per edge for degree ``K``: about twice the unknowns per edge, in rows."""
    return K + 16


@dataclass
class TrefftzState:
    """A fitted crack: its Arnoldi basis and coefficients (what an evaluation needs).

    ``H`` (K + 1, K) the Hessenberg matrix, ``D`` (K + 1, K + 1) the derivative matrix and
    ``q0`` the constant of the basis (the largest degree factorised); ``c, d`` (K + 1,)
    complex coefficients of ``chi`` and ``gamma``, zero above ``degree``, the degree
    chosen; ``residual`` the relative boundary residual ``sqrt(loss) / traction``;
    ``change`` the fitness between the strains at the evaluation points of this degree and
    the one before, ``converged`` whether it met the tolerance; ``rigid`` the removed rigid
    motion ``(c_x + i c_y, theta)``; ``jaws`` the uniform normal displacements (length) of
    the grips of given force (:class:`holocrack.boundary.Jaw`), in their order; ``poles``
    (J,) (crack frame, :mod:`holocrack.trefftz_poles`) and their elements' ``p, q`` (J,).
    """

    crack: Crack
    H: np.ndarray
    D: np.ndarray
    q0: float
    c: np.ndarray
    d: np.ndarray
    degree: int
    residual: float
    change: float = math.inf
    converged: bool = False
    rigid: tuple[complex, float] = (0j, 0.0)
    jaws: tuple[float, ...] = ()
    poles: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    p: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    q: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))


def _green_terms(z, phi, dphi, psi) -> list[np.ndarray]:
    """``G`` with ``dG/dconj(z) = g`` for the six area integrands of the rigid motion:
    ``phi, conj(z) phi', psi`` and ``conj(z) phi, |z|^2 phi', z psi``."""
    zb = z.conj()
    return [zb * phi, zb * zb / 2 * dphi, zb * psi, zb * zb / 2 * phi, z * zb * zb / 2 * dphi,
            z * zb * psi]


#: Columns that only add a rigid motion (zero stress): ``Re d_0, Im d_0, Im d_1``.
_NULL = (2, 3, 7)


def _change(new: np.ndarray, old: np.ndarray) -> float:
    """``sum |new - old|^2 / sum |new|^2``: the fitness (eq. (13)) between two fits."""
    return float(np.sum((new - old) ** 2) / max(np.sum(new**2), np.finfo(float).tiny))


class TrefftzModel:
    """Trefftz forward model of a :class:`~holocrack.problem.Problem` (implements ``Model``).

    Parameters
    ----------
    problem : plate, sensors (evaluation points by default) and search space.
    degree : polynomial degree ``K`` of ``chi`` and ``gamma`` (at least 2), or ``"auto"``
        (default): the degrees of :data:`STAGES` (:data:`GRIP_STAGES` in grips), raised
        until the strains at the evaluation points change by at most ``tol`` from one degree
        to the next (the change measured as
        eq. (13)'s fitness between the two fits), or the boundary residual stops
        falling, or the last degree is reached; the last two are reported as not converged.
        A fixed degree ``K`` is checked against ``K - 4`` (``K - 1`` below 5) the same way.
    tol : tolerance of that change (default 1e-6, i.e. about 1e-3 in relative strain).
    n_boundary : Gauss nodes on the boundary, a quarter per edge (default ``4 (K + 16)``
        for each stage's largest degree ``K``).
    basis : ``"arnoldi"``, the only one (monomials lose conditioning near the corners).
    poles : the lightning poles (module notes) beside the polynomials, default ``False``;
        refused in grips (their jaws' corners limit the convergence); ``"auto"``: poles
        under tractions, none in grips.
    """

    supports_transfer = False
    #: Deterministic and smooth in the crack: the least-squares refinement and the GA polish
    #: apply (with the degree frozen, :meth:`frozen`).
    supports_least_squares = True

    def __init__(
        self,
        problem: Problem,
        *,
        degree: int | str = "auto",
        tol: float = TOL,
        n_boundary: int | None = None,
        basis: str = "arnoldi",
        poles: bool | str = False,
    ) -> None:
        if isinstance(poles, str) and poles == "auto":
            poles = not problem.plate.edge_loads.grips
        if not isinstance(poles, bool | np.bool_):
            raise ValueError(f"poles must be True, False or 'auto', got {poles!r}")
        if poles and problem.plate.edge_loads.grips:
            raise ValueError("poles=True is for a plate under tractions: in grips the jaws' corners "
                             "limit the convergence, not the tips' images; use poles=False")
        self.poles = bool(poles)
        #: The edges imaging each tip (fixed by :meth:`frozen`; ``None``: each crack's own).
        self.signs: tuple | None = None
        if degree == "auto":
            self.stages = (GRIP_STAGES if problem.plate.edge_loads.grips
                           else POLE_STAGES if self.poles else STAGES)  # fmt: skip
        elif (isinstance(degree, (int, np.integer)) and not isinstance(degree, bool)
              and 2 <= degree <= MAX_DEGREE):
            K = int(degree)
            self.stages = ((K - 4 if K > 4 else K - 1, K),)
        else:
            raise ValueError(
                f"degree must be an integer in [2, {MAX_DEGREE}] or 'auto', got {degree!r}"
            )
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (
            math.isfinite(tol) and tol > 0
        ):
            raise ValueError(f"tol must be a positive number, got {tol!r}")
        if basis != "arnoldi":
            raise ValueError(f"basis must be 'arnoldi', got {basis!r}")
        K = max(stage[-1] for stage in self.stages)
        if n_boundary is not None and (
            isinstance(n_boundary, bool)
            or not isinstance(n_boundary, (int, np.integer))
            or n_boundary % 4
            or n_boundary < 4 * (K + 1)
        ):
            raise ValueError(
                f"n_boundary must be a multiple of 4 of at least {4 * (K + 1)} for degree {K}, "
                f"got {n_boundary!r}"
            )
        self.problem = problem
        self.tol = float(tol)
        self.n_boundary = n_boundary
        plate = problem.plate
        self._nodes = {st[-1]: plate_rows(plate, (n_boundary or 4 * _n_edge(st[-1])) // 4)
                       for st in self.stages}  # fmt: skip

    def frozen(self, crack: Crack) -> TrefftzModel:
        """The model to refine ``crack`` with: its automatic degree fixed at the one it picks
        for ``crack`` (so that the strains are smooth in the crack), with poles also the
        edges that image its tips; itself when both are fixed already."""
        if len(self.stages) == 1 and (not self.poles or self.signs is not None):
            return self
        degree = self.evaluate([crack], outputs=("strains",)).states[0].degree
        model = TrefftzModel(self.problem, degree=degree, tol=self.tol, poles=self.poles)
        model.signs = tip_signs(crack) if self.poles else None
        return model

    def _fit_stage(self, cracks: Sequence[Crack], degrees: Sequence[int]):
        """Least-squares fits of every crack at every degree of one stage.

        Returns ``fits[j][k]``, the :class:`TrefftzState` of crack ``k`` at ``degrees[j]``.
        """
        plate = self.problem.plate
        K = degrees[-1]
        rows = self._nodes[K]
        zb, w = self._boundary(cracks, rows)
        rot, zc, a = crack_frames(cracks)
        zh = rot * (zb - zc)
        Q, H, q0 = arnoldi(zh, w, K)
        D = derivative_matrix(H)
        sw = np.sqrt(w)
        A, U = basis_columns(Q, zb, zh, a, rot, zc, H, D, q0, rows.nx, rows.ny,
                             np.ones(w.shape[1]) if self.poles else sw,
                             plate if rows.gripped else None)  # fmt: skip
        s = image_poles(plate, cracks, self.signs, self.poles)
        if self.poles:  # each crack its nodes' weights; the poles' columns lead, at every degree
            A = np.concatenate([pole_columns(zh, zb, s, a, rot, zc, rows.nx, rows.ny, sw),
                                A * np.concatenate([sw, sw], axis=1)[:, :, None]], axis=2)
        n_jaws = len(rows.jaws)
        lead, null = n_jaws + 4 * s.shape[1], () if rows.gripped else _NULL
        if rows.gripped:
            A, b = gripped_system(A, U, rows, sw, plate.mu / plate.L)
        else:
            b = np.broadcast_to(rows.target * np.concatenate([sw, sw], axis=-1), A.shape[:2])
        keep, res, R, scale = solve_prefixes(A, b, degrees, lead, null)
        rel = res / math.sqrt(float(np.sum(rows.w))) / plate.stress_scale
        fits = []
        for j, Kj in enumerate(degrees):
            c, d, v = prefix_coefficients(keep, R, scale, Kj, A.shape[2], lead)
            pq = v[:, n_jaws:].reshape(len(cracks), -1, 2, 2) @ np.array([1.0, 1j])
            fits.append([TrefftzState(crack, H[k], D[k], q0, c[k], d[k], Kj, float(rel[k, j]),
                                      jaws=tuple(float(x) for x in v[k, :n_jaws]), poles=s[k],
                                      p=pq[k, :, 0], q=pq[k, :, 1])
                         for k, crack in enumerate(cracks)])  # fmt: skip
        return fits

    def fit(self, cracks: Sequence[Crack], points: np.ndarray):
        """The fitted state of every crack, its degree chosen on the strains at ``points``,
        and those strains (N, P, 3).

        Per stage, the degrees are raised until the change (the fitness between the strains
        of two consecutive degrees) is at most ``tol`` (converged) or the boundary residual
        falls by less than a tenth (stalled: no later stage can help); a crack with neither
        goes on to the next stage. The degrees of a stage share one basis, evaluated at the
        points once.
        """
        chosen: list[TrefftzState] = [None] * len(cracks)  # type: ignore[list-item]
        strains = np.zeros((len(cracks), points.size, 3))
        pending = list(range(len(cracks)))
        for stage in self.stages:
            if not pending:
                break
            fits = self._fit_stage([cracks[i] for i in pending], stage)
            z = np.broadcast_to(points[None, :], (len(pending), points.size))
            eps = self._stage_strains(fits, z)
            left = []
            for k, i in enumerate(pending):
                for j in range(1, len(stage)):
                    st = fits[j][k]
                    st.change = _change(eps[j][k], eps[j - 1][k])
                    st.converged = st.change <= self.tol
                    if st.converged or st.residual > 0.9 * fits[j - 1][k].residual:
                        break
                else:
                    left.append(i)
                chosen[i] = st
                strains[i] = eps[j][k]
            pending = left
        return chosen, strains

    def _boundary(self, cracks: Sequence[Crack], rows: BoundaryRows) -> tuple[np.ndarray, np.ndarray]:
        """The boundary nodes (1, M) and weights (M,) of ``rows``; with poles, each crack's
        (N, M) graded toward its tips' feet (:func:`holocrack.trefftz_poles.graded_nodes`)."""
        if not self.poles:
            return rows.z[None, :], rows.w
        return graded_nodes(self.problem.plate, cracks, rows.z.size // 4, self.signs)

    def _stage_strains(self, fits: list[list[TrefftzState]], z: np.ndarray) -> list[np.ndarray]:
        """Strains (N, P, 3) at global points ``z`` (N, P) of each degree's fits of one
        stage (:meth:`_fit_stage`), from one evaluation of the stage's basis."""
        plate = self.problem.plate
        H, D, _, _ = stacked(fits[0])
        zh, rot, zc, a = _crack_frame([s.crack for s in fits[0]], z)
        basis = point_basis(zh, H, D, fits[0][0].q0, 2)
        funcs = states_functions(fits[0], zh, a, 2)
        out = []
        for row in fits:
            c, d = np.stack([s.c for s in row]), np.stack([s.d for s in row])
            _, dphi, ddphi, _, domega = with_poles(basis_potentials(basis, c, d, zh, a), funcs, row)
            sxx, syy, sxy = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
            out.append(np.stack(strain_from_stress(plate, sxx, syy, sxy), axis=-1))
        return out

    def _state_potentials(self, states: Sequence[TrefftzState], z: np.ndarray, order: int):
        """Frames and crack-frame potentials of fitted cracks at global points ``z`` (N, P).

        ``order=1`` skips ``phi_hat''`` (returned as ``None``): what displacements need.
        """
        zh, rot, zc, a = _crack_frame([s.crack for s in states], z)
        H, D, c, d = stacked(states)
        pot = basis_potentials(point_basis(zh, H, D, states[0].q0, order), c, d, zh, a)
        return zh, rot, zc, with_poles(pot, states_functions(states, zh, a, order), states)

    def _displacements(self, states: Sequence[TrefftzState], z: np.ndarray) -> np.ndarray:
        """Displacements (N, P, 2) of fitted cracks at points ``z`` (P,), the rigid motion
        removed (:meth:`_rigid_motion`, recorded in each state)."""
        zg = np.broadcast_to(z[None, :], (len(states), z.size))
        zh, rot, zc, (phi, dphi, _, omega, _) = self._state_potentials(states, zg, order=1)
        u = displacements_from_potentials(self.problem.plate, zg, zh, rot, zc, phi, dphi, omega)
        if self._nodes[max(self._nodes)].gripped:  # the grips hold the rigid motion
            return np.stack([u.real, u.imag], axis=-1)
        for k, (s, rigid) in enumerate(zip(states, self._rigid_motion(states))):
            s.rigid = rigid
            u[k] -= rigid[0] + 1j * rigid[1] * z
        return np.stack([u.real, u.imag], axis=-1)

    def _rigid_motion(self, states: Sequence[TrefftzState]) -> list[tuple[complex, float]]:
        """Mean translation and rotation of each fitted field over the plate (as the FE).

        The area integrals of ``u`` and ``Im(conj(z) u)`` (eq. (3): ``2 mu u = kappa phi -
        z conj(phi') - conj(psi)``) become contour integrals by ``int_D g dA = (1/2i)
        oint G dz`` with ``dG/dconj(z) = g`` (Green), over the outer boundary (Gauss nodes)
        and both crack faces, where only the jumps of ``phi, phi', psi`` count: ``[R] = 2i
        sqrt(a^2 - x^2)``, ``[R'] = -2i x / sqrt(a^2 - x^2)``, integrated in ``x = a
        cos(theta)`` so that the tip singularities cancel.
        """
        plate = self.problem.plate
        K = max(s.degree for s in states)
        rows = plate_rows(plate, _n_edge(K))
        zb, w = self._boundary([s.crack for s in states], rows)
        zg = np.broadcast_to(zb, (len(states), zb.shape[1]))
        zh, rot, zc, (phi_h, dphi, _, omega, _) = self._state_potentials(states, zg, order=1)
        psi = rot * omega - (rot * zh + zc.conj()) * dphi
        dz = 1j * (rows.nx + 1j * rows.ny) * w
        integrals = [np.sum(g * dz, axis=1) for g in _green_terms(zg, phi_h / rot, dphi, psi)]
        th, wt = gauss_legendre(K + 16)
        th, wt = (th + 1.0) * np.pi / 2.0, wt * np.pi / 2.0
        a = np.array([s.crack.a for s in states])[:, None]
        x = (a * np.cos(th)).astype(complex)
        sn2 = (a * np.sin(th)) ** 2  # sqrt(a^2 - x^2) times dx/dtheta
        H, D, c, _ = stacked(states)
        q, dq = basis_at(x, H, D, states[0].q0, 1)
        (qc,) = basis_at(x, H.conj(), D.conj(), states[0].q0, 0)
        pole = states_chi(states, x)
        chi, dchi = (np.einsum("nk,nkp->np", c, t) + u for t, u in zip((q, dq), pole[:2]))
        chi_c = np.einsum("nk,nkp->np", c.conj(), qc) + pole[2]
        jphi = 2j * chi * sn2
        jdphi = 2j * dchi * sn2 - 2j * chi * x
        jpsi = 2j * rot * chi_c * sn2 - (rot * x + zc.conj()) * jdphi
        faces = _green_terms(zc + x / rot, jphi / rot, jdphi, jpsi)
        integrals = [
            (v + np.sum(g * wt, axis=1) / rot[:, 0]) / 2j for v, g in zip(integrals, faces)
        ]
        kappa, mu = plate.kappa, plate.mu
        mean_u = (kappa * integrals[0] - integrals[1].conj() - integrals[2].conj()) / (2 * mu)
        mean_zu = (kappa * integrals[3] - integrals[4].conj() - integrals[5].conj()) / (2 * mu)
        area = 4.0 * plate.L * plate.H
        t = mean_u / area
        theta = mean_zu.imag / (area * (plate.L**2 + plate.H**2) / 3.0)
        return [(complex(tk), float(thk)) for tk, thk in zip(t, theta)]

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
        """Fit every crack and return strains, displacements and SIFs at ``points``.

        ``points`` complex (default: the sensors), also where the degree is judged.
        Deterministic and not trained: ``warm_start`` and ``seed`` are ignored, ``epochs``
        is refused. ``Responses.converged[k]`` is False where crack ``k``'s fit did not meet
        ``tol`` (its state says by how much); ``loss`` is the mean squared boundary traction
        misfit. ``outputs`` (default all): the displacements (with the rigid motion's
        quadrature, a fifth of the cost) and the SIFs are computed only when asked for.
        """
        t0, c0 = time.perf_counter(), time.process_time()
        asked = check_outputs(outputs)
        cracks = list(cracks)
        if not cracks:
            raise ValueError("evaluate needs at least one crack")
        if epochs is not None:
            raise ValueError("the Trefftz model is not trained: epochs does not apply")
        plate = self.problem.plate
        z = self.problem.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        for k, c in enumerate(cracks):
            self.problem.check_crack(c, f"cracks[{k}]")
            self.problem.check_off_crack(c, z, f"crack {k}")
        terms = max(st[-1] for st in self.stages) + 1 + POLE_TERMS * self.poles
        check_memory(BYTES_PER_TERM * len(cracks) * z.size * terms,
                     f"the Trefftz model at {z.size} points for {len(cracks)} crack(s)",
                     "evaluate fewer points (thin a full-field map: holocrack import --every) or "
                     "fewer cracks at once")  # fmt: skip
        states, strains = self.fit(cracks, z)
        residual = np.array([s.residual for s in states])
        return Responses(
            strains=strains if "strains" in asked else None,
            displacements=self._displacements(states, z) if "displacements" in asked else None,
            sif=_sif(states) if "sif" in asked else None,
            loss=(residual * plate.stress_scale) ** 2,
            states=list(states),
            wall_seconds=time.perf_counter() - t0,
            cpu_seconds=time.process_time() - c0,
            converged=np.array([s.converged for s in states]),
        )


def _crack_frame(cracks: Sequence[Crack], z: np.ndarray):
    """Crack-frame points ``zh`` (N, P) of global points ``z`` (N, P), and the frames
    ``rot, zc, a`` (:func:`holocrack.potentials.crack_frames`)."""
    rot, zc, a = crack_frames(cracks)
    return rot * (z - zc), rot, zc, a


def _sif(states: Sequence[TrefftzState]) -> np.ndarray:
    """``(K_I, K_II)`` at ``tip_plus`` and ``tip_minus``, (N, 2, 2): ``K_I - i K_II =
    2 sqrt(pi a) chi(+-a)``, each in its tip's frame (as :meth:`holocrack.hnn.HNNModel.sif`)."""
    a = np.array([s.crack.a for s in states])
    H, D, c, _ = stacked(states)
    x = np.stack([a, -a], axis=1).astype(complex)
    q = basis_at(x, H, D, states[0].q0, 0)[0]
    chi = np.einsum("nk,nkp->np", c, q) + states_chi(states, x)[0]
    K = 2.0 * np.sqrt(np.pi * a)[:, None] * chi
    return np.stack([K.real, -K.imag], axis=-1)
