"""Lightning poles of the internal-crack Trefftz model at the tips' images in the edges (issue 23).

Why the polynomials converge slowly. A straight edge of the plate, free or gripped, continues
the elastic field across itself (the reflection principle), the crack with it: the continued
potentials are singular on the crack's mirror image, with a square-root branch point at each
tip's image. A tip at distance ``d`` from an edge puts a singularity at distance ``d`` outside
the boundary, and the polynomial ``chi, gamma`` of :mod:`holocrack.trefftz` converge at a rate
set by it (measured: the boundary residual concentrates at the edge point nearest the tip; the
shipped cases with a tip 0.2-0.3 L from an edge need degree 32-48, random admissible cracks
degree 28-48, 8.6 ms an evaluation against 1.5 at experiment I's crack). Near a corner the
tip has a third image, the point reflection through the corner.

The poles (:func:`image_poles`). For each tip, its images in the nearer vertical edge, the
nearer horizontal edge and the corner between them, and on each image of the crack
(:data:`N_EDGE_POLES`, :data:`N_CORNER_POLES`) poles ``s = t' + u delta_j`` from the image tip
``t'`` along the image crack (unit ``u``) at distances ``delta_j`` graded geometrically from
``min(RHO d, a / 4)`` to ``2 a`` (the image crack's length; ``d`` the image's distance from the
boundary), like the lightning poles of Gopal and Trefethen (PNAS 2019) toward a singular point:
a fixed number a crack, the same for every crack of a population. The nodes
(:func:`graded_nodes`): each crack's own, as many on each edge as the polynomials' nodes but
graded toward the tips' feet on the imaging edges, where the poles' functions vary on the
scale ``d`` (on the plain Gauss nodes the fit oscillated between them: F 1e-2 at degree 8
for a crack 0.2 L from an edge, 1e-9 on graded ones).

Rice's representation with poles. A pole of ``chi`` or ``gamma`` at ``s`` (crack frame) appears
in ``omega_hat = chi_chk R - gamma_chk`` at ``conj(s)``, inside the plate for most images;
the edge-crack model keeps its poles on the crack line (:mod:`holocrack.trefftz_edge`, ``s =
conj(s)``), these cancel it instead. Two elements per pole, complex coefficients ``p, q``::

    A: chi = p / (z - s),        gamma =  p R(s) / (z - s):
       phi_hat = p g_s,          omega_hat = conj(p) h_conj(s)
    B: chi = q / (z - conj(s)),  gamma = -q R(conj(s)) / (z - conj(s)):
       phi_hat = q h_conj(s),    omega_hat = conj(q) g_s

with ``g_s(z) = (R(z) + R(s)) / (z - s)``, singular at ``s`` alone, and ``h_w(z) = (R(z) -
R(w)) / (z - w)``, holomorphic off the crack (``w`` removable; evaluated as ``(z + w) / (R(z)
+ R(w))`` within ``|w| / 2`` of ``w``, without cancellation); ``R_chk = R``. So
both potentials are holomorphic in the plate cut along the crack for any ``s`` outside the
plate, and the faces stay traction free (eq. (6)'s identity holds pointwise on the faces for
any ``chi, gamma`` continuous across them). Element A makes ``phi_hat`` singular at ``s``,
element B ``omega_hat``: four real unknowns ``Re p, Im p, Re q, Im q`` a pole, R-linear as the
polynomials' (:func:`pole_columns`).

Measured (:mod:`holocrack.bench`, one core, population 9, strains): 54 random admissible
cracks 1.7 ms an evaluation (8.6 without poles), all converged (50 without), 45 at degree 8
and 9 at 14; the 18 shipped cases converged at degree 8 or 14, F 3e-9 to 7.6e-7 against the
reference FE. Not for a plate in grips (:class:`holocrack.trefftz.TrefftzModel` refuses it):
there the jaws' corners limit the convergence. A crack along an edge closer than about 0.1 L
needs more poles on its image than these (reported unconverged, not silently).

Arrays: ``N`` cracks, ``J`` poles, ``M`` or ``P`` points; points and poles in the crack frame
(length units); coefficients ``p, q`` (N, J) complex (stress x length^2 units).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .boundary import gauss_legendre
from .loads import EDGES
from .potentials import crack_frames, rice
from .problem import Crack, Plate

__all__ = [
    "N_CORNER_POLES",
    "N_EDGE_POLES",
    "POLE_TERMS",
    "RHO",
    "crack_chi",
    "graded_nodes",
    "image_poles",
    "n_poles",
    "pole_columns",
    "pole_functions",
    "pole_potentials",
    "states_chi",
    "states_functions",
    "tip_signs",
    "with_poles",
]

#: Poles on each tip's image in its nearer vertical and nearer horizontal edge, and in the
#: corner between them (measured: 2 on the edges' images left 35 of 54 random cracks to the
#: second stage or beyond, 1 at the corner made a case 2.5e-5 off the reference FE).
N_EDGE_POLES, N_CORNER_POLES = 3, 2
#: The nearest pole to an image tip at distance ``d`` from the boundary: ``RHO d`` (or ``a/4``).
RHO = 0.1
#: The basis terms' worth of memory the poles hold per crack and point in an evaluation
#: (measured with tracemalloc: 2170 bytes a point more, at 110 a term).
POLE_TERMS = 20
#: ``[g_s, g_s', ...]`` and ``[h_conj(s), ...]``, each (N, J, P): :func:`pole_functions`.
_Functions = tuple[list[np.ndarray], list[np.ndarray]]


def n_poles() -> int:
    """The poles a crack gets (:func:`image_poles`): ``2 (2 N_EDGE_POLES + N_CORNER_POLES)``."""
    return 2 * (2 * N_EDGE_POLES + N_CORNER_POLES)


def tip_signs(crack: Crack) -> tuple[tuple[int, int], tuple[int, int]]:
    """For ``tip_plus`` and ``tip_minus``: the signs ``(sx, sy)`` of the nearer vertical edge
    ``x = sx L`` and the nearer horizontal edge ``y = sy H`` (``+1`` on a centre line)."""
    return tuple((1 if t.real >= 0 else -1, 1 if t.imag >= 0 else -1)  # type: ignore[return-value]
                 for t in (crack.tip_plus, crack.tip_minus))  # fmt: skip


def _tips(cracks: Sequence[Crack], signs: tuple[tuple[int, int], tuple[int, int]] | None,
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The tips ``(tip_plus, tip_minus)`` (N, 2) and the signs ``sx, sy`` (N, 2) of their
    edges: ``signs`` for every crack, or each crack's :func:`tip_signs`."""
    T = np.array([[c.tip_plus, c.tip_minus] for c in cracks])
    if signs is None:
        return T, np.where(T.real >= 0, 1.0, -1.0), np.where(T.imag >= 0, 1.0, -1.0)
    sg = np.broadcast_to(np.array(signs, dtype=float), (len(cracks), 2, 2))
    return T, sg[:, :, 0], sg[:, :, 1]


