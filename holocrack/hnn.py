"""The Rice-enriched holomorphic neural network (HNN) model, batched over a crack population.

Paper sections "Complex representation", "Solid with internal crack" and "Solution using
holomorphic neural networks". For each crack two complex MLPs ``chi`` and ``gamma`` (units
``[1, 10, 10, 10, 1]``, complex weights and biases, ``exp`` after each hidden layer) define the
potentials in the crack frame (eq. (6))::

    phi_hat(z) = chi(z) R(z) + gamma(z),    omega_hat(z) = chi_chk(z) R(z) - gamma_chk(z),
    R(z) = sqrt(z - a) sqrt(z + a)          (principal branches, cut on the crack),
    g_chk(z) = conj(g(conj(z)))             (double conjugation),

which are roto-translated to the global ``phi, psi`` (eq. (7), eq. (8))
and turned into stresses and displacements by the Kolosov-Muskhelishvili formulae (eq. (3)).
Any ``chi, gamma`` give traction-free crack faces, so the networks learn only the outer
boundary conditions (eq. (9), traction misfit on ``N_sigma`` random boundary points).

Speed (the reason for this module's shape):

* the whole population trains at once: every tensor has a leading crack axis ``N`` and a
  network axis (``chi``, ``gamma``); crack ``k``'s numbers equal training it alone;
* ``phi'``, ``phi''`` and ``omega'`` come from forward-mode propagation of the complex
  derivatives through the MLP (``d exp(s) = exp(s) ds``), not from nested autograd;
* the torch kernel's loss (:func:`_training_loss`) works in real arithmetic with the
  points on the last axis (small batched matrix products are five times faster that way
  round) and one matrix product per layer for all derivative streams, split by reshape and
  ``unbind`` (autograd stacks their adjoints; slices would scatter them into zeros);
* its weight gradients are autograd's (``torch.func.grad_and_value``); Adam (Kingma & Ba,
  torch's defaults, lr 1e-2) is written out, and each epoch (loss, gradients, Adam step)
  is one function that ``torch.compile`` fuses, backward pass included;
* what does not change between epochs (boundary points in the crack frame, normals, target
  tractions, ``R, R', R''``, the rotation factors) is computed once per evaluation;
* on the CPU, in float64, all epochs of all cracks run in one call of the C kernel
  :mod:`holocrack.hnn_c`, the one hand-written reverse pass (the same computation, block by
  block of four points inside the L1 cache: 0.14 s for a fresh 200-epoch evaluation on
  one core, against about 0.4 s for the compiled torch kernel); the torch kernel serves CUDA,
  complex64 and CPUs without a C compiler;
* both kernels' gradients are tested against autograd through the plain complex
  formulation :func:`_loss`.

The complex formulation (:func:`potentials` and :mod:`holocrack.potentials`) evaluates
trained networks anywhere (sensors, fields, SIFs) and is the independent reference of the
tests.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from . import hnn_c
from .potentials import displacements_from_potentials, rice_potentials, stresses_from_potentials
from .problem import Crack, Problem, strain_from_stress
from .responses import Responses, check_outputs

__all__ = [
    "HNNModel",
    "HNNState",
    "boundary_points",
    "potentials",
    "warm_up",
]

BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8
_COMPILED: dict[tuple, object] = {}


@dataclass
class HNNState:
    """Trained weights of one crack's two networks, the hand-on for transfer learning.

    ``weights[l]`` and ``biases[l]`` have shapes ``(2, n_in, n_out)`` and ``(2, 1, n_out)``
    (axis 0: ``chi``, ``gamma``), complex, on the CPU. ``adam`` holds Adam's first and second
    moments (of the real training parameters, ``[Wr, Wi, br, bi]`` per layer, transposed)
    and its step count, when the model passes them on (``transfer_adam``).
    """

    weights: list[torch.Tensor]
    biases: list[torch.Tensor]
    adam: tuple[list[torch.Tensor], list[torch.Tensor], int] | None = None


def boundary_points(L: float, n_per_side: int, generator: torch.Generator) -> np.ndarray:
    """``4 n_per_side`` points drawn uniformly on the edges of ``[-L, L]^2``.

    Order: top (``y = L``), bottom, left, right; returns complex, shape (4 n_per_side,).
    """
    u = (2.0 * torch.rand(4, n_per_side, generator=generator, dtype=torch.float64) - 1.0) * L
    u = u.numpy()
    return np.concatenate([u[0] + 1j * L, u[1] - 1j * L, -L + 1j * u[2], L + 1j * u[3]])


def _boundary_normals_targets(z: np.ndarray, L: float, traction: float):
    """Outward normals and prescribed tractions at the boundary points of :func:`boundary_points`."""
    n = z.size // 4
    nx = np.repeat([0.0, 0.0, -1.0, 1.0], n)
    ny = np.repeat([1.0, -1.0, 0.0, 0.0], n)
    tx = np.zeros_like(nx)
    ty = np.repeat([traction, -traction, 0.0, 0.0], n)
    return nx, ny, tx, ty


def _rice(zh: torch.Tensor, a: torch.Tensor):
    """``R = sqrt(z-a) sqrt(z+a)``, ``R' = z/R``, ``R'' = -a^2/R^3`` (eq. (6))."""
    R = torch.sqrt(zh - a) * torch.sqrt(zh + a)
    return R, zh / R, -(a * a) / (R * R * R)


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
    """Crack-frame potentials of the two networks (eq. (6)), see :func:`rice_potentials`.

    ``weights, biases`` per layer (N, 2, n_in, n_out) and (N, 2, 1, n_out), network 0
    ``chi``, network 1 ``gamma``; the double conjugates are the networks at ``conj(zh)``.
    ``zh`` (N, P), ``a`` (N, 1).
    """
    x = torch.stack([zh, zh.conj()], dim=1).reshape(zh.shape[0], 1, -1, 1)
    g = mlp_with_derivatives(x, weights, biases, order=2)
    P = zh.shape[1]
    chi, gam = [t[:, 0, :P] for t in g], [t[:, 1, :P] for t in g]
    chi_c, gam_c = [t[:, 0, P:].conj() for t in g], [t[:, 1, P:].conj() for t in g]
    return rice_potentials(*_rice(zh, a), chi, gam, chi_c, gam_c)


