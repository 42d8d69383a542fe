"""The Trefftz model of a plate with several cracks (issue 23).

Each crack ``j`` of a configuration carries Rice's term of the paper's eq. (6) in its own
frame ``z_hat_j = rot_j (z - z_c,j)`` (:func:`holocrack.potentials.crack_frames`)::

    phi_hat += chi_j R_j,      omega_hat += (chi_chk_j + theta_j) R_j,

``chi_j`` paired as in eq. (6), so that crack ``j``'s own term leaves its faces traction
free, and ``theta_j`` unpaired: the other cracks' fields load crack ``j``'s faces, and only a
term that itself loads them (a crack under a face load) can cancel that. The regular parts,
``phi_hat += gamma``, ``omega_hat += -gamma_chk + eta``, are carried once, in the first
crack's frame (in any other frame they would span the same functions). All are polynomials
of degree ``K`` in the Vandermonde-with-Arnoldi basis of their frame
(:mod:`holocrack.trefftz_basis`), and the stresses are R-linear in the real and imaginary
parts of their coefficients (:func:`holocrack.potentials.stresses_from_potentials`).

The coefficients solve one weighted linear least-squares problem: the traction misfit on
the outer boundary (Gauss nodes, :func:`holocrack.boundary.boundary_nodes`, as the single
crack's model) and the traction on both faces of every crack, collocated at Gauss nodes in
``x = a cos(t)`` (clustered at the tips), just above and just below the crack line (the
side picked by an imaginary part of ``+-1e-300`` in the crack's frame, which selects the
branch of ``R_j``). With one crack the unpaired terms are left out and the model is the
single crack's (:class:`holocrack.trefftz.TrefftzModel`) with a plain solver.

Edge cracks (:class:`holocrack.edge.EdgeCrack`) join in their tip frame with the one-tip
``R_j = sqrt(z_hat_j)`` of :mod:`holocrack.trefftz_edge` (its faces ``[-a_j, 0]``, both
collocated, clustered at the tip and the mouth), and with that model's lightning poles at
the mouth (:func:`holocrack.trefftz_edge.mouth_poles`) in two more terms of their frame,
``chi_pole_j`` (paired as ``chi_j``, times ``R_j``) and ``gamma_pole_j`` (paired as
``gamma``); the outer boundary's nodes are then split and graded at every mouth
(:func:`holocrack.trefftz_edge.edge_nodes`).

A tip near another crack's faces gives that crack poles on the second sheet of its ``R_j``,
unpaired terms ``near_phi_j`` and ``near_omega_j``, and denser face nodes
(:mod:`holocrack.trefftz_near`).

Image cracks. A tip near a side of the plate leaves the fields a singularity just outside
that side: the side is straight and (for the crack's own field) traction free, so the fields
continue across it to the crack's mirror image. Paired terms need holomorphy in the plate
*and* in its mirror image across the crack line, which for an oblique crack covers part of
the plate: the image's singularity then falls inside that domain and polynomials do not
converge (measured: 35 of 150 random edge cracks unconverged with the one-tip model, the
misfit on the side beside the tip). So each crack whose tip lies within
``image_gap`` ``L`` of a side (:data:`IMAGE_GAP`; an edge crack's own mouth side too, where a
shallow oblique crack runs near it) gains its reflection across that side (:func:`images`),
an internal crack outside the plate (across its own side, meeting it at the mouth) with
``chi`` and ``theta`` of its own (``R`` of the image segment, degree :data:`IMAGE_DEGREE`:
on 12 such random edge cracks F is the same at degree 4 as at 64) and no faces to collocate; a
configuration with an image carries every unpaired term, and its real cracks' faces are
collocated as above. On the random edge crack of the count's grid whose fit stalled (tip
``0.2 L`` from the right side) F against the FE falls from 2e-2 to 7e-7.

Accuracy: the strains at the points at degree ``K`` against ``K - 4``, as eq. (13)'s fitness
(``change``, converged when at most ``tol``). SIFs: ``K_I - i K_II = 2 sqrt(pi a) chi_j(+-a)``
at crack ``j``'s tips (``sqrt(2 pi) chi_j(0)`` at an edge crack's one tip), as the single
crack's models read them (near crack ``j``'s tips only
``chi_j R_j`` is singular in ``phi``, with the near-tip poles' share, and the fit drives
``theta_j(+-a)`` to zero with the face tractions). Only strains and SIFs are given:
displacements (the rigid motion of several cracks' faces) are refused by name.

Cost. A fit is one dense least-squares solve (about 40 % of its time) and the columns of
every term at the boundary's and faces' nodes. Each frame's functions and roots are
evaluated once for all its terms; frames (their Arnoldi bases) and column blocks are kept,
read-only, under the crack, the degree and the points they are of (the least recently used
dropped beyond :data:`CACHE_BYTES`): the searches' finite differences move one crack at a
time, so the other cracks' frames and blocks recur. Bitwise the same fits; a least-squares refinement of
two cracks about 22 % faster, a mixed fit of :mod:`holocrack.several_edge` 19 %.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from .boundary import boundary_nodes, gauss_legendre
from .cracks import check_cracks, ends
from .edge import EdgeCrack
from .potentials import rice, stresses_from_potentials
from .problem import Crack, Problem, strain_from_stress
from .responses import Responses, check_outputs
from .trefftz_basis import arnoldi, basis_at, derivative_matrix
from .trefftz_edge import N_POLES, POLE_SIGMA, edge_nodes, mouth_poles, root
from .trefftz_near import NEAR_GAP, NEAR_NODES, chi_at_tips, near_basis, near_columns, near_poles

__all__ = ["DEGREE", "IMAGE_GAP", "SIDE", "CracksFit", "CracksTrefftz", "images"]

#: Default polynomial degree of every term.
DEGREE = 28
#: Tolerance on the change of the strains from degree ``K - 4`` to ``K`` (eq. (13)).
TOL = 1e-6
#: The imaginary part (crack frame) that puts a face node on the upper or lower side.
SIDE = 1e-300
#: A tip this near a side (times L) gives its crack an image across it (module notes).
IMAGE_GAP = 0.3
#: The degree of an image crack's terms (at most the model's).
IMAGE_DEGREE = 8
#: The most bytes of frames and column blocks kept for reuse (module notes; a block at the
#: default degree is 0.2-1 MB, at a caller's many points more: one over an eighth of this
#: is not kept).
CACHE_BYTES = 64 * 2**20
#: The terms of a configuration (module notes): whether each is singular on its crack (times
#: ``R_j``), and how its ``omega_hat`` pairs with its ``phi_hat`` (``None``: unpaired); the
#: near-tip poles' ``near_phi`` and ``near_omega`` are :mod:`holocrack.trefftz_near`'s.
TERMS = {"chi": (True, "chi"), "theta": (True, None), "gamma": (False, "gamma"),
         "eta": (False, None), "chi_pole": (True, "chi"), "gamma_pole": (False, "gamma")}


@dataclass
class _Frame:
    """A crack's frame (``z_hat = rot (z - zc)``: an internal crack's centre, an edge crack's
    tip), its ``a`` (half length; an edge crack's depth), the Arnoldi basis of its
    polynomials (degree ``K``) and an edge crack's mouth ``poles`` (frame points)."""

    crack: Crack | EdgeCrack
    rot: np.complex128
    zc: np.complex128
    a: float
    H: np.ndarray
    D: np.ndarray
    q0: float
    poles: np.ndarray
    key: tuple

    @property
    def edge(self) -> bool:
        return isinstance(self.crack, EdgeCrack)

    def local(self, z: np.ndarray) -> np.ndarray:
        return self.rot * (z - self.zc)

    def roots(self, zh: np.ndarray):
        """``R_j, R_j', R_j''`` at frame points ``zh``."""
        return root(zh) if self.edge else rice(zh, self.a, np)


def _nbytes(value) -> int:
    return value.nbytes if isinstance(value, np.ndarray) else value.H.nbytes + value.D.nbytes


class _Kept:
    """Values kept read-only under their keys, the least recently used dropped first, at
    most ``limit`` bytes in all (module notes); safe across threads."""

    def __init__(self, limit: int) -> None:
        self.limit, self.size, self.values, self.lock = limit, 0, OrderedDict(), threading.Lock()

    def get(self, key: tuple, compute):
        """The value kept under ``key``, else ``compute()`` (kept if it is small enough)."""
        with self.lock:
            hit = self.values.get(key)
            if hit is not None:
                self.values.move_to_end(key)
                return hit[0]
        value = compute()
        n = _nbytes(value)
        if n > self.limit // 8:
            return value
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
        with self.lock:
            if key not in self.values:
                self.values[key] = (value, n)
                self.size += n
            while self.size > self.limit:
                self.size -= self.values.popitem(last=False)[1][1]
        return value

    def clear(self) -> None:
        with self.lock:
            self.values.clear()
            self.size = 0


_KEPT = _Kept(CACHE_BYTES)


def _frame(c: Crack | EdgeCrack, zb: np.ndarray, w: np.ndarray, K: int, n_poles: int, key: tuple) -> _Frame:
    """Crack ``c``'s frame on boundary nodes ``zb`` with weights ``w`` at degree ``K``, its
    arrays read-only, under ``key`` (what it is of: the crack, ``K``, ``n_poles``, the nodes)."""
    rot = np.complex128(np.exp(-1j * c.alpha))
    zc = np.complex128(c.tip if isinstance(c, EdgeCrack) else c.z_c)
    _, H, q0 = arnoldi(rot * (zb[None, :] - zc), w, K)
    poles = mouth_poles(c, n_poles) if isinstance(c, EdgeCrack) else np.zeros(0, complex)
    f = _Frame(c, rot, zc, float(c.a), H, derivative_matrix(H), q0, poles, key)
    for a in (f.H, f.D, f.poles):
        a.flags.writeable = False
    return f


def _frames(cracks: Sequence[Crack | EdgeCrack], zb: np.ndarray, w: np.ndarray, K: int,
            n_poles: int) -> list[_Frame]:  # fmt: skip
    nodes = (zb.tobytes(), w.tobytes(), K, n_poles)
    keys = [(type(c).__name__, c.as_array().tobytes(), *nodes) for c in cracks]
    return [_KEPT.get(("frame", *k), lambda c=c, k=k: _frame(c, zb, w, K, n_poles, k))
            for c, k in zip(cracks, keys, strict=True)]  # fmt: skip


def images(cracks: Sequence[Crack | EdgeCrack], L: float, gap: float = IMAGE_GAP) -> list[Crack]:
    """The image cracks of ``cracks`` on the plate ``[-L, L]^2`` (module notes): each
    crack's reflection (a :class:`~holocrack.problem.Crack`, its ends in the crack's order)
    across every side within ``gap L`` of one of its tips (an edge crack's own side too: its
    image then meets it at the mouth)."""
    sides = {"right": lambda z: 2.0 * L - z.conjugate(), "left": lambda z: -2.0 * L - z.conjugate(),
             "top": lambda z: z.conjugate() + 2j * L, "bottom": lambda z: z.conjugate() - 2j * L}
    out = []
    for c in cracks:
        tips = [c.tip] if isinstance(c, EdgeCrack) else [c.tip_plus, c.tip_minus]
        gaps = {"right": L - max(t.real for t in tips), "left": L + min(t.real for t in tips),
                "top": L - max(t.imag for t in tips), "bottom": L + min(t.imag for t in tips)}
        out += [Crack(*map(mirror, ends(c))) for side, mirror in sides.items() if gaps[side] < gap * L]
    return out


def _terms(frames: Sequence[_Frame], near: dict[int, np.ndarray]) -> list[tuple[str, int]]:
    """``(term, crack)`` of a configuration (its images last) with ``near`` poles
    (:func:`holocrack.trefftz_near.near_poles`), in column order (module notes)."""
    n = len(frames)
    singular = [("chi", j) for j in range(n)] + ([("theta", j) for j in range(n)] if n > 1 else [])
    poles = [(t, j) for j, f in enumerate(frames) if f.poles.size for t in ("chi_pole", "gamma_pole")]
    tips = [(t, j) for j in near for t in ("near_phi", "near_omega")]
    return singular + poles + tips + [("gamma", 0)] + ([("eta", 0)] if n > 1 else [])


#: Columns (index in a term's ``2 (K + 1)``: ``2k`` real, ``2k + 1`` imaginary part of the
#: degree-``k`` coefficient) that only add a rigid motion (zero stress).
NULL = {"gamma": (0, 1, 3), "eta": (0, 1)}


def _basis(term: str, f: _Frame, zh: np.ndarray) -> tuple[np.ndarray, ...]:
    """A term's functions at frame points ``zh`` (P,): ``g, g', g''`` and the double
    conjugates ``g_chk, g_chk'``, each (J, P): the frame's polynomials, or its poles'
    ``1 / (z - p)``."""
    if term.endswith("_pole"):
        u = 1.0 / (zh[None, :] - f.poles[:, None])
        uc = 1.0 / (zh[None, :] - f.poles.conj()[:, None])
        return u, -u * u, 2.0 * u * u * u, uc, -uc * uc
    q, dq, ddq = (b[0] for b in basis_at(zh[None, :], f.H, f.D, f.q0, 2))
    qc, dqc = (b[0] for b in basis_at(zh[None, :], f.H.conj(), f.D.conj(), f.q0, 1))
    return q, dq, ddq, qc, dqc


def _stress_columns(term: str, f: _Frame, z: np.ndarray, zh: np.ndarray, basis: tuple,
                    roots: tuple | None) -> np.ndarray:  # fmt: skip
    """Stresses ``(sxx, syy, sxy)`` (3, 2 J, P) at global points ``z`` (P,) (frame points
    ``zh``) of each real unknown of ``term`` in frame ``f``: the real then imaginary part of
    the coefficient of each of its ``J`` functions ``basis`` (:func:`_basis`) in turn;
    ``roots``: ``R, R', R''`` at ``zh`` (:meth:`_Frame.roots`) for a singular term."""
    q, dq, ddq, qc, dqc = basis
    singular, pairing = TERMS[term]
    if singular:  # the function times R
        R, dR, ddR = roots
        d1, d2, c1 = dq * R + q * dR, ddq * R + 2.0 * dq * dR + q * ddR, dqc * R + qc * dR
    else:
        d1, d2, c1 = dq, ddq, dqc
    zero = np.zeros_like(d1)
    if pairing == "chi":  # phi_hat = c f R, omega_hat = conj(c) f_chk R
        variants = ((d1, d2, c1), (1j * d1, 1j * d2, -1j * c1))
    elif pairing == "gamma":  # phi_hat = d g, omega_hat = -conj(d) g_chk
        variants = ((d1, d2, -c1), (1j * d1, 1j * d2, 1j * c1))
    else:  # theta, eta: omega_hat = t f (R)
        variants = ((zero, zero, d1), (zero, zero, 1j * d1))
    cols = [np.stack(stresses_from_potentials(z, zh, f.rot, f.zc, *v)) for v in variants]
    return np.stack(cols, axis=-2).reshape(3, 2 * q.shape[0], z.size)


def _columns(frames: list[_Frame], z: np.ndarray, own: dict[int, np.ndarray] | None = None,
             near: dict[int, np.ndarray] | None = None):  # fmt: skip
    """Stresses (3, n_unknowns, P) at global points ``z`` of every kept unknown
    (:func:`_terms` with the ``near`` poles, less :data:`NULL`); ``own[j]``: crack ``j``'s
    frame points of ``z`` (its face nodes, with their side) instead of ``rot_j (z -
    z_c,j)``. A frame's functions and roots are evaluated once for all its terms."""
    blocks, points, bases, roots, near = [], {}, {}, {}, near or {}
    for term, j in _terms(frames, near):
        f = frames[j]
        if j not in points:
            points[j] = own[j] if own and j in own else f.local(z)
        zh, kind = points[j], "near" if term.startswith("near_") else term.endswith("_pole")
        tail = (near[j].tobytes(),) if kind == "near" else ()

        def block(term=term, f=f, j=j, zh=zh, kind=kind) -> np.ndarray:
            if kind == "near":  # one near basis for both of its terms
                if (j, kind) not in bases:
                    bases[j, kind] = near_basis(zh, f.a, f.edge, near[j])
                return near_columns(term, f.rot, f.zc, bases[j, kind], z, zh)
            if (j, kind) not in bases:
                bases[j, kind] = _basis(term, f, zh)
            if TERMS[term][0] and j not in roots:
                roots[j] = f.roots(zh)
            S = _stress_columns(term, f, z, zh, bases[j, kind], roots.get(j))
            return S[:, [i for i in range(S.shape[1]) if i not in NULL.get(term, ())]]

        blocks.append(_KEPT.get(("block", term, f.key, z.tobytes(), zh.tobytes(), *tail), block))
    return np.concatenate(blocks, axis=1)


def _traction_rows(S: np.ndarray, nx, ny, sw) -> np.ndarray:
    """Rows ``t_x`` then ``t_y`` (2P, n) of stress columns ``S`` (3, n, P) on normals ``nx,
    ny``, times ``sqrt(w)``."""
    sxx, syy, sxy = S
    tx = (sxx * nx + sxy * ny) * sw
    ty = (sxy * nx + syy * ny) * sw
    return np.concatenate([tx.T, ty.T], axis=0)


def _face_nodes(f: _Frame, n: int):
    """Crack ``f``'s face nodes: frame points on both sides (2n,), their global points,
    the faces' normal and ``sqrt`` of the arc-length weights. Gauss nodes in ``t``, ``x =
    a cos(t)`` on an internal crack (clustered at both tips), ``x = -a (1 + cos(t)) / 2``
    on an edge crack (at the tip and the mouth)."""
    t, wt = gauss_legendre(n)
    t = (t + 1.0) * np.pi / 2.0
    if f.edge:
        x, w = -f.a * (1.0 + np.cos(t)) / 2.0, wt * np.pi / 4.0 * f.a * np.sin(t)
    else:
        x, w = f.a * np.cos(t), wt * np.pi / 2.0 * f.a * np.sin(t)
    zh = np.concatenate([x + 1j * SIDE, x - 1j * SIDE])
    z = f.zc + np.concatenate([x, x]) / f.rot
    normal = 1j / f.rot  # i exp(i alpha): the same line for both faces (a zero target)
    return zh, z, normal, np.sqrt(np.concatenate([w, w]))


def _length(f: _Frame) -> float:
    """The length of crack ``f``'s segment."""
    return f.a if f.edge else 2.0 * f.a


@dataclass
class CracksFit:
    """A configuration's fitted coefficients at degree ``K``: ``x`` the real unknowns (the
    columns of :func:`_columns`; ``frames`` the cracks' then their images'), ``residual``
    the relative misfit of the boundary and face tractions (``sqrt`` of the weighted squared
    misfit over the boundary's and faces' length, over ``|T|``), ``face_residual`` the
    faces' part alone: dominated by the nodes nearest the tips, where what is left of
    ``theta_j(+-a)`` meets ``1 / sqrt(a - x)`` (measured: 1e-3 on the overlapping pair
    ``near_pair`` at degrees 28 and 36, whose strains match the FE to F = 2e-10); ``near``
    the near-tip poles (:func:`holocrack.trefftz_near.near_poles`)."""

    cracks: tuple[Crack | EdgeCrack, ...]
    frames: list[_Frame]
    K: int
    x: np.ndarray
    residual: float
    face_residual: float
    near: dict[int, np.ndarray]
    change: float = math.inf
    converged: bool = False

    def stresses(self, z: np.ndarray) -> np.ndarray:
        """``(sxx, syy, sxy)`` (3, P) at global points ``z`` (P,), off every crack."""
        return np.einsum("snp,n->sp", _columns(self.frames, z, near=self.near), self.x)

    def strains(self, z: np.ndarray, problem: Problem) -> np.ndarray:
        """Strains (P, 3) ``eps_xx, eps_yy, gamma_xy`` at global points ``z``."""
        return np.stack(strain_from_stress(problem.plate, *self.stresses(z)), axis=-1)

    def coefficients(self, term: str, j: int) -> np.ndarray:
        """The complex coefficients (J,) of ``term`` (:data:`TERMS`) of crack ``j``: of its
        ``K + 1`` polynomials, or of its poles (near-tip poles too)."""
        start = 0
        for t, k in _terms(self.frames, self.near):
            null = NULL.get(t, ())
            if t.startswith("near_"):
                J = self.near[k].size
            else:
                J = self.frames[k].poles.size if t.endswith("_pole") else self.frames[k].H.shape[-2]
            size = 2 * J - len(null)
            if (t, k) == (term, j):
                full = np.zeros(2 * J)
                full[[i for i in range(full.size) if i not in null]] = self.x[start:start + size]
                return full[0::2] + 1j * full[1::2]
            start += size
        raise ValueError(f"no term {term!r} of crack {j} in a configuration of {len(self.frames)}")

    def sif(self) -> np.ndarray:
        """``(K_I, K_II)`` (n, 2, 2) at each crack's ``tip_plus`` and ``tip_minus``, each in
        its tip's frame: ``K_I - i K_II = 2 sqrt(pi a) chi_j(+-a)`` (as the single crack's
        model: near crack ``j``'s tips only its ``chi_j R_j`` and its near-tip poles are
        singular in ``phi``, :func:`holocrack.trefftz_near.chi_at_tips`); an edge crack's at
        its tip, ``sqrt(2 pi) chi_j(0)``, then NaN (its mouth)."""
        out = np.full((len(self.cracks), 2, 2), np.nan)
        for j, f in enumerate(self.frames[: len(self.cracks)]):
            at = np.array([0.0 if f.edge else f.a, -f.a], dtype=complex)
            chi = self.coefficients("chi", j) @ _basis("chi", f, at)[0]
            if f.edge:
                chi = chi[:1] + (self.coefficients("chi_pole", j) @ _basis("chi_pole", f, at[:1])[0]
                                 if f.poles.size else 0.0)  # fmt: skip
            if j in self.near:
                chi = chi + chi_at_tips(self.coefficients("near_phi", j), self.near[j], f.a, f.edge)
            k = math.sqrt(2.0 * math.pi) * chi if f.edge else 2.0 * math.sqrt(math.pi * f.a) * chi
            out[j, : k.size] = np.stack([k.real, -k.imag], axis=-1)
        return out


class CracksTrefftz:
    """The Trefftz model of a :class:`~holocrack.problem.Problem`'s plate with several cracks
    (module notes).

    Parameters
    ----------
    problem : plate and sensors (the evaluation points by default); the paper's loads
        (traction on the top and bottom edges).
    degree : polynomial degree ``K`` of every term (at least 6, default :data:`DEGREE`),
        checked against ``K - 4``.
    tol : tolerance of that check (default 1e-6).
    n_poles : lightning poles at each edge crack's mouth (default
        :data:`holocrack.trefftz_edge.N_POLES`; fewer make a cheaper, coarser model).
    image_gap : a tip this near a side (times L) gives its crack an image across it
        (:func:`images`; default :data:`IMAGE_GAP`, 0: none).
    near_gap : a tip this near another crack (times L) gives that crack near-tip poles
        (:mod:`holocrack.trefftz_near`; default its ``NEAR_GAP``, 0: none).
    """

    def __init__(self, problem: Problem, *, degree: int = DEGREE, tol: float = TOL, n_poles: int = N_POLES,
                 image_gap: float = IMAGE_GAP, near_gap: float = NEAR_GAP) -> None:  # fmt: skip
        problem.plate.check_paper("the several-crack Trefftz model")
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 6 <= degree <= 64:
            raise ValueError(f"degree must be an integer in [6, 64], got {degree!r}")
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be a positive number, got {tol!r}")
        if isinstance(n_poles, bool) or not isinstance(n_poles, (int, np.integer)) or n_poles < 0:
            raise ValueError(f"n_poles must be a non-negative integer, got {n_poles!r}")
        for name, gap in (("image_gap", image_gap), ("near_gap", near_gap)):
            if isinstance(gap, bool) or not isinstance(gap, (int, float)) or not 0 <= gap <= 1:
                raise ValueError(f"{name} must be a number in [0, 1] (times L), got {gap!r}")
        self.problem, self.degree, self.tol, self.n_poles = problem, int(degree), float(tol), int(n_poles)
        self.image_gap, self.near_gap = float(image_gap), float(near_gap)

    def fit_at(self, cracks: Sequence[Crack | EdgeCrack], K: int) -> CracksFit:
        """The least-squares fit (module notes) of configuration ``cracks`` at degree ``K``."""
        plate = self.problem.plate
        edges = [c for c in cracks if isinstance(c, EdgeCrack)]
        zb, nx, ny, w, tx, ty = (edge_nodes(plate.L, edges, K + 16, plate.traction, self.n_poles, POLE_SIGMA)
                                 if edges else boundary_nodes(plate.L, K + 16, plate.traction))  # fmt: skip
        virtual = images(cracks, plate.L, self.image_gap) if self.image_gap else []
        real = _frames(cracks, zb, w, K, self.n_poles)
        frames = real + _frames(virtual, zb, w, min(K, IMAGE_DEGREE), 0)
        near = near_poles(cracks, plate.L, self.near_gap) if self.near_gap else {}
        sw = np.sqrt(w)
        rows = [_traction_rows(_columns(frames, zb, near=near), nx, ny, sw)]
        rhs = [np.concatenate([tx * sw, ty * sw])]
        for j, f in enumerate(real):
            zh, z, normal, fw = _face_nodes(f, 2 * K * (NEAR_NODES if j in near else 1))
            S = _columns(frames, z, own={j: zh}, near=near)
            rows.append(_traction_rows(S, normal.real, normal.imag, fw))
            rhs.append(np.zeros(2 * z.size))
        A, b = np.concatenate(rows), np.concatenate(rhs)
        scale = np.linalg.norm(A, axis=0)
        scale[scale == 0.0] = 1.0
        y, *_ = np.linalg.lstsq(A / scale, b, rcond=1e-14)
        x = y / scale
        r = A @ x - b
        n_b, faces = rhs[0].size, sum(2.0 * _length(f) for f in real)  # both faces of each crack
        rel = math.sqrt(float(r @ r) / (float(np.sum(w)) + faces)) / abs(plate.traction)
        face = math.sqrt(float(r[n_b:] @ r[n_b:]) / faces) / abs(plate.traction)
        return CracksFit(tuple(cracks), frames, K, x, rel, face, near)

    def fit(self, cracks: Sequence[Crack | EdgeCrack], points: np.ndarray) -> tuple[CracksFit, np.ndarray]:
        """The fit of ``cracks`` at the model's degree, its change from ``K - 4`` at
        ``points`` (and whether it converged), and the strains there (P, 3)."""
        check_cracks(self.problem, cracks)
        for k, c in enumerate(cracks):
            self.problem.check_off_crack(c, points, f"cracks[{k}]")
        low = self.fit_at(cracks, self.degree - 4)
        fit = self.fit_at(cracks, self.degree)
        eps, eps_low = fit.strains(points, self.problem), low.strains(points, self.problem)
        fit.change = float(np.sum((eps - eps_low) ** 2) / max(np.sum(eps**2), np.finfo(float).tiny))
        fit.converged = fit.change <= self.tol
        return fit, eps

    def evaluate(self, configurations: Sequence[Sequence[Crack | EdgeCrack]], *,
                 points: np.ndarray | None = None,
                 outputs: Collection[str] | None = None) -> Responses:  # fmt: skip
        """Strains (N, P, 3) at ``points`` (default the sensors) and SIFs (N, n, 2, 2) of
        ``N`` configurations of ``n`` cracks each; ``loss`` the squared relative traction
        misfit times ``T^2``, ``converged`` the degree check, ``states`` the fits.
        ``outputs`` (default both): asking for displacements is an error (module notes)."""
        t0, c0 = time.perf_counter(), time.process_time()
        asked = check_outputs(("strains", "sif") if outputs is None else outputs)
        if "displacements" in asked:
            raise ValueError("the Trefftz model of several cracks gives strains and SIFs, not "
                             "displacements: ask for outputs=('strains', 'sif')")
        configurations = [list(c) for c in configurations]
        if not configurations or len({len(c) for c in configurations}) != 1:
            raise ValueError("evaluate needs at least one configuration, all of the same number of cracks")
        z = self.problem.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        fits, strains = zip(*(self.fit(c, z) for c in configurations))
        return Responses(
            strains=np.stack(strains) if "strains" in asked else None, displacements=None,
            sif=np.stack([f.sif() for f in fits]) if "sif" in asked else None,
            loss=np.array([(f.residual * self.problem.plate.traction) ** 2 for f in fits]),
            states=list(fits), wall_seconds=time.perf_counter() - t0,
            cpu_seconds=time.process_time() - c0, converged=np.array([f.converged for f in fits]),
        )  # fmt: skip
