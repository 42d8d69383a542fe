"""The Trefftz model of an edge crack: the one-tip form of Rice's representation (issue 23).

In the tip frame of an :class:`holocrack.edge.EdgeCrack` (``z_hat = exp(-i alpha) (z - tip)``,
the crack on ``[-a, 0]``, the mouth at ``-a`` on the plate's boundary) the potentials are

    phi_hat = chi R + gamma,    omega_hat = chi_chk R - gamma_chk,    R(z) = sqrt(z),

the paper's eq. (6) with the internal crack's ``sqrt(z - a) sqrt(z + a)`` replaced by the
square root with its cut on the negative real axis: from the tip through the mouth and on
outside the plate. ``R`` keeps the two properties the traction-free faces rest on
(``R_chk = R``, and ``R`` purely imaginary and of opposite signs on the two faces), so the
faces are free for *any* ``chi, gamma`` holomorphic in the plate and in its mirror image
across the crack line (``omega_hat`` holds the double conjugates), and the domain (the plate
cut from its boundary to the tip) is simply connected: polynomial ``chi, gamma`` and the
boundary tractions fitted by least squares, as in :mod:`holocrack.trefftz`. Near the tip
``phi_hat' = chi(0) / (2 sqrt(z))``, hence ``K_I - i K_II = sqrt(2 pi) chi(0)``.

The boundary (:func:`edge_nodes`): Gauss-Legendre points on the four edges, the mouth's edge
split at the mouth, so the nodes cluster toward the plate's corners and toward the mouth's two
corners (free edge meeting the free face at an angle, where the solution is weakly singular).

:func:`holocrack.potentials.traction_columns` is :func:`traction_columns_of` with Rice's
internal ``R``: written twice until the next recompute of the run store (``potentials.py`` is
in every stored run's provenance), when it should call this one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from .boundary import gauss_legendre
from .edge import EdgeCrack, checked_evaluation
from .potentials import rice_potentials, stresses_from_potentials
from .problem import Problem, strain_from_stress
from .responses import Responses
from .trefftz import _NULL, _change
from .trefftz_basis import arnoldi, basis_at, derivative_matrix, point_basis

__all__ = ["STAGES", "N_POLES", "POLE_SIGMA", "EdgeState", "EdgeTrefftzModel", "edge_nodes",
           "mouth_poles", "root", "traction_columns_of"]

#: Lightning poles at the mouth (:func:`mouth_poles`) and their clustering.
N_POLES, POLE_SIGMA = 24, 4.0
#: Least Gauss nodes on an interval of the graded boundary.
MIN_NODES = 6
#: The degrees tried, in stages of one factorisation each (at the stage's largest): the
#: smallest whose strains change by at most ``tol`` from the one before is taken.
STAGES = ((16, 20, 24), (32, 40, 48))


def root(zh: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``R = sqrt(z)``, ``R' = 1 / (2 R)``, ``R'' = -1 / (4 R^3)`` at tip-frame points ``zh``
    (principal branch: the cut along the crack and its extension beyond the mouth)."""
    R = np.sqrt(zh)
    return R, 0.5 / R, -0.25 / (R * R * R)


def _graded(a: complex, b: complex, n: int, grades: int, sigma: float):
    """Gauss-Legendre nodes and weights on the segment from ``a`` to ``b``, composite on
    intervals graded geometrically toward ``a`` (breakpoints at ``exp(-sigma (sqrt(grades) -
    sqrt(j)))`` of its length, as the poles), each with about ``n`` nodes per unit fraction
    of the length and at least :data:`MIN_NODES`; ``grades=0``: plain Gauss."""
    j = np.arange(1, grades)
    cuts = np.concatenate([[0.0], np.exp(-sigma * (math.sqrt(grades) - np.sqrt(j))), [1.0]])
    z, w = [], []
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        x, wg = gauss_legendre(max(MIN_NODES, int(round(n * (hi - lo)))))
        t = lo + (hi - lo) * (x + 1.0) / 2.0
        z.append(a + (b - a) * t)
        w.append(abs(b - a) * (hi - lo) / 2.0 * wg)
    return np.concatenate(z), np.concatenate(w)