def _loss(weights, biases, zh, a, z, rot, zc, nx, ny, tx, ty):
    """Per-crack mean squared traction misfit on the boundary points (eq. (9)), (N,)."""
    _, dphi, ddphi, _, domega = potentials(zh, a, weights, biases)
    sxx, syy, sxy = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
    rx = sxx * nx + sxy * ny - tx
    ry = sxy * nx + syy * ny - ty
    return (rx * rx + ry * ry).mean(dim=1)


Pair = tuple[torch.Tensor, torch.Tensor]  # (real part, imaginary part)


def _cmul(ar, ai, br, bi) -> Pair:
    """``a b`` in real arithmetic."""
    return ar * br - ai * bi, ar * bi + ai * br


def _exp(sr: torch.Tensor, si: torch.Tensor) -> Pair:
    """Complex ``exp`` in real arithmetic."""
    e = torch.exp(sr)
    return e * torch.cos(si), e * torch.sin(si)


def _block_t(Wr: torch.Tensor, Wi: torch.Tensor) -> torch.Tensor:
    """Real block ``[[Wr, -Wi], [Wi, Wr]]`` of transposed weights (n_out, n_in).

    ``block @ [hr; hi] = [Re(W h); Im(W h)]`` with the units on the second-last axis and
    the points on the last (the fast layout for small batched matrix products).
    """
    return torch.cat([torch.cat([Wr, -Wi], -1), torch.cat([Wi, Wr], -1)], -2)


def _first_layer(Wr, Wi, br, bi, xr, xi) -> list[Pair]:
    """The first layer and its ``exp`` for the five streams of :func:`_training_loss`.

    ``s = W x + b``, ``s' = W``, ``s'' = 0``, so ``h = exp(s)``, ``h' = h W``,
    ``h'' = h W^2``; stream A at ``x = z``, stream B at ``conj(z)``. ``Wr, Wi, br, bi``
    (N, 2, n, 1), ``xr, xi`` (N, 1, 1, P); returns ``[h_A, h_A', h_A'', h_B, h_B']``,
    each an (N, 2, n, P) pair.
    """
    hA = _exp(Wr * xr - Wi * xi + br, Wi * xr + Wr * xi + bi)
    hB = _exp(Wr * xr + Wi * xi + br, Wi * xr - Wr * xi + bi)
    return [hA, _cmul(*hA, Wr, Wi), _cmul(*hA, *_cmul(Wr, Wi, Wr, Wi)), hB, _cmul(*hB, Wr, Wi)]


def _linear(Wr, Wi, br, bi, streams: list[Pair]) -> list[Pair]:
    """``s = W h + b``, ``s' = W h'``, ``s'' = W h''`` for the five streams at once.

    One real matrix product (:func:`_block_t`) per layer: the streams side by side on the
    points axis, (N, 2, 2 n_in, 5P). ``Wr, Wi`` (N, 2, n_out, n_in), ``br, bi`` (N, 2,
    n_out, 1), ``streams`` as :func:`_first_layer` returns them; returns the same for
    ``n_out`` units. The result is split by reshape and ``unbind``, whose adjoints stack
    (slices would scatter into zeros).
    """
    n, P = Wr.shape[-2], streams[0][0].shape[-1]
    X = torch.cat([torch.cat([s[i] for s in streams], -1) for i in (0, 1)], -2)
    Y = (_block_t(Wr, Wi) @ X).unflatten(-1, (5, P)).unflatten(-3, (2, n))
    re, im = Y.unbind(-4)
    y = list(zip(re.unbind(-2), im.unbind(-2)))
    for j in (0, 3):  # the values carry the bias, the derivatives do not
        y[j] = (y[j][0] + br, y[j][1] + bi)
    return y


