"""One crack on the XFEM's fixed mesh: enriched nodes, enrichment functions, quadrature pieces.

Paper, section "XFEM-based genetic optimization"; the model is :mod:`holocrack.xfem`.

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

Lengths are in the plate's units; ``(x_hat, y_hat)`` is the crack frame of eq. (8).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .problem import Crack
from .xfem_quadrature import gauss01, q4_shape, triangle_points

if TYPE_CHECKING:
    from .xfem import XFEMModel  # annotations only: xfem imports this module (a cycle)

__all__ = ["GEOM_TOL", "N_FUN", "TIP_FUNS", "CrackGeometry"]

#: enrichment functions, in slot order: Heaviside, then the near-tip basis
N_FUN = 7  # H, Re W, Im W, Re W s+, Im W s+, Re W s-, Im W s-
TIP_FUNS = ((1, 2, 3, 4), (1, 2, 5, 6))  # functions of the nodes enriched by tip + / tip -
GEOM_TOL = 1e-9  # geometric tolerance, in units of h

Polygon = list[tuple[float, float]]
#: a convex piece of a special element: polygon, crack face (+1/-1, 0: uncut), fan apex (tip)
Piece = tuple[Polygon, int, complex | None]


def _clip(poly: Polygon, f: list[float]) -> Polygon:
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


def _area(poly: Polygon) -> float:
    """Signed area of a polygon (positive counter-clockwise)."""
    s = 0.0
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        s += x0 * y1 - x1 * y0
    return 0.5 * s


def _inside(poly: Polygon, z: complex, tol: float) -> bool:
    """``z`` in the closed convex counter-clockwise polygon, within ``tol``."""
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        ex, ey = x1 - x0, y1 - y0
        if (ex * (z.imag - y0) - ey * (z.real - x0)) < -tol * math.hypot(ex, ey):
            return False
    return True


class _Window(NamedTuple):
    """The block of elements a crack may touch: columns ``i0..i1``, rows ``j0..j1``, row by
    row, and their lower-left corners ``ex0, ey0`` (E,)."""

    i0: int
    i1: int
    j0: int
    j1: int
    ex0: np.ndarray
    ey0: np.ndarray


def _window(model: XFEMModel, crack: Crack) -> tuple[np.ndarray, _Window]:
    """Elements (E,) of the crack's box plus the enrichment and J-domain margins."""
    nx, ny, h, L, H = model.nx, model.ny, model.h, model.plate.L, model.plate.H
    margin = 2 + math.ceil(max(model.tip_radius, model.j_radius * h) / h)
    xs = (crack.tip_plus.real, crack.tip_minus.real)
    ys = (crack.tip_plus.imag, crack.tip_minus.imag)
    i0 = max(0, math.floor((min(xs) + L) / h) - margin)
    i1 = min(nx - 1, math.floor((max(xs) + L) / h) + margin)
    j0 = max(0, math.floor((min(ys) + H) / h) - margin)
    j1 = min(ny - 1, math.floor((max(ys) + H) / h) + margin)
    jj, ii = np.meshgrid(np.arange(j0, j1 + 1), np.arange(i0, i1 + 1), indexing="ij")
    return (jj * nx + ii).ravel(), _Window(i0, i1, j0, j1, -L + ii.ravel() * h,
                                           -H + jj.ravel() * h)


