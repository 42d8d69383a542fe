"""Where to put the sensors (beyond the paper, issue 21): a layout that best determines a
crack anywhere in the search space.

The information a sensor set ``S`` carries about a crack's tips ``p`` (4 genes) is, to first
order, ``M(p) = sum_{s in S} J_s(p)^T J_s(p)``, ``J_s`` the Jacobian (3 x 4) of sensor
``s``'s three strains weighted by the noise of eq. (19) (:class:`holocrack.refine.Residuals`,
the Trefftz model): the linearised covariance of the tips is ``m^2 M^-1``
(:func:`holocrack.refine.uncertainty`). :func:`propose` picks ``n`` sensors from candidate
positions greedily for the D-optimal criterion averaged over cracks drawn from the search
space, ``mean_c log det M(p_c)`` (each step adds the candidate that raises it most, by the
matrix determinant lemma ``log det(M + A^T A) = log det M + log det(I + A M^-1 A^T)``). A
candidate on or next to a crack (:data:`CLEARANCE`) tells nothing of that crack. The noise
weights are those of the candidate set's strains, an approximation: :func:`tip_spread`
measures any layout exactly, as the refinement would, per crack.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .ga import random_cracks
from .problem import Crack, Plate, Problem, SearchSpace, Sensors
from .refine import Residuals, uncertainty
from .trefftz import TrefftzModel

__all__ = ["CLEARANCE", "DEGREE", "candidate_grid", "design_cracks", "propose", "tip_spread"]

#: A candidate this close to a crack (times L) carries no information about it.
CLEARANCE = 0.02
#: The Trefftz degree of the design's Jacobians (the visibility map's).
DEGREE = 32
#: Regularisation of the information matrices before any sensor is chosen.
_RIDGE = 1e-12


def candidate_grid(plate: Plate, n: int = 25, margin: float = 0.05) -> np.ndarray:
    """An ``n x n`` grid of candidate positions (complex) over the plate ``[-L, L] x [-H,
    H]``, ``margin`` (times L) inside its edges."""
    if n < 2:
        raise ValueError(f"the candidate grid needs n >= 2 points a side, got {n}")
    x = np.linspace(-(plate.L - margin * plate.L), plate.L - margin * plate.L, n)
    y = np.linspace(-(plate.H - margin * plate.L), plate.H - margin * plate.L, n)
    return (x[None, :] + 1j * y[:, None]).ravel()


def design_cracks(search: SearchSpace, n: int, seed: int) -> list[Crack]:
    """``n`` cracks drawn as the search's initial population is (:func:`holocrack.ga.random_cracks`)."""
    return random_cracks(n, search, np.random.default_rng(seed))


def _jacobians(plate: Plate, search: SearchSpace, candidates: np.ndarray,
               cracks: Sequence[Crack]) -> np.ndarray:  # fmt: skip
    """The weighted Jacobians (n_cracks, n_candidates, 3, 4); zero at candidates within
    :data:`CLEARANCE` of the crack."""
    problem = Problem(plate, Sensors(candidates, np.zeros((len(candidates), 3))), search)
    model = TrefftzModel(problem, degree=DEGREE)
    out = np.zeros((len(cracks), len(candidates), 3, 4))
    for k, crack in enumerate(cracks):
        near = crack.distance(candidates) < CLEARANCE * plate.L
        strains = model.evaluate([crack], outputs=("strains",)).strains[0]
        strains[near] = 0.0
        _, J = Residuals(model, strains, plate.L).both(crack.as_array())
        J = J.reshape(len(candidates), 3, 4)
        J[near] = 0.0
        out[k] = J
    return out


def _gains(J: np.ndarray, Minv: np.ndarray) -> np.ndarray:
    """Mean over cracks of ``log det(I + A M^-1 A^T)`` for each candidate's ``A`` (3 x 4)."""
    B = np.einsum("kcij,kjl,kcml->kcim", J, Minv, J)
    sign, logdet = np.linalg.slogdet(np.eye(3) + B)
    return logdet.mean(axis=0)


def propose(plate: Plate, search: SearchSpace, n: int, cracks: Sequence[Crack],
            candidates: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """``n`` sensor positions (complex, in the order chosen) from ``candidates`` (default
    :func:`candidate_grid`) maximising the mean D-criterion over ``cracks`` (module notes)."""
    candidates = candidate_grid(plate) if candidates is None else np.asarray(candidates, complex)
    if not 1 <= n <= len(candidates):
        raise ValueError(f"sensors must be between 1 and the {len(candidates)} candidates, got {n}")
    if not cracks:
        raise ValueError("the design needs at least one crack to average over")
    J = _jacobians(plate, search, candidates, cracks)
    M = np.repeat(_RIDGE * np.eye(4)[None], len(cracks), axis=0)
    chosen: list[int] = []
    for _ in range(n):  # one sensor a step: n steps
        gains = _gains(J, np.linalg.inv(M))
        gains[chosen] = -np.inf
        best = int(np.argmax(gains))
        chosen.append(best)
        M = M + np.einsum("kij,kil->kjl", J[:, best], J[:, best])
    return candidates[chosen]


def tip_spread(plate: Plate, search: SearchSpace, sensors: np.ndarray, cracks: Sequence[Crack],
               noise: float) -> np.ndarray:  # fmt: skip
    """Per crack, the linearised standard deviation of the tips at noise level ``noise``
    (:func:`holocrack.refine.uncertainty` of noise-free data at the sensors ``sensors``), the
    root mean square of the two tips' position deviations; NaN where the crack is not
    identifiable or lies on a sensor."""
    sensors = np.asarray(sensors, dtype=complex)
    problem = Problem(plate, Sensors(sensors, np.zeros((len(sensors), 3))), search)
    model = TrefftzModel(problem, degree=DEGREE)
    out = np.full(len(cracks), math.nan)
    for k, crack in enumerate(cracks):
        if problem.on_crack(crack).any():
            continue
        strains = model.evaluate([crack], outputs=("strains",)).strains[0]
        r, J = Residuals(model, strains, plate.L).both(crack.as_array())
        u = uncertainty(r, J, problem, noise, crack.as_array())
        if u.identifiable:
            out[k] = float(np.sqrt(np.mean(u.std**2) * 2))
    return out