def _activate(s: list[Pair]) -> list[Pair]:
    """``exp`` with forward-mode derivatives: ``h = exp(s)``, ``h' = h s'``,
    ``h'' = h (s'' + s'^2)`` (streams as :func:`_first_layer`)."""
    hA, hB = _exp(*s[0]), _exp(*s[3])
    q = _cmul(*s[1], *s[1])
    ddhA = _cmul(*hA, s[2][0] + q[0], s[2][1] + q[1])
    return [hA, _cmul(*hA, *s[1]), ddhA, hB, _cmul(*hB, *s[4])]


def _head(out: list[Pair], consts: tuple) -> torch.Tensor:
    """Rice form (eq. (6)), KM stresses (eq. (3)) and traction misfit (eq. (9)), (N,).

    ``out`` are the network outputs of :func:`_linear` (N, 2, 1, P): at ``z`` the value,
    ``'`` and ``''`` of ``chi`` (network 0) and ``gamma`` (network 1), at ``conj(z)`` value
    and ``'``, whose conjugates are the double conjugates ``chi_chk, gamma_chk``.
    """
    (_, _, Rr, Ri, dRr, dRi, ddRr, ddRi, Ar, Ai, Br, Bi, nx, ny, tx, ty) = consts
    (c0, _), (c1, g1), (c2, g2), (k0, _), (k1, m1) = [
        tuple((t[0][:, i, 0], t[1][:, i, 0]) for i in (0, 1)) for t in out
    ]
    k0, k1, m1 = [(t[0], -t[1]) for t in (k0, k1, m1)]  # chi_chk, chi_chk', gamma_chk'
    R, dR, ddR, Ac, Bc = (Rr, Ri), (dRr, dRi), (ddRr, ddRi), (Ar, Ai), (Br, Bi)
    t1, t2 = _cmul(*c1, *R), _cmul(*c0, *dR)
    dp = (t1[0] + t2[0] + g1[0], t1[1] + t2[1] + g1[1])
    t3, t4, t5 = _cmul(*c2, *R), _cmul(*c1, *dR), _cmul(*c0, *ddR)
    ddp = (t3[0] + 2.0 * t4[0] + t5[0] + g2[0], t3[1] + 2.0 * t4[1] + t5[1] + g2[1])
    t6, t7 = _cmul(*k1, *R), _cmul(*k0, *dR)
    do = (t6[0] + t7[0] - m1[0], t6[1] + t7[1] - m1[1])
    u1, u2 = _cmul(*Ac, *ddp), _cmul(*Bc, do[0] - dp[0], do[1] - dp[1])
    Are, Aim = u1[0] + u2[0], u1[1] + u2[1]
    sxx, syy, sxy = 2.0 * dp[0] - Are, 2.0 * dp[0] + Are, Aim
    rx = sxx * nx + sxy * ny - tx
    ry = sxy * nx + syy * ny - ty
    return (rx * rx + ry * ry).mean(dim=-1)


def _training_loss(params: list[torch.Tensor], consts: tuple) -> torch.Tensor:
    """Per-crack loss (eq. (9)) in real arithmetic: what the torch kernel differentiates.

    The same numbers as :func:`_loss`, laid out for speed: the two networks and their first
    and second derivatives by forward-mode propagation (``d exp(s) = exp(s) ds``) for two
    streams, the boundary points ``z`` (value, ``'``, ``''``) and their conjugates (value,
    ``'``, for the double conjugates of eq. (6)); points on the last axis, one matrix
    product per layer for all five streams. Its gradient comes from autograd
    (:func:`_epoch`); tested against autograd of :func:`_loss`.

    ``params`` is ``[Wr, Wi, br, bi]`` per layer, transposed: (N, 2, n_out, n_in) and
    (N, 2, n_out, 1), network 0 ``chi``, 1 ``gamma``; ``consts`` from :func:`_real_consts`.
    Returns the losses (N,).
    """
    streams = _first_layer(*params[:4], consts[0], consts[1])
    for k in range(4, len(params) - 4, 4):  # the hidden layers after the first
        streams = _activate(_linear(*params[k : k + 4], streams))
    return _head(_linear(*params[-4:], streams), consts)


