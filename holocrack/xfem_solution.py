"""The XFEM solution of one crack: displacements and recovered strains at points, SIFs.

Paper, section "XFEM-based genetic optimization"; the model is :mod:`holocrack.xfem`.
Without grips the rigid-body motion (the L2 projection of the displacement on rigid motions
over the plate, of area ``4 L H`` and polar moment ``4 L H (L^2 + H^2) / 3``) is removed
from the displacements (strains do not depend on it); in grips none is: the grips hold it.
Stress intensity factors come from the domain interaction integral (Yau et al. 1980,
:mod:`holocrack.fracture`) with Williams' auxiliary fields over a ring of elements
``j_radius * h`` around each tip, in the tip's frame (``x_1`` ahead of the tip). They need the
crack to be longer than about ``(j_radius + 2) h`` (the domain of one tip must not hold the
other).
"""

from __future__ import annotations

import numpy as np

from .fracture import interaction_density, sif_from_interaction
from .xfem_geometry import CrackGeometry
from .xfem_quadrature import q4_shape

__all__ = ["XFEMSolution"]


def _strain(du: np.ndarray) -> np.ndarray:
    """Strains ``(eps_xx, eps_yy, gamma_xy)`` (P, 3) from displacement gradients (P, 2, 2)."""
    return np.stack([du[:, 0, 0], du[:, 1, 1], du[:, 0, 1] + du[:, 1, 0]], -1)


class XFEMSolution:
    """The XFEM solution of one crack: dofs, fields at points, SIFs.

    ``dofs`` (2 n_nodes + 2 n_pairs,): the standard ``(u_x, u_y)`` node by node, then the
    enriched pairs (natural numbering); ``moments`` (n_pairs, 3): ``int N, int x N, int y N``
    of the enriched shape functions (:func:`holocrack.xfem_assembly.enriched_blocks`);
    ``jaws``: each jaw of given force's uniform outward normal displacement (length), by edge.
    ``rigid``: the removed rigid motion, translation (2,) and rotation (rad); zero in grips.
    """

    def __init__(self, geo: CrackGeometry, dofs: np.ndarray, moments: np.ndarray,
                 jaws: dict[str, float]):
        self.geo, self.model = geo, geo.model
        m = self.model
        self.dofs, self.jaws = dofs, jaws
        self.rigid = (np.zeros(2), 0.0)
        if not m.constraints.gripped:
            # L2 projection of u on rigid motions c + th (-y, x): int u / |plate|, int x x u / J
            V = dofs.reshape(-1, 2)
            mom = np.concatenate([m.moments, moments])  # (pairs, 3): int N, int x N, int y N
            L, H = m.plate.L, m.plate.H
            t = mom[:, 0] @ V / (4.0 * L * H)
            th = (mom[:, 1] @ V[:, 1] - mom[:, 2] @ V[:, 0]) / (4.0 * L * H * (L * L + H * H) / 3.0)
            self.rigid = (t, float(th))

    def _dof_values(self, pair: np.ndarray) -> np.ndarray:
        """Dof values (P, 32, 2) of the slots of :meth:`CrackGeometry.shape` (0 where unused)."""
        m = self.model
        idx = np.where(pair >= 0, pair, 0)
        base = np.concatenate([idx[:, :4], m.n_nodes + idx[:, 4:]], axis=1)  # dof pairs
        vals = self.dofs.reshape(-1, 2)[base]
        return vals * (pair >= 0)[..., None]

    def gradients(
        self, elem: np.ndarray, x: np.ndarray, y: np.ndarray, side: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Displacements (P, 2) without the rigid-body correction and gradients (P, 2, 2),
        ``du[p, i, j] = d u_i / d x_j``, at points ``(x, y)`` of ``elem`` on face ``side``."""
        N, G, pair = self.geo.shape(elem, x, y, side)
        V = self._dof_values(pair)
        u = np.einsum("ps,psi->pi", N, V)
        du = np.einsum("psi,psj->pij", V, G)  # du[p, i, j] = d u_i / d x_j
        return u, du

    def fields(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacements (n, 2) and strains (n, 3) (engineering shear) at complex ``points``.

        Displacements are the XFEM field at the point, rigid motion removed (:attr:`rigid`).
        Strains are recovered: the bilinear interpolation of the strains at the centres (the Q4
        superconvergent points) of the 2 x 2 elements around the point, one order more
        accurate away from the crack; where one of those elements is enriched, the XFEM
        strain at the point itself.
        """
        m = self.model
        L, H, h, nx = m.plate.L, m.plate.H, m.h, m.nx
        z = np.asarray(points, complex).ravel()
        zero = np.zeros(z.size, int)
        u, du = self.gradients(m.locate(z), z.real, z.imag, zero)
        t, w = self.rigid
        u = u - t - w * np.stack([-z.imag, z.real], -1)
        eps = _strain(du)
        s, r = (z.real + L) / h - 0.5, (z.imag + H) / h - 0.5
        i0 = np.clip(np.floor(s).astype(int), 0, nx - 2)
        j0 = np.clip(np.floor(r).astype(int), 0, m.ny - 2)
        fs, fr = s - i0, r - j0
        near = np.stack([j0 * nx + i0, j0 * nx + i0 + 1, (j0 + 1) * nx + i0,
                         (j0 + 1) * nx + i0 + 1])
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
        """``(K_I, K_II)`` at ``(tip_plus, tip_minus)``, shape (2, 2), by the interaction integral
        (stress x sqrt(length)).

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
            _, du = self.gradients(e, x, y, side)
            ex0, ey0 = m.origin(e)
            _, dN = q4_shape(2.0 * (x - ex0) / m.h - 1.0, 2.0 * (y - ey0) / m.h - 1.0)
            gq = np.einsum("pa,pai->pi", qn[m.conn[e]], dN) * (2.0 / m.h)
            # tip frame: e1 ahead of the tip, e2 = e1 rotated by +90 deg
            sgn = 1.0 if t == 0 else -1.0
            R = sgn * np.array([[geo.cos, -geo.sin], [geo.sin, geo.cos]])  # columns e1, e2
            duL = np.einsum("ki,pkl,lj->pij", R, du, R)
            sig = m.D @ _strain(duL).T  # (3, P): s11, s22, s12
            gqL = gq @ R  # (P, 2): dq/dx1, dq/dx2
            xh, yh = geo.local(x, y)
            yh = np.where(side != 0, np.copysign(np.abs(yh), side), yh)
            x1, x2 = sgn * (xh - sgn * geo.a), sgn * yh
            for mode in (1, 2):
                density = interaction_density(plate, sig, duL[:, :, 0].T, x1, x2, gqL.T, mode)
                out[t, mode - 1] = sif_from_interaction(plate, np.sum(w * density))
        return out