def _graded(n: int, d: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``n`` distances (N, n) (length) graded geometrically from ``min(RHO d, a / 4)`` to
    ``2 a``, for the distances ``d`` (N,) of the images and the half lengths ``a`` (N,)."""
    lo = np.minimum(RHO * d, a / 4.0)[:, None]
    return lo * (2.0 * a[:, None] / lo) ** (np.arange(n) / (n - 1)) if n > 1 else lo


def image_poles(plate: Plate, cracks: Sequence[Crack],
                signs: tuple[tuple[int, int], tuple[int, int]] | None = None,
                on: bool = True) -> np.ndarray:  # fmt: skip
    """The poles (N, :func:`n_poles`) of every crack, in its crack frame (module notes); (N, 0)
    unless ``on``.

    ``signs``: which edges image each tip, for every crack (a frozen model fixes its crack's,
    so that its poles move smoothly with the crack); default each crack's :func:`tip_signs`.
    """
    if not on:
        return np.zeros((len(cracks), 0), complex)
    rot, zc, a = crack_frames(cracks)
    T, sx, sy = _tips(cracks, signs)
    poles = []
    for i in (0, 1):
        t, o, ex, ey = T[:, i], T[:, 1 - i], sx[:, i] * plate.L, sy[:, i] * plate.H
        dx, dy = ex - t.real, ey - t.imag
        for ti, oi, d, n in ((2 * ex - t.conj(), 2 * ex - o.conj(), np.abs(dx), N_EDGE_POLES),
                             (t.conj() + 2j * ey, o.conj() + 2j * ey, np.abs(dy), N_EDGE_POLES),
                             (2 * ex + 2j * ey - t, 2 * ex + 2j * ey - o, np.hypot(dx, dy),
                              N_CORNER_POLES)):  # fmt: skip
            poles.append(ti[:, None] + ((oi - ti) / np.abs(oi - ti))[:, None] * _graded(n, d, a[:, 0]))
    return rot * (np.concatenate(poles, axis=1) - zc)


def _toward(n: int, lo: float | np.ndarray, hi: float | np.ndarray, foot: np.ndarray,
            d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``n`` Gauss-Legendre nodes and weights (N, n) on ``[lo, hi]`` (scalars or (N,)) graded
    toward ``foot`` (N,) on the scale ``d`` (N,): ``x = foot + d sinh(u)``, ``u`` mapped
    linearly from Gauss's ``[-1, 1]``, so that the spacing grows as ``sqrt(d^2 + (x -
    foot)^2)`` (plain Gauss where ``d`` is large)."""
    t, wt = gauss_legendre(n)
    ua, ub = (np.arcsinh((np.asarray(x) - foot) / d)[:, None] for x in (lo, hi))
    u = ua + (t + 1.0) * (ub - ua) / 2.0
    return foot[:, None] + d[:, None] * np.sinh(u), wt * (ub - ua) / 2.0 * d[:, None] * np.cosh(u)


def _edge_nodes(n: int, half: float, on: np.ndarray, foot: np.ndarray,
                d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``n`` nodes and weights (N, n) on ``[-half, half]``, Gauss-Legendre graded toward the
    feet of the tips ``on`` it (N, 2) (positions ``foot``, scales ``d``, (N, 2)): one foot,
    :func:`_toward` it; two, split halfway between them, half the nodes toward each; none,
    plain Gauss (``d`` a million times the edge)."""
    first = on[:, 0] | ~on[:, 1]
    f1 = np.where(on.any(axis=1), np.where(first, foot[:, 0], foot[:, 1]), 0.0)
    d1 = np.where(on.any(axis=1), np.where(first, d[:, 0], d[:, 1]), 1e6 * half)
    x, w = _toward(n, -half, half, f1, d1)
    if on.all(axis=1).any():
        lo = np.argmin(foot, axis=1)[:, None]
        fa, fb = np.take_along_axis(foot, lo, 1)[:, 0], np.take_along_axis(foot, 1 - lo, 1)[:, 0]
        da, db = np.take_along_axis(d, lo, 1)[:, 0], np.take_along_axis(d, 1 - lo, 1)[:, 0]
        (xa, wa), (xb, wb) = (_toward(n // 2, -half, (fa + fb) / 2, fa, da),
                              _toward(n - n // 2, (fa + fb) / 2, half, fb, db))  # fmt: skip
        two = on.all(axis=1)[:, None]
        x = np.where(two, np.concatenate([xa, xb], axis=1), x)
        w = np.where(two, np.concatenate([wa, wb], axis=1), w)
    return x, w


def graded_nodes(plate: Plate, cracks: Sequence[Crack], n_edge: int,
                 signs: tuple[tuple[int, int], tuple[int, int]] | None = None,
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Boundary nodes ``z`` and arc-length weights ``w`` of every crack, each (N, 4 n_edge):
    ``n_edge`` on each edge in :func:`holocrack.boundary.plate_rows`'s order (so its normals,
    targets and grips' rows hold), Gauss-Legendre graded toward the feet of the tips on the
    edges that image them (:func:`_edge_nodes`, on the scale of a tip's distance ``d`` to the
    edge): the poles' functions vary there on that scale.
    """
    L, H = plate.L, plate.H
    T, sx, sy = _tips(cracks, signs)
    z, w = [], []
    for edge in EDGES:
        vertical, side = edge in ("left", "right"), 1.0 if edge in ("right", "top") else -1.0
        if vertical:
            s, ws = _edge_nodes(n_edge, H, sx == side, T.imag, np.abs(side * L - T.real))
            z.append(side * L + 1j * s)
        else:
            s, ws = _edge_nodes(n_edge, L, sy == side, T.real, np.abs(side * H - T.imag))
            z.append(s + 1j * side * H)
        w.append(ws)
    return np.concatenate(z, axis=1), np.concatenate(w, axis=1)


def _h(zh: np.ndarray, w: np.ndarray, R: list[np.ndarray], Rw: np.ndarray,
       order: int) -> list[np.ndarray]:
    """``h_w = (R(z) - R(w)) / (z - w)`` and ``order`` derivatives (``h' = (R' - h) / (z - w)``,
    ``h'' = (R'' - 2 h') / (z - w)``), each (N, J, P), at ``zh`` (N, 1, P) from ``R, R', R''``
    (N, 1, P) and ``R(w)`` (N, J, 1). Where ``|z - w| < |w| / 2`` the difference of near
    values is replaced by ``h = (z + w) / (R(z) + R(w))`` (the same function, as ``R^2 = z^2
    - a^2``), ``h' = (1 - h R') / (R + R(w))``, ``h'' = -(2 h' R' + h R'') / (R + R(w))``."""
    zw = zh - w
    with np.errstate(divide="ignore", invalid="ignore"):  # z = w: replaced below
        W = 1.0 / zw
        out = [(R[0] - Rw) * W]
        for k in range(1, order + 1):
            out.append((R[k] - k * out[-1]) * W)
    n, j, p = np.nonzero(np.abs(zw) < 0.5 * np.abs(w))
    if n.size:
        z, wn, Rz, Rn = zh[n, 0, p], w[n, j, 0], [r[n, 0, p] for r in R], Rw[n, j, 0]
        S = 1.0 / (Rz[0] + Rn)
        fix = [(z + wn) * S]
        if order >= 1:
            fix.append((1.0 - fix[0] * Rz[1]) * S)
        if order >= 2:
            fix.append(-(2.0 * fix[1] * Rz[1] + fix[0] * Rz[2]) * S)
        for o, f in zip(out, fix):
            o[n, j, p] = f
    return out


def pole_functions(zh: np.ndarray, s: np.ndarray, a: np.ndarray, order: int) -> _Functions:
    """``[g_s, g_s', ...]`` and ``[h_conj(s), ...]`` (``order`` derivatives, each (N, J, P)) at
    crack-frame points ``zh`` (N, P) for poles ``s`` (N, J) of cracks of half length ``a``
    (N, 1): ``g' = (R' - g) / (z - s)``, ``g'' = (R'' - 2 g') / (z - s)``; ``h`` by :func:`_h`."""
    z = zh[:, None, :]
    R = [t[:, None, :] for t in rice(zh, a, np)]
    sj, aj = s[:, :, None], a[:, :, None]
    Rs = np.sqrt(sj - aj) * np.sqrt(sj + aj)
    inv = 1.0 / (z - sj)
    g = [(R[0] + Rs) * inv]
    for k in range(1, order + 1):
        g.append((R[k] - k * g[-1]) * inv)
    return g, _h(z, sj.conj(), R, Rs.conj(), order)


def pole_potentials(funcs: _Functions, p: np.ndarray, q: np.ndarray) -> tuple:
    """The poles' parts of ``phi_hat, phi_hat', phi_hat'', omega_hat, omega_hat'`` (N, P) for
    coefficients ``p, q`` (N, J) on :func:`pole_functions` ``funcs`` (``phi_hat''`` ``None``
    at order 1): ``phi_hat = p g + q h``, ``omega_hat = conj(p) h + conj(q) g``."""
    g, h = funcs

    def sum_(x, y, u, v):
        return np.einsum("nj,njp->np", x, u) + np.einsum("nj,njp->np", y, v)

    phi = [sum_(p, q, gk, hk) for gk, hk in zip(g, h)]
    omega = [sum_(p.conj(), q.conj(), hk, gk) for gk, hk in zip(g[:2], h[:2])]
    return phi[0], phi[1], phi[2] if len(phi) > 2 else None, omega[0], omega[1]


def pole_columns(zh: np.ndarray, zb: np.ndarray, s: np.ndarray, a: np.ndarray, rot: np.ndarray,
                 zc: np.ndarray, nx: np.ndarray, ny: np.ndarray, sw: np.ndarray) -> np.ndarray:
    """Boundary tractions (times ``sw = sqrt(w)``, each crack's (N, M)) of the poles' unknowns,
    (N, 2M, 4J): rows ``t_x`` at the M nodes ``zb`` (global, (N, M)), then ``t_y``; columns
    ``Re p_j, Im p_j, Re q_j, Im q_j`` per pole. A unit ``(phi_hat, omega_hat) = (F, G)``
    gives ``p = 2 Re F'`` and ``A = X + Y``, ``X = A_c F'' - B_c F'``, ``Y = B_c G'``
    (:func:`holocrack.potentials.stresses_from_potentials`), and ``t = p n - conj(A n)``; an
    imaginary unit, ``(i F, -i G)``, gives ``-2 Im F'`` and ``i (X - Y)``."""
    g, h = pole_functions(zh, s, a, 2)
    N, J, M = g[0].shape
    sw3 = sw[:, None, :]
    nsw, nxs, nys = (nx + 1j * ny) * sw3, nx * sw3, ny * sw3
    Ac = (rot * (zb.conj() - rot * zh - zc.conj()))[:, None, :]
    Bc = (rot * rot)[:, :, None]
    Bg, Bh = Bc * g[1], Bc * h[1]
    out = np.empty((N, J, 4, 2 * M))
    for k, (F1, X, Y) in enumerate(((g[1], Ac * g[2] - Bg, Bh), (h[1], Ac * h[2] - Bh, Bg))):
        for u, (p, V) in enumerate(((2.0 * F1.real, -(X + Y) * nsw), (-2.0 * F1.imag, (X - Y) * nsw))):
            Vr, Vi = (V.real, V.imag) if u == 0 else (V.imag, V.real)
            out[:, :, 2 * k + u, :M] = p * nxs + Vr
            out[:, :, 2 * k + u, M:] = p * nys + (-Vi if u == 0 else Vi)
    return np.swapaxes(out.reshape(N, 4 * J, 2 * M), 1, 2)


def crack_chi(x: np.ndarray, s: np.ndarray, p: np.ndarray,
              q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The poles' parts of ``chi, chi'`` and ``chi_chk`` (N, X) at crack-frame points ``x``
    (N, X) (the crack's faces, the tips): ``chi = sum p / (z - s) + q / (z - conj(s))``,
    ``chi_chk = sum conj(p) / (z - conj(s)) + conj(q) / (z - s)``."""
    u = 1.0 / (x[:, None, :] - s[:, :, None])
    uc = 1.0 / (x[:, None, :] - s.conj()[:, :, None])

    def sum_(x_, y_, a_, b_):
        return np.einsum("nj,njx->nx", x_, a_) + np.einsum("nj,njx->nx", y_, b_)

    return sum_(p, q, u, uc), -sum_(p, q, u * u, uc * uc), sum_(p.conj(), q.conj(), uc, u)


def states_functions(states: Sequence[Any], zh: np.ndarray, a: np.ndarray,
                     order: int) -> _Functions | None:
    """:func:`pole_functions` of fitted cracks' poles (:class:`holocrack.trefftz.TrefftzState`)
    at crack-frame points ``zh`` (N, P), ``None`` without poles."""
    if not states[0].poles.size:
        return None
    return pole_functions(zh, np.stack([s.poles for s in states]), a, order)


def with_poles(pot: tuple, funcs: _Functions | None, states: Sequence[Any]) -> tuple:
    """Potentials ``pot`` (the polynomials') plus the poles' of fitted cracks ``states`` on
    ``funcs`` (:func:`states_functions`; ``None``: ``pot`` itself)."""
    if funcs is None:
        return pot
    extra = pole_potentials(funcs, np.stack([s.p for s in states]), np.stack([s.q for s in states]))
    return tuple(None if u is None else u + v for u, v in zip(pot, extra, strict=True))


def states_chi(states: Sequence[Any],
               x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The poles' ``chi, chi', chi_chk`` (N, X) at crack-frame points ``x`` (N, X)
    of fitted cracks (:func:`crack_chi`), zeros without poles."""
    if not states[0].poles.size:
        return np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    return crack_chi(x, *(np.stack([getattr(s, f) for s in states]) for f in ("poles", "p", "q")))