def _loss_sum(params: list[torch.Tensor], consts: tuple):
    """``sum`` of :func:`_training_loss` over the population (what is differentiated; the
    cracks do not share parameters), and the losses (N,) as auxiliary output."""
    loss = _training_loss(params, consts)
    return loss.sum(), loss


def _real_consts(zh, a, z, rot, zc, nx, ny, tx, ty) -> tuple:
    """What :func:`_training_loss` needs, computed once per evaluation, as real tensors.

    With ``phi'' = rot phi_hat''`` and ``psi' = rot^2 (omega_hat' - phi_hat') -
    rot (rot zh + conj(zc)) phi_hat''`` (eq. (7)):
    ``conj(z) phi'' + psi' = A phi_hat'' + B (omega_hat' - phi_hat')`` with
    ``A = rot (conj(z) - rot zh - conj(zc))`` and ``B = rot^2``.
    """
    x = zh[:, None, None, :]
    R, dR, ddR = _rice(zh, a)
    A = rot * (z.conj() - rot * zh - zc.conj())
    B = (rot * rot).expand_as(A)
    out = [x.real, x.imag]
    for t in (R, dR, ddR, A, B):
        out += [t.real.contiguous(), t.imag.contiguous()]
    return tuple(out) + (nx, ny, tx, ty)


def _epoch(params, m, v, c1, c2, lr, consts):
    """One training epoch, functional: loss, gradients, Adam step (torch's algorithm).

    The gradients are autograd's (``torch.func.grad_and_value`` of :func:`_loss_sum`,
    which ``torch.compile`` traces into the same graph as the forward pass and the step).
    ``c1 = 1 - beta1^t`` and ``c2 = sqrt(1 - beta2^t)`` are the bias corrections, tensors
    of shape (N, 1, 1, 1) (each crack has its own step count ``t``; tensors, so that one
    compiled epoch serves every step). Adam treats the real and imaginary
    parts apart, as ``torch.optim.Adam`` does for complex tensors. Returns the new
    ``params, m, v`` and the per-crack loss before the step.
    """
    grads, (_, loss) = torch.func.grad_and_value(_loss_sum, has_aux=True)(params, consts)
    b1, b2 = BETAS
    m = [b1 * mi + (1.0 - b1) * g for mi, g in zip(m, grads)]
    v = [b2 * vi + (1.0 - b2) * g * g for vi, g in zip(v, grads)]
    params = [p - (lr / c1) * mi / (vi.sqrt() / c2 + ADAM_EPS) for p, mi, vi in zip(params, m, v)]
    return params, m, v, loss


def _crack_frames(cracks: Sequence[Crack], device: torch.device, dtype: torch.dtype):
    """``exp(-i alpha)``, ``z_c`` and ``a`` of each crack (eq. (8)), each (N, 1)."""
    alpha = torch.tensor([c.alpha for c in cracks], dtype=torch.float64)
    rot = torch.polar(torch.ones_like(alpha), -alpha).to(device, dtype)[:, None]
    zc = torch.tensor([c.z_c for c in cracks], dtype=torch.complex128).to(device, dtype)[:, None]
    a = torch.tensor([c.a for c in cracks], dtype=torch.float64).to(device, dtype)[:, None]
    return rot, zc, a


def _to_real(weights, biases) -> list[torch.Tensor]:
    """Complex per-layer ``weights, biases`` to the flat transposed ``[Wr, Wi, br, bi, ...]``."""
    out = []
    for W, b in zip(weights, biases):
        W, b = W.transpose(-1, -2), b.transpose(-1, -2)
        out += [W.real.contiguous(), W.imag.contiguous(), b.real.contiguous(), b.imag.contiguous()]
    return out


def _to_complex(params: list[torch.Tensor]):
    """Inverse of :func:`_to_real`: ``(weights, biases)``."""
    W = [
        torch.complex(params[i], params[i + 1]).transpose(-1, -2) for i in range(0, len(params), 4)
    ]
    b = [
        torch.complex(params[i + 2], params[i + 3]).transpose(-1, -2)
        for i in range(0, len(params), 4)
    ]
    return W, b


