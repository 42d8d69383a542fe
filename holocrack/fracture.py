"""Linear elastic fracture mechanics shared by the reference FE and the XFEM.

Both extract the stress intensity factors of a crack tip by the domain form of the
interaction integral (Yau et al. 1980) with Williams' auxiliary fields, in the tip frame
(``x_1`` ahead of the tip, ``x_2`` a quarter turn anticlockwise)::

    I = int_A [sigma_ij du^aux_i/dx_1 + sigma^aux_ij du_i/dx_1 - sigma_ij eps^aux_ij delta_1j] dq/dx_j dA
    K = E' I / 2

with ``q`` a weight that is 1 at the tip and 0 outside the domain ``A``, and ``E'`` the
plate's :attr:`~holocrack.problem.Plate.E_prime` (``E`` in plane stress, ``E/(1-nu^2)`` in
plane strain, i.e. ``8 mu/(kappa+1)``). ``K_II`` is positive for the usual sliding mode in
that frame. The models differ only in how they integrate (their own quadrature and ``q``).
Stresses are in Voigt order ``(s11, s22, s12)``, strains with the engineering shear.
"""

from __future__ import annotations

import math

import numpy as np

from .problem import Plate, strain_from_stress

__all__ = ["interaction_density", "sif_from_interaction", "williams_aux"]


def williams_aux(
    r: np.ndarray, theta: np.ndarray, mu: float, kappa: float, mode: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Williams' leading near-tip field for ``K = 1`` of ``mode`` 1 or 2, in the tip frame.

    Parameters: polar coordinates ``r`` (length), ``theta`` in ``(-pi, pi]`` from the crack
    extension (crack faces at ``+-pi``); shear modulus ``mu`` and Kolosov constant ``kappa``.

    Returns ``(sigma, du_dx1, u)``: stresses ``(s11, s22, s12)`` (3, P), the derivatives
    ``(du1/dx1, du2/dx1)`` (2, P) and displacements ``(u1, u2)`` (2, P).
    """
    sr = np.sqrt(r)
    c = 1.0 / np.sqrt(2.0 * np.pi * r)
    ch, sh = np.cos(theta / 2.0), np.sin(theta / 2.0)
    c3, s3 = np.cos(1.5 * theta), np.sin(1.5 * theta)
    ct, st = np.cos(theta), np.sin(theta)
    C = 1.0 / (2.0 * mu * math.sqrt(2.0 * math.pi))
    if mode == 1:
        sig = c * np.stack([ch * (1.0 - sh * s3), ch * (1.0 + sh * s3), ch * sh * c3])
        g = C * np.stack([ch * (kappa - ct), sh * (kappa - ct)])
        dg = C * np.stack(
            [-0.5 * sh * (kappa - ct) + ch * st, 0.5 * ch * (kappa - ct) + sh * st]
        )
    elif mode == 2:
        sig = c * np.stack([-sh * (2.0 + ch * c3), sh * ch * c3, ch * (1.0 - sh * s3)])
        g = C * np.stack([sh * (kappa + 2.0 + ct), -ch * (kappa - 2.0 + ct)])
        dg = C * np.stack(
            [0.5 * ch * (kappa + 2.0 + ct) - sh * st, 0.5 * sh * (kappa - 2.0 + ct) + ch * st]
        )
    else:
        raise ValueError(f"mode must be 1 or 2, got {mode!r}")
    # d/dx1 = cos(theta) d/dr - sin(theta)/r d/dtheta, with u = sqrt(r) g(theta)
    du = (ct * g / 2.0 - st * dg) / sr
    return sig, du, sr * g


def interaction_density(plate: Plate, sig: np.ndarray, du1: np.ndarray, x1: np.ndarray,
                        x2: np.ndarray, dq: np.ndarray, mode: int) -> np.ndarray:
    """The integrand of the interaction integral at points of the tip frame, mode 1 or 2.

    Parameters
    ----------
    (at P points of the tip frame; any trailing shape works)
    sig : (3, P) the solution's stresses ``(s11, s22, s12)``.
    du1 : (2, P) its ``(du1/dx1, du2/dx1)``.
    x1, x2 : (P,) the points' coordinates relative to the tip (length).
    dq : (2, P) the weight's gradient ``(dq/dx1, dq/dx2)`` (1/length).

    Returns (P,) ``[sigma_ij du^aux_i,1 + sigma^aux_ij u_i,1 - sigma:eps^aux delta_1j] q,j``;
    its integral times ``E'/2`` is the SIF of ``mode`` (:func:`sif_from_interaction`).
    """
    r, theta = np.hypot(x1, x2), np.arctan2(x2, x1)
    sa, dua, _ = williams_aux(r, theta, plate.mu, plate.kappa, mode)
    ea = np.stack(strain_from_stress(plate, *sa))
    w = sig[0] * ea[0] + sig[1] * ea[1] + sig[2] * ea[2]
    t1 = sig[0] * dua[0] + sig[2] * dua[1] + sa[0] * du1[0] + sa[2] * du1[1] - w
    t2 = sig[2] * dua[0] + sig[1] * dua[1] + sa[2] * du1[0] + sa[1] * du1[1]
    return t1 * dq[0] + t2 * dq[1]


def sif_from_interaction(plate: Plate, integral: float) -> float:
    """``K = E' I / 2`` for the interaction integral ``I`` with a unit auxiliary ``K``."""
    return plate.E_prime * float(integral) / 2.0
