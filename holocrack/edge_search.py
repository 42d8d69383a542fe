"""One edge crack fitted to measured strains: the count's edge-crack hypothesis (issue 23).

An edge crack (:class:`holocrack.edge.EdgeCrack`) on the paper's plate has three unknowns:
where its mouth lies along the boundary (the arc length ``s`` counter-clockwise from the
corner ``(-L, -L)``, :func:`holocrack.edge.boundary_point`), its depth and its direction
from the inward normal. :func:`fit_edge_crack` minimises the chi-square of the residuals,
weighted by the noise of eq. (19) (:func:`holocrack.noise.weighted_residuals`), of the
one-tip Trefftz model (:class:`holocrack.trefftz_edge.EdgeTrefftzModel`):

1. a scan of ``(s, depth, angle)`` on the :data:`COARSE` model (the strains to about 0.4 %,
   seven times cheaper than the full one: enough to rank cracks): the mouth at every
   quarter ``L`` of the boundary, the depths :data:`SCAN_DEPTHS` and angles
   :data:`SCAN_ANGLES` (896 cracks, evaluated at once);
2. the best :data:`CANDIDATES` distinct cracks of the scan by their chi-square and the best
   :data:`CANDIDATES` by Cauchy's robust cost at :data:`ROBUST_SCALE` (the scan point
   beside a short crack ranked 31st by chi-square and first by the robust cost), with the
   caller's ``starts`` (the count gives the edge cracks its internal-crack fit may stand
   for), refined by least
   squares (:func:`scipy.optimize.least_squares`, bounded by :data:`DEPTHS` and
   :data:`SPREAD`, at most :data:`MAX_NFEV` evaluations each) on the coarse model, once
   plainly and once with Cauchy's robust loss at :data:`ROBUST_SCALE` (weighted residuals,
   in units of the noise): a sensor beside the tip, whose strains vary as ``r^(-1/2)``,
   dominates a plain chi-square and walls its minimum in narrowly, so that a plain
   refinement from a scan point beside the truth can stall in a neighbouring minimum, and
   the robust one can settle short of the truth where no sensor is that near;
3. the best :data:`FINAL` distinct of the starts and their coarse fits, ranked on the full
   model, refined on the full model, its degree frozen at
   the start (:meth:`~holocrack.trefftz_edge.EdgeTrefftzModel.frozen`: a degree that
   changes between evaluations makes the misfit jump) and frozen again at the result, up to
   :data:`ROUNDS` times while the chi-square falls (a refinement stalls where the degree it
   was frozen at no longer fits);
4. each of those fits whose tip lies near a side (:func:`holocrack.trefftz_cracks.images`)
   refined again on the several-crack model, whose image cracks fit what the one-tip model
   cannot there (:mod:`holocrack.trefftz_cracks`: 9 of the outlook page's 30 random cases
   above F = 1e-6 with the one-tip model);
5. where the best fit's chi-square stays above ``explain`` (the caller's: the count gives the
   chi-square at which the fit stops explaining the data, where its one internal crack does
   not explain them either), every distinct start and coarse fit whose tip lies near a side
   refined on the several-crack model too: there the one-tip models misrank the cracks
   (measured on the count study's experiment I layout, one edge crack of configuration 9 at
   5 % noise, its tip 0.2 L from a side, two sensors beside its faces: the truth at
   chi-square 31 on the several-crack model and 348 on the full one-tip one, 10247 on the
   coarse; the search's best 903, its mouth on the wrong side; refined from the coarse fit
   0.03 L from the truth, chi-square 2870 there, 26.0; 11 such candidates, about 120 CPU-s).
   Deterministic: no random draw.

A crack whose mouth lies within :data:`CORNER` ``L`` of a corner, whose tip comes within
:data:`~holocrack.problem.MIN_GAP` ``L`` of the boundary or that passes through a sensor is
inadmissible: left out of the scan, a flat residual (chi-square :data:`PENALTY`) in the
refinement.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .edge import EdgeCrack, arc_length, boundary_point
from .noise import weighted_residuals
from .problem import MIN_GAP, ON_CRACK_TOL, Crack, Problem
from .trefftz_cracks import CracksTrefftz, images
from .trefftz_edge import EdgeTrefftzModel

__all__ = ["CANDIDATES", "COARSE", "CORNER", "DEPTHS", "DIFF_STEP", "FINAL", "MAX_NFEV", "PENALTY",
           "ROBUST_SCALE", "ROUNDS", "SCAN_ANGLES", "SCAN_DEPTHS", "SPREAD", "admissible", "edge_crack",
           "edge_parameters", "fit_edge_crack", "starts_from"]

#: The scale of the coarse refinement's robust loss (weighted residuals, module notes).
ROBUST_SCALE = 10.0
#: Depths searched (times L).
DEPTHS = (0.05, 1.2)
#: Largest angle (rad) between the crack and the inward normal at its mouth.
SPREAD = math.radians(75.0)
#: Least distance of the mouth from a corner (times L).
CORNER = 0.05
#: The scan's depths (times L) and angles (rad from the inward normal), at every quarter
#: ``L`` of the boundary.
SCAN_DEPTHS = (0.15, 0.3, 0.5, 0.8)
SCAN_ANGLES = (-1.2, -0.8, -0.4, 0.0, 0.4, 0.8, 1.2)
#: The scan's and the first refinement's model (:class:`EdgeTrefftzModel` options): one
#: stage of degrees 12 and 16 and 12 poles; against the full model on 40 random edge cracks,
#: the strains' relative error has median 4e-3, at 6.5 ms a crack against 49 ms.
COARSE = {"stages": ((12, 16),), "n_poles": 12}
#: Distinct best cracks of the scan refined on the coarse model.
CANDIDATES = 8
#: Distinct best starts or coarse fits (on the full model) refined on the full model.
FINAL = 3
#: Times the full refinement is frozen again at its result (while the chi-square falls).
ROUNDS = 3
#: Bound on each refinement's model evaluations.
MAX_NFEV = 150
#: Relative step of the refinement's finite-difference Jacobian: the one-tip model's misfit
#: is smooth in the crack only to about 1e-4 relative (a step of 1e-4 stalled the refinement
#: 0.09 L from a random crack's truth, 1e-3 reached it to 1e-4 L).
DIFF_STEP = 1e-3
#: The refinement's chi-square of an inadmissible crack.
PENALTY = 1e12


def edge_crack(p: np.ndarray, L: float) -> EdgeCrack:
    """The edge crack of ``(s, depth, angle)`` on the plate ``[-L, L]^2``."""
    s, depth, angle = (float(v) for v in p)
    mouth, normal = boundary_point(s % (8.0 * L), L)
    return EdgeCrack(mouth, mouth + depth * normal * complex(math.cos(angle), math.sin(angle)))


def admissible(problem: Problem, p: np.ndarray) -> bool:
    """Whether the edge crack of ``p = (s, depth, angle)`` is searched (module notes)."""
    L = problem.plate.L
    side = float(p[0]) % (2.0 * L)
    if min(side, 2.0 * L - side) < CORNER * L:
        return False
    crack = edge_crack(p, L)
    gap = min(L - abs(crack.tip.real), L - abs(crack.tip.imag))
    return gap >= MIN_GAP * L and float(np.min(crack.distance(problem.sensors.z))) > ON_CRACK_TOL * L


def edge_parameters(crack: EdgeCrack, L: float) -> np.ndarray:
    """``(s, depth, angle)`` of ``crack`` (the inverse of :func:`edge_crack`)."""
    d = crack.tip - crack.mouth
    normal = boundary_point(arc_length(crack.mouth, L), L)[1]
    return np.array([arc_length(crack.mouth, L), abs(d), math.atan2((d / normal).imag, (d / normal).real)])


def starts_from(crack: Crack, L: float) -> list[EdgeCrack]:
    """The edge cracks an internal ``crack`` may stand for: either tip kept, the other moved
    to the nearest point of the boundary (the mouth), away from the corners."""
    out = []
    for tip, end in ((crack.tip_plus, crack.tip_minus), (crack.tip_minus, crack.tip_plus)):
        x, y = (float(np.clip(v, -(1 - CORNER) * L, (1 - CORNER) * L)) for v in (end.real, end.imag))
        gaps = {complex(-L, y): x + L, complex(L, y): L - x, complex(x, -L): y + L, complex(x, L): L - y}
        mouth = min(gaps, key=gaps.get)
        if mouth != tip:
            out.append(EdgeCrack(mouth, tip))
    return out


def _residuals(problem: Problem, measured: np.ndarray, noise: float,
               model: EdgeTrefftzModel | CracksTrefftz):  # fmt: skip
    """Weighted residuals (n_s * 3,) of ``p = (s, depth, angle)`` on ``model`` (the one-tip
    model, or the several-crack model at its degree), flat where inadmissible."""
    flat = np.full(measured.size, math.sqrt(PENALTY / measured.size))

    def residuals(p: np.ndarray) -> np.ndarray:
        if not admissible(problem, p):
            return flat
        crack = edge_crack(p, problem.plate.L)
        if isinstance(model, CracksTrefftz):
            eps = model.fit_at([crack], model.degree).strains(problem.sensors.z, problem)
        else:
            eps = model.evaluate([crack], outputs=("strains",)).strains[0]
        return weighted_residuals(eps, measured, noise).ravel()

    return residuals


def _distinct(xs: list[np.ndarray], n: int, L: float) -> list[np.ndarray]:
    """The first ``n`` of ``xs`` (in order) at least 0.1 L (tips, mouth) from each kept one."""
    kept: list[np.ndarray] = []
    for x in xs:
        if all(np.linalg.norm(edge_crack(x, L).as_array() - edge_crack(y, L).as_array()) > 0.1 * L
               for y in kept):
            kept.append(x)
        if len(kept) == n:
            break
    return kept


def fit_edge_crack(problem: Problem, measured: np.ndarray, noise: float,
                   starts: list[EdgeCrack] | tuple = (),
                   explain: float = math.inf) -> tuple[EdgeCrack, float]:  # fmt: skip
    """The edge crack that best explains ``measured`` strains (n_s, 3) at ``problem``'s
    sensors at the noise level ``noise`` (module notes), refined also from ``starts`` and,
    where its chi-square stays above ``explain``, from every candidate near a side on the
    several-crack model; and its chi-square."""
    problem.plate.check_paper("the edge-crack search")
    L = problem.plate.L
    model, coarse = EdgeTrefftzModel(problem), EdgeTrefftzModel(problem, **COARSE)
    measured = np.asarray(measured, dtype=float)
    bounds = [(0.0, 8.0 * L), (DEPTHS[0] * L, DEPTHS[1] * L), (-SPREAD, SPREAD)]
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    scan = np.array([(s, d * L, a) for s in np.arange(0.5, 32.0) * L / 4 for d in SCAN_DEPTHS
                     for a in SCAN_ANGLES])  # fmt: skip
    ok = [x for x in scan if admissible(problem, x)]
    eps = coarse.evaluate([edge_crack(x, L) for x in ok], outputs=("strains",)).strains
    r = weighted_residuals(eps, measured, noise)
    costs = (np.sum(r**2, axis=1), np.sum(np.log1p((r / ROBUST_SCALE) ** 2), axis=1))
    firsts = _distinct([x for c in costs for x in _distinct([ok[i] for i in np.argsort(c)], CANDIDATES, L)],
                       2 * CANDIDATES, L)
    firsts += [np.clip(edge_parameters(c, L), lo, hi) for c in starts]
    residuals = _residuals(problem, measured, noise, coarse)
    xs = firsts + [least_squares(residuals, x, bounds=(lo, hi), max_nfev=MAX_NFEV, x_scale="jac",
                                 diff_step=DIFF_STEP, **robust).x
                   for x in firsts for robust in ({}, {"loss": "cauchy", "f_scale": ROBUST_SCALE})]
    full = _residuals(problem, measured, noise, model)
    ranked = sorted(xs, key=lambda x: float(np.sum(full(x) ** 2)))
    fits = [_polished(problem, measured, noise, model, x, lo, hi) for x in _distinct(ranked, FINAL, L)]
    best = min((_imaged(problem, measured, noise, f.x, lo, hi) if images([edge_crack(f.x, L)], L) else f
                for f in fits), key=lambda f: f.cost)  # fmt: skip
    if 2.0 * best.cost > explain:
        near = _distinct([x for x in xs if images([edge_crack(x, L)], L)], len(xs), L)
        deeper = [_imaged(problem, measured, noise, x, lo, hi) for x in near]
        best = min([best, *deeper], key=lambda f: f.cost)
    return edge_crack(best.x, L), float(2.0 * best.cost)


def _imaged(problem: Problem, measured: np.ndarray, noise: float, x: np.ndarray, lo: np.ndarray,
            hi: np.ndarray):  # fmt: skip
    """The least-squares fit from ``x`` on the several-crack model with its image cracks
    (module notes)."""
    residuals = _residuals(problem, measured, noise, CracksTrefftz(problem))
    return least_squares(residuals, x, bounds=(lo, hi), max_nfev=MAX_NFEV, x_scale="jac", diff_step=DIFF_STEP)


def _polished(problem: Problem, measured: np.ndarray, noise: float, model: EdgeTrefftzModel,
              x: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """The least-squares fit from ``x`` on the full model, frozen at its start and again at
    each result, at most :data:`ROUNDS` times while the chi-square falls."""
    L, best = problem.plate.L, None
    for _ in range(ROUNDS):
        frozen = model.frozen(edge_crack(x, L))
        fit = least_squares(_residuals(problem, measured, noise, frozen), x, bounds=(lo, hi),
                            max_nfev=MAX_NFEV, x_scale="jac", diff_step=DIFF_STEP)
        if best is not None and fit.cost >= best.cost * (1 - 1e-3):
            break
        best, x = fit, fit.x
    return best