class HNNModel:
    """HNN forward model of a :class:`~holocrack.problem.Problem` (implements ``Model``).

    Parameters
    ----------
    problem : plate, sensors (evaluation points by default) and search space.
    width, depth : hidden units per layer and hidden layers (paper: 10, 3).
    epochs : fresh-training epochs (paper: 200); ``transfer_epochs`` when warm-started (50).
    lr : Adam learning rate (Tab. 2: 1e-2).
    n_boundary : ``N_sigma`` training points on the outer boundary, a quarter per edge (300).
    beta, m_e : initialisation of Calafa et al. 2024, sec. 3.2.4 (0.5, 3).
    transfer_adam : whether a warm start also resumes the parent's Adam moments and step
        count (default, measured in the book: after 50 transferred epochs the sensor misfit
        of a mutated crack is 0.0062 with them, 0.0075 with fresh moments, whose first
        steps of size ``lr`` in every weight undo part of the parent's training).
    dtype : ``torch.complex128`` (default) or ``torch.complex64``.
    device : ``"cpu"`` or ``"cuda"``.
    kernel : the training loop: ``"c"`` (:mod:`holocrack.hnn_c`, compiled at first use;
        CPU and complex128 only), ``"torch"`` (:func:`_epoch`, any device and dtype), or
        ``"auto"`` (default): ``"c"`` where it applies and builds, else ``"torch"`` with a
        warning. Both compute the same epoch; their numbers differ by round-off.
    compile : fuse the torch kernel's epoch with ``torch.compile`` (default: on, unless the
        environment sets ``HOLOCRACK_COMPILE=0``). The first evaluation compiles, with a
        symbolic population size (one to two minutes, cached on disk for later processes).
    output : ``"adam"`` (default, the paper: every layer trained by Adam) or ``"lstsq"``:
        after the Adam epochs, the output layers of ``chi`` and ``gamma`` (the weights on the
        last hidden features and the bias) are replaced by the linear least-squares fit of
        the boundary tractions (:meth:`solve_output_layer`), the Trefftz method
        (:mod:`holocrack.trefftz`) over the trained features.
    """

    supports_transfer = True

    def __init__(
        self,
        problem: Problem,
        *,
        width: int = 10,
        depth: int = 3,
        epochs: int = 200,
        transfer_epochs: int = 50,
        lr: float = 1e-2,
        n_boundary: int = 300,
        beta: float = 0.5,
        m_e: int = 3,
        transfer_adam: bool = True,
        dtype: torch.dtype = torch.complex128,
        device: str | torch.device = "cpu",
        kernel: str = "auto",
        compile: bool | None = None,
        output: str = "adam",
    ) -> None:
        if output not in ("adam", "lstsq"):
            raise ValueError(f"output must be 'adam' or 'lstsq', got {output!r}")
        self.output = output
        if n_boundary % 4 or n_boundary <= 0:
            raise ValueError(f"n_boundary must be a positive multiple of 4, got {n_boundary}")
        if dtype not in (torch.complex128, torch.complex64):
            raise ValueError(f"dtype must be torch.complex128 or torch.complex64, got {dtype}")
        for name, v in (("width", width), ("depth", depth), ("epochs", epochs)):
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if int(transfer_epochs) != transfer_epochs or transfer_epochs < 0:
            raise ValueError(
                f"transfer_epochs must be a non-negative integer, got {transfer_epochs!r}"
            )
        self.problem = problem
        self.units = [1] + [int(width)] * int(depth) + [1]
        self.epochs = int(epochs)
        self.transfer_epochs = int(transfer_epochs)
        self.lr = float(lr)
        self.n_boundary = int(n_boundary)
        self.beta = float(beta)
        self.m_e = int(m_e)
        self.transfer_adam = bool(transfer_adam)
        if compile is None:
            compile = os.environ.get("HOLOCRACK_COMPILE", "1") != "0"
        self.compile = bool(compile)
        self.dtype = dtype
        self.device = torch.device(device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError("device='cuda' requested but torch sees no CUDA device")
        if kernel not in ("auto", "c", "torch"):
            raise ValueError(f"kernel must be 'auto', 'c' or 'torch', got {kernel!r}")
        c_applies = self.device.type == "cpu" and dtype == torch.complex128
        if kernel == "c" and not c_applies:
            raise ValueError("kernel='c' needs device='cpu' and dtype=torch.complex128")
        if kernel != "torch" and c_applies:
            try:
                hnn_c.load(int(width), int(depth))
                kernel = "c"
            except hnn_c.KernelUnavailable as e:
                if kernel == "c":
                    raise
                warnings.warn(f"{e}\nthe HNN trains with the (slower) torch kernel", stacklevel=2)
        self.kernel = "c" if kernel == "c" else "torch"

    # -- initialisation -------------------------------------------------------------------
    def _init_network(self, zh: torch.Tensor, g: torch.Generator):
        """One network's weights and biases (Calafa et al. 2024, sec. 3.2.4), complex128.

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
        for i, (n_in, n_out) in enumerate(zip(self.units[:-1], self.units[1:])):
            if i < self.m_e:
                s = self.beta / float(torch.mean(h.abs() ** 2))
            else:
                s = self.beta / math.exp(self.beta)
            std = math.sqrt(s / (4.0 * n_in))
            re = torch.randn(n_in, n_out, generator=g, dtype=torch.float64) * std
            im = torch.randn(n_in, n_out, generator=g, dtype=torch.float64) * std
            W = torch.complex(re, im)
            Ws.append(W)
            bs.append(torch.zeros(1, n_out, dtype=torch.complex128))
            if i < len(self.units) - 2:
                h = torch.exp(h @ W)
        return Ws, bs

    def _setup(self, cracks: Sequence[Crack], seeds: Sequence[int], warm_start):
        """Per-crack boundary points, constants and initial (or inherited) parameters."""
        L, T = self.problem.plate.L, self.problem.plate.traction
        cdt = self.dtype
        rdt = torch.float64 if cdt == torch.complex128 else torch.float32
        zs, Ws, bs, adams = [], [], [], []
        for crack, seed, state in zip(cracks, seeds, warm_start):
            g = torch.Generator().manual_seed(int(seed))
            z = boundary_points(L, self.n_boundary // 4, g)
            zs.append(z)
            if state is None:
                zh = torch.from_numpy(crack.to_local(z))
                nets = [self._init_network(zh, g) for _ in range(2)]
                Ws.append(
                    [
                        torch.stack([nets[0][0][k], nets[1][0][k]])
                        for k in range(len(self.units) - 1)
                    ]
                )
                bs.append(
                    [
                        torch.stack([nets[0][1][k], nets[1][1][k]])
                        for k in range(len(self.units) - 1)
                    ]
                )
                adams.append(None)
            else:
                if len(state.weights) != len(self.units) - 1 or any(
                    tuple(w.shape) != (2, i, o)
                    for w, i, o in zip(state.weights, self.units[:-1], self.units[1:])
                ):
                    raise ValueError(
                        f"warm_start state does not match the architecture {self.units}"
                    )
                Ws.append([w.to(torch.complex128) for w in state.weights])
                bs.append([b.to(torch.complex128) for b in state.biases])
                adams.append(state.adam if self.transfer_adam else None)
        dev = self.device
        z = torch.from_numpy(np.stack(zs)).to(dev, cdt)
        rot, zc, a = _crack_frames(cracks, dev, cdt)
        zh = rot * (z - zc)
        nx, ny, tx, ty = (
            torch.from_numpy(v).to(dev, rdt) for v in _boundary_normals_targets(zs[0], L, T)
        )
        consts = (zh, a, z, rot, zc, nx, ny, tx, ty)
        n_layers = len(self.units) - 1
        weights = [torch.stack([w[k] for w in Ws]).to(dev, cdt) for k in range(n_layers)]
        biases = [torch.stack([b[k] for b in bs]).to(dev, cdt) for k in range(n_layers)]
        return weights, biases, consts, adams

    # -- training ---------------------------------------------------------------------------
    def _kernel(self):
        """The epoch function; with ``compile``, fused once for every population size."""
        if not self.compile:
            return _epoch
        key = (self.device.type, self.dtype)
        if key not in _COMPILED:
            _COMPILED[key] = torch.compile(_epoch, dynamic=True, fullgraph=True)
        return _COMPILED[key]

    def _train(self, weights, biases, consts, epochs: int, adams):
        """Adam on the real and imaginary parts of all weights of the population at once.

        A crack with an inherited Adam state (``adams[k]``, its parent's moments and step
        count) continues that optimisation; the others start from zero moments.
        """
        params = _to_real(weights, biases)
        rc = _real_consts(*consts)
        rdt = params[0].dtype
        m = [torch.zeros_like(p) for p in params]
        v = [torch.zeros_like(p) for p in params]
        for j, a in enumerate(adams):
            if a is not None:
                for k in range(len(params)):
                    m[k][j] = a[0][k].to(m[k])
                    v[k][j] = a[1][k].to(v[k])
        step0 = torch.tensor([0 if a is None else a[2] for a in adams], dtype=rdt, device=self.device)
        if self.kernel == "c":
            params, m, v = self._train_c(params, m, v, step0, rc, epochs)
        else:
            params, m, v = self._train_torch(params, m, v, step0, rc, epochs)
        W, b = _to_complex(params)
        with torch.no_grad():
            loss = _loss(W, b, *consts)
        return W, b, loss, (m, v, (step0 + epochs).to(torch.int64).tolist())

    def _train_torch(self, params, m, v, step0, rc, epochs: int):
        """The epochs with the torch kernel (:func:`_epoch`), one call each."""
        N = params[0].shape[0]
        rdt = params[0].dtype
        epoch_fn = self._kernel()
        b1 = torch.tensor(BETAS[0], dtype=rdt, device=self.device)
        b2 = torch.tensor(BETAS[1], dtype=rdt, device=self.device)
        for t in range(1, epochs + 1):
            step = (step0 + t).reshape(N, 1, 1, 1)
            c1 = 1.0 - b1**step
            c2 = torch.sqrt(1.0 - b2**step)
            params, m, v, _ = epoch_fn(params, m, v, c1, c2, self.lr, rc)
        return params, m, v

    def _train_c(self, params, m, v, step0, rc, epochs: int):
        """All epochs in one call of the C kernel (:func:`holocrack.hnn_c.train`)."""
        N = params[0].shape[0]
        shapes = [p.shape[1:] for p in params]
        sizes = [math.prod(s) for s in shapes]

        def flat(ts):
            return torch.cat([t.reshape(N, -1) for t in ts], 1).numpy()

        P = rc[0].shape[-1]
        consts = np.stack([t.reshape(N, P).numpy() for t in rc[:12]], 1)
        bnd = np.stack([t.numpy() for t in rc[12:]])
        arrays = [flat(params), flat(m), flat(v)]
        hnn_c.train(
            self.units[1], len(self.units) - 2, *arrays, step0.numpy(), consts, bnd,
            epochs, self.lr, BETAS, ADAM_EPS,
        )  # fmt: skip

        def unflat(a):
            parts = np.split(a, np.cumsum(sizes)[:-1], axis=1)
            return [torch.from_numpy(p.reshape(N, *s)) for p, s in zip(parts, shapes)]

        return tuple(unflat(a) for a in arrays)

    def solve_output_layer(self, cracks: Sequence[Crack], weights, biases):
        """Output layers of ``chi`` and ``gamma`` by least squares over the hidden features.

        With the hidden layers fixed, ``chi = sum_j c_j h_j + c_0`` and ``gamma = sum_j d_j
        g_j + d_0`` are linear in the output weights, and the boundary traction misfit is a
        linear least-squares problem (:func:`holocrack.trefftz.traction_columns`), solved on
        Gauss nodes of the boundary (its integral, not the training points). ``gamma``'s
        bias only adds a rigid motion and stays. Returns the new ``weights, biases``.
        """
        from .trefftz import _frames, boundary_nodes, traction_columns

        plate = self.problem.plate
        width = self.units[-2]
        zb, nx, ny, w, tx, ty = boundary_nodes(plate.L, 4 * width + 16, plate.traction)
        rot, zc, a = _frames(cracks)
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

    # -- evaluation -------------------------------------------------------------------------
    def fields(self, cracks: Sequence[Crack], states: Sequence[HNNState], points: np.ndarray):
        """Stresses, strains and displacements of trained networks at complex ``points``.

        Returns a dict of (N, P) numpy arrays: ``sxx, syy, sxy, eps_xx, eps_yy, gamma_xy,
        u_x, u_y``. Points on a crack's line segment are refused (the potentials jump there).
        """
        plate = self.problem.plate
        points = np.atleast_1d(np.asarray(points, dtype=complex))
        for k, c in enumerate(cracks):
            self.problem.check_off_crack(c, points, f"crack {k}")
        dev, cdt = self.device, self.dtype
        n_layers = len(self.units) - 1
        W = [torch.stack([s.weights[k] for s in states]).to(dev, cdt) for k in range(n_layers)]
        B = [torch.stack([s.biases[k] for s in states]).to(dev, cdt) for k in range(n_layers)]
        z = torch.from_numpy(points).to(dev, cdt)[None, :].expand(len(cracks), -1)
        rot, zc, a = _crack_frames(cracks, dev, cdt)
        zh = rot * (z - zc)
        with torch.no_grad():
            phi, dphi, ddphi, omega, domega = potentials(zh, a, W, B)
            sxx, syy, sxy = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
            u = displacements_from_potentials(plate, z, zh, rot, zc, phi, dphi, omega)
        exx, eyy, gxy = strain_from_stress(plate, sxx, syy, sxy)
        out = dict(
            sxx=sxx, syy=syy, sxy=sxy, eps_xx=exx, eps_yy=eyy, gamma_xy=gxy, u_x=u.real, u_y=u.imag
        )
        return {k: t.double().cpu().numpy() for k, t in out.items()}

    def sif(self, cracks: Sequence[Crack], states: Sequence[HNNState]) -> np.ndarray:
        """``(K_I, K_II)`` at ``tip_plus`` and ``tip_minus`` of each crack, shape (N, 2, 2).

        With ``phi_hat = chi R + gamma`` the tip field gives ``K_I - i K_II = 2 sqrt(pi a)
        chi(+-a)`` at both tips, each in its own tip frame (x' ahead of the tip, y' so that
        the frame is right-handed): the stress-intensity factors follow from ``chi`` alone.
        """
        out = np.zeros((len(cracks), 2, 2))
        for k, (c, s) in enumerate(zip(cracks, states)):
            x = torch.tensor([c.a, -c.a], dtype=torch.complex128).reshape(1, 1, 2, 1)
            W = [w[None].to(torch.complex128) for w in s.weights]
            B = [b[None].to(torch.complex128) for b in s.biases]
            with torch.no_grad():
                chi = mlp_with_derivatives(x, W, B, order=0)[0][0, 0].numpy()
            K = 2.0 * math.sqrt(math.pi * c.a) * chi
            out[k, :, 0] = K.real
            out[k, :, 1] = -K.imag
        return out

    def evaluate(
        self,
        cracks: Sequence[Crack],
        *,
        points: np.ndarray | None = None,
        warm_start: Sequence[HNNState | None] | None = None,
        epochs: int | None = None,
        seed: int | Sequence[int] = 0,
        outputs: Collection[str] | None = None,
    ) -> Responses:
        """Train the two networks of every crack and return their responses at ``points``.

        ``warm_start[k]`` (an :class:`HNNState`, e.g. a parent's ``Responses.states[k]``)
        starts crack ``k`` from those weights and trains ``transfer_epochs`` (default 50);
        ``None`` trains fresh for ``epochs`` (default 200). ``epochs`` overrides both.
        ``seed`` (one int for all, or one per crack) fixes crack ``k``'s boundary points
        and initial weights: crack ``k`` gives the same numbers alone or in any population.
        Every output is computed (they cost little beside the training); ``outputs`` only
        selects those returned.
        """
        t0, c0 = time.perf_counter(), time.process_time()
        asked = check_outputs(outputs)
        cracks = list(cracks)
        if not cracks:
            raise ValueError("evaluate needs at least one crack")
        for k, c in enumerate(cracks):
            self.problem.check_crack(c, f"cracks[{k}]")
        N = len(cracks)
        seeds = [int(seed)] * N if np.isscalar(seed) else [int(s) for s in seed]
        if len(seeds) != N:
            raise ValueError(f"seed has {len(seeds)} entries for {N} cracks")
        warm = [None] * N if warm_start is None else list(warm_start)
        if len(warm) != N:
            raise ValueError(f"warm_start has {len(warm)} entries for {N} cracks")
        if epochs is not None and (int(epochs) != epochs or epochs < 0):
            raise ValueError(f"epochs must be a non-negative integer, got {epochs!r}")
        pts = (
            self.problem.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        )

        states: list[HNNState | None] = [None] * N
        losses = np.zeros(N)
        groups: dict[int, list[int]] = {}
        for k, w in enumerate(warm):
            n_ep = (
                epochs
                if epochs is not None
                else (self.epochs if w is None else self.transfer_epochs)
            )
            groups.setdefault(int(n_ep), []).append(k)
        for n_ep, idx in groups.items():
            weights, biases, consts, adams = self._setup(
                [cracks[k] for k in idx], [seeds[k] for k in idx], [warm[k] for k in idx]
            )
            W, B, loss, (m, v, step) = self._train(weights, biases, consts, n_ep, adams)
            if self.output == "lstsq":
                W, B = self.solve_output_layer([cracks[k] for k in idx], W, B)
                with torch.no_grad():
                    loss = _loss(W, B, *consts)
            for j, k in enumerate(idx):
                states[k] = HNNState(
                    [w[j].cpu().to(torch.complex128) for w in W],
                    [b[j].cpu().to(torch.complex128) for b in B],
                    ([t[j].cpu() for t in m], [t[j].cpu() for t in v], step[j])
                    if self.transfer_adam
                    else None,
                )
                losses[k] = float(loss[j])
        f = self.fields(cracks, states, pts)
        strains = np.stack([f["eps_xx"], f["eps_yy"], f["gamma_xy"]], axis=-1)
        disp = np.stack([f["u_x"], f["u_y"]], axis=-1)
        return Responses(
            strains=strains,
            displacements=disp,
            sif=self.sif(cracks, states),
            loss=losses,
            states=states,
            wall_seconds=time.perf_counter() - t0,
            cpu_seconds=time.process_time() - c0,
        ).keep(asked)


def warm_up(
    device: str | torch.device = "cpu",
    dtype: torch.dtype = torch.complex128,
    kernel: str = "auto",
    compile: bool | None = None,
) -> None:
    """Build the C kernel, or compile the torch kernel, before anything is timed.

    Runs one epoch at populations 1 and 2 (the torch kernel's symbolic size then serves the
    larger ones), so that neither the C build (about a second, cached on disk) nor the
    torch compile (a minute or two, cached) lands in the CPU seconds of a process's first
    detection.
    """
    from .experiments import experiment

    exp = experiment(1, load_data=False)
    model = HNNModel(exp.problem, epochs=1, dtype=dtype, device=device, kernel=kernel, compile=compile)
    for n in (1, 2):
        model.evaluate([exp.crack] * n, seed=list(range(n)))
