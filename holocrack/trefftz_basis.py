"""The Trefftz model's polynomial basis: Vandermonde with Arnoldi, evaluated anywhere.

The basis ``q_k`` (Brubeck, Nakatsukasa and Trefethen, SIAM Review 2021) is the polynomials
orthonormal on the boundary nodes (:mod:`holocrack.boundary`) of each crack's frame, built by
the Arnoldi recurrence ``h_{k+1,k} q_{k+1} = z q_k - sum_{j<=k} h_{jk} q_j`` (:func:`arnoldi`)
and evaluated anywhere (values, first and second derivatives) by the same recurrence
(:func:`values`, :func:`derivative_matrix`, :func:`basis_at`); the double conjugates
``q_chk`` follow it with ``conj(h)``. The basis arrays have a leading crack axis ``N`` (but
:func:`pad`'s, of one crack); ``K`` is the degree; points are crack-frame coordinates
(length units).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "arnoldi",
    "basis_at",
    "derivative_matrix",
    "pad",
    "point_basis",
    "stacked",
    "values",
]


def arnoldi(zh: np.ndarray, w: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Polynomials orthonormal on nodes ``zh`` (N, M) with weights ``w`` (M,), degree <= K.

    Returns their values ``Q`` (N, K + 1, M), the Hessenberg matrices ``H`` (N, K + 1, K)
    of the recurrence, complex, and ``q0``, the constant of degree 0. Classical
    Gram-Schmidt, twice per step (Brubeck et al. 2021).
    """
    N, M = zh.shape
    q0 = 1.0 / math.sqrt(float(np.sum(w)))
    Q = np.zeros((N, K + 1, M), dtype=complex)  # basis on the middle axis: contiguous slices
    Q[:, 0] = q0
    H = np.zeros((N, K + 1, K), dtype=complex)
    for k in range(K):
        v = (zh * Q[:, k])[:, :, None]
        Qk = Q[:, : k + 1]
        for _ in range(2):
            h = Qk.conj() @ (w[:, None] * v)
            v = v - np.swapaxes(Qk, 1, 2) @ h
            H[:, : k + 1, k] += h[:, :, 0]
        norm = np.sqrt(np.einsum("nm,m->n", (v[:, :, 0] * v[:, :, 0].conj()).real, w))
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