def _parts(p: complex, q: complex, mouths: list[complex]) -> list[tuple[complex, complex]]:
    """The side from ``p`` to ``q`` split at ``mouths`` (on it), each part running from a
    mouth (toward which it is graded); between two mouths the part is halved."""
    if not mouths:
        return [(p, q)]
    m = sorted(mouths, key=lambda z: abs(z - p))
    parts = [(m[0], p), (m[-1], q)]
    for u, v in zip(m[:-1], m[1:]):
        parts += [(u, (u + v) / 2.0), (v, (u + v) / 2.0)]
    return parts


def edge_nodes(L: float, crack: EdgeCrack | Sequence[EdgeCrack], n_segment: int, traction: float,
               grades: int = 0, sigma: float = POLE_SIGMA):  # fmt: skip
    """Quadrature nodes on the boundary of ``[-L, L]^2``, each mouth's edge split at the
    mouth (``crack``: one edge crack or several): Gauss-Legendre, ``n_segment`` on each side
    and on each part of a mouth's side, those parts composite on ``grades`` intervals graded
    toward the mouth (:func:`_graded`, the clustering of the poles relative to each part's
    length; more nodes then). Returns, each (M,): ``z`` complex, outward normals ``nx, ny``,
    arc-length weights ``w`` (summing to the perimeter ``8 L``) and the tractions ``tx, ty``
    (``(0, +T)`` on top, ``(0, -T)`` on the bottom, free sides)."""
    sides = {"top": (complex(-L, L), complex(L, L), 1j),
             "bottom": (complex(-L, -L), complex(L, -L), -1j),
             "left": (complex(-L, -L), complex(-L, L), -1),
             "right": (complex(L, -L), complex(L, L), 1)}  # fmt: skip
    cracks = [crack] if isinstance(crack, EdgeCrack) else list(crack)
    z, n, w = [], [], []
    for name, (p, q, normal) in sides.items():
        mouths = [c.mouth for c in cracks if c.edge(L, L) == name]
        for a, b in _parts(p, q, mouths):
            zs, ws = _graded(a, b, n_segment, grades if mouths else 0, sigma)
            z.append(zs)
            w.append(ws)
            n.append(np.full(zs.size, normal, dtype=complex))
    z, n, w = np.concatenate(z), np.concatenate(n), np.concatenate(w)
    ty = traction * np.where(np.isclose(n, 1j), 1.0, np.where(np.isclose(n, -1j), -1.0, 0.0))
    return z, n.real, n.imag, w, np.zeros_like(ty), ty


def traction_columns_of(roots, chi_basis, gamma_basis, zb, zh, rot, zc, nx, ny, sw):
    """Boundary tractions (times ``sqrt(w)``) of every real unknown of ``phi_hat = chi R +
    gamma``, ``omega_hat = chi_chk R - gamma_chk``, for ``roots = (R, R', R'')`` at the
    nodes (N, M); otherwise as :func:`holocrack.potentials.traction_columns`: the columns of
    ``Re c_j, Im c_j`` and of ``Re d_j, Im d_j``, each (N, 2M, J, 2)."""
    f, df, ddf, fc, dfc = chi_basis
    _, dg, ddg, _, dgc = gamma_basis
    R, dR, ddR = (t[:, None, :] for t in roots)
    Ac = (rot * (zb.conj() - rot * zh - zc.conj()))[:, None, :]
    Bc = (rot * rot)[:, :, None]
    P1 = df * R + f * dR
    X = Ac * (ddf * R + 2.0 * df * dR + f * ddR) - Bc * P1
    Y = Bc * (dfc * R + fc * dR)
    Xg, Yg = Ac * ddg - Bc * dg, Bc * dgc

    def columns(variants):
        tx = np.stack([(p - A.real) * nx + A.imag * ny for p, A in variants], axis=-1)
        ty = np.stack([A.imag * nx + (p + A.real) * ny for p, A in variants], axis=-1)
        return np.swapaxes(np.concatenate([tx * sw[:, None], ty * sw[:, None]], axis=2), 1, 2)

    chi_cols = columns(((2.0 * P1.real, X + Y), (-2.0 * P1.imag, 1j * (X - Y))))
    gamma_cols = columns(((2.0 * dg.real, Xg - Yg), (-2.0 * dg.imag, 1j * (Xg + Yg))))
    return chi_cols, gamma_cols


