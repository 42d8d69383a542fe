"""Rice's representation and the Kolosov-Muskhelishvili formulae, for numpy and torch alike.

Paper, sections "Complex representation" and "Solid with internal crack". In the crack frame
``z_hat = rot (z - z_c)``, ``rot = exp(-i alpha)`` (eq. (8)), two functions ``chi`` and
``gamma``, holomorphic across the crack line, give the potentials (eq. (6))::

    phi_hat = chi R + gamma,    omega_hat = chi_chk R - gamma_chk,
    R(z) = sqrt(z - a) sqrt(z + a),    g_chk(z) = conj(g(conj(z))),

whose crack faces are traction free for any ``chi, gamma``. They are roto-translated to the
global ``phi, psi`` (eq. (7)) and give stresses and displacements by
eq. (3). Both forward models built on the representation use these functions: the HNN
(:mod:`holocrack.hnn`, ``chi, gamma`` two small networks, torch tensors) and the Trefftz
model (:mod:`holocrack.trefftz`, ``chi, gamma`` polynomials fitted by least squares, numpy).
Only arithmetic, ``.conj()`` and ``.real``/``.imag`` are used, so either array type works;
:func:`rice` takes the array namespace (``numpy`` or ``torch``) for its square roots, and
:func:`crack_frames` gives numpy arrays, which the HNN casts to its device and dtype.
:func:`traction_columns` (numpy) writes the boundary tractions as linear in the real
coefficients of ``chi, gamma`` on given bases: the least-squares system of the Trefftz model
and of the HNN's least-squares output layer.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType

import numpy as np

from .problem import Crack

__all__ = [
    "crack_frames",
    "displacement_columns",
    "displacements_from_potentials",
    "rice",
    "rice_potentials",
    "stresses_from_potentials",
    "traction_columns",
]


def crack_frames(cracks: Sequence[Crack]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``rot = exp(-i alpha)``, ``z_c`` and ``a`` of each crack (eq. (8)), each (N, 1).

    ``rot`` and ``z_c`` complex128, ``a`` float64 (length units); the crack frame of a
    global point ``z`` is ``z_hat = rot (z - z_c)``.
    """
    rot = np.array([np.exp(-1j * c.alpha) for c in cracks])[:, None]
    zc = np.array([c.z_c for c in cracks])[:, None]
    a = np.array([c.a for c in cracks], dtype=float)[:, None]
    return rot, zc, a


def rice(zh, a, xp: ModuleType):
    """``R = sqrt(z-a) sqrt(z+a)``, ``R' = z/R``, ``R'' = -a^2/R^3`` at crack-frame points
    ``zh`` (eq. (6)), principal branches (cut on the crack); ``a`` the half length,
    broadcastable. ``xp`` is the array namespace of ``zh``: ``numpy`` or ``torch``."""
    R = xp.sqrt(zh - a) * xp.sqrt(zh + a)
    return R, zh / R, -(a * a) / (R * R * R)


def rice_potentials(R, dR, ddR, chi, gam, chi_c, gam_c):
    """Crack-frame potentials and derivatives from ``chi, gamma`` (eq. (6)).

    ``R, dR, ddR`` are ``R, R' = z/R, R'' = -a^2/R^3`` at the points; ``chi, gam`` are
    ``[g, g', g'']`` there and ``chi_c, gam_c`` the same for the double conjugates
    ``g_chk`` (``[g, g']`` suffice). Returns ``phi_hat, phi_hat', phi_hat'', omega_hat,
    omega_hat'``, each of the points' shape; ``phi_hat''`` is ``None`` when ``chi, gam``
    stop at the first derivative (what displacements need).
    """
    phi = chi[0] * R + gam[0]
    omega = chi_c[0] * R - gam_c[0]
    dphi = chi[1] * R + chi[0] * dR + gam[1]
    domega = chi_c[1] * R + chi_c[0] * dR - gam_c[1]
    if len(chi) < 3:
        return phi, dphi, None, omega, domega
    ddphi = chi[2] * R + 2.0 * chi[1] * dR + chi[0] * ddR + gam[2]
    return phi, dphi, ddphi, omega, domega


def stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega):
    """Global stresses from crack-frame potentials (eqs. (7) and (3)).

    ``z`` global points, ``zh`` crack-frame points, ``rot = exp(-i alpha)``, ``zc`` centre;
    all broadcastable. With ``phi' = phi_hat'``, ``phi'' = rot phi_hat''`` and
    ``psi' = rot^2 (omega_hat' - phi_hat') - rot (rot zh + conj(zc)) phi_hat''``::

        sxx = Re(2 phi' - conj(z) phi'' - psi'),  syy = Re(2 phi' + conj(z) phi'' + psi'),
        sxy = Im(conj(z) phi'' + psi').

    Returns ``sxx, syy, sxy`` (stress units).
    """
    d2 = rot * ddphi
    dpsi = rot * rot * (domega - dphi) - rot * (rot * zh + zc.conj()) * ddphi
    A = z.conj() * d2 + dpsi
    p = 2.0 * dphi.real
    return p - A.real, p + A.real, A.imag


