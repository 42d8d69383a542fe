"""The HNN's complex formulation: the two networks, their potentials and the loss (eq. (9)).

Paper sections "Solid with internal crack" and "Solution using holomorphic neural
networks". Per crack, two complex MLPs ``chi`` and ``gamma`` (complex weights and biases,
``exp`` after each hidden layer, initialised as Calafa et al. 2024) define the crack-frame
potentials of Rice's representation (eq. (6), :mod:`holocrack.potentials`); their first and
second input derivatives come from forward-mode propagation (``d exp(s) = exp(s) ds``), not
from nested autograd. The networks learn the outer boundary conditions from the traction
misfit on ``N_sigma`` random boundary points (eq. (9)); optionally their output layers are
then solved by least squares over the trained hidden features (:func:`solve_output_layer`).

This is the formulation that evaluates trained networks anywhere (sensors, fields, SIFs)
and the independent reference the tests hold both training kernels against
(:mod:`holocrack.hnn_torch`, :mod:`holocrack.hnn_c`). Tensors carry a leading crack axis
``N`` and a network axis (``chi``, ``gamma``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch

from .boundary import boundary_nodes
from .potentials import crack_frames, rice, rice_potentials, stresses_from_potentials, traction_columns
from .problem import Crack, Plate

__all__ = [
    "boundary_normals_targets",
    "boundary_points",
    "init_network",
    "mlp_with_derivatives",
    "potentials",
    "solve_output_layer",
    "traction_loss",
]


def boundary_points(L: float, n_per_side: int, generator: torch.Generator) -> np.ndarray:
    """``4 n_per_side`` points drawn uniformly on the edges of ``[-L, L]^2``.

    Order: top (``y = L``), bottom, left, right; returns complex, shape (4 n_per_side,).
    """
    u = (2.0 * torch.rand(4, n_per_side, generator=generator, dtype=torch.float64) - 1.0) * L
    u = u.numpy()
    return np.concatenate([u[0] + 1j * L, u[1] - 1j * L, -L + 1j * u[2], L + 1j * u[3]])


def boundary_normals_targets(
    z: np.ndarray, L: float, traction: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Outward normals and prescribed tractions at the boundary points of :func:`boundary_points`."""
    n = z.size // 4
    nx = np.repeat([0.0, 0.0, -1.0, 1.0], n)
    ny = np.repeat([1.0, -1.0, 0.0, 0.0], n)
    tx = np.zeros_like(nx)
    ty = np.repeat([traction, -traction, 0.0, 0.0], n)
    return nx, ny, tx, ty



def init_network(
    zh: torch.Tensor, units: Sequence[int], beta: float, m_e: int, g: torch.Generator
) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """One network's weights (n_in, n_out) and biases (1, n_out) per layer of ``units``,
    complex128, drawn from ``g`` (Calafa et al. 2024, sec. 3.2.4).

    Layer ``l`` draws ``W ~ CN(0, s / (2 n_in))`` with ``s = beta / mean|x_l|^2`` for the
    first ``m_e`` layers (``x_l`` the sample pushed through the earlier layers; the
    sample is the crack-frame boundary points the network sees) and ``s = beta /
    exp(beta)`` after; biases zero. ``CN(0, v)`` is torch's complex normal: real and
    imaginary parts each of variance ``v / 2``, i.e. ``s / (4 n_in)``. That is what
    pihnn (the authors' library) draws with ``torch.nn.init.normal_`` on complex
    weights, although its docstring writes ``s / (2 n_in)`` per part; with the latter,
    experiment I's misfit after 200 epochs is about 1.5 times larger (see the book).
    """
    Ws, bs = [], []
    h = zh.reshape(-1, 1)
    for i, (n_in, n_out) in enumerate(zip(units[:-1], units[1:])):
        if i < m_e:
            s = beta / float(torch.mean(h.abs() ** 2))
        else:
            s = beta / math.exp(beta)
        std = math.sqrt(s / (4.0 * n_in))
        re = torch.randn(n_in, n_out, generator=g, dtype=torch.float64) * std
        im = torch.randn(n_in, n_out, generator=g, dtype=torch.float64) * std
        W = torch.complex(re, im)
        Ws.append(W)
        bs.append(torch.zeros(1, n_out, dtype=torch.complex128))
        if i < len(units) - 2:
            h = torch.exp(h @ W)
    return Ws, bs


def mlp_with_derivatives(x: torch.Tensor, weights, biases, order: int = 2, hidden: bool = False):
    """Complex MLP value and first/second input derivatives by forward propagation.

    Parameters
    ----------
    x : (N, 1, P, 1) complex inputs (broadcast over the network axis).
    weights, biases : per layer, (N, 2, n_in, n_out) and (N, 2, 1, n_out).
    order : highest derivative computed (0, 1 or 2).
    hidden : return the last hidden layer's features instead of the output.

    Returns
    -------
    list of ``order + 1`` tensors (N, 2, P): ``g, g', g''``; with ``hidden``, (N, 2, P, width).
    """
    h = x
    dh = ddh = None
    last = len(weights) - 1
    for i, (W, b) in enumerate(zip(weights, biases)):
        s = h @ W + b
        if i == 0:
            ds = W if order >= 1 else None  # dx/dz = 1
            dds = None
        else:
            ds = dh @ W if order >= 1 else None
            dds = ddh @ W if order >= 2 else None
        if i == last:
            if hidden:
                P, width = x.shape[2], h.shape[-1]
                return [g.expand(g.shape[0], 2, P, width) for g in [h, dh, ddh][: order + 1]]
            h, dh, ddh = s, ds, dds
            break
        h = torch.exp(s)
        if order >= 1:
            dh = h * ds
        if order >= 2:
            ddh = h * (ds * ds if dds is None else dds + ds * ds)
    out = [h, dh, ddh][: order + 1]
    P = x.shape[2]
    return [g.expand(g.shape[0], 2, P, 1)[..., 0] for g in out]