@dataclass
class EdgeState:
    """A fitted edge crack: its Arnoldi basis (``H`` (K + 1, K), ``D`` (K + 1, K + 1),
    ``q0``), the coefficients ``c, d`` (K + 1,) of ``chi, gamma`` at the ``degree`` chosen
    (zero above it), the relative boundary residual, the lightning ``poles`` (J,) (tip frame)
    with the coefficients ``cp, dp`` (J,) of their terms ``1 / (z - p)`` in ``chi`` and
    ``gamma``, the change of the strains from the degree before and whether it met the
    tolerance."""

    crack: EdgeCrack
    H: np.ndarray
    D: np.ndarray
    q0: float
    c: np.ndarray
    d: np.ndarray
    degree: int
    residual: float
    poles: np.ndarray
    cp: np.ndarray
    dp: np.ndarray
    change: float = math.inf
    converged: bool = False


def _frame(crack: EdgeCrack) -> tuple[np.ndarray, np.ndarray]:
    """``rot = exp(-i alpha)`` and the frame's origin, the tip, each (1, 1)."""
    return np.array([[np.exp(-1j * crack.alpha)]]), np.array([[crack.tip]])


def mouth_poles(crack: EdgeCrack, n: int, sigma: float = POLE_SIGMA) -> np.ndarray:
    """``n`` lightning poles (tip frame) clustered toward the mouth from outside the plate
    on the crack's extension, ``-a - a exp(-sigma (sqrt(n) - sqrt(j)))``, ``j = 1..n``
    (Gopal and Trefethen, PNAS 2019). On the real axis because ``chi`` and ``gamma`` must be
    holomorphic in the plate *and in its mirror image across the crack line* (``omega_hat``
    holds ``chi_chk``, whose poles are the conjugates): the extension beyond the mouth is
    outside both."""
    j = np.arange(1, n + 1)
    return (-crack.a * (1.0 + np.exp(-sigma * (math.sqrt(n) - np.sqrt(j))))).astype(complex)


def _pole_basis(zh: np.ndarray, poles: np.ndarray, order: int) -> tuple[list, list]:
    """``1 / (z - p)`` and ``order`` derivatives, and the double conjugate ``1 / (z -
    conj(p))`` with one, at tip-frame points ``zh`` (N, M): each (N, J, M)."""
    u = 1.0 / (zh[:, None, :] - poles[None, :, None])
    uc = 1.0 / (zh[:, None, :] - poles.conj()[None, :, None])
    f = [u, -u * u, 2.0 * u * u * u][: order + 1]
    return f, [uc, -uc * uc]


def _prefix_solves(A: np.ndarray, b: np.ndarray, sizes: Sequence[int], null: Sequence[int]):
    """Least squares of ``A`` (m, n) restricted to its first ``sizes`` columns, less the
    columns ``null``: one QR of the column-scaled ``[A | b]``. Returns the residual norms
    and, per size, the solution (n,) (zero where not used)."""
    keep = np.array([j for j in range(A.shape[1]) if j not in set(null)])
    As = A[:, keep]
    scale = np.linalg.norm(As, axis=0)
    scale[scale == 0.0] = 1.0
    R = np.linalg.qr(np.concatenate([As / scale, b[:, None]], axis=1), mode="r")
    n = As.shape[1]
    res, sols = [], []
    for size in sizes:
        p = int(np.searchsorted(keep, size))
        res.append(float(np.sqrt(np.sum(R[p : n + 1, n] ** 2))))
        x = np.zeros(A.shape[1])
        x[keep[:p]] = np.linalg.solve(R[:p, :p], R[:p, n]) / scale[:p]
        sols.append(x)
    return res, sols


