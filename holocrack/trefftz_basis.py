"""The Trefftz model's polynomial basis: Vandermonde with Arnoldi, evaluated anywhere.

The basis ``q_k`` (Brubeck, Nakatsukasa and Trefethen, SIAM Review 2021) is the polynomials
orthonormal on the boundary nodes (:mod:`holocrack.boundary`) of each crack's frame, built by
the Arnoldi recurrence ``h_{k+1,k} q_{k+1} = z q_k - sum_{j<=k} h_{jk} q_j`` (:func:`arnoldi`)
and evaluated anywhere (values, first and second derivatives) by the same recurrence
(:func:`values`, :func:`derivative_matrix`, :func:`basis_at`); the double conjugates
``q_chk`` follow it with ``conj(h)``. On it: the boundary columns of Rice's representation
(:func:`basis_columns`) and the potentials of fitted coefficients (:func:`basis_potentials`);
the least squares with the columns ordered by degree, one QR factorisation at the largest
degree giving the residual and the coefficients of every smaller one
(:func:`solve_prefixes`, :func:`prefix_coefficients`), and a plate in grips with its
displacement and force rows (:func:`gripped_system`). The basis arrays have a leading crack
axis ``N`` (but :func:`pad`'s, of one crack); ``K`` is the degree; points are crack-frame
coordinates (length units).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .boundary import BoundaryRows
from .potentials import displacement_columns, rice, rice_potentials, traction_columns

__all__ = [
    "arnoldi",
    "basis_at",
    "basis_columns",
    "basis_potentials",
    "derivative_matrix",
    "gripped_system",
    "pad",
    "point_basis",
    "prefix_coefficients",
    "solve_prefixes",
    "stacked",
    "values",
]


def arnoldi(zh: np.ndarray, w: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Polynomials orthonormal on nodes ``zh`` (N, M) with weights ``w`` (M,), or (N, M) where
    each crack has its nodes (of one total weight, the perimeter), degree <= K.

    Returns their values ``Q`` (N, K + 1, M), the Hessenberg matrices ``H`` (N, K + 1, K)
    of the recurrence, complex, and ``q0``, the constant of degree 0. Classical
    Gram-Schmidt, twice per step (Brubeck et al. 2021).
    """
    N, M = zh.shape
    q0 = 1.0 / math.sqrt(float(np.sum(w)) / (w.size // M))
    Q = np.zeros((N, K + 1, M), dtype=complex)  # basis on the middle axis: contiguous slices
    Q[:, 0] = q0
    H = np.zeros((N, K + 1, K), dtype=complex)
    for k in range(K):
        v = (zh * Q[:, k])[:, :, None]
        Qk = Q[:, : k + 1]
        for _ in range(2):
            h = Qk.conj() @ (w[..., None] * v)
            v = v - np.swapaxes(Qk, 1, 2) @ h
            H[:, : k + 1, k] += h[:, :, 0]
        norm = np.sqrt(np.einsum("nm,m->n" if w.ndim == 1 else "nm,nm->n",
                                 (v[:, :, 0] * v[:, :, 0].conj()).real, w))
        H[:, k + 1, k] = norm
        Q[:, k + 1] = v[:, :, 0] / norm[:, None]
    return Q, H, q0


def values(z: np.ndarray, H: np.ndarray, q0: float) -> np.ndarray:
    """``q_k(z)`` (N, K + 1, P) at points ``z`` (N, P) by the Arnoldi recurrence
    ``h_{k+1,k} q_{k+1} = z q_k - sum_{j<=k} h_{jk} q_j``. Pass ``conj(H)`` for ``q_chk``."""
    N, P = z.shape
    K = H.shape[2]
    q = np.zeros((N, K + 1, P), dtype=complex)
    q[:, 0] = q0
    Ht = np.swapaxes(H, 1, 2)[:, :, None, :]  # (N, K, 1, K + 1)
    scale = 1.0 / H[:, 1:, :].diagonal(axis1=1, axis2=2).real  # (N, K)
    for k in range(K):
        v = z * q[:, k] - (Ht[:, k, :, : k + 1] @ q[:, : k + 1])[:, 0]
        q[:, k + 1] = v * scale[:, k, None]
    return q


def derivative_matrix(H: np.ndarray) -> np.ndarray:
    """``D`` (N, K + 1, K + 1) with ``q'_k = sum_j D_jk q_j``: the recurrence differentiated,
    ``h_{k+1,k} q'_{k+1} = q_k + z q'_k - sum_{j<=k} h_{jk} q'_j``, in coefficient space
    (``z q_i = sum_l h_{li} q_l``), so derivatives anywhere cost one matrix product."""
    N, K1, K = H.shape
    Hz = np.zeros((N, K1, K1), dtype=complex)
    Hz[:, :, :K] = H
    D = np.zeros((N, K1, K1), dtype=complex)
    for k in range(K):
        v = Hz @ D[:, :, k : k + 1] - D[:, :, : k + 1] @ H[:, : k + 1, k : k + 1]
        v[:, k, 0] += 1.0
        D[:, :, k + 1] = v[:, :, 0] / H[:, k + 1, k].real[:, None]
    return D


def basis_at(
    z: np.ndarray, H: np.ndarray, D: np.ndarray, q0: float, order: int, q: np.ndarray | None = None
) -> list[np.ndarray]:
    """``q_k`` and its first ``order`` derivatives at ``z`` (N, P): each (N, K + 1, P).

    ``H, D`` (N, K + 1, K) and (N, K + 1, K + 1) from :func:`arnoldi` and
    :func:`derivative_matrix`; ``q``: the values when known (the Arnoldi nodes). Pass
    ``conj(H), conj(D)`` for the double conjugates ``q_chk``.
    """
    out = [values(z, H, q0) if q is None else q]
    Dt = np.swapaxes(D, 1, 2)
    for _ in range(order):
        out.append(Dt @ out[-1])
    return out


def point_basis(
    zh: np.ndarray, H: np.ndarray, D: np.ndarray, q0: float, order: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``q_k`` with ``order`` derivatives and ``q_chk_k`` with one at crack-frame points
    ``zh`` (N, P) (:func:`basis_at`)."""
    return basis_at(zh, H, D, q0, order), basis_at(zh, H.conj(), D.conj(), q0, 1)


def pad(H: np.ndarray, K: int) -> np.ndarray:
    """``H`` (k + 1, k) grown to (K + 1, K) with unit subdiagonal: the added polynomials get
    zero coefficients, so any nonzero ``h_{j+1,j}`` will do."""
    k = H.shape[1]
    out = np.zeros((K + 1, K), dtype=complex)
    out[: k + 1, :k] = H
    out[np.arange(k + 1, K + 1), np.arange(k, K)] = 1.0
    return out


def stacked(states: Sequence[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``H`` (N, K + 1, K), ``D`` (N, K + 1, K + 1) and the coefficients ``c, d`` (N, K + 1)
    of fitted cracks (:class:`holocrack.trefftz.TrefftzState`), padded to the largest ``K``."""
    K = max(s.H.shape[1] for s in states)
    N = len(states)
    H = np.zeros((N, K + 1, K), dtype=complex)
    D = np.zeros((N, K + 1, K + 1), dtype=complex)
    c, d = np.zeros((N, K + 1), dtype=complex), np.zeros((N, K + 1), dtype=complex)
    for i, s in enumerate(states):
        k = s.H.shape[1]
        H[i] = s.H if k == K else pad(s.H, K)
        D[i, : k + 1, : k + 1] = s.D
        c[i, : s.c.size], d[i, : s.d.size] = s.c, s.d
    return H, D, c, d


def basis_columns(Q, zb, zh, a, rot, zc, H, D, q0, nx, ny, sw, plate=None):
    """The Trefftz least-squares matrix (N, 2M, 4(K+1)), columns ordered by degree: ``4k + j``
    for ``j = 0..3`` the unknowns ``Re c_k, Im c_k, Re d_k, Im d_k``
    (:func:`holocrack.potentials.traction_columns` with the Arnoldi basis for both ``chi``
    and ``gamma``); with ``plate``, also the same columns of the displacements
    (:func:`holocrack.potentials.displacement_columns`), else ``None``."""
    basis = (*basis_at(zh, H, D, q0, 2, q=Q), *basis_at(zh, H.conj(), D.conj(), q0, 1))
    chi_cols, gamma_cols = traction_columns(basis, basis, zb, zh, a, rot, zc, nx, ny, sw)
    N, M2, K1, _ = chi_cols.shape
    A = np.concatenate([chi_cols, gamma_cols], axis=3).reshape(N, M2, 4 * K1)
    if plate is None:
        return A, None
    chi_u, gamma_u = displacement_columns(basis, basis, plate, zb, zh, a, rot, zc, sw)
    return A, np.concatenate([chi_u, gamma_u], axis=3).reshape(N, M2, 4 * K1)


def basis_potentials(basis, c: np.ndarray, d: np.ndarray, zh: np.ndarray, a: np.ndarray):
    """Crack-frame potentials (:func:`holocrack.potentials.rice_potentials`) of coefficients
    ``c, d`` (N, K + 1) on a :func:`point_basis` at ``zh``."""
    q, qc = basis
    chi = [np.einsum("nk,nkp->np", c, t) for t in q]
    gam = [np.einsum("nk,nkp->np", d, t) for t in q]
    chi_c = [np.einsum("nk,nkp->np", c.conj(), t) for t in qc]
    gam_c = [np.einsum("nk,nkp->np", d.conj(), t) for t in qc]
    return rice_potentials(*rice(zh, a, np), chi, gam, chi_c, gam_c)


def solve_prefixes(A: np.ndarray, b: np.ndarray, degrees: Sequence[int], lead: int,
                   null: Sequence[int]):
    """Residual norms of the nested problems of ``degrees`` and a solver for each.

    ``A`` (N, m, lead + 4(K+1)): ``lead`` columns kept at every degree, then the columns
    ordered by degree, those of ``null`` (counted after ``lead``) left out; ``b`` (N, m).
    Returns the kept column indices, the residual norms (N, len(degrees)) and ``R`` (the
    triangular factor of the scaled ``[A | b]``) with the column scales.
    """
    keep = np.array([j for j in range(A.shape[2]) if j - lead not in null])
    A = A[:, :, keep]
    scale = np.linalg.norm(A, axis=1)
    scale[scale == 0.0] = 1.0
    X = np.concatenate([A / scale[:, None, :], b[:, :, None]], axis=2)
    R = np.linalg.qr(X, mode="r")
    n = A.shape[2]
    tail = R[:, :, n] ** 2
    res = []
    for K in degrees:
        p = int(np.searchsorted(keep, lead + 4 * (K + 1)))
        res.append(np.sqrt(np.sum(tail[:, p : n + 1], axis=1)))
    return keep, np.stack(res, axis=1), R, scale


def prefix_coefficients(keep, R, scale, K: int, n_total: int, lead: int = 0):
    """The coefficients ``c, d`` (N, (n_total - lead) / 4) of every crack at degree ``K``
    from the QR factor, zero above ``K``, and the ``lead`` unknowns (N, lead)."""
    p = int(np.searchsorted(keep, lead + 4 * (K + 1)))
    n = R.shape[2] - 1
    x = np.linalg.solve(R[:, :p, :p], R[:, :p, n, None])[:, :, 0] / scale[:, :p]
    full = np.zeros((R.shape[0], n_total))
    full[:, keep[:p]] = x
    first, full = full[:, :lead], full[:, lead:].reshape(R.shape[0], -1, 4)
    return full[:, :, 0] + 1j * full[:, :, 1], full[:, :, 2] + 1j * full[:, :, 3], first


def gripped_system(A: np.ndarray, U: np.ndarray, rows: BoundaryRows, sw: np.ndarray,
                   scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares system (N, 2M + J, J + n) and right-hand side of a plate in grips.

    Displacement rows (scaled by ``scale = mu / L`` to stresses) replace the traction rows
    where :class:`~holocrack.boundary.BoundaryRows` prescribes a displacement; each of the
    ``J`` jaws of given force adds a leading column, its uniform displacement ``V`` (``u_n -
    V = 0`` on its rows), and a row, its force ``int t_n ds = F`` over ``sqrt(length)``.
    """
    sw2 = np.concatenate([sw, sw])
    mixed = np.where(rows.displacement[None, :, None], U * scale, A)
    b = rows.target * sw2 * np.where(rows.displacement, scale, 1.0)
    lead = np.zeros((A.shape[0], A.shape[1], len(rows.jaws)))
    force_rows = np.zeros((A.shape[0], len(rows.jaws), A.shape[2] + len(rows.jaws)))
    force_b = np.zeros(len(rows.jaws))
    for j, jaw in enumerate(rows.jaws):
        lead[:, jaw.rows, j] = -(jaw.sign * sw2 * scale)[jaw.rows]
        weight = (jaw.sign * sw2)[jaw.rows] / math.sqrt(jaw.length)
        force_rows[:, j, len(rows.jaws):] = np.einsum("r,nrc->nc", weight, A[:, jaw.rows])
        force_b[j] = jaw.force / math.sqrt(jaw.length)
    top = np.concatenate([lead, mixed], axis=2)
    full = np.concatenate([top, force_rows], axis=1)
    rhs = np.broadcast_to(np.concatenate([b, force_b]), full.shape[:2])
    return full, rhs
