"""The paper's HNN with an edge crack: its networks in the one-tip form (issue 23).

The paper's conclusions call the edge crack "straightforward". This module tests that claim
the direct way: the HNN of :mod:`holocrack.hnn_network` (two complex MLPs ``chi`` and
``gamma``, ``exp`` activations, the paper's width, depth, initialisation, ``N_sigma`` random
boundary points, Adam) with Rice's internal ``R = sqrt(z - a) sqrt(z + a)`` replaced by the
one-tip ``R = sqrt(z)`` in the tip frame of an :class:`holocrack.edge.EdgeCrack`, exactly as
the Trefftz model of :mod:`holocrack.trefftz_edge` does: the faces are traction free by
construction and the networks learn the outer boundary. The only other change is that the
networks' inputs are tip-frame points, where the internal crack's are centred on the crack.

It trains with torch's autograd and ``torch.optim.Adam`` on the complex weights, one crack at
a time (the C kernel of :mod:`holocrack.hnn_c` is written for the internal crack), and gives
strains and ``K_I - i K_II = sqrt(2 pi) chi(0)``. No lightning poles: a network is what the
paper has. :func:`edge_potentials` repeats the five lines of
:func:`holocrack.hnn_network.potentials` around another ``R`` until the next recompute of the
run store (``hnn_network.py`` is in stored runs' provenance), when that function should take
the root as an argument.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence

import numpy as np
import torch

from .edge import EdgeCrack, checked_evaluation
from .hnn_network import boundary_normals_targets, boundary_points, init_network, mlp_with_derivatives
from .potentials import rice_potentials, stresses_from_potentials
from .problem import Problem, strain_from_stress
from .responses import Responses

__all__ = ["EdgeHNN", "edge_potentials"]


def edge_potentials(zh: torch.Tensor, weights, biases):
    """Tip-frame potentials ``phi_hat, phi_hat', phi_hat'', omega_hat, omega_hat'`` of the two
    networks in the one-tip form (``R = sqrt(z)``), at ``zh`` (N, P); ``weights, biases`` as
    :func:`holocrack.hnn_network.potentials`'s."""
    x = torch.stack([zh, zh.conj()], dim=1).reshape(zh.shape[0], 1, -1, 1)
    g = mlp_with_derivatives(x, weights, biases, order=2)
    P = zh.shape[1]
    chi, gam = [t[:, 0, :P] for t in g], [t[:, 1, :P] for t in g]
    chi_c, gam_c = [t[:, 0, P:].conj() for t in g], [t[:, 1, P:].conj() for t in g]
    R = torch.sqrt(zh)
    return rice_potentials(R, 0.5 / R, -0.25 / (R * R * R), chi, gam, chi_c, gam_c)


