"""The one way to evaluate a model response for a population of cracks.

Every forward model (the HNN of :mod:`holocrack.hnn`, the XFEM of :mod:`holocrack.xfem`,
the reference finite elements of :mod:`holocrack.fem`, the Trefftz model of
:mod:`holocrack.trefftz`) implements :class:`Model`, so the
genetic search never knows which model it drives.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .problem import Crack, Problem

__all__ = ["OUTPUTS", "Model", "Responses", "check_outputs"]

#: The fields of :class:`Responses` that ``Model.evaluate(..., outputs=...)`` may ask for.
OUTPUTS = ("strains", "displacements", "sif")


def check_outputs(outputs: Collection[str] | None) -> frozenset[str]:
    """The set of requested outputs: all of :data:`OUTPUTS` for ``None``; an unknown name or
    an empty request is an error."""
    if outputs is None:
        return frozenset(OUTPUTS)
    if isinstance(outputs, str):
        outputs = (outputs,)
    asked = frozenset(outputs)
    unknown = sorted(asked - set(OUTPUTS))
    if unknown or not asked:
        raise ValueError(f"outputs must be a non-empty subset of {OUTPUTS}, got {outputs!r}")
    return asked


@dataclass
class Responses:
    """Model response for a population of ``N`` cracks at ``n`` points.

    Attributes
    ----------
    strains : (N, n, 3) ``eps_xx, eps_yy, gamma_xy`` (engineering shear), dimensionless.
        This and the next two are ``None`` when the evaluation did not ask for them
        (``outputs``): a model computes only what it is asked for.
    displacements : (N, n, 2) ``u_x, u_y`` (length), defined up to a rigid-body motion
        (each model removes it its own documented way).
    sif : (N, 2, 2) stress intensity factors, ``sif[k, t] = (K_I, K_II)`` at tip ``t``
        (0: ``tip_plus``, 1: ``tip_minus``), in stress x sqrt(length).
    loss : (N,) final training loss (eq. (9)) for the HNN, the mean squared boundary
        traction misfit for the Trefftz model; NaN for the FE models.
    states : per crack, what a later evaluation may start from (the trained HNN weights);
        ``None`` where the model has no such state.
    wall_seconds, cpu_seconds : time of the whole evaluation (all ``N`` cracks).
    converged : (N,) False where the model's own accuracy check failed (the Trefftz fit
        did not meet its tolerance): that crack's response is not to be trusted to it.
        Models without such a check report True.
    """

    strains: np.ndarray | None
    displacements: np.ndarray | None
    sif: np.ndarray | None
    loss: np.ndarray
    states: list[Any] = field(default_factory=list)
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0
    converged: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.converged is None:
            self.converged = np.ones(len(self), dtype=bool)

    def keep(self, asked: Collection[str]) -> Responses:
        """This response with the outputs not in ``asked`` (:func:`check_outputs`) set to
        ``None``: for models that compute every output at once."""
        for name in OUTPUTS:
            if name not in asked:
                setattr(self, name, None)
        return self

    def __len__(self) -> int:
        return int(self.loss.shape[0])


class Model(Protocol):
    """A forward model: strains, displacements and SIFs of a plate with one crack."""

    problem: Problem
    #: True when ``warm_start`` states shorten later evaluations (transfer learning).
    supports_transfer: bool
    #: True when the responses are deterministic and smooth in the tips, so that least squares
    #: through them converges (the refinement, the GA's polish).
    supports_least_squares: bool

    def frozen(self, crack: Crack) -> Model:
        """This model with its automatic resolution fixed at the one it picks for ``crack``
        (itself when it has none): smooth residuals for least squares near ``crack``."""
        ...

    def evaluate(
        self,
        cracks: Sequence[Crack],
        *,
        points: np.ndarray | None = None,
        warm_start: Sequence[Any] | None = None,
        epochs: int | None = None,
        seed: int | Sequence[int] = 0,
        outputs: Collection[str] | None = None,
    ) -> Responses:
        """Responses of each crack at ``points`` (complex, default: the problem's sensors).

        ``warm_start`` (one state or ``None`` per crack), ``epochs`` and ``seed`` matter
        only for trained models; deterministic solvers accept and ignore them. ``outputs``
        (default: all of :data:`OUTPUTS`) names the fields to compute; the others are
        ``None`` (the genetic search asks for the strains alone).
        """
        ...
