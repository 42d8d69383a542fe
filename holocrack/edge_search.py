"""One edge crack fitted to measured strains: the count's edge-crack hypothesis (issue 23).

An edge crack (:class:`holocrack.edge.EdgeCrack`) on the paper's plate has three unknowns:
where its mouth lies along the boundary (the arc length ``s`` counter-clockwise from the
corner ``(-L, -L)``, :func:`holocrack.edge.boundary_point`), its depth and its direction
from the inward normal. :func:`fit_edge_crack` minimises the chi-square of the residuals,
weighted by the noise of eq. (19) (:func:`holocrack.noise.weighted_residuals`), of the
one-tip Trefftz model (:class:`holocrack.trefftz_edge.EdgeTrefftzModel`):

1. a scan of ``(s, depth, angle)``: the mouth at every quarter ``L`` of the boundary, the
   depths :data:`SCAN_DEPTHS` and angles :data:`SCAN_ANGLES` (480 cracks, evaluated at once);
2. the best :data:`CANDIDATES` distinct cracks of the scan refined by least squares
   (:func:`scipy.optimize.least_squares`, bounded by :data:`DEPTHS` and :data:`SPREAD`, at
   most :data:`MAX_NFEV` evaluations each), each with the model's degree frozen at its
   start (:meth:`~holocrack.trefftz_edge.EdgeTrefftzModel.frozen`: a degree that changes
   between evaluations makes the misfit jump). Deterministic: no random draw.

A crack whose mouth lies within :data:`CORNER` ``L`` of a corner, whose tip comes within
:data:`~holocrack.problem.MIN_GAP` ``L`` of the boundary or that passes through a sensor is
inadmissible: :data:`PENALTY` in the scan, a flat residual in the refinement.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .edge import EdgeCrack, boundary_point
from .noise import weighted_residuals
from .problem import MIN_GAP, ON_CRACK_TOL, Problem
from .trefftz_edge import EdgeTrefftzModel

__all__ = ["CANDIDATES", "CORNER", "DEPTHS", "DIFF_STEP", "MAX_NFEV", "PENALTY", "SCAN_ANGLES", "SCAN_DEPTHS",
           "SPREAD", "edge_crack", "fit_edge_crack"]

#: Depths searched (times L).
DEPTHS = (0.05, 1.2)
#: Largest angle (rad) between the crack and the inward normal at its mouth.
SPREAD = math.radians(75.0)
#: Least distance of the mouth from a corner (times L).
CORNER = 0.05
#: The scan's depths (times L) and angles (rad from the inward normal), at every quarter
#: ``L`` of the boundary.
SCAN_DEPTHS = (0.15, 0.35, 0.7)
SCAN_ANGLES = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: Distinct best cracks of the scan refined.
CANDIDATES = 6
#: Bound on each refinement's model evaluations.
MAX_NFEV = 150
#: Relative step of the refinement's finite-difference Jacobian: the one-tip model's misfit
#: is smooth in the crack only to about 1e-4 relative (a step of 1e-4 stalled the refinement
#: 0.09 L from a random crack's truth, 1e-3 reached it to 1e-4 L).
DIFF_STEP = 1e-3
#: The scan's chi-square of an inadmissible crack.
PENALTY = 1e12


def edge_crack(p: np.ndarray, L: float) -> EdgeCrack:
    """The edge crack of ``(s, depth, angle)`` on the plate ``[-L, L]^2``."""
    s, depth, angle = (float(v) for v in p)
    mouth, normal = boundary_point(s % (8.0 * L), L)
    return EdgeCrack(mouth, mouth + depth * normal * complex(math.cos(angle), math.sin(angle)))


def _admissible(problem: Problem, p: np.ndarray) -> bool:
    L = problem.plate.L
    side = float(p[0]) % (2.0 * L)
    if min(side, 2.0 * L - side) < CORNER * L:
        return False
    crack = edge_crack(p, L)
    gap = min(L - abs(crack.tip.real), L - abs(crack.tip.imag))
    return gap >= MIN_GAP * L and float(np.min(crack.distance(problem.sensors.z))) > ON_CRACK_TOL * L


def _residuals(problem: Problem, measured: np.ndarray, noise: float, model: EdgeTrefftzModel):
    """Weighted residuals (n_s * 3,) of ``p = (s, depth, angle)``, flat where inadmissible."""
    flat = np.full(measured.size, math.sqrt(PENALTY / measured.size))

    def residuals(p: np.ndarray) -> np.ndarray:
        if not _admissible(problem, p):
            return flat
        eps = model.evaluate([edge_crack(p, problem.plate.L)], outputs=("strains",)).strains[0]
        return weighted_residuals(eps, measured, noise).ravel()

    return residuals


def fit_edge_crack(problem: Problem, measured: np.ndarray, noise: float) -> tuple[EdgeCrack, float]:
    """The edge crack that best explains ``measured`` strains (n_s, 3) at ``problem``'s
    sensors at the noise level ``noise`` (module notes) and its chi-square."""
    problem.plate.check_paper("the edge-crack search")
    L = problem.plate.L
    model = EdgeTrefftzModel(problem)
    measured = np.asarray(measured, dtype=float)

    def chi2(x: np.ndarray) -> np.ndarray:
        ok = [i for i in range(x.shape[1]) if _admissible(problem, x[:, i])]
        out = np.full(x.shape[1], PENALTY)
        if ok:
            eps = model.evaluate([edge_crack(x[:, i], L) for i in ok], outputs=("strains",)).strains
            out[ok] = np.sum(weighted_residuals(eps, measured, noise) ** 2, axis=1)
        return out

    bounds = [(0.0, 8.0 * L), (DEPTHS[0] * L, DEPTHS[1] * L), (-SPREAD, SPREAD)]
    scan = np.array([(s, d * L, a) for s in np.arange(0.5, 32.0) * L / 4 for d in SCAN_DEPTHS
                     for a in SCAN_ANGLES])  # fmt: skip
    energies = chi2(scan.T)
    starts: list[np.ndarray] = []
    for i in np.argsort(energies):
        x = scan[i]
        if energies[i] >= PENALTY:
            break
        if all(np.linalg.norm(edge_crack(x, L).as_array() - edge_crack(y, L).as_array()) > 0.1 * L
               for y in starts):
            starts.append(x)
        if len(starts) == CANDIDATES:
            break
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    fits = [least_squares(_residuals(problem, measured, noise, model.frozen(edge_crack(x, L))),
                          np.clip(x, lo, hi), bounds=(lo, hi), max_nfev=MAX_NFEV,
                          x_scale="jac", diff_step=DIFF_STEP)
            for x in starts]  # fmt: skip
    best = min(fits, key=lambda f: f.cost)
    return edge_crack(best.x, L), float(2.0 * best.cost)