class EdgeTrefftzModel:
    """The Trefftz model of a plate with one edge crack (module notes); ``evaluate`` takes
    :class:`~holocrack.edge.EdgeCrack` s. ``stages``: the degrees tried (:data:`STAGES`),
    ``tol`` the change of the strains at which a degree is taken, ``n_segment`` Gauss nodes
    per boundary segment (default a stage's largest degree + 16), ``n_poles`` poles at the
    mouth (:func:`mouth_poles`; 0: polynomials alone)."""

    supports_transfer = False
    #: The least-squares refinement and the GA's polish work on internal cracks' four genes.
    supports_least_squares = False

    def __init__(self, problem: Problem, *, stages: Sequence[Sequence[int]] = STAGES,
                 tol: float = 1e-6, n_segment: int | None = None,
                 n_poles: int = N_POLES) -> None:  # fmt: skip
        problem.plate.check_paper("the edge-crack Trefftz model")
        stages = tuple(tuple(int(k) for k in st) for st in stages)
        flat = [k for st in stages for k in st]
        if not all(stages) or sorted(set(flat)) != flat or flat[0] < 2:
            raise ValueError(f"stages must hold degrees rising strictly from 2, got {stages!r}")
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (
                math.isfinite(tol) and tol > 0):  # fmt: skip
            raise ValueError(f"tol must be a positive number, got {tol!r}")
        if isinstance(n_poles, bool) or not isinstance(n_poles, int) or n_poles < 0:
            raise ValueError(f"n_poles must be a non-negative integer, got {n_poles!r}")
        self.problem, self.stages, self.tol, self.n_poles = problem, stages, float(tol), n_poles
        self.n_segment = n_segment

    def frozen(self, crack: EdgeCrack) -> EdgeTrefftzModel:
        """The model at the degree it picks for ``crack`` (smooth in the crack), checked
        against the degree tried before it; itself when it has one stage of two degrees."""
        if len(self.stages) == 1 and len(self.stages[0]) <= 2:
            return self
        flat = [k for st in self.stages for k in st]
        k = self.fit(crack, self.problem.sensors.z)[0].degree
        j = flat.index(k)
        stage = next(st for st in self.stages if k in st)  # its quadrature, as in the fit
        return EdgeTrefftzModel(self.problem, stages=(tuple(flat[max(j - 1, 0): j + 1]),),
                                tol=self.tol, n_segment=self.n_segment or stage[-1] + 16,
                                n_poles=self.n_poles)  # fmt: skip

    def _states(self, crack: EdgeCrack, degrees: Sequence[int]) -> list[EdgeState]:
        """The least-squares fit of ``crack`` at every one of ``degrees`` (one QR): the
        poles' columns first, then the polynomials' by degree."""
        plate = self.problem.plate
        zb, nx, ny, w, tx, ty = edge_nodes(plate.L, crack, self.n_segment or degrees[-1] + 16,
                                           plate.traction, self.n_poles, POLE_SIGMA)  # fmt: skip
        rot, zc = _frame(crack)
        zh = rot * (zb[None, :] - zc)
        K = degrees[-1]
        Q, H, q0 = arnoldi(zh, w, K)
        D = derivative_matrix(H)
        sw = np.sqrt(w)
        poly = (*basis_at(zh, H, D, q0, 2, q=Q), *basis_at(zh, H.conj(), D.conj(), q0, 1))
        poles = mouth_poles(crack, self.n_poles)
        f, fc = _pole_basis(zh, poles, 2)
        blocks = []
        for basis in ((*f, *fc), poly):
            chi, gamma = traction_columns_of(root(zh), basis, basis, zb[None, :], zh, rot, zc,
                                             nx, ny, sw)  # fmt: skip
            blocks.append(np.concatenate([chi, gamma], axis=3).reshape(2 * zb.size, -1))
        A = np.concatenate(blocks, axis=1)
        b = np.concatenate([tx * sw, ty * sw])
        n_p = 4 * poles.size
        res, sols = _prefix_solves(A, b, [n_p + 4 * (k + 1) for k in degrees],
                                   [n_p + j for j in _NULL])  # fmt: skip
        norm = math.sqrt(float(np.sum(w))) * abs(plate.traction)
        out = []
        for k, r, x in zip(degrees, res, sols):
            xp, xq = x[:n_p].reshape(-1, 4), x[n_p:].reshape(-1, 4)
            out.append(EdgeState(crack, H[0], D[0], q0, xq[:, 0] + 1j * xq[:, 1],
                                 xq[:, 2] + 1j * xq[:, 3], k, r / norm, poles,
                                 xp[:, 0] + 1j * xp[:, 1], xp[:, 2] + 1j * xp[:, 3]))  # fmt: skip
        return out

    def fit(self, crack: EdgeCrack, points: np.ndarray) -> tuple[EdgeState, np.ndarray]:
        """The fitted state of ``crack``, its degree chosen on the strains at ``points``, and
        those strains (P, 3)."""
        prev = None
        for stage in self.stages:
            for st in self._states(crack, stage):
                eps = self.strains(st, points)
                if prev is not None:
                    st.change = _change(eps, prev)
                    st.converged = st.change <= self.tol
                    if st.converged:
                        return st, eps
                prev = eps
        return st, eps

    def _chi_gamma(self, state: EdgeState, zh: np.ndarray, order: int):
        """``[chi, chi', ...]``, ``[gamma, ...]`` (``order`` derivatives) and the double
        conjugates with one, at tip-frame points ``zh`` (1, P)."""
        q, qc = point_basis(zh, state.H[None], state.D[None], state.q0, order)
        f, fc = _pole_basis(zh, state.poles, order)

        def sums(coef, poly, pole):
            return [np.einsum("k,kp->p", coef[0], a[0]) + np.einsum("k,kp->p", coef[1], b[0])
                    for a, b in zip(poly, pole)]  # fmt: skip

        chi = sums((state.c, state.cp), q, f)
        gam = sums((state.d, state.dp), q, f)
        chi_c = sums((state.c.conj(), state.cp.conj()), qc, fc)
        gam_c = sums((state.d.conj(), state.dp.conj()), qc, fc)
        return chi, gam, chi_c, gam_c

    def strains(self, state: EdgeState, points: np.ndarray) -> np.ndarray:
        """Strains (P, 3) of a fitted crack at global ``points``."""
        rot, zc = _frame(state.crack)
        z = np.atleast_1d(points)[None, :]
        zh = rot * (z - zc)
        pots = rice_potentials(*(t[0] for t in root(zh)), *self._chi_gamma(state, zh, 2))
        _, dphi, ddphi, _, domega = pots
        s = stresses_from_potentials(z[0], zh[0], rot[0, 0], zc[0, 0], dphi, ddphi, domega)
        return np.stack(strain_from_stress(self.problem.plate, *s), axis=-1)

    def sif(self, state: EdgeState) -> np.ndarray:
        """``(K_I, K_II)`` at the tip: ``K_I - i K_II = sqrt(2 pi) chi(0)``."""
        chi = self._chi_gamma(state, np.zeros((1, 1), complex), 0)[0][0]
        k = math.sqrt(2.0 * math.pi) * complex(chi[0])
        return np.array([k.real, -k.imag])

    def evaluate(self, cracks: Sequence[EdgeCrack], *, points: np.ndarray | None = None,
                 warm_start: Sequence | None = None, epochs: int | None = None,
                 seed: int | Sequence[int] = 0, outputs: Collection[str] | None = None,
                 ) -> Responses:  # fmt: skip
        """Strains and ``(K_I, K_II)`` (``sif`` (N, 1, 2)) of every crack at ``points``
        (default: the sensors). Not trained (``warm_start`` and ``seed`` ignored, ``epochs``
        refused); displacements are not computed (refused when asked for by name)."""
        t0, c0 = time.perf_counter(), time.process_time()
        if epochs is not None:
            raise ValueError("the edge-crack Trefftz model is not trained: epochs does not apply")
        asked, cracks, z = checked_evaluation("Trefftz model", self.problem.plate.L,
                                              self.problem.sensors.z, cracks, points, outputs)
        fits = [self.fit(c, z) for c in cracks]
        states = [f[0] for f in fits]
        return Responses(
            strains=np.stack([f[1] for f in fits]) if "strains" in asked else None,
            displacements=None,
            sif=np.stack([self.sif(s)[None] for s in states]) if "sif" in asked else None,
            loss=np.array([(s.residual * self.problem.plate.traction) ** 2 for s in states]),
            states=states, wall_seconds=time.perf_counter() - t0,
            cpu_seconds=time.process_time() - c0,
            converged=np.array([s.converged for s in states]),
        )  # fmt: skip