class EdgeHNN:
    """The paper's HNN with an edge crack (module notes). ``width``, ``depth``, ``epochs``,
    ``lr``, ``n_boundary`` (``N_sigma``, a quarter per edge), ``beta`` and ``m_e`` (the
    initialisation) as :class:`holocrack.hnn.HNNModel`'s, the paper's by default."""

    supports_transfer = False
    supports_least_squares = False

    def __init__(self, problem: Problem, *, width: int = 10, depth: int = 3, epochs: int = 200,
                 lr: float = 1e-2, n_boundary: int = 300, beta: float = 0.5,
                 m_e: int = 3) -> None:  # fmt: skip
        problem.plate.check_paper("the edge-crack HNN")
        for name, v in (("width", width), ("depth", depth), ("epochs", epochs),
                        ("n_boundary", n_boundary)):  # fmt: skip
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if n_boundary % 4:
            raise ValueError(f"n_boundary must be a multiple of 4, got {n_boundary}")
        self.problem, self.epochs, self.lr, self.n_boundary = problem, epochs, float(lr), n_boundary
        self.units = [1] + [width] * depth + [1]
        self.beta, self.m_e = float(beta), int(m_e)

    def frozen(self, crack: EdgeCrack) -> EdgeHNN:
        return self

    def _frame(self, crack: EdgeCrack) -> tuple[torch.Tensor, torch.Tensor]:
        rot = torch.tensor([[complex(np.exp(-1j * crack.alpha))]], dtype=torch.complex128)
        return rot, torch.tensor([[crack.tip]], dtype=torch.complex128)

    def train(self, crack: EdgeCrack, seed: int = 0, epochs: int | None = None):
        """The networks' weights and biases after ``epochs`` (default the model's) of Adam on
        the boundary traction misfit (eq. (9)), and the final misfit."""
        plate = self.problem.plate
        g = torch.Generator().manual_seed(int(seed))
        zb = boundary_points(plate.L, self.n_boundary // 4, g)
        nx, ny, tx, ty = (torch.from_numpy(v) for v in boundary_normals_targets(zb, plate.L,
                                                                                 plate.traction))
        rot, zc = self._frame(crack)
        z = torch.from_numpy(zb)[None, :]
        zh = rot * (z - zc)
        nets = [init_network(zh, self.units, self.beta, self.m_e, g) for _ in range(2)]
        params = [torch.stack([nets[0][i][k], nets[1][i][k]])[None].requires_grad_()
                  for i in (0, 1) for k in range(len(self.units) - 1)]  # fmt: skip
        n = len(self.units) - 1
        opt = torch.optim.Adam(params, lr=self.lr)
        for _ in range(self.epochs if epochs is None else epochs):
            opt.zero_grad()
            loss = self._loss(params[:n], params[n:], zh, z, rot, zc, nx, ny, tx, ty)
            loss.backward()
            opt.step()
        with torch.no_grad():
            loss = self._loss(params[:n], params[n:], zh, z, rot, zc, nx, ny, tx, ty)
        return [p.detach() for p in params[:n]], [p.detach() for p in params[n:]], float(loss)

    @staticmethod
    def _loss(weights, biases, zh, z, rot, zc, nx, ny, tx, ty) -> torch.Tensor:
        _, dphi, ddphi, _, domega = edge_potentials(zh, weights, biases)
        sxx, syy, sxy = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
        rx, ry = sxx * nx + sxy * ny - tx, sxy * nx + syy * ny - ty
        return (rx * rx + ry * ry).mean()

    def evaluate(self, cracks: Sequence[EdgeCrack], *, points: np.ndarray | None = None,
                 warm_start: Sequence | None = None, epochs: int | None = None,
                 seed: int | Sequence[int] = 0, outputs: Collection[str] | None = None,
                 ) -> Responses:  # fmt: skip
        """Train on each crack (seed ``seed``, or one per crack) and return the strains and
        ``(K_I, K_II)`` (``sif`` (N, 1, 2)) at ``points`` (default the sensors), the final
        misfit as ``loss``; displacements are not computed (refused by name)."""
        t0, c0 = time.perf_counter(), time.process_time()
        asked, cracks, pts = checked_evaluation("HNN", self.problem.plate.L,
                                                self.problem.sensors.z, cracks, points, outputs)
        seeds = [seed] * len(cracks) if isinstance(seed, int) else list(seed)
        strains, sif, loss = [], [], []
        for c, s in zip(cracks, seeds, strict=True):
            W, b, misfit = self.train(c, s, epochs)
            rot, zc = self._frame(c)
            z = torch.from_numpy(pts)[None, :]
            with torch.no_grad():
                zh = rot * (z - zc)
                _, dphi, ddphi, _, domega = edge_potentials(zh, W, b)
                st = stresses_from_potentials(z, zh, rot, zc, dphi, ddphi, domega)
                chi0 = mlp_with_derivatives(torch.zeros(1, 1, 1, 1, dtype=torch.complex128), W, b,
                                            order=0)[0][0, 0, 0]  # fmt: skip
            strains.append(np.stack(strain_from_stress(self.problem.plate,
                                                       *(t[0].numpy() for t in st)), axis=-1))  # fmt: skip
            k = math.sqrt(2.0 * math.pi) * complex(chi0)
            sif.append([[k.real, -k.imag]])
            loss.append(misfit)
        return Responses(strains=np.stack(strains) if "strains" in asked else None,
                         displacements=None, sif=np.array(sif) if "sif" in asked else None,
                         loss=np.array(loss), wall_seconds=time.perf_counter() - t0,
                         cpu_seconds=time.process_time() - c0)  # fmt: skip
