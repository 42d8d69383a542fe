"""The torch training kernel of the HNN: the loss in real arithmetic, autograd, Adam.

What :class:`holocrack.hnn.HNNModel` runs where the C kernel (:mod:`holocrack.hnn_c`) does
not apply: on CUDA, in complex64, and on CPUs without a C compiler. One epoch is the loss of
eq. (9) for every crack of the population, its weight gradients and an Adam step; the
numbers are those of the complex formulation (:func:`holocrack.hnn_network.traction_loss`),
laid out for speed:

* the loss (:func:`training_loss`) works in real arithmetic with the points on the last
  axis (small batched matrix products are five times faster that way round) and one matrix
  product per layer for all derivative streams, split by reshape and ``unbind`` (autograd
  stacks their adjoints; slices would scatter them into zeros);
* ``phi'``, ``phi''`` and ``omega'`` come from forward-mode propagation of the complex
  derivatives through the MLP (``d exp(s) = exp(s) ds``), not from nested autograd;
* the weight gradients are autograd's (``torch.func.grad_and_value``); Adam (Kingma & Ba,
  torch's defaults) is written out, and each epoch (loss, gradients, Adam step) is one
  function (:func:`epoch`) that ``torch.compile`` fuses, backward pass included;
* what does not change between epochs (boundary points in the crack frame, normals, target
  tractions, ``R, R', R''``, the rotation factors) is computed once per evaluation
  (:func:`real_consts`).

The parameters are real: ``[Wr, Wi, br, bi]`` per layer, transposed (:func:`to_real`).
"""

from __future__ import annotations

import torch

from .potentials import rice

__all__ = [
    "ADAM_EPS",
    "BETAS",
    "epoch",
    "epoch_function",
    "real_consts",
    "to_complex",
    "to_real",
    "train",
    "training_loss",
]

#: Adam's ``beta1, beta2`` and ``eps`` (torch's defaults), shared with the C kernel.
BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8
_COMPILED: dict[tuple, object] = {}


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
    """The first layer and its ``exp`` for the five streams of :func:`training_loss`.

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


def training_loss(params: list[torch.Tensor], consts: tuple) -> torch.Tensor:
    """Per-crack loss (eq. (9)) in real arithmetic: what the torch kernel differentiates.

    The same numbers as :func:`holocrack.hnn_network.traction_loss`, laid out for speed: the
    two networks and their first and second derivatives by forward-mode propagation
    (``d exp(s) = exp(s) ds``) for two streams, the boundary points ``z`` (value, ``'``,
    ``''``) and their conjugates (value, ``'``, for the double conjugates of eq. (6)); points
    on the last axis, one matrix product per layer for all five streams. Its gradient comes
    from autograd (:func:`epoch`); tested against autograd of the complex formulation.

    ``params`` is ``[Wr, Wi, br, bi]`` per layer, transposed: (N, 2, n_out, n_in) and
    (N, 2, n_out, 1), network 0 ``chi``, 1 ``gamma``; ``consts`` from :func:`real_consts`.
    Returns the losses (N,).
    """
    streams = _first_layer(*params[:4], consts[0], consts[1])
    for k in range(4, len(params) - 4, 4):  # the hidden layers after the first
        streams = _activate(_linear(*params[k : k + 4], streams))
    return _head(_linear(*params[-4:], streams), consts)


def _loss_sum(params: list[torch.Tensor], consts: tuple):
    """``sum`` of :func:`training_loss` over the population (what is differentiated; the
    cracks do not share parameters), and the losses (N,) as auxiliary output."""
    loss = training_loss(params, consts)
    return loss.sum(), loss


def real_consts(zh, a, z, rot, zc, nx, ny, tx, ty) -> tuple[torch.Tensor, ...]:
    """What :func:`training_loss` needs, computed once per evaluation, as real tensors.

    With ``phi'' = rot phi_hat''`` and ``psi' = rot^2 (omega_hat' - phi_hat') -
    rot (rot zh + conj(zc)) phi_hat''`` (eq. (7)):
    ``conj(z) phi'' + psi' = A phi_hat'' + B (omega_hat' - phi_hat')`` with
    ``A = rot (conj(z) - rot zh - conj(zc))`` and ``B = rot^2``.
    """
    x = zh[:, None, None, :]
    R, dR, ddR = rice(zh, a, torch)
    A = rot * (z.conj() - rot * zh - zc.conj())
    B = (rot * rot).expand_as(A)
    out = [x.real, x.imag]
    for t in (R, dR, ddR, A, B):
        out += [t.real.contiguous(), t.imag.contiguous()]
    return tuple(out) + (nx, ny, tx, ty)


def epoch(
    params: list[torch.Tensor],
    m: list[torch.Tensor],
    v: list[torch.Tensor],
    c1: torch.Tensor,
    c2: torch.Tensor,
    lr: float,
    consts: tuple,
):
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


def to_real(weights: list[torch.Tensor], biases: list[torch.Tensor]) -> list[torch.Tensor]:
    """Complex per-layer ``weights, biases`` to the flat transposed ``[Wr, Wi, br, bi, ...]``."""
    out = []
    for W, b in zip(weights, biases):
        W, b = W.transpose(-1, -2), b.transpose(-1, -2)
        out += [W.real.contiguous(), W.imag.contiguous(), b.real.contiguous(), b.imag.contiguous()]
    return out


def to_complex(params: list[torch.Tensor]) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """Inverse of :func:`to_real`: ``(weights, biases)``."""
    W = [
        torch.complex(params[i], params[i + 1]).transpose(-1, -2) for i in range(0, len(params), 4)
    ]
    b = [
        torch.complex(params[i + 2], params[i + 3]).transpose(-1, -2)
        for i in range(0, len(params), 4)
    ]
    return W, b


def epoch_function(device: torch.device, dtype: torch.dtype, compile: bool):
    """:func:`epoch`; with ``compile``, fused once per device type and dtype for every
    population size (a symbolic size: one to two minutes, cached on disk)."""
    if not compile:
        return epoch
    key = (device.type, dtype)
    if key not in _COMPILED:
        _COMPILED[key] = torch.compile(epoch, dynamic=True, fullgraph=True)
    return _COMPILED[key]


def train(
    params: list[torch.Tensor],
    m: list[torch.Tensor],
    v: list[torch.Tensor],
    step0: torch.Tensor,
    consts: tuple,
    epochs: int,
    lr: float,
    compile: bool,
):
    """``epochs`` Adam epochs of the whole population with :func:`epoch`, one call each.

    ``params, m, v`` as :func:`epoch` takes them, ``step0`` (N,) the Adam step counts
    before the call (real, on the parameters' device), ``consts`` from :func:`real_consts`.
    Returns the new ``params, m, v``.
    """
    N = params[0].shape[0]
    rdt, device = params[0].dtype, params[0].device
    epoch_fn = epoch_function(device, rdt, compile)
    b1 = torch.tensor(BETAS[0], dtype=rdt, device=device)
    b2 = torch.tensor(BETAS[1], dtype=rdt, device=device)
    for t in range(1, epochs + 1):
        step = (step0 + t).reshape(N, 1, 1, 1)
        c1 = 1.0 - b1**step
        c2 = torch.sqrt(1.0 - b2**step)
        params, m, v, _ = epoch_fn(params, m, v, c1, c2, lr, consts)
    return params, m, v