def potentials(zh: torch.Tensor, a: torch.Tensor, weights, biases):
    """Crack-frame potentials of the two networks (eq. (6)), see :func:`holocrack.potentials.rice_potentials`.

    ``weights, biases`` per layer (N, 2, n_in, n_out) and (N, 2, 1, n_out), network 0
    ``chi``, network 1 ``gamma``; the double conjugates are the networks at ``conj(zh)``.
    ``zh`` (N, P), ``a`` (N, 1).
    """
    x = torch.stack([zh, zh.conj()], dim=1).reshape(zh.shape[0], 1, -1, 1)
    g = mlp_with_derivatives(x, weights, biases, order=2)
    P = zh.shape[1]
    chi, gam = [t[:, 0, :P] for t in g], [t[:, 1, :P] for t in g]
    chi_c, gam_c = [t[:, 0, P:].conj() for t in g], [t[:, 1, P:].conj() for t in g]
    return rice_potentials(*rice(zh, a, torch), chi, gam, chi_c, gam_c)


def traction_loss(weights, biases, zh, a, z, rot, zc, nx, ny, tx, ty) -> torch.Tensor:
    """Per-crack mean squared traction misfit on the boundary points (eq. (9)), (N,)."""
    _, dphi, ddphi, _, domega = potentials(zh, a, weights, biases)
    sxx, syy, sxy = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
    rx = sxx * nx + sxy * ny - tx
    ry = sxy * nx + syy * ny - ty
    return (rx * rx + ry * ry).mean(dim=1)


def solve_output_layer(
    plate: Plate, cracks: Sequence[Crack], weights: list[torch.Tensor], biases: list[torch.Tensor]
) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """Output layers of ``chi`` and ``gamma`` by least squares over the hidden features.

    With the hidden layers fixed, ``chi = sum_j c_j h_j + c_0`` and ``gamma = sum_j d_j
    g_j + d_0`` are linear in the output weights, and the boundary traction misfit is a
    linear least-squares problem (:func:`holocrack.potentials.traction_columns`), solved on
    Gauss nodes of the boundary (its integral, not the training points). ``gamma``'s
    bias only adds a rigid motion and stays. ``weights, biases`` per layer (N, 2, n_in,
    n_out) and (N, 2, 1, n_out) of the ``cracks`` in ``plate``; returns the new ones.
    """
    width = weights[-1].shape[-2]
    zb, nx, ny, w, tx, ty = boundary_nodes(plate.L, 4 * width + 16, plate.traction)
    rot, zc, a = crack_frames(cracks)
    zh = rot * (zb[None, :] - zc)
    W = [t.detach().cpu().to(torch.complex128) for t in weights]
    B = [t.detach().cpu().to(torch.complex128) for t in biases]
    feats = []
    for pts, order in ((zh, 2), (zh.conj(), 1)):
        x = torch.from_numpy(pts).reshape(len(cracks), 1, -1, 1)
        with torch.no_grad():
            feats.append([t.numpy() for t in mlp_with_derivatives(x, W, B, order, True)])
    (h, dh, ddh), (hc, dhc) = feats  # (N, 2, M, width); at conj(zh): conjugate (check)
    one, zero = np.ones_like(h[..., :1]), np.zeros_like(h[..., :1])

    def basis(net: int):
        parts = (h, dh, ddh, hc.conj(), dhc.conj())
        return [np.swapaxes(np.concatenate([p[:, net], (one if k in (0, 3) else zero)[:, net]],
                                           -1), 1, 2) for k, p in enumerate(parts)]  # fmt: skip

    sw = np.sqrt(w)
    chi_cols, gam_cols = traction_columns(basis(0), basis(1), zb[None, :], zh, a, rot, zc,
                                          nx, ny, sw)  # fmt: skip
    N, M2, J, _ = chi_cols.shape
    A = np.concatenate([chi_cols.reshape(N, M2, 2 * J), gam_cols[:, :, :-1].reshape(
        N, M2, 2 * (J - 1))], axis=2)  # fmt: skip
    b = np.concatenate([tx * sw, ty * sw])
    for k in range(N):
        scale = np.linalg.norm(A[k], axis=0)
        x = np.linalg.lstsq(A[k] / scale, b, rcond=None)[0] / scale
        c = x[: 2 * J : 2] + 1j * x[1 : 2 * J : 2]
        d = x[2 * J :: 2] + 1j * x[2 * J + 1 :: 2]
        W[-1][k, 0, :, 0], B[-1][k, 0, 0, 0] = torch.from_numpy(c[:-1]), complex(c[-1])
        W[-1][k, 1, :, 0] = torch.from_numpy(d)
    dev, cdt = weights[0].device, weights[0].dtype
    return [t.to(dev, cdt) for t in W], [t.to(dev, cdt) for t in B]
