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

The model (:class:`HNNModel`) sets up, trains and evaluates; its pieces live beside it:

* :mod:`holocrack.hnn_network`: the complex formulation (the networks with their
  forward-mode derivatives, the potentials, the loss), which evaluates trained networks
  anywhere (sensors, fields, SIFs) and is the independent reference of the tests;
* :mod:`holocrack.hnn_torch`: the torch training kernel (the loss in real arithmetic,
  autograd's gradients, Adam (Kingma & Ba, torch's defaults, lr 1e-2) written out, each epoch
  one function that ``torch.compile`` fuses), for CUDA, complex64 and CPUs without a C
  compiler;
* :mod:`holocrack.hnn_c`: the C training kernel, the one hand-written reverse pass: on the
  CPU, in float64, all epochs of all cracks in one call (the same computation, block by
  block of four points inside the L1 cache: 0.14 s for a fresh 200-epoch evaluation on one
  core, against about 0.4 s for the compiled torch kernel).

Speed (the reason for this shape): the whole population trains at once (every tensor has a
leading crack axis ``N`` and a network axis, ``chi``, ``gamma``; crack ``k``'s numbers equal
training it alone), and what does not change between epochs (boundary points in the crack
frame, normals, target tractions, ``R, R', R''``, the rotation factors) is computed once per
evaluation. Both kernels' gradients are tested against autograd through the complex
formulation.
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

from . import hnn_c, hnn_torch
from .experiments import experiment
from .hnn_network import (
    boundary_normals_targets,
    boundary_points,
    init_network,
    mlp_with_derivatives,
    potentials,
    solve_output_layer,
    traction_loss,
)
from .potentials import crack_frames, displacements_from_potentials, stresses_from_potentials
from .problem import Crack, Problem, strain_from_stress
from .responses import Responses, check_outputs

__all__ = [
    "HNNModel",
    "HNNState",
    "boundary_points",
    "mlp_with_derivatives",
    "potentials",
    "warm_up",
]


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


def _crack_frames(cracks: Sequence[Crack], device: torch.device, dtype: torch.dtype):
    """The crack frames ``rot, zc, a`` (eq. (8), :func:`holocrack.potentials.crack_frames`,
    built in float64), each (N, 1), cast to ``device`` and ``dtype``."""
    return tuple(torch.from_numpy(t).to(device, dtype) for t in crack_frames(cracks))


def _choose_kernel(kernel: str, device: torch.device, dtype: torch.dtype, width: int, depth: int) -> str:
    """The training kernel of :class:`HNNModel` (see its ``kernel``): ``"c"`` or ``"torch"``."""
    if kernel not in ("auto", "c", "torch"):
        raise ValueError(f"kernel must be 'auto', 'c' or 'torch', got {kernel!r}")
    c_applies = device.type == "cpu" and dtype == torch.complex128
    if kernel == "c" and not c_applies:
        raise ValueError("kernel='c' needs device='cpu' and dtype=torch.complex128")
    if kernel != "torch" and c_applies:
        try:
            hnn_c.load(width, depth)
            return "c"
        except hnn_c.KernelUnavailable as e:
            if kernel == "c":
                raise
            warnings.warn(f"{e}\nthe HNN trains with the (slower) torch kernel", stacklevel=3)
    return "torch"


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
        CPU and complex128 only), ``"torch"`` (:mod:`holocrack.hnn_torch`, any device and
        dtype), or ``"auto"`` (default): ``"c"`` where it applies and builds, else
        ``"torch"`` with a warning. Both compute the same epoch; their numbers differ by round-off.
    compile : fuse the torch kernel's epoch with ``torch.compile`` (default: on, unless the
        environment sets ``HOLOCRACK_COMPILE=0``). The first evaluation compiles, with a
        symbolic population size (one to two minutes, cached on disk for later processes).
    output : ``"adam"`` (default, the paper: every layer trained by Adam) or ``"lstsq"``:
        after the Adam epochs, the output layers of ``chi`` and ``gamma`` (the weights on the
        last hidden features and the bias) are replaced by the linear least-squares fit of
        the boundary tractions (:func:`holocrack.hnn_network.solve_output_layer`), the
        Trefftz method (:mod:`holocrack.trefftz`) over the trained features.
    """

    supports_transfer = True
    #: The least-squares refinement and the GA polish need a deterministic smooth model; a
    #: trained network is neither (its numbers depend on the seed and the epochs).
    supports_least_squares = False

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
        problem.plate.check_paper("the HNN")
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
        self.kernel = _choose_kernel(kernel, self.device, dtype, int(width), int(depth))

    def frozen(self, crack: Crack) -> HNNModel:
        """The model to refine ``crack`` with: itself (it has no automatic resolution)."""
        return self

    # -- initialisation -------------------------------------------------------------------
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
                nets = [init_network(zh, self.units, self.beta, self.m_e, g) for _ in range(2)]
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
            torch.from_numpy(v).to(dev, rdt) for v in boundary_normals_targets(zs[0], L, T)
        )
        consts = (zh, a, z, rot, zc, nx, ny, tx, ty)
        n_layers = len(self.units) - 1
        weights = [torch.stack([w[k] for w in Ws]).to(dev, cdt) for k in range(n_layers)]
        biases = [torch.stack([b[k] for b in bs]).to(dev, cdt) for k in range(n_layers)]
        return weights, biases, consts, adams

    # -- training ---------------------------------------------------------------------------
    def _train(self, weights, biases, consts, epochs: int, adams):
        """Adam on the real and imaginary parts of all weights of the population at once.

        A crack with an inherited Adam state (``adams[k]``, its parent's moments and step
        count) continues that optimisation; the others start from zero moments.
        """
        params = hnn_torch.to_real(weights, biases)
        rc = hnn_torch.real_consts(*consts)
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
        W, b = hnn_torch.to_complex(params)
        with torch.no_grad():
            loss = traction_loss(W, b, *consts)
        return W, b, loss, (m, v, (step0 + epochs).to(torch.int64).tolist())

    def _train_torch(self, params, m, v, step0, rc, epochs: int):
        """The epochs with the torch kernel (:func:`holocrack.hnn_torch.train`)."""
        return hnn_torch.train(params, m, v, step0, rc, epochs, self.lr, self.compile)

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
            epochs, self.lr, hnn_torch.BETAS, hnn_torch.ADAM_EPS,
        )  # fmt: skip

        def unflat(a):
            parts = np.split(a, np.cumsum(sizes)[:-1], axis=1)
            return [torch.from_numpy(p.reshape(N, *s)) for p, s in zip(parts, shapes)]

        return tuple(unflat(a) for a in arrays)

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
        seeds, warm = self._check_evaluation(cracks, warm_start, epochs, seed)
        pts = (
            self.problem.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        )
        states, losses = self._fit(cracks, seeds, warm, epochs)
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

    def _check_evaluation(self, cracks: list[Crack], warm_start, epochs: int | None, seed):
        """The arguments of :meth:`evaluate`, checked: one seed and one warm start per crack."""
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
        return seeds, warm

    def _fit(self, cracks: list[Crack], seeds: list[int], warm: list, epochs: int | None):
        """Train every crack: the states and the final losses (N,).

        The cracks train in one population per epoch count (``epochs``, else ``epochs`` of
        the model for fresh cracks and ``transfer_epochs`` for warm-started ones).
        """
        N = len(cracks)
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
                W, B = solve_output_layer(self.problem.plate, [cracks[k] for k in idx], W, B)
                with torch.no_grad():
                    loss = traction_loss(W, B, *consts)
            for j, k in enumerate(idx):
                states[k] = HNNState(
                    [w[j].cpu().to(torch.complex128) for w in W],
                    [b[j].cpu().to(torch.complex128) for b in B],
                    ([t[j].cpu() for t in m], [t[j].cpu() for t in v], step[j])
                    if self.transfer_adam
                    else None,
                )
                losses[k] = float(loss[j])
        return states, losses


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
    exp = experiment(1, load_data=False)
    model = HNNModel(exp.problem, epochs=1, dtype=dtype, device=device, kernel=kernel, compile=compile)
    for n in (1, 2):
        model.evaluate([exp.crack] * n, seed=list(range(n)))