def _crossings(crack: Crack, win: _Window, h: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Liang-Barsky clipping of the segment ``z- -> z+`` by each element box of ``win``.

    Returns ``touched`` (the crack runs through or along the element, over more than ``tol``)
    and ``split`` (through its interior), boolean (E,).
    """
    ex0, ey0 = win.ex0, win.ey0
    ex1, ey1 = ex0 + h, ey0 + h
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
    touched = (t1 - t0) * abs(d) > tol
    return touched, touched & (inner > tol)


def _in_boxes(z: complex, win: _Window, h: float, tol: float) -> np.ndarray:
    """The element boxes of ``win`` (closed, widened by ``tol``) that hold ``z``, (E,)."""
    ex0, ey0 = win.ex0, win.ey0
    return (
        (z.real >= ex0 - tol) & (z.real <= ex0 + h + tol)
        & (z.imag >= ey0 - tol) & (z.imag <= ey0 + h + tol)
    )


class CrackGeometry:
    """One crack on the fixed mesh: element classification, enrichment, quadrature pieces.

    Attributes
    ----------
    elems : (E,) the elements the crack may touch (:func:`_window`); ``special`` (E,) those
        cut by the crack or holding a tip, ``pieces`` their convex pieces (element -> list of
        :data:`Piece`), ``active`` the elements with an enriched node.
    pair_node, pair_fun : (m,) node and enrichment function (0..6) of each enriched dof pair;
        ``table`` (n_nodes, 7) the pair of a node's function (-1: none); ``shift`` (m,) the
        function's value at its node.
    elem_tip : element -> whether one of its nodes is tip-enriched.
    """

    def __init__(self, model: XFEMModel, crack: Crack):
        self.model, self.crack = model, crack
        self.a, self.zc = crack.a, crack.z_c
        self.cos, self.sin = math.cos(crack.alpha), math.sin(crack.alpha)
        self.tips = (crack.tip_plus, crack.tip_minus)
        h, tol = model.h, GEOM_TOL * model.h
        self.elems, win = _window(model, crack)
        touched, split = _crossings(crack, win, h, tol)
        tip_elem = [_in_boxes(z, win, h, tol) for z in self.tips]
        self.special = split | tip_elem[0] | tip_elem[1]
        s = self.special
        self.pieces = {int(e): self._pieces(int(e), x, y, bool(tp), bool(tm))
                       for e, x, y, tp, tm in zip(self.elems[s], win.ex0[s], win.ey0[s],
                                                  tip_elem[0][s], tip_elem[1][s], strict=True)}
        tip_nodes = self._tip_nodes(tip_elem)
        h_nodes = self._heaviside_nodes(win, touched, tip_nodes[0] | tip_nodes[1])
        self._set_pairs(h_nodes, tip_nodes)

    @property
    def n_pairs(self) -> int:
        """Number ``m`` of enriched dof pairs."""
        return int(self.pair_node.size)

    def _tip_nodes(self, tip_elem: list[np.ndarray]) -> list[set[int]]:
        """Per tip, the nodes of its elements, plus those within ``tip_radius`` (geometric
        enrichment)."""
        m = self.model
        nodes_r = np.unique(m.conn[self.elems])
        out = []
        for k, z in enumerate(self.tips):
            s = set(m.conn[self.elems[tip_elem[k]]].ravel().tolist())
            if m.tip_radius > 0.0:
                dist = np.abs(m.xy[nodes_r] - z)
                s.update(nodes_r[dist <= m.tip_radius].tolist())
            out.append(s)
        return out

    def _heaviside_nodes(self, win: _Window, touched: np.ndarray, all_tip: set[int]) -> np.ndarray:
        """Nodes with a split support, no tip enrichment, and both sides above ``area_tol``."""
        m = self.model
        nx, ny, h = m.nx, m.ny, m.h
        area_plus = np.where(self.local(win.ex0 + h / 2, win.ey0 + h / 2)[1] >= 0.0, h * h, 0.0)
        for k in np.nonzero(self.special)[0]:
            area_plus[k] = sum(_area(p) for p, side, _ in self.pieces[int(self.elems[k])]
                               if side > 0)
        cand = np.setdiff1d(np.unique(m.conn[self.elems[touched]]), np.fromiter(all_tip, int))
        ci, cj = cand % (nx + 1), cand // (nx + 1)
        plus, total = np.zeros(cand.size), np.zeros(cand.size)
        ni = win.i1 - win.i0 + 1
        for di in (-1, 0):
            for dj in (-1, 0):
                ei, ej = ci + di, cj + dj
                ok = (ei >= 0) & (ei < nx) & (ej >= 0) & (ej < ny)
                loc = (ej - win.j0) * ni + (ei - win.i0)
                plus += np.where(ok, area_plus[np.where(ok, loc, 0)], 0.0)
                total += np.where(ok, h * h, 0.0)
        frac = np.minimum(plus, total - plus) / total
        return cand[frac > m.area_tol]

    def _set_pairs(self, h_nodes: np.ndarray, tip_nodes: list[set[int]]) -> None:
        """The pair table (node -> function -> pair index, 2 dofs each), shifts, active elements."""
        m = self.model
        pairs = [(int(v), 0) for v in h_nodes]
        for k in range(2):
            pairs += [(v, f) for v in sorted(tip_nodes[k]) for f in TIP_FUNS[k]]
        pairs = sorted(set(pairs))
        self.pair_node = np.array([p[0] for p in pairs], dtype=int)
        self.pair_fun = np.array([p[1] for p in pairs], dtype=int)
        self.table = -np.ones((m.xy.size, N_FUN), dtype=int)
        self.table[self.pair_node, self.pair_fun] = np.arange(len(pairs))
        xh, yh = self.local(m.xy[self.pair_node].real, m.xy[self.pair_node].imag)
        F, _ = self.enrichment(xh, yh + 0.0)  # +0.0: a node on the crack takes the upper face
        self.shift = F[np.arange(len(pairs)), self.pair_fun]
        tip_any = np.zeros(m.xy.size, bool)
        tip_any[list(tip_nodes[0] | tip_nodes[1])] = True
        self.elem_tip = dict(zip(self.elems.tolist(), tip_any[m.conn[self.elems]].any(1).tolist(),
                                 strict=True))
        has_enr = (self.table[m.conn[self.elems]] >= 0).any(axis=(1, 2))
        self.active = self.elems[has_enr]

    def local(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Crack-frame coordinates ``(x_hat, y_hat)`` (eq. (8)) of points ``(x, y)``."""
        dx, dy = x - self.zc.real, y - self.zc.imag
        return self.cos * dx + self.sin * dy, -self.sin * dx + self.cos * dy

    def _pieces(self, e: int, x0: float, y0: float, tip_p: bool, tip_m: bool) -> list[Piece]:
        """Convex pieces of special element ``e`` (lower-left corner ``(x0, y0)``).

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

        polys = cut(polys, lambda x, y: self.local(x, y)[1], True)
        if tip_p or tip_m:
            polys = cut(polys, lambda x, y: self.local(x, y)[0], False)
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

    def quadrature(
        self, elems: np.ndarray, order_smooth: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Quadrature points of ``elems``: ``(element, x, y, weight, side)`` arrays (Q,),
        sorted by element.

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
            pts, w = triangle_points(np.array(tris, float), order)
            k = order * order
            out.append((np.repeat(es, k), pts[:, 0], pts[:, 1], w, np.repeat(sides, k)))
        for order, es in tens.items():
            x, wg = gauss01(order)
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

    def shape(
        self, elem: np.ndarray, x: np.ndarray, y: np.ndarray, side: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Shape functions and gradients, standard and enriched, at points ``(x, y)`` (P,) of
        ``elem`` (P,), on crack face ``side`` (P,: +1/-1, 0 off the crack).

        Returns ``N`` (P, 32), ``grad`` (P, 32, 2) and the dof pairs ``pair`` (P, 32): slots
        0-3 are the standard nodes (pair = node), slots ``4 + 7a + k`` node ``a``'s function
        ``k`` (pair index, ``-1`` when not enriched).
        """
        m = self.model
        ex0, ey0 = m.origin(elem)
        xi, eta = 2.0 * (x - ex0) / m.h - 1.0, 2.0 * (y - ey0) / m.h - 1.0
        N, dN = q4_shape(xi, eta)
        dN = dN * (2.0 / m.h)
        nodes = m.conn[elem]  # (P, 4)
        pair = self.table[nodes]  # (P, 4, 7)
        mask = pair >= 0
        xh, yh = self.local(x, y)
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
