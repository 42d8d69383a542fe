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
Only arithmetic, ``.conj()`` and ``.real``/``.imag`` are used, so either array type works.
"""

from __future__ import annotations

__all__ = [
    "displacements_from_potentials",
    "rice_potentials",
    "stresses_from_potentials",
]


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
