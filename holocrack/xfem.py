"""Our own XFEM on a fixed regular mesh: the model response of the GA-XFEM baseline.

Paper, sections "XFEM-based genetic optimization" and "Efficiency comparison": every
candidate crack is evaluated by XFEM on one regular mesh of element size ``h = 0.06 L``
whose geometry never changes; only the crack's enrichment does.

Discretisation
--------------
* ``n x n`` bilinear quadrilaterals (Q4) over ``[-L, L]^2``, ``n = round(2 / mesh_size)``, so
  ``h = 2L / n`` is the nearest size to ``mesh_size * L`` that tiles the plate.
* Shifted enrichment ``N_I(x) (F(x) - F(x_I))``: nodal values stay the standard dofs, and
  ``F`` vanishes in every element where it is constant.
* Heaviside ``H = sign(y_hat)`` at the nodes whose support the crack splits, unless the
  smaller side holds less than ``area_tol`` of the support (the usual rule, Moes et al. 1999,
  which also handles a crack along a mesh line: the nodes on the line are enriched, those whose
  support only touches the crack are not).
* Williams' near-tip basis at the nodes of the elements that contain a tip (and, with
  ``tip_radius > 0``, at all nodes within that radius: geometric enrichment). Written with
  ``W(z_hat) = sqrt(z_hat - a) sqrt(z_hat + a) / sqrt(2a)`` (the Rice factor of eq. (6),
  principal branches): near ``z+`` it is ``sqrt(r) exp(i theta / 2)`` times a smooth factor, near
  ``z-`` the same up to a sign, and its only cut is the crack itself. The basis is
  ``Re W, Im W, Re W sin(theta), Im W sin(theta)`` with ``sin(theta) = y_hat / r`` of the
  enriching tip -- the span of ``sqrt(r) {sin, cos}(theta/2) {1, sin(theta)}`` -- and, unlike
  per-tip polar angles, it has no spurious cut behind the other tip, so cracks of one or two
  elements (both tips' supports overlapping) are exact in kind.
* Sub-triangulation quadrature: cut and tip elements are clipped by the crack line (and, in
  tip elements, by the crack's bisector ``x_hat = 0`` so that each piece sees one tip), each
  convex piece is fanned from its tip (or its centroid) and every triangle gets a collapsed
  (Duffy) Gauss rule whose collapsed vertex is the fan apex, which removes the ``1/r``
  singularity of the tip integrands. Blending elements get a tensor Gauss rule.

Solution
--------
The standard stiffness ``K0`` of the fixed mesh is assembled once; per crack only the
enriched rows and columns (standard-enriched and enriched-enriched blocks; the crack has zero
measure, so the standard-standard block is ``K0`` exactly) are integrated, and the augmented
symmetric system is solved by a sparse direct LU. The load (traction ``(0, +-T)`` on
``y = +-L``, free sides and crack faces) is self-equilibrated: three standard dofs are pinned
(no reactions arise), then the rigid-body motion with zero mean nodal translation and
rotation is removed from the displacements. Strains do not depend on that choice.

Stress intensity factors come from the domain interaction integral (Yau et al. 1980) with
Williams' auxiliary fields over a ring of elements ``j_radius * h`` around each tip, in the
tip's frame (``x_1`` ahead of the tip). They need the crack to be longer than about
``(j_radius + 2) h`` (the domain of one tip must not hold the other).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Collection, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .fracture import interaction_density, sif_from_interaction
from .problem import Crack, Problem
from .responses import Responses, check_outputs

__all__ = ["XFEMModel", "XFEMSolution"]

#: enrichment functions, in slot order: Heaviside, then the near-tip basis
N_FUN = 7  # H, Re W, Im W, Re W s+, Im W s+, Re W s-, Im W s-
TIP_FUNS = ((1, 2, 3, 4), (1, 2, 5, 6))  # functions of the nodes enriched by tip + / tip -
GEOM_TOL = 1e-9  # geometric tolerance, in units of h
#: Largest element size (units of L): at least 8 elements per side of the plate.
MAX_MESH_SIZE = 0.25
#: Memory of a solve ~ BYTES_PER_DOF * N * log2(N) for N dofs (measured: 0.02L 48 MB, 0.01L 231 MB).
BYTES_PER_DOF = 190.0


def memory_estimate(mesh_size: float) -> float:
    """Bytes the sparse factorisation of one XFEM solve needs at ``mesh_size`` (units of L)."""
    n = max(2, round(2.0 / mesh_size))
    dofs = 2 * (n + 1) ** 2
    return BYTES_PER_DOF * dofs * math.log2(dofs)


def _available_memory() -> float:
    """Bytes of memory available to this process now."""
    import psutil

    return float(psutil.virtual_memory().available)


@functools.cache
def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on ``[0, 1]``."""
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1.0) / 2.0, w / 2.0