def displacements_from_potentials(plate, z, zh, rot, zc, phi, dphi, omega):
    """``u_x + i u_y`` from ``2 mu u = kappa phi - z conj(phi') - conj(psi)`` (eq. (3)), global.

    ``plate`` gives ``kappa`` and ``mu``; the rest as :func:`stresses_from_potentials`.
    Defined up to the rigid motion that the potentials leave free.
    """
    ph = phi / rot
    psi = rot * omega - (rot * zh + zc.conj()) * dphi
    return (plate.kappa * ph - z * dphi.conj() - psi.conj()) / (2.0 * plate.mu)


def traction_columns(chi_basis, gamma_basis, zb, zh, a, rot, zc, nx, ny, sw):
    """Boundary tractions (times ``sqrt(w)``) of every real unknown of Rice's representation.

    ``chi = sum_j c_j f_j`` and ``gamma = sum_j d_j g_j`` (eq. (6)) with complex
    ``c_j, d_j``: the stresses are R-linear in them, since ``chi_chk = sum_j conj(c_j)
    f_chk_j``. ``chi_basis`` is ``(f, f', f'', f_chk, f_chk')`` at the crack-frame nodes
    ``zh`` (N, M), each (N, J, M), and ``gamma_basis`` the same for ``g``. Returns the
    columns of ``Re c_j, Im c_j`` and of ``Re d_j, Im d_j``, each (N, 2M, J, 2): rows ``t_x``
    at the M nodes, then ``t_y``. With ``A = conj(z) phi'' + psi' = A_c phi_hat'' + B_c
    (omega_hat' - phi_hat')`` (:func:`stresses_from_potentials`) and
    ``p = 2 Re phi'``: ``sxx = p - Re A``, ``syy = p + Re A``, ``sxy = Im A``; an imaginary
    unit coefficient multiplies ``phi_hat`` by ``i`` and ``omega_hat`` by ``conj(i) = -i``.
    """
    f, df, ddf, fc, dfc = chi_basis
    _, dg, ddg, _, dgc = gamma_basis
    R, dR, ddR = (t[:, None, :] for t in rice(zh, a, np))
    Ac = (rot * (zb.conj() - rot * zh - zc.conj()))[:, None, :]
    Bc = (rot * rot)[:, :, None]
    P1 = df * R + f * dR  # phi_hat' of chi = f_j
    X = Ac * (ddf * R + 2.0 * df * dR + f * ddR) - Bc * P1
    Y = Bc * (dfc * R + fc * dR)
    Xg, Yg = Ac * ddg - Bc * dg, Bc * dgc  # gamma = g_j

    def columns(variants):
        tx = np.stack([(p - A.real) * nx + A.imag * ny for p, A in variants], axis=-1)
        ty = np.stack([A.imag * nx + (p + A.real) * ny for p, A in variants], axis=-1)
        return np.swapaxes(np.concatenate([tx * sw[:, None], ty * sw[:, None]], axis=2), 1, 2)

    chi_cols = columns(((2.0 * P1.real, X + Y), (-2.0 * P1.imag, 1j * (X - Y))))
    gamma_cols = columns(((2.0 * dg.real, Xg - Yg), (-2.0 * dg.imag, 1j * (Xg + Yg))))
    return chi_cols, gamma_cols


def displacement_columns(chi_basis, gamma_basis, plate, zb, zh, a, rot, zc, sw):
    """Displacements (times ``sqrt(w)``) of every real unknown of Rice's representation.

    As :func:`traction_columns` (the same bases, nodes and unknowns), the displacement
    ``2 mu u = kappa phi - z conj(phi') - conj(psi)`` (eq. (3), :func:`displacements_from_potentials`)
    of each unit coefficient: ``Re c_j`` gives ``phi_hat = f_j R, omega_hat = f_chk_j R``, ``Im
    c_j`` the same times ``i`` and ``-i``, ``Re d_j`` gives ``phi_hat = g_j, omega_hat =
    -g_chk_j`` and ``Im d_j`` those times ``i`` and ``-i``. Returns the columns of ``Re c_j,
    Im c_j`` and of ``Re d_j, Im d_j``, each (N, 2M, J, 2): rows ``u_x`` at the M nodes, then
    ``u_y`` (length). ``Re d_0, Im d_0, Im d_1`` are the rigid motions.
    """
    f, df, _, fc, _ = chi_basis
    g, dg, _, gc, _ = gamma_basis
    R, dR, _ = (t[:, None, :] for t in rice(zh, a, np))
    z, zhb = zb[:, None, :], zh[:, None, :]
    rot3, zc3 = rot[:, :, None], zc[:, :, None]

    def u(phi, dphi, omega):
        psi = rot3 * omega - (rot3 * zhb + zc3.conj()) * dphi
        return (plate.kappa * phi / rot3 - z * dphi.conj() - psi.conj()) / (2.0 * plate.mu)

    def columns(variants):
        us = np.stack([u(*v) for v in variants], axis=-1)  # (N, J, M, 2)
        sw4 = sw[:, None]
        return np.swapaxes(np.concatenate([us.real * sw4, us.imag * sw4], axis=2), 1, 2)

    phi_c, dphi_c, omega_c = f * R, df * R + f * dR, fc * R
    chi_cols = columns(((phi_c, dphi_c, omega_c), (1j * phi_c, 1j * dphi_c, -1j * omega_c)))
    gamma_cols = columns(((g, dg, -gc), (1j * g, 1j * dg, 1j * gc)))
    return chi_cols, gamma_cols
