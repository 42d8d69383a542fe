"""Two cracks of which one or both are edge cracks: the count's mixed hypotheses (issue 23).

The hypotheses ``("edge", "internal")`` (7 unknowns: the edge crack's mouth, depth and
direction, :func:`holocrack.edge_search.edge_crack`, and the internal crack's tips) and
``("edge", "edge")`` (6 unknowns), each fitted with the several-crack Trefftz model
(:class:`holocrack.trefftz_cracks.CracksTrefftz`, the cracks' interaction included) by
minimising the chi-square of the residuals weighted by the noise of eq. (19)
(:func:`holocrack.noise.weighted_residuals`):

1. starts: a fit the count already has (the one edge crack's, the one internal crack's)
   with the cracks that best explain the data beside it (:func:`second_cracks`: for an
   internal crack :func:`holocrack.several._second_crack`, for an edge crack a scan of
   mouths, depths and directions and a seeded evolution over them, the evolution's best
   and the scan's best :data:`SCAN_KEPT` by each ranking), and the configurations
   the count's other two-crack fits may stand for, a crack moved to an edge crack by
   :func:`holocrack.edge_search.starts_from`; for two edge cracks, the forks the one edge
   crack may stand for (:func:`_forks`: two mouths close together);
2. every start refined by least squares (:func:`scipy.optimize.least_squares`, bounded by
   the searched box, :mod:`holocrack.box`; at most :data:`MAX_NFEV` evaluations) on the
   coarse model (degree :data:`holocrack.several.SURROGATE_DEGREE`, :data:`SURROGATE_POLES`
   poles at each mouth, no near-tip poles), the best :data:`FINAL` again at the model's
   defaults where they come near the best (:func:`_finalists`), the best of those kept;
   where a fit of other kinds already explains the data (``explained``) and no start's
   coarse fit comes near it (:func:`_needed`), the best of them is the fit and the
   search ends here: the steps below find configurations the data need, and these data
   need none of these kinds. Such a fit is screened first, every start refined on the
   coarse model in the search's unknowns alone, at most
   :data:`holocrack.several.SCREEN_NFEV` evaluations:
   where none comes near, the search ends before the refinements. So it does where the
   data leave no room for these kinds (:func:`holocrack.several.room`: a fit of fewer
   unknowns so close that no configuration of them could outweigh it), from the starts
   that need no search beside a crack where there are any.
   Each refinement of edge cracks is polished in their tip form
   (:func:`holocrack.box.tip_form`: an edge crack's mouth arc length and its tip; its depth
   and direction kept in the box), the better kept. The data fix a short edge crack's tip
   far more sharply than its mouth, and in
   ``(s, depth, angle)`` the well-fixed tip couples all three into a narrow valley where the
   least squares stall (measured on the count study's two edge cracks, configuration 2,
   clean data, from the stalled fit: chi-square 9.8 and the mouth 0.013 L off in that form;
   0.011 and 0.0007 L in six evaluations in the tip form). The tip form alone is no
   substitute: in that count, refining every start in it alone settled on a wrong second
   crack (chi-square 2275). On the coarse model the start is refined in the tip form
   too, the best of the three kept: near a plate's corner the coarse model's six poles
   misplace a short crack's field (measured on the count study's two edge cracks,
   configuration 4, clean data: chi-square 6.7 at the truth, 0.057 on the full model), and
   from the scan's cell beside the truth (0.015 L along the edge, depth 0.15 L) the
   refinement in ``(s, depth, angle)`` ran to a crack along a sensor (chi-square 36); in
   the tip form, 5.0, and from there on the full model the truth (0.0074). The
   evolution had settled beside that sensor too (chi-square 19.5 on the coarse model);
3. up to :data:`ROUNDS` rounds that search each crack again beside the other
   (:func:`second_cracks`) and refine the pair, while the chi-square falls: a crack whose
   face or tip passes near a sensor makes the misfit rough, and a search beside a misplaced
   first crack can settle on a wrong second one (measured on the count study's two edge
   cracks, clean data: a crack 0.39 L off at chi-square 4895 before the rounds, 0.14 L at
   94 after one);
4. the best fit's edge cracks pivoted about their tips: each mouth moved along the boundary
   by :data:`PIVOTS` (times L), the tip kept, refined as the starts are but on the coarse
   model in the tip form alone (the form that moves the mouth with the tip held: one
   refinement, not three), kept where the chi-square falls (a short edge crack's
   data fix its tip far better than its mouth: in that count the crack found after the
   rounds had the true tip, its mouth 0.14 L off; pivoted and refined, 0.004 L. Ranking
   the pivots unrefined and refining the best two missed it).

The edge crack's scan ranks its cracks by the chi-square and by Cauchy's robust cost at
:data:`holocrack.edge_search.ROBUST_SCALE` and seeds the evolution with the best of each (as
:func:`holocrack.edge_search.fit_edge_crack` does: beside a sensor the plain chi-square walls
the right crack in).

An inadmissible configuration (a crack out of its bounds or through a sensor, cracks that
cross or touch: :func:`holocrack.box.configuration`) costs :data:`PENALTY`, a flat
residual in the refinement. Deterministic under ``seed``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import differential_evolution, least_squares

from .box import bounds, configuration, from_tip_form, tip_form, unknowns
from .cracks import kind
from .edge import EdgeCrack, boundary_point
from .edge_search import ROBUST_SCALE, edge_crack, edge_parameters, starts_from
from .hypotheses import KINDS
from .noise import weighted_residuals
from .problem import Crack, Problem
from .several import PENALTY, SCREEN_NFEV, SURROGATE_DEGREE, _chi2, _second_crack
from .trefftz_cracks import CracksTrefftz

__all__ = ["FINAL", "MAX_NFEV", "MIXED", "NEAR_BEST", "PIVOTS", "ROUNDS", "SCAN_KEPT", "SURROGATE_POLES",
           "fit_mixed", "second_cracks"]

#: The mixed hypotheses, by their kinds (edge cracks first).
MIXED = (("edge", "internal"), ("edge", "edge"))
#: Poles at each mouth of the coarse model (the strains within 1e-6 of the full model's).
SURROGATE_POLES = 6
#: The edge crack's scan beside a fixed crack: the mouth every ``SCAN_STEP L`` of the
#: boundary, the depths (times L) and the angles (rad from the inward normal).
SCAN_STEP, SCAN_DEPTHS, SCAN_ANGLES = 0.25, (0.15, 0.3, 0.5), (-0.8, 0.0, 0.8)
#: Generations of the edge crack's evolution, and its population over 3 (scipy's ``popsize``).
GENERATIONS, POPSIZE = 20, 10
#: The scan's cells kept beside the evolution's best, by each of its rankings.
SCAN_KEPT = 2
#: Bound on each refinement's model evaluations (the screen's: :data:`holocrack.several.SCREEN_NFEV`).
MAX_NFEV = 150
#: Relative steps of the refinement's finite-difference Jacobian, per unknown of each kind
#: (an edge crack's as :data:`holocrack.edge_search.DIFF_STEP`, an internal crack's as
#: :data:`holocrack.several.DIFF_STEP`).
DIFF_STEPS = {"internal": 1e-4, "edge": 1e-3}
#: The same in the tip form: an edge crack's mouth, then its tip as an internal crack's.
TIP_DIFF_STEPS = {"internal": (1e-4,) * 4, "edge": (1e-3, 1e-4, 1e-4)}
#: Starts refined on the full model, at most, and how far above the best's chi-square
#: (a factor, plus the number of data) the others may lie (:func:`_finalists`).
FINAL, NEAR_BEST = 2, 2.0
#: Rounds that search each crack again beside the other (module notes).
ROUNDS = 2
#: The moves of an edge crack's mouth along the boundary (times L) that pivot it about its tip.
PIVOTS = (-0.3, -0.2, -0.15, -0.1, -0.05, 0.05, 0.1, 0.15, 0.2, 0.3)
#: A fork's second crack (:func:`_forks`): where it ends (fractions of the way from the one
#: edge crack's mouth to its tip) and its mouth's offsets (times L) from the first's.
FORK_FRACTIONS, FORK_OFFSETS = (1 / 3, 1 / 2, 2 / 3), (-0.05, 0.05)


def _kinds(cracks: Sequence) -> tuple[str, ...]:
    return tuple(map(kind, cracks))


def _ordered(cracks: Sequence) -> tuple:
    """``cracks`` with the edge cracks first (the order of :data:`MIXED`' kinds)."""
    return tuple(sorted(cracks, key=lambda c: not isinstance(c, EdgeCrack)))


def _residuals(problem: Problem, measured: np.ndarray, noise: float, kinds: Sequence[str],
               model: CracksTrefftz, fixed: tuple = ()):  # fmt: skip
    """Weighted residuals (3 n_s,) of unknowns ``p``, flat where inadmissible."""
    flat = np.full(measured.size, math.sqrt(PENALTY / measured.size))

    def residuals(p: np.ndarray) -> np.ndarray:
        cracks = configuration(problem, kinds, p, fixed)
        if cracks is None:
            return flat
        eps = model.fit_at(cracks, model.degree).strains(problem.sensors.z, problem)
        return weighted_residuals(eps, measured, noise).ravel()

    return residuals


def _coarse(problem: Problem) -> CracksTrefftz:
    return CracksTrefftz(problem, degree=SURROGATE_DEGREE, n_poles=SURROGATE_POLES, near_gap=0.0)


def _second_edges(problem: Problem, measured: np.ndarray, noise: float, fixed: tuple,
                  seed: int) -> list[EdgeCrack]:  # fmt: skip
    """The edge cracks that, beside ``fixed``, best explain ``measured`` on the coarse
    model: a scan (:data:`SCAN_STEP`, :data:`SCAN_DEPTHS`, :data:`SCAN_ANGLES`), then a
    differential evolution (seeded, :data:`GENERATIONS`) whose first population holds the
    scan's best half and random cracks; the evolution's best, then the scan's best
    :data:`SCAN_KEPT` by each ranking (module notes), each once."""
    L, rng = problem.plate.L, np.random.default_rng(seed)
    r = _residuals(problem, measured, noise, ("edge",), _coarse(problem), fixed)

    def chi2(p: np.ndarray) -> float:
        return float(np.sum(r(p) ** 2))

    mouths = np.arange(0.5 * SCAN_STEP, 8.0, SCAN_STEP) * L
    scan = np.array([(s, d * L, a) for s, d, a in itertools.product(mouths, SCAN_DEPTHS, SCAN_ANGLES)])
    res = np.array([r(p) for p in scan]) / ROBUST_SCALE
    plain = scan[np.argsort(np.sum(res**2, axis=1), kind="stable")]
    robust = scan[np.argsort(np.sum(np.log1p(res**2), axis=1), kind="stable")]
    box = bounds(problem, ("edge",))
    init = rng.uniform([b[0] for b in box], [b[1] for b in box], size=(3 * POPSIZE, 3))
    half = 3 * POPSIZE // 4
    init[:half], init[half : 2 * half] = plain[:half], robust[:half]
    de = differential_evolution(chi2, box, init=init, maxiter=GENERATIONS, seed=rng,
                                polish=False, updating="deferred", tol=0)  # fmt: skip
    kept = [de.x, *plain[:SCAN_KEPT], *robust[:SCAN_KEPT]]
    return [edge_crack(p, L) for i, p in enumerate(kept) if not any(np.array_equal(p, q) for q in kept[:i])]


def second_cracks(problem: Problem, measured: np.ndarray, noise: float, fixed: Crack | EdgeCrack,
                  kind: str, seed: int) -> list[Crack | EdgeCrack]:  # fmt: skip
    """The cracks of ``kind`` that, beside ``fixed``, best explain ``measured`` (module
    notes): one internal crack, or the edge cracks of :func:`_second_edges`."""
    if kind == "internal":
        return [_second_crack(problem, measured, noise, fixed, seed, n_poles=SURROGATE_POLES)]
    return _second_edges(problem, measured, noise, (fixed,), seed)


def _least_squares(problem: Problem, measured: np.ndarray, noise: float, cracks: tuple, model: CracksTrefftz,
                   tip: bool, max_nfev: int = MAX_NFEV) -> tuple[tuple, float]:  # fmt: skip
    """``cracks`` refined by least squares on ``model`` in the search's unknowns or in their
    tip form (module notes), at most ``max_nfev`` evaluations, and the chi-square."""
    kinds, L = _kinds(cracks), problem.plate.L
    b = bounds(problem, kinds, tip=tip)
    lo, hi = np.array([x[0] for x in b]), np.array([x[1] for x in b])
    r = _residuals(problem, measured, noise, kinds, model)
    flat = np.full(measured.size, math.sqrt(PENALTY / measured.size))

    def searched(q: np.ndarray) -> np.ndarray | None:
        return from_tip_form(problem, kinds, q) if tip else q

    def residuals(q: np.ndarray) -> np.ndarray:
        p = searched(q)
        return flat if p is None else r(p)

    start = tip_form(cracks, L) if tip else unknowns(cracks, L)
    steps = np.concatenate([TIP_DIFF_STEPS[k] if tip else (DIFF_STEPS[k],) * KINDS[k] for k in kinds])
    sol = least_squares(residuals, np.clip(start, lo, hi), bounds=(lo, hi), method="trf",
                        x_scale=0.1 * L, diff_step=steps, max_nfev=max_nfev)  # fmt: skip
    p = searched(sol.x)
    found = None if p is None else configuration(problem, kinds, p)
    return (found, float(np.sum(sol.fun**2))) if found is not None else (cracks, PENALTY)


def _refined(problem: Problem, measured: np.ndarray, noise: float, cracks: tuple,
             model: CracksTrefftz, from_start: bool = False) -> tuple[tuple, float]:  # fmt: skip
    """``cracks`` refined by least squares on ``model`` in the search's unknowns, then, where
    an edge crack is among them, again in their tip form, and with ``from_start`` in the
    tip form from ``cracks`` too (module notes); the best fit and its chi-square."""
    fits = [_least_squares(problem, measured, noise, cracks, model, tip=False)]
    if not any(isinstance(c, EdgeCrack) for c in cracks):
        return fits[0]
    for start in (fits[0][0], cracks) if from_start else (fits[0][0],):
        fits.append(_least_squares(problem, measured, noise, start, model, tip=True))
    return min(fits, key=lambda f: f[1])


def _starts(problem: Problem, measured: np.ndarray, noise: float, kinds: tuple[str, ...],
            fits: dict, seed: int, searched: bool = True) -> list[tuple]:  # fmt: skip
    """The admissible starts of ``kinds`` (module notes) from the count's ``fits`` (by their
    kinds); without ``searched``, only those that need no search beside a crack."""
    L, out = problem.plate.L, []
    for one in (("edge",), ("internal",)) if searched else ():
        if one in fits and one[0] in kinds:
            other = kinds[1] if kinds[0] == one[0] else kinds[0]
            c = fits[one][0]
            out += [(c, s) for s in second_cracks(problem, measured, noise, c, other, seed)]
    for pair in (fits[k] for k in fits if len(k) == 2 and k != kinds):
        for i, c in enumerate(pair):
            moved = starts_from(c, L) if isinstance(c, Crack) else [c]
            out += [(m, pair[1 - i]) for m in moved]
    if kinds == ("edge", "edge") and ("edge",) in fits:
        out += _forks(problem, measured, noise, fits[("edge",)][0])
    return [s for s in map(_ordered, out)
            if _kinds(s) == kinds and configuration(problem, kinds, unknowns(s, L)) is not None]


def _forks(problem: Problem, measured: np.ndarray, noise: float, c: EdgeCrack) -> list[tuple]:
    """The pairs of edge cracks from mouths close together (a fork) that the one edge crack
    ``c`` may stand for: ``c``'s tip kept, its mouth moved by 0 or :data:`PIVOTS` (times L),
    the other crack from beside that mouth (:data:`FORK_OFFSETS`) to a point of ``c``
    (:data:`FORK_FRACTIONS`); the :data:`SCAN_KEPT` best on the coarse model, unrefined.
    The one crack then runs from the side of both mouths past the shorter one's tip to the
    longer one's (measured on the count study's grid, two edge cracks, configuration 10,
    clean data: mouths 0.034 L apart, the one edge crack's mouth 0.3 L below them; every
    other start refined to a wrong pair, chi-square 7520; the fork to the truth, 0.062)."""
    L = problem.plate.L
    s = edge_parameters(c, L)[0]
    r = _residuals(problem, measured, noise, ("edge", "edge"), _coarse(problem))
    forks = []
    for d, f, e in itertools.product((0.0, *PIVOTS), FORK_FRACTIONS, FORK_OFFSETS):
        first = EdgeCrack(boundary_point((s + d * L) % (8.0 * L), L)[0], c.tip)
        mouth = boundary_point((s + (d + e) * L) % (8.0 * L), L)[0]
        pair = (first, EdgeCrack(mouth, c.mouth + f * (c.tip - c.mouth)))
        u = unknowns(pair, L)
        if configuration(problem, _kinds(pair), u) is not None:
            forks.append((float(np.sum(r(u) ** 2)), pair))
    return [p for _, p in sorted(forks, key=lambda x: x[0])[:SCAN_KEPT]]


def fit_mixed(problem: Problem, measured: np.ndarray, noise: float, kinds: tuple[str, ...],
              fits: dict, seed: int = 0, explained: float = math.inf,
              room: bool = True) -> tuple[tuple, float]:  # fmt: skip
    """The best configuration of ``kinds`` (one of :data:`MIXED`) and its chi-square
    (module notes), started from the count's ``fits`` (by their kinds). ``explained``: the
    least chi-square of a fit of other kinds that explains the data; where every start's
    coarse fit stays far above it (:func:`_needed`), or where the data leave no ``room``
    for these kinds (:func:`holocrack.several.room`), the best of those, its chi-square on
    the full model, without the full model's refinement, the rounds or the pivots."""
    if kinds not in MIXED:
        raise ValueError(f"kinds must be one of {MIXED}, got {kinds!r}")
    starts = _starts(problem, measured, noise, kinds, fits, seed, searched=room)
    if not starts and not room:
        starts = _starts(problem, measured, noise, kinds, fits, seed)
    if not starts:
        return (), PENALTY
    if math.isfinite(explained) or not room:
        model = _coarse(problem)
        screen = [_least_squares(problem, measured, noise, s, model, False, SCREEN_NFEV) for s in starts]
        if not room or not _needed(screen, explained, measured.size):
            return _unneeded(problem, measured, noise, screen)
    coarse = _coarse_fits(problem, measured, noise, starts)
    if not _needed(coarse, explained, measured.size):
        return _unneeded(problem, measured, noise, coarse)
    best = _full(problem, measured, noise, coarse)
    for _ in range(ROUNDS):
        tries = [(s, best[0][1 - k]) for k in (0, 1)
                 for s in second_cracks(problem, measured, noise, best[0][1 - k], kinds[k], seed)]
        new = _best(problem, measured, noise, [_ordered(t) for t in tries])
        if new[1] >= best[1] * (1 - 1e-3):
            break
        best = new
    pivots = _pivoted(problem, best[0])
    if pivots:
        new = _best(problem, measured, noise, pivots, pivots=True)
        best = new if new[1] < best[1] else best
    return best


def _pivoted(problem: Problem, cracks: tuple) -> list[tuple]:
    """``cracks`` with one edge crack's mouth moved along the boundary by :data:`PIVOTS`
    (times L), its tip kept (module notes): the admissible ones."""
    L, out = problem.plate.L, []
    for i, c in enumerate(cracks):
        if not isinstance(c, EdgeCrack):
            continue
        s = edge_parameters(c, L)[0]
        for d in PIVOTS:
            mouth = boundary_point((s + d * L) % (8.0 * L), L)[0]
            if mouth == c.tip:
                continue
            moved = (*cracks[:i], EdgeCrack(mouth, c.tip), *cracks[i + 1:])
            if configuration(problem, _kinds(moved), unknowns(moved, L)) is not None:
                out.append(moved)
    return out


def _best(problem: Problem, measured: np.ndarray, noise: float, starts: list[tuple],
          pivots: bool = False) -> tuple[tuple, float]:  # fmt: skip
    """The best of ``starts`` refined on the coarse model (``pivots``: in the tip form alone),
    the :data:`FINAL` best of those refined on the full one where they come near the best
    (:func:`_finalists`; module notes), and its chi-square."""
    return _full(problem, measured, noise, _coarse_fits(problem, measured, noise, starts, pivots))


def _coarse_fits(problem: Problem, measured: np.ndarray, noise: float, starts: list[tuple],
                 pivots: bool = False) -> list[tuple[tuple, float]]:  # fmt: skip
    """Each of ``starts`` refined on the coarse model (``pivots``: in the tip form alone)."""
    model = _coarse(problem)
    if pivots:
        return [_least_squares(problem, measured, noise, s, model, tip=True) for s in starts]
    return [_refined(problem, measured, noise, s, model, from_start=True) for s in starts]


def _full(problem: Problem, measured: np.ndarray, noise: float,
          coarse: list[tuple[tuple, float]]) -> tuple[tuple, float]:  # fmt: skip
    """The best of the :data:`FINAL` best ``coarse`` fits refined on the full model
    (:func:`_finalists`), and its chi-square."""
    full = CracksTrefftz(problem)
    return min((_refined(problem, measured, noise, c, full) for c, _ in _finalists(coarse, measured.size)),
               key=lambda r: r[1])  # fmt: skip


def _unneeded(problem: Problem, measured: np.ndarray, noise: float,
              coarse: list[tuple[tuple, float]]) -> tuple[tuple, float]:  # fmt: skip
    """The best ``coarse`` fit of a configuration the data do not need (:func:`_needed`), and
    its chi-square on the full model."""
    cracks = min(coarse, key=lambda r: r[1])[0]
    return cracks, _chi2(problem, measured, noise, cracks)


def _needed(coarse: list[tuple[tuple, float]], explained: float, n_data: int) -> bool:
    """Whether the best ``coarse`` fit comes near (:data:`NEAR_BEST` times, plus ``n_data``)
    the chi-square ``explained`` of a fit of other kinds that explains the data: where it
    does not, the data need no configuration of these kinds and the search beyond the starts
    would refine one they do not need (measured on experiment I's noise-free data at an
    assumed 1 % noise: the one internal crack at chi-square 0.0035, the best start of two
    edge cracks at 69575 on the coarse model)."""
    return min(r[1] for r in coarse) <= NEAR_BEST * explained + n_data


def _finalists(coarse: list[tuple[tuple, float]], n_data: int) -> list[tuple[tuple, float]]:
    """The :data:`FINAL` best coarse fits, each after the best only where its chi-square is at
    most :data:`NEAR_BEST` times the best's plus ``n_data`` (the coarse model's misranking
    is of that order, module notes; a fit far above the best does not overtake it on the
    full model: measured on the grid's two edge cracks of configuration 10, the second of
    the first starts at chi-square 15780 against 771, 15770 against 418 on the full model)."""
    ranked = sorted(coarse, key=lambda r: r[1])[:FINAL]
    return [r for r in ranked if r[1] <= NEAR_BEST * ranked[0][1] + n_data]