@functools.cache
def _collapsed_rule(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collapsed (Duffy) ``n x n`` rule on a triangle: ``(u, v, weight)`` with Jacobian ``u``."""
    x, w = _gauss01(n)
    u, v = np.meshgrid(x, x, indexing="ij")
    return u.ravel(), v.ravel(), (np.outer(w, w) * u).ravel()


def _triangle_points(tri: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature on triangles ``tri`` (T, 3, 2), collapsed at vertex 0 (the fan apex).

    ``x = A (1 - u) + u ((1 - v) B + v C)``; the weight is ``2 |ABC| u w_u w_v``, so an
    integrand ``~ 1/r`` at ``A`` becomes smooth. Returns points (T*n*n, 2), weights (T*n*n,).
    """
    u, v, wr = _collapsed_rule(n)
    A, B, C = tri[:, 0, None, :], tri[:, 1, None, :], tri[:, 2, None, :]
    U, V = u[None, :, None], v[None, :, None]
    pts = A * (1.0 - U) + U * ((1.0 - V) * B + V * C)
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return pts.reshape(-1, 2), (cross[:, None] * wr[None, :]).ravel()


def _shape(xi: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Q4 shape functions (P, 4) and their ``(d/dxi, d/deta)`` (P, 4, 2); nodes CCW from (-1,-1)."""
    xm, xp, em, ep = 1.0 - xi, 1.0 + xi, 1.0 - eta, 1.0 + eta
    N = 0.25 * np.stack([xm * em, xp * em, xp * ep, xm * ep], axis=-1)
    dxi = 0.25 * np.stack([-em, em, ep, -ep], axis=-1)
    deta = 0.25 * np.stack([-xm, -xp, xp, xm], axis=-1)
    return N, np.stack([dxi, deta], axis=-1)


def _bmat(g: np.ndarray) -> np.ndarray:
    """Strain-displacement matrices (P, 3, 2m) from shape gradients (P, m, 2); engineering shear."""
    P, m, _ = g.shape
    B = np.zeros((P, 3, 2 * m))
    B[:, 0, 0::2] = g[..., 0]
    B[:, 1, 1::2] = g[..., 1]
    B[:, 2, 0::2] = g[..., 1]
    B[:, 2, 1::2] = g[..., 0]
    return B


def _clip(poly: list[tuple[float, float]], f: list[float]) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of convex ``poly`` where the linear function ``f >= 0``."""
    out = []
    k = len(poly)
    for i in range(k):
        p, q, fp, fq = poly[i], poly[(i + 1) % k], f[i], f[(i + 1) % k]
        if fp >= 0.0:
            out.append(p)
        if (fp > 0.0 and fq < 0.0) or (fp < 0.0 and fq > 0.0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _area(poly: list[tuple[float, float]]) -> float:
    """Signed area of a polygon (positive counter-clockwise)."""
    s = 0.0
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        s += x0 * y1 - x1 * y0
    return 0.5 * s


class _Geometry:
    """One crack on the fixed mesh: element classification, enrichment, quadrature pieces."""

    def __init__(self, model: XFEMModel, crack: Crack):
        self.model, self.crack = model, crack
        n, h, L = model.n, model.h, model.plate.L
        self.a, self.zc = crack.a, crack.z_c
        self.cos, self.sin = math.cos(crack.alpha), math.sin(crack.alpha)
        self.tips = (crack.tip_plus, crack.tip_minus)
        tol = GEOM_TOL * h
        # the region of elements that may be touched: crack box plus enrichment and J margins
        margin = 2 + math.ceil(max(model.tip_radius, model.j_radius * h) / h)
        xs = (crack.tip_plus.real, crack.tip_minus.real)
        ys = (crack.tip_plus.imag, crack.tip_minus.imag)
        i0 = max(0, math.floor((min(xs) + L) / h) - margin)
        i1 = min(n - 1, math.floor((max(xs) + L) / h) + margin)
        j0 = max(0, math.floor((min(ys) + L) / h) - margin)
        j1 = min(n - 1, math.floor((max(ys) + L) / h) + margin)
        jj, ii = np.meshgrid(np.arange(j0, j1 + 1), np.arange(i0, i1 + 1), indexing="ij")
        self.elems = (jj * n + ii).ravel()
        ex0, ey0 = -L + ii.ravel() * h, -L + jj.ravel() * h
        ex1, ey1 = ex0 + h, ey0 + h
        # Liang-Barsky clipping of the segment z- -> z+ by each element box
        p0, d = crack.tip_minus, crack.tip_plus - crack.tip_minus
        t0, t1 = np.zeros(ex0.size), np.ones(ex0.size)
        for p, q in (
            (-d.real, p0.real - ex0),
            (d.real, ex1 - p0.real),
            (-d.imag, p0.imag - ey0),
            (d.imag, ey1 - p0.imag),
        ):
            if p == 0.0:
                t1 = np.where(q < 0.0, -1.0, t1)
                continue
            t = q / p
            if p < 0.0:
                t0 = np.maximum(t0, t)
            else:
                t1 = np.minimum(t1, t)
        tm = (t0 + t1) / 2.0
        mx, my = p0.real + tm * d.real, p0.imag + tm * d.imag
        inner = np.minimum.reduce([mx - ex0, ex1 - mx, my - ey0, ey1 - my])
        touched = (t1 - t0) * abs(d) > tol  # the crack runs through or along the element
        split = touched & (inner > tol)  # ... through its interior

        def in_box(z: complex) -> np.ndarray:
            return (
                (z.real >= ex0 - tol) & (z.real <= ex1 + tol)
                & (z.imag >= ey0 - tol) & (z.imag <= ey1 + tol)
            )

        tip_elem = [in_box(z) for z in self.tips]
        self.special = split | tip_elem[0] | tip_elem[1]
        conn = model.conn
        # tip nodes: nodes of tip elements, plus those within tip_radius (geometric enrichment)
        nodes_r = np.unique(conn[self.elems])
        tip_nodes = []
        for k, z in enumerate(self.tips):
            s = set(conn[self.elems[tip_elem[k]]].ravel().tolist())
            if model.tip_radius > 0.0:
                dist = np.abs(model.xy[nodes_r] - z)
                s.update(nodes_r[dist <= model.tip_radius].tolist())
            tip_nodes.append(s)
        self.pieces = {int(e): self._pieces(int(e), x, y, bool(tp), bool(tm_))
                       for e, x, y, tp, tm_ in zip(self.elems[self.special], ex0[self.special],
                                                  ey0[self.special], tip_elem[0][self.special],
                                                  tip_elem[1][self.special], strict=True)}
        # Heaviside nodes: split support, no tip in it, both sides above area_tol
        area_plus = np.where(self._local(ex0 + h / 2, ey0 + h / 2)[1] >= 0.0, h * h, 0.0)
        for k in np.nonzero(self.special)[0]:
            area_plus[k] = sum(_area(p) for p, side, _ in self.pieces[int(self.elems[k])]
                               if side > 0)
        all_tip = tip_nodes[0] | tip_nodes[1]
        cand = np.setdiff1d(np.unique(conn[self.elems[touched]]), np.fromiter(all_tip, int))
        ci, cj = cand % (n + 1), cand // (n + 1)
        plus, total = np.zeros(cand.size), np.zeros(cand.size)
        ni = i1 - i0 + 1
        for di in (-1, 0):
            for dj in (-1, 0):
                ei, ej = ci + di, cj + dj
                ok = (ei >= 0) & (ei < n) & (ej >= 0) & (ej < n)
                loc = (ej - j0) * ni + (ei - i0)
                plus += np.where(ok, area_plus[np.where(ok, loc, 0)], 0.0)
                total += np.where(ok, h * h, 0.0)
        frac = np.minimum(plus, total - plus) / total
        h_nodes = cand[frac > model.area_tol]
        # pair table: node -> function -> pair index (2 dofs each), shift values per pair
        pairs = [(int(v), 0) for v in h_nodes]
        for k in range(2):
            pairs += [(v, f) for v in sorted(tip_nodes[k]) for f in TIP_FUNS[k]]
        pairs = sorted(set(pairs))
        self.pair_node = np.array([p[0] for p in pairs], dtype=int)
        self.pair_fun = np.array([p[1] for p in pairs], dtype=int)
        self.table = -np.ones((model.xy.size, N_FUN), dtype=int)
        self.table[self.pair_node, self.pair_fun] = np.arange(len(pairs))
        xh, yh = self._local(model.xy[self.pair_node].real, model.xy[self.pair_node].imag)
        F, _ = self.enrichment(xh, yh + 0.0)  # +0.0: a node on the crack takes the upper face
        self.shift = F[np.arange(len(pairs)), self.pair_fun]
        tip_any = np.zeros(model.xy.size, bool)
        tip_any[list(all_tip)] = True
        self.elem_tip = dict(zip(self.elems.tolist(), tip_any[conn[self.elems]].any(1).tolist(),
                                 strict=True))
        has_enr = (self.table[conn[self.elems]] >= 0).any(axis=(1, 2))
        self.active = self.elems[has_enr]

    @property
    def n_pairs(self) -> int:
        return int(self.pair_node.size)

    def _local(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Crack-frame coordinates ``(x_hat, y_hat)`` (eq. (8))."""
        dx, dy = x - self.zc.real, y - self.zc.imag
        return self.cos * dx + self.sin * dy, -self.sin * dx + self.cos * dy

    def _pieces(self, e: int, x0: float, y0: float, tip_p: bool, tip_m: bool):
        """Convex pieces of special element ``e``: ``(polygon, side, apex)`` list.

        ``side`` is the crack face (+1/-1, 0 when the crack line does not cross the element),
        ``apex`` the tip (complex) the piece is fanned from, or ``None`` (centroid).
        """
        h, tol = self.model.h, GEOM_TOL * self.model.h
        box = [(x0, y0), (x0 + h, y0), (x0 + h, y0 + h), (x0, y0 + h)]
        polys = [(box, 0)]

        def cut(polys, fun, sided):
            out = []
            for poly, side in polys:
                f = [fun(*v) for v in poly]
                f = [0.0 if abs(v) < tol else v for v in f]
                if min(f) < 0.0 < max(f):
                    for sgn in (1.0, -1.0):
                        piece = _clip(poly, [sgn * v for v in f])
                        if _area(piece) > tol * h:
                            out.append((piece, int(sgn) if sided else side))
                else:
                    out.append((poly, side))
            return out

        polys = cut(polys, lambda x, y: self._local(x, y)[1], True)
        if tip_p or tip_m:
            polys = cut(polys, lambda x, y: self._local(x, y)[0], False)
        res = []
        for poly, side in polys:
            apex = None
            for z, is_tip in zip(self.tips, (tip_p, tip_m), strict=True):
                if is_tip and _inside(poly, z, tol):
                    apex = z
                    break
            res.append((poly, side, apex))
        return res

    def enrichment(self, xh: np.ndarray, yh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Enrichment functions (P, 7) and their global gradients (P, 7, 2) at crack-frame points.

        The sign bit of ``y_hat`` picks the face on the crack (``-0.0``: lower face). At a tip
        itself (a node on the tip) the values are the limits (0) and the gradients are set to 0.
        """
        a = self.a
        z = np.empty(xh.shape, complex)
        z.real, z.imag = xh, yh
        rp, rm = np.sqrt(z - a), np.sqrt(z + a)
        c = 1.0 / math.sqrt(2.0 * a)
        W = rp * rm * c
        prod = rp * rm
        dW = z / np.where(prod == 0.0, 1.0, prod) * c * (prod != 0.0)
        gRe = np.stack([dW.real, -dW.imag], -1)
        gIm = np.stack([dW.imag, dW.real], -1)
        F = np.empty(xh.shape + (N_FUN,))
        G = np.zeros(xh.shape + (N_FUN, 2))
        F[..., 0] = np.where(np.signbit(yh), -1.0, 1.0)
        F[..., 1], F[..., 2] = W.real, W.imag
        G[..., 1, :], G[..., 2, :] = gRe, gIm
        for k, xt in ((3, xh - a), (5, xh + a)):
            r = np.hypot(xt, yh)
            r = np.where(r == 0.0, np.inf, r)  # at the tip: s = 0 (W = 0 there anyway)
            s = yh / r
            gs = np.stack([-yh * xt, xt * xt], -1) / r[..., None] ** 3
            F[..., k], F[..., k + 1] = W.real * s, W.imag * s
            G[..., k, :] = gRe * s[..., None] + W.real[..., None] * gs
            G[..., k + 1, :] = gIm * s[..., None] + W.imag[..., None] * gs
        gx = self.cos * G[..., 0] - self.sin * G[..., 1]
        gy = self.sin * G[..., 0] + self.cos * G[..., 1]
        return F, np.stack([gx, gy], -1)

    def quadrature(self, elems: np.ndarray, order_smooth: int | None = None):
        """Quadrature points of ``elems``: ``(element, x, y, weight, side)`` arrays.

        Special elements use their pieces (collapsed rules of order ``tip_order`` at a tip
        apex, ``blend_order`` in tip-enriched elements, 3 otherwise); the others a tensor
        Gauss rule of order ``blend_order`` (tip-enriched) or ``order_smooth`` (default 2).
        """
        m = self.model
        groups: dict[int, tuple[list, list, list]] = {}
        tens: dict[int, list[int]] = {}
        for e in elems.tolist():
            tipped = self.elem_tip.get(e, False)
            if e in self.pieces:
                for poly, side, apex in self.pieces[e]:
                    if apex is None:
                        cx = sum(v[0] for v in poly) / len(poly)
                        cy = sum(v[1] for v in poly) / len(poly)
                        order = m.blend_order if tipped else 3
                    else:
                        cx, cy = apex.real, apex.imag
                        order = m.tip_order
                    tris, sides, es = groups.setdefault(order, ([], [], []))
                    for i in range(len(poly)):
                        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % len(poly)]
                        if (x1 - cx) * (y2 - cy) - (y1 - cy) * (x2 - cx) > GEOM_TOL * m.h**2:
                            tris.append(((cx, cy), (x1, y1), (x2, y2)))
                            sides.append(side)
                            es.append(e)
            else:
                order = m.blend_order if tipped else (order_smooth or 2)
                tens.setdefault(order, []).append(e)
        out = []
        for order, (tris, sides, es) in groups.items():
            pts, w = _triangle_points(np.array(tris, float), order)
            k = order * order
            out.append((np.repeat(es, k), pts[:, 0], pts[:, 1], w, np.repeat(sides, k)))
        for order, es in tens.items():
            x, wg = _gauss01(order)
            es = np.array(es)
            ex0, ey0 = m.origin(es)
            X = ex0[:, None, None] + m.h * x[None, :, None]
            Y = ey0[:, None, None] + m.h * x[None, None, :]
            X, Y = np.broadcast_arrays(X, Y)
            W = np.broadcast_to(m.h**2 * np.outer(wg, wg), X.shape)
            out.append((np.repeat(es, order * order), X.ravel(), Y.ravel(), W.ravel(),
                        np.zeros(X.size, int)))
        if not out:
            e0 = np.zeros(0, int)
            return e0, np.zeros(0), np.zeros(0), np.zeros(0), e0
        cat = [np.concatenate(c) for c in zip(*out, strict=True)]
        order = np.argsort(cat[0], kind="stable")
        return tuple(c[order] for c in cat)

    def shape(self, elem: np.ndarray, x: np.ndarray, y: np.ndarray, side: np.ndarray):
        """Shape functions and gradients, standard and enriched, at points of ``elem``.

        Returns ``N`` (P, 32), ``grad`` (P, 32, 2) and the dof pairs ``pair`` (P, 32): slots
        0-3 are the standard nodes (pair = node), slots ``4 + 7a + k`` node ``a``'s function
        ``k`` (pair index, ``-1`` when not enriched).
        """
        m = self.model
        ex0, ey0 = m.origin(elem)
        xi, eta = 2.0 * (x - ex0) / m.h - 1.0, 2.0 * (y - ey0) / m.h - 1.0
        N, dN = _shape(xi, eta)
        dN = dN * (2.0 / m.h)
        nodes = m.conn[elem]  # (P, 4)
        pair = self.table[nodes]  # (P, 4, 7)
        mask = pair >= 0
        xh, yh = self._local(x, y)
        yh = np.where(side != 0, np.copysign(np.abs(yh), side), yh)
        F, G = self.enrichment(xh, yh)
        dF = F[:, None, :] - np.where(mask, self.shift[np.maximum(pair, 0)], 0.0)
        Ne = N[:, :, None] * dF * mask
        Ge = (dN[:, :, None, :] * dF[..., None] + N[:, :, None, None] * G[:, None, :, :])
        Ge = Ge * mask[..., None]
        P = x.size
        Nall = np.concatenate([N, Ne.reshape(P, -1)], axis=1)
        Gall = np.concatenate([dN, Ge.reshape(P, -1, 2)], axis=1)
        return Nall, Gall, np.concatenate([nodes, pair.reshape(P, -1)], axis=1)


def _strain(du: np.ndarray) -> np.ndarray:
    """Strains ``(eps_xx, eps_yy, gamma_xy)`` (P, 3) from displacement gradients (P, 2, 2)."""
    return np.stack([du[:, 0, 0], du[:, 1, 1], du[:, 0, 1] + du[:, 1, 0]], -1)


def _inside(poly: list[tuple[float, float]], z: complex, tol: float) -> bool:
    """``z`` in the closed convex counter-clockwise polygon, within ``tol``."""
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        ex, ey = x1 - x0, y1 - y0
        if (ex * (z.imag - y0) - ey * (z.real - x0)) < -tol * math.hypot(ex, ey):
            return False
    return True


class XFEMSolution:
    """The XFEM solution of one crack: dofs, fields at points, SIFs."""

    def __init__(self, geo: _Geometry, dofs: np.ndarray):
        self.geo, self.model = geo, geo.model
        m = self.model
        self.dofs = dofs
        # L2 projection of u on rigid motions c + th (-y, x): int u / |plate|, int x x u / J
        V = dofs.reshape(-1, 2)
        mom = np.concatenate([m.moments, geo.moments])  # (pairs, 3): int N, int x N, int y N
        Lp = m.plate.L
        t = mom[:, 0] @ V / (4.0 * Lp * Lp)
        th = (mom[:, 1] @ V[:, 1] - mom[:, 2] @ V[:, 0]) / (8.0 * Lp**4 / 3.0)
        self.rigid = (t, float(th))

    def _dof_values(self, pair: np.ndarray) -> np.ndarray:
        """Dof values (P, 32, 2) of the slots of :meth:`_Geometry.shape` (0 where unused)."""
        m = self.model
        idx = np.where(pair >= 0, pair, 0)
        base = np.concatenate([idx[:, :4], m.n_nodes + idx[:, 4:]], axis=1)  # dof pairs
        vals = self.dofs.reshape(-1, 2)[base]
        return vals * (pair >= 0)[..., None]

    def gradients(self, elem, x, y, side) -> tuple[np.ndarray, np.ndarray]:
        """Displacements (P, 2) without the rigid-body correction and gradients (P, 2, 2)."""
        N, G, pair = self.geo.shape(elem, x, y, side)
        V = self._dof_values(pair)
        u = np.einsum("ps,psi->pi", N, V)
        du = np.einsum("psi,psj->pij", V, G)  # du[p, i, j] = d u_i / d x_j
        return u, du

    def fields(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacements (n, 2) and strains (n, 3) (engineering shear) at complex ``points``.

        Displacements are the XFEM field at the point, rigid motion removed. Strains are
        recovered: the bilinear interpolation of the strains at the centres (the Q4
        superconvergent points) of the 2 x 2 elements around the point, one order more
        accurate away from the crack; where one of those elements is enriched, the XFEM
        strain at the point itself.
        """
        m = self.model
        L, h, n = m.plate.L, m.h, m.n
        z = np.asarray(points, complex).ravel()
        zero = np.zeros(z.size, int)
        u, du = self.gradients(m.locate(z), z.real, z.imag, zero)
        t, w = self.rigid
        u = u - t - w * np.stack([-z.imag, z.real], -1)
        eps = _strain(du)
        s, r = (z.real + L) / h - 0.5, (z.imag + L) / h - 0.5
        i0 = np.clip(np.floor(s).astype(int), 0, n - 2)
        j0 = np.clip(np.floor(r).astype(int), 0, n - 2)
        fs, fr = s - i0, r - j0
        near = np.stack([j0 * n + i0, j0 * n + i0 + 1, (j0 + 1) * n + i0, (j0 + 1) * n + i0 + 1])
        wts = np.stack([(1 - fs) * (1 - fr), fs * (1 - fr), (1 - fs) * fr, fs * fr])
        ok = ~(self.geo.table[m.conn[near]] >= 0).any(axis=(2, 3)).any(axis=0)
        if ok.any():
            e = near[:, ok].ravel()
            ex0, ey0 = m.origin(e)
            _, dc = self.gradients(e, ex0 + h / 2, ey0 + h / 2, np.zeros(e.size, int))
            ec = _strain(dc).reshape(4, -1, 3)
            eps[ok] = np.einsum("kp,kpc->pc", wts[:, ok], ec)
        return u, eps

    def sif(self) -> np.ndarray:
        """``(K_I, K_II)`` at ``(tip_plus, tip_minus)``, shape (2, 2), by the interaction integral.

        The domain form of :mod:`holocrack.fracture` over the elements where the nodal weight
        ``q`` (1 within ``j_radius h`` of the tip, else 0) varies.
        """
        geo, m = self.geo, self.model
        plate = m.plate
        out = np.zeros((2, 2))
        rd = m.j_radius * m.h
        elems = geo.elems
        for t, tip in enumerate(geo.tips):
            qn = (np.abs(m.xy - tip) <= rd).astype(float)
            qe = qn[m.conn[elems]].sum(axis=1)
            ring = elems[(qe > 0) & (qe < 4)]
            e, x, y, w, side = geo.quadrature(ring, order_smooth=4)
            u, du = self.gradients(e, x, y, side)
            ex0, ey0 = m.origin(e)
            _, dN = _shape(2.0 * (x - ex0) / m.h - 1.0, 2.0 * (y - ey0) / m.h - 1.0)
            gq = np.einsum("pa,pai->pi", qn[m.conn[e]], dN) * (2.0 / m.h)
            # tip frame: e1 ahead of the tip, e2 = e1 rotated by +90 deg
            sgn = 1.0 if t == 0 else -1.0
            R = sgn * np.array([[geo.cos, -geo.sin], [geo.sin, geo.cos]])  # columns e1, e2
            duL = np.einsum("ki,pkl,lj->pij", R, du, R)
            sig = m.D @ _strain(duL).T  # (3, P): s11, s22, s12
            gqL = gq @ R  # (P, 2): dq/dx1, dq/dx2
            xh, yh = geo._local(x, y)
            yh = np.where(side != 0, np.copysign(np.abs(yh), side), yh)
            x1, x2 = sgn * (xh - sgn * geo.a), sgn * yh
            for mode in (1, 2):
                density = interaction_density(plate, sig, duL[:, :, 0].T, x1, x2, gqL.T, mode)
                out[t, mode - 1] = sif_from_interaction(plate, np.sum(w * density))
        return out


def _nested_dissection(n1: int) -> np.ndarray:
    """Nested-dissection order of the nodes of an ``n1 x n1`` grid (node ``j n1 + i``)."""
    out: list[np.ndarray] = []

    def rec(i0: int, i1: int, j0: int, j1: int) -> None:
        if (i1 - i0) * (j1 - j0) <= 16:
            out.append((np.arange(j0, j1)[:, None] * n1 + np.arange(i0, i1)[None, :]).ravel())
        elif i1 - i0 >= j1 - j0:
            im = (i0 + i1) // 2
            rec(i0, im, j0, j1)
            rec(im + 1, i1, j0, j1)
            out.append(np.arange(j0, j1) * n1 + im)
        else:
            jm = (j0 + j1) // 2
            rec(i0, i1, j0, jm)
            rec(i0, i1, jm + 1, j1)
            out.append(jm * n1 + np.arange(i0, i1))

    rec(0, n1, 0, n1)
    return np.concatenate(out)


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
    """

    supports_transfer = False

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
        if (isinstance(mesh_size, bool) or not isinstance(mesh_size, int | float)
                or not 0.0 < mesh_size <= MAX_MESH_SIZE):
            raise ValueError(f"XFEM mesh_size must be in (0, {MAX_MESH_SIZE}] (units of L, at least "
                             f"{round(2 / MAX_MESH_SIZE)} elements per side), got {mesh_size!r}")
        need, have = memory_estimate(mesh_size), _available_memory()
        if need > have:
            n = round(2.0 / mesh_size)
            raise ValueError(
                f"XFEM mesh_size {mesh_size!r}: {n} x {n} elements need about {need / 2**30:.1f} GiB "
                f"for the sparse solve, more than the {have / 2**30:.1f} GiB available"
            )
        if not tip_radius >= 0.0:
            raise ValueError(f"tip_radius must be >= 0, got {tip_radius!r}")
        if not j_radius > 0.0:
            raise ValueError(f"j_radius must be positive, got {j_radius!r}")
        self.problem = problem
        self.plate = plate = problem.plate
        L = plate.L
        self.n = n = max(2, round(2.0 / mesh_size))
        self.h = h = 2.0 * L / n
        self.tip_radius, self.j_radius = float(tip_radius), float(j_radius)
        self.tip_order, self.blend_order, self.area_tol = tip_order, blend_order, area_tol
        g = -L + h * np.arange(n + 1)
        self.xy = (g[None, :] + 1j * g[:, None]).ravel()  # node k = j (n+1) + i
        self.n_nodes = (n + 1) ** 2
        jj, ii = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        b = (jj * (n + 1) + ii).ravel()
        self.conn = np.stack([b, b + 1, b + n + 2, b + n + 1], axis=1)  # element e = j n + i
        lt, mu = plate.lam_tilde, plate.mu
        self.D = np.array([[lt + 2 * mu, lt, 0.0], [lt, lt + 2 * mu, 0.0], [0.0, 0.0, mu]])
        # element stiffness of the (identical) square elements, 2 x 2 Gauss
        x, wg = _gauss01(2)
        XI, ETA = np.meshgrid(2 * x - 1, 2 * x - 1, indexing="ij")
        _, dN = _shape(XI.ravel(), ETA.ravel())
        B = _bmat(dN * (2.0 / h))
        wq = np.outer(wg, wg).ravel() * h * h
        Ke = np.einsum("p,pki,kl,plj->ij", wq, B, self.D, B)
        # int N_I, int x N_I, int y N_I over the plate (2 x 2 Gauss is exact), for rigid motion
        Nq, _ = _shape(XI.ravel(), ETA.ravel())
        ex0, ey0 = -L + h * (np.arange(n * n) % n), -L + h * (np.arange(n * n) // n)
        xq, yq = ex0[:, None] + h * (XI.ravel() + 1) / 2, ey0[:, None] + h * (ETA.ravel() + 1) / 2
        self.moments = np.zeros((self.n_nodes, 3))
        for k, g in enumerate((1.0, xq, yq)):
            contrib = np.einsum("q,eq,qa->ea", wq, np.broadcast_to(g, xq.shape), Nq)
            np.add.at(self.moments[:, k], self.conn, contrib)
        edofs = np.stack([2 * self.conn, 2 * self.conn + 1], axis=-1).reshape(-1, 8)
        rows = np.repeat(edofs, 8, axis=1).ravel()
        cols = np.tile(edofs, (1, 8)).ravel()
        vals = np.tile(Ke.ravel(), n * n)
        # pin u at the bottom-left corner and u_y at the bottom-right one (no reactions arise)
        self.pinned = np.array([0, 1, 2 * n + 1])
        self.is_pinned = np.zeros(2 * self.n_nodes, bool)
        self.is_pinned[self.pinned] = True
        keep = ~(self.is_pinned[rows] | self.is_pinned[cols])
        # the solver's std dof numbering: nested dissection of the node grid (less fill)
        order = _nested_dissection(n + 1)
        self._inv = np.empty(2 * self.n_nodes, dtype=int)  # natural dof -> solver dof
        self._inv[np.stack([2 * order, 2 * order + 1], -1).ravel()] = np.arange(2 * self.n_nodes)
        self._k0 = sp.csc_matrix(
            (
                np.concatenate([vals[keep], np.ones(3)]),
                (self._inv[np.concatenate([rows[keep], self.pinned])],
                 self._inv[np.concatenate([cols[keep], self.pinned])]),
            ),
            shape=(2 * self.n_nodes,) * 2,
        )
        # consistent nodal loads of the traction (0, +-T) on y = +-L
        f = np.zeros(2 * self.n_nodes)
        wts = np.full(n + 1, h)
        wts[[0, -1]] = h / 2
        T = plate.traction
        f[2 * (n * (n + 1) + np.arange(n + 1)) + 1] += T * wts
        f[2 * np.arange(n + 1) + 1] -= T * wts
        f[self.pinned] = 0.0
        self.f0 = f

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
        geo = _Geometry(self, crack)
        nstd = 2 * self.n_nodes
        ndof = nstd + 2 * geo.n_pairs
        C, A = self._enriched_blocks(geo)
        f = np.zeros(ndof)
        f[self._inv] = self.f0
        self._enriched_load(geo, f)
        K = sp.bmat([[self._k0, C], [C.T, A]], format="csc")
        try:
            lu = splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        except RuntimeError as err:
            raise RuntimeError(f"XFEM system is singular for {crack}: {err}") from None
        x = lu.solve(f)
        dofs = np.concatenate([x[self._inv], x[nstd:]])
        return XFEMSolution(geo, dofs)

    def _enriched_blocks(self, geo: _Geometry) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """Standard-enriched ``C`` (2 n_nodes, m) and enriched-enriched ``A`` (m, m) blocks.

        Per element ``K_ab = int lam (g_a x g_b) + mu (g_b x g_a) + mu (g_a . g_b) I`` over the
        used slots (eq. (1)), rows in the solver numbering.
        """
        nstd, m = 2 * self.n_nodes, 2 * geo.n_pairs
        lt, mu = self.plate.lam_tilde, self.plate.mu
        e, x, y, w, side = geo.quadrature(geo.active)
        N, G, pair = geo.shape(e, x, y, side)
        geo.moments = np.zeros((geo.n_pairs, 3))
        idx = pair[:, 4:]
        for k, g in enumerate((1.0, x, y)):
            contrib = (w * g)[:, None] * N[:, 4:]
            geo.moments[:, k] = np.bincount(idx[idx >= 0], contrib[idx >= 0], geo.n_pairs)
        G = G * np.sqrt(w)[:, None, None]
        starts = np.flatnonzero(np.r_[True, e[1:] != e[:-1]])
        ends = np.r_[starts[1:], e.size]
        X = G.transpose(0, 2, 1).reshape(e.size, 64)  # columns (i, slot)
        M = np.stack([X[s0:s1].T @ X[s0:s1] for s0, s1 in zip(starts, ends, strict=True)])
        M = M.reshape(-1, 2, 32, 2, 32)  # M[e, i, a, j, b] = sum_p w g_a,i g_b,j
        tr = M[:, 0, :, 0] + M[:, 1, :, 1]
        Ke = np.empty_like(M)
        Ke[:, 0, :, 0] = (lt + mu) * M[:, 0, :, 0] + mu * tr
        Ke[:, 1, :, 1] = (lt + mu) * M[:, 1, :, 1] + mu * tr
        Ke[:, 0, :, 1] = lt * M[:, 0, :, 1] + mu * M[:, 1, :, 0]
        Ke[:, 1, :, 0] = Ke[:, 0, :, 1].transpose(0, 2, 1)
        pr = pair[starts]  # (E, 32): node (slots 0-3) or pair index (-1: unused)
        std = np.arange(32) < 4
        d = np.stack([
            np.where(std, self._inv[2 * pr * std], nstd + 2 * pr),
            np.where(std, self._inv[(2 * pr + 1) * std], nstd + 2 * pr + 1),
        ], axis=1).reshape(-1, 64)
        used = np.tile(pr >= 0, 2)
        keep = used[:, :, None] & (used & (d >= nstd))[:, None, :]  # enriched columns
        rows = np.broadcast_to(d[:, :, None], keep.shape)[keep]
        cols = np.broadcast_to(d[:, None, :], keep.shape)[keep]
        vals = Ke.reshape(-1, 64, 64)[keep]
        pinned = np.zeros(nstd + m, bool)
        pinned[self._inv[self.pinned]] = True
        c_part = (rows < nstd) & ~pinned[rows]
        a_part = rows >= nstd
        C = sp.csc_matrix((vals[c_part], (rows[c_part], cols[c_part] - nstd)), shape=(nstd, m))
        A = sp.csc_matrix(
            (vals[a_part], (rows[a_part] - nstd, cols[a_part] - nstd)), shape=(m, m)
        )
        return C, A

    def _enriched_load(self, geo: _Geometry, f: np.ndarray) -> None:
        """Add the traction's work on enriched dofs of nodes on ``y = +-L`` to ``f`` (in place)."""
        n, L, T = self.n, self.plate.L, self.plate.traction
        on_edge = geo.pair_node[(geo.pair_node < n + 1) | (geo.pair_node >= n * (n + 1))]
        if on_edge.size == 0:
            return
        x, wg = _gauss01(6)
        nstd = 2 * self.n_nodes
        for e in geo.active.tolist():
            j = e // n
            if j not in (0, n - 1):
                continue
            ex0, _ = self.origin(np.array([e]))
            yy = -L if j == 0 else L
            px = ex0[0] + self.h * x
            N, _, pair = geo.shape(np.full(x.size, e), px, np.full(x.size, yy),
                                   np.zeros(x.size, int))
            load = (T if j else -T) * self.h * wg @ N[:, 4:]
            pr = pair[0, 4:]
            f[nstd + 2 * pr[pr >= 0] + 1] += load[pr >= 0]  # enriched dofs: same numbering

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

