"""How many cracks, and of which kind: none, one internal, one edge or two cracks (each
internal or edge), decided from the data (issue 23, part 3).

Each hypothesis gets its best fit to the measured strains (n_s, 3) and, from it, Laplace's
approximation of its log evidence under a uniform prior over the searched box, floored at
Schwarz's penalty (:mod:`holocrack.evidence`, :func:`holocrack.hypotheses.laplace_log_evidence`;
the nested sampler of :mod:`holocrack.posterior` is too costly in eight dimensions), with the
chi-square of the residuals weighted by the noise of eq. (19) at the given level
(:func:`holocrack.noise.weighted_residuals`); :func:`holocrack.hypotheses.decide` decides.
Schwarz's penalty alone charges a crack's unknowns the same wherever it was searched: at 5 %
noise it let a spurious shallow edge crack beside a true one through (the count page).

* **No crack**: the uncracked plate's uniform strain, no unknown.
* **One crack**: the library's target-free GA-Trefftz detection, refined by least squares
  (:func:`holocrack.detection.detect`), 4 unknowns; after the two-crack fit, each of its
  cracks refined alone too, and after the mixed kinds' fits each of their internal cracks,
  the best single crack kept (:func:`_best_single`).
* **One edge crack** (its mouth on the boundary): the scan and least squares of
  :func:`holocrack.edge_search.fit_edge_crack` with the one-tip Trefftz model, started also
  from the edge cracks the one-crack fit may stand for
  (:func:`~holocrack.edge_search.starts_from`), and, where neither it nor the one internal
  crack explains the data (:func:`_unexplained`), from its candidates near a side on the
  several-crack model, 3 unknowns.
* **Two cracks**, 8 unknowns, in two steps:

  1. a differential evolution (:func:`scipy.optimize.differential_evolution`, seeded) over
     both cracks' tips on a surrogate: the superposition ``eps(c_1) + eps(c_2) - eps_0`` of
     the single crack's Trefftz model at degree :data:`SURROGATE_DEGREE` (a population at
     once), exact where the cracks do not interact. Its first population holds, beside
     random pairs, pairs of the one-crack fit and a random crack;
  2. seeds refined jointly by least squares (:func:`scipy.optimize.least_squares`, bounded
     by the search box) with the Trefftz model of several cracks
     (:mod:`holocrack.trefftz_cracks`) at :data:`REFINE_DEGREE`, which includes the
     interaction: the one-crack fit with the second crack that best explains the data beside
     it (:func:`_second_crack`: a scan of centres, directions and lengths, then an evolution
     seeded with its best, both with the several-crack model: where the cracks interact, the
     superposition misplaces the weaker one); the pairs that one crack may stand for
     (:func:`_split`: parallel copies to either side, two halves); the :data:`CANDIDATES`
     best distinct pairs of the evolution's last population;
  3. up to :data:`ROUNDS` rounds that search each crack of the best pair again with the
     other fixed (:func:`_second_crack`), while the chi-square falls;
  4. the best pair refined once more at the model's default degree (its final fit's);

  where the data leave two cracks no room (:func:`room`), the best of the pairs one crack
  may stand for, each refined briefly (:func:`_split_fit`, at the surrogate's degree), instead.
* **Two cracks, one or both edge cracks** (7 and 6 unknowns): started from the fits above
  and the crack that best explains the data beside each, refined with the several-crack
  model (:func:`holocrack.several_edge.fit_mixed`); where another hypothesis (of fewer
  unknowns or of more) already explains the data (:func:`_explained`) and no start comes
  near it, or where the data leave no room for the hypothesis (:func:`room`), the best
  start's coarse fit stands for the hypothesis, without the search beyond it.

An inadmissible pair (:func:`holocrack.box.admitted`: the rules of
:func:`holocrack.cracks.check_cracks`, a crack shorter than the search space's minimum length
or through a sensor) costs :data:`PENALTY` in the evolutions and
a flat residual in the refinement. Every loop is bounded: the evolution by ``generations``,
each refinement by :data:`MAX_NFEV` evaluations. ``max_cracks`` (default and at most
:data:`MAX_CRACKS`) bounds the hypotheses' number of cracks: 1 leaves out the two cracks (and
their cost), 0 tests the uncracked plate alone.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from scipy.optimize import differential_evolution, least_squares

from .adequacy import ALPHA
from .box import admitted, bounds
from .detection import detect
from .edge import EdgeCrack
from .edge_search import fit_edge_crack, starts_from
from .evidence import log_evidence
from .hypotheses import KINDS, Decision, Hypothesis, decide
from .noise import check_level, weighted_residuals
from .problem import Crack, Problem, strain_from_stress
from .refine import refine
from .run import GENES
from .stops import StopRules
from .trefftz import TrefftzModel
from .trefftz_cracks import DEGREE, CracksTrefftz
from .trefftz_edge import N_POLES

__all__ = ["CANDIDATES", "MAX_CRACKS", "MAX_NFEV", "PENALTY", "ROOM", "SCREEN_NFEV", "SURROGATE_DEGREE",
           "CrackCount", "check_max_cracks", "count_cracks", "fit_p_value", "room", "uncracked_strains"]

#: The most cracks a hypothesis holds (the default of ``max_cracks``).
MAX_CRACKS = 2
#: Degree of the single-crack Trefftz model in the two-crack surrogate, and of the
#: several-crack model in the searches of a crack beside another (which keeps no near-tip
#: poles, :mod:`holocrack.trefftz_near`: they cost a fit 1.6-4 times; the refinements have them).
SURROGATE_DEGREE = 16
#: Degree of the several-crack model in the seeds' refinements (the last one's: the model's
#: default, :data:`holocrack.trefftz_cracks.DEGREE`).
REFINE_DEGREE = 24
#: Generations of the second crack's evolution (:func:`_second_crack`), and its population
#: over 4 (scipy's ``popsize``).
SECOND_GENERATIONS, SECOND_POPSIZE = 30, 10
#: The second crack's scan (:func:`_scan`): centres per side of its grid, directions, half
#: lengths (times L).
SCAN_CENTRES, SCAN_ANGLES, SCAN_HALF = 8, 4, (0.1, 0.2)
#: Distinct pairs of the evolution's last population refined exactly.
CANDIDATES = 3
#: Offsets (times L) of the parallel pairs seeded from the one-crack fit.
OFFSETS = (0.06, 0.15)
#: Rounds of the two-crack fit that search each crack again with the other fixed.
ROUNDS = 2
#: Bound on each refinement's model evaluations, and on a refinement of a hypothesis the
#: data leave no room (:func:`room`) or of a screen (:mod:`holocrack.several_edge`).
MAX_NFEV, SCREEN_NFEV = 200, 15
#: The most probability, against a closer fit of fewer unknowns, that leaves a hypothesis
#: no room (:func:`room`).
ROOM = 0.01
#: Relative step of the refinement's finite-difference Jacobian (the fit's least squares is
#: smooth in the tips only to about 1e-10).
DIFF_STEP = 1e-4
#: The surrogate's chi-square of an inadmissible pair.
PENALTY = 1e12


@dataclass
class CrackCount:
    """The decision (:class:`holocrack.hypotheses.Decision`), and per hypothesis (by its
    kinds: ``()``, ``("internal",)``, ``("edge",)``, ``("internal", "internal")``,
    ``("edge", "internal")``, ``("edge", "edge")``) its best
    ``fits[kinds]`` (a tuple of cracks: :class:`~holocrack.problem.Crack` or
    :class:`~holocrack.edge.EdgeCrack`), ``chi2[kinds]`` and ``cpu_seconds[kinds]``;
    ``n_data`` the measured values."""

    decision: Decision
    fits: dict[tuple[str, ...], tuple]
    chi2: dict[tuple[str, ...], float]
    cpu_seconds: dict[tuple[str, ...], float] = field(default_factory=dict)
    n_data: int = 0

    @property
    def cracks(self) -> tuple:
        """The cracks of the most probable hypothesis."""
        return self.fits[self.decision.best.kinds]

    @property
    def p_value(self) -> float:
        """The decided fit's chi-square test: ``chi2.sf(chi2, n_data - k)`` (scipy, ``k`` its
        unknowns), the probability of a misfit this large if the fit were the cracks and the
        noise level right."""
        best = self.decision.best
        return fit_p_value(self.chi2[best.kinds], self.n_data, best.parameters)

    @property
    def adequate(self) -> bool:
        """Whether the decided fit explains the data at the adequacy check's level
        (:data:`holocrack.adequacy.ALPHA`): where it does not, its cracks are not to be
        trusted, whatever the decision says (the search may have missed the best pair, or the
        data hold what no hypothesis here models)."""
        return self.p_value >= ALPHA


def fit_p_value(chi2: float, n_data: int, n_parameters: int) -> float:
    """The chi-square test of a fit of ``n_parameters`` unknowns to ``n_data`` values:
    ``chi2.sf(chi2, n_data - k)`` (scipy; at least one degree of freedom)."""
    return float(stats.chi2.sf(chi2, _freedom(n_data, n_parameters)))


def _freedom(n_data: int, n_parameters: int) -> int:
    """The degrees of freedom of :func:`fit_p_value`'s test: ``n_data - k``, at least one."""
    return max(n_data - n_parameters, 1)


def uncracked_strains(problem: Problem) -> np.ndarray:
    """The uncracked plate's strains (n_s, 3) at the sensors: the uniaxial stress ``T``."""
    plate = problem.plate
    eps = np.array(strain_from_stress(plate, 0.0, plate.traction, 0.0), dtype=float)
    return np.broadcast_to(eps, (problem.sensors.n, 3)).copy()


def _surrogate(problem: Problem, measured: np.ndarray, noise: float):
    """The evolution's objective: chi-square (S,) of pairs ``x`` (8, S) (module notes)."""
    model = TrefftzModel(problem, degree=SURROGATE_DEGREE)
    eps0 = uncracked_strains(problem)

    def chi2(x: np.ndarray) -> np.ndarray:
        pairs = [admitted(problem, p) for p in x.T]
        ok = [i for i, pair in enumerate(pairs) if pair is not None]
        out = np.full(len(pairs), PENALTY)
        if ok:
            eps = model.evaluate([c for i in ok for c in pairs[i]], outputs=("strains",)).strains
            both = eps[0::2] + eps[1::2] - eps0
            out[ok] = np.sum(weighted_residuals(both, measured, noise) ** 2, axis=1)
        return out

    return chi2


def _flip(c: np.ndarray) -> np.ndarray:
    """A crack's genes (4,) in the other tip order."""
    return np.r_[c[2:], c[:2]]


def _forms(p: np.ndarray) -> list[np.ndarray]:
    """The eight gene vectors (8,) of the pair ``p``: either crack first, either tip order."""
    return [np.r_[u, v] for x, y in ((p[:4], p[4:]), (p[4:], p[:4]))
            for u in (x, _flip(x)) for v in (y, _flip(y))]  # fmt: skip


def _distinct(population: np.ndarray, energies: np.ndarray, n: int, L: float) -> list[np.ndarray]:
    """The ``n`` best pairs of ``population`` (S, 8) that differ, under the order of the
    cracks and of their tips, by more than ``0.05 L`` in some tip coordinate."""
    chosen: list[np.ndarray] = []
    for i in np.argsort(energies):
        if all(min(np.max(np.abs(f - q)) for f in _forms(population[i])) > 0.05 * L for q in chosen):
            chosen.append(population[i])
        if len(chosen) == n:
            break
    return chosen


def _refined_pair(problem: Problem, measured: np.ndarray, noise: float, start: np.ndarray,
                  degree: int = REFINE_DEGREE, max_nfev: int = MAX_NFEV):  # fmt: skip
    """The least-squares refinement (module notes) of the pair ``start`` (8,): its genes
    and chi-square with the several-crack model at ``degree``, at most ``max_nfev``
    evaluations."""
    lo, hi = np.array(bounds(problem, ("internal", "internal"))).T
    model = CracksTrefftz(problem, degree=degree)
    flat = math.sqrt(PENALTY / (3 * problem.sensors.n))

    def residuals(p: np.ndarray) -> np.ndarray:
        pair = admitted(problem, p)
        if pair is None:
            return np.full(3 * problem.sensors.n, flat)
        eps = model.fit_at(pair, degree).strains(problem.sensors.z, problem)
        return weighted_residuals(eps, measured, noise)

    sol = least_squares(residuals, np.clip(start, lo, hi), bounds=(lo, hi), method="trf",
                        x_scale=0.1 * problem.plate.L, diff_step=DIFF_STEP, max_nfev=max_nfev)  # fmt: skip
    return sol.x, float(np.sum(sol.fun**2))


def _chi2(problem: Problem, measured: np.ndarray, noise: float, cracks: tuple[Crack, ...]) -> float:
    """The chi-square of ``cracks`` with the several-crack model at its default degree."""
    eps = CracksTrefftz(problem).fit(cracks, problem.sensors.z)[1]
    return float(np.sum(weighted_residuals(eps, measured, noise) ** 2))


def _scan(problem: Problem, chi2) -> np.ndarray:
    """The second crack's scan: cracks (M, 4) centred on a :data:`SCAN_CENTRES` square grid
    of the search box, in :data:`SCAN_ANGLES` directions and of the half lengths
    :data:`SCAN_HALF` (times L), best ``chi2`` first (an inadmissible crack's last)."""
    s, L = problem.search, problem.plate.L
    xs = np.linspace(s.x_min, s.x_max, SCAN_CENTRES + 2)[1:-1]
    ys = np.linspace(s.y_min, s.y_max, SCAN_CENTRES + 2)[1:-1]
    angles = np.pi * np.arange(SCAN_ANGLES) / SCAN_ANGLES
    scan = itertools.product(xs, ys, angles, SCAN_HALF)
    genes = np.array([Crack(complex(x, y) + h * L * np.exp(1j * t),
                            complex(x, y) - h * L * np.exp(1j * t)).as_array()
                      for x, y, t, h in scan])  # fmt: skip
    return genes[np.argsort([chi2(g) for g in genes], kind="stable")]


def _second_crack(problem: Problem, measured: np.ndarray, noise: float, fixed: Crack | EdgeCrack,
                  seed: int, n_poles: int = N_POLES) -> Crack:  # fmt: skip
    """The internal crack that, beside ``fixed`` (internal or edge), best explains
    ``measured``, with the several-crack model at :data:`SURROGATE_DEGREE` (``n_poles`` at
    an edge crack's mouth; the cracks' interaction included: a crack whose tip nears the
    other's faces leaves a residual no single crack explains): a differential evolution
    over its tips (seeded, :data:`SECOND_GENERATIONS` generations), its first population
    half the best of the scan (:func:`_scan`), half random."""
    s, rng = problem.search, np.random.default_rng(seed)
    model = CracksTrefftz(problem, degree=SURROGATE_DEGREE, n_poles=n_poles, near_gap=0.0)

    def chi2(x: np.ndarray) -> float:
        new = admitted(problem, x, (fixed,))
        if new is None:
            return PENALTY
        eps = model.fit_at((fixed, *new), SURROGATE_DEGREE).strains(problem.sensors.z, problem)
        return float(np.sum(weighted_residuals(eps, measured, noise) ** 2))

    bounds = [(s.x_min, s.x_max), (s.y_min, s.y_max)] * 2
    init = rng.uniform([b[0] for b in bounds], [b[1] for b in bounds], size=(4 * SECOND_POPSIZE, 4))
    init[: 2 * SECOND_POPSIZE] = _scan(problem, chi2)[: 2 * SECOND_POPSIZE]
    de = differential_evolution(chi2, bounds, init=init, maxiter=SECOND_GENERATIONS, seed=rng,
                                polish=False, updating="deferred", tol=0)  # fmt: skip
    return Crack.from_array(de.x)


def _split(c: Crack, L: float) -> list[np.ndarray]:
    """Pairs (8,) made of the one-crack fit ``c``, where one crack may stand for two: parallel
    copies :data:`OFFSETS` ``L`` to either side of it, level (as long as it) or staggered by
    a third of its length (two thirds as long: together they span it), and its two halves
    with a gap."""
    e = (c.tip_plus - c.tip_minus) / (2.0 * c.a)
    n = 1j * e
    out = []
    for d in OFFSETS:
        for s, half in ((0.0, c.a), (c.a / 3, 2 * c.a / 3), (-c.a / 3, 2 * c.a / 3)):
            centres = (c.z_c + d * L * n + s * e, c.z_c - d * L * n - s * e)
            out.append(np.concatenate([Crack(z + half * e, z - half * e).as_array() for z in centres]))
    gap = 0.1 * c.a * e
    out.append(np.r_[Crack(c.tip_plus, c.z_c + gap).as_array(), Crack(c.z_c - gap, c.tip_minus).as_array()])
    return out


def _two_cracks(problem: Problem, measured: np.ndarray, noise: float, one: Crack, seed: int,
                generations: int, popsize: int) -> tuple[Crack, Crack]:  # fmt: skip
    """The two-crack fit (module notes): the refined best of the successive seed (``one``
    and the crack explaining its residual) and of the evolution's best distinct pairs, then
    up to :data:`ROUNDS` rounds that search each crack again with the other fixed, while
    the chi-square falls."""
    s, rng = problem.search, np.random.default_rng(seed)
    bounds = [(s.x_min, s.x_max), (s.y_min, s.y_max)] * 4
    init = rng.uniform([b[0] for b in bounds], [b[1] for b in bounds], size=(8 * popsize, 8))
    init[: 2 * popsize, :4] = one.as_array()  # seeded from the one-crack fit
    de = differential_evolution(_surrogate(problem, measured, noise), bounds, init=init,
                                maxiter=generations, seed=rng, polish=False, vectorized=True,
                                updating="deferred", tol=0)  # fmt: skip
    seeds = [np.r_[one.as_array(), _second_crack(problem, measured, noise, one, seed).as_array()]]
    seeds += _split(one, problem.plate.L)
    seeds += _distinct(de.population, de.population_energies, CANDIDATES, problem.plate.L)
    best = min((_refined_pair(problem, measured, noise, x) for x in seeds), key=lambda r: r[1])
    for _ in range(ROUNDS):
        pair = (Crack.from_array(best[0][:4]), Crack.from_array(best[0][4:]))
        tries = [np.r_[_second_crack(problem, measured, noise, pair[1 - k], seed).as_array(),
                       pair[1 - k].as_array()] for k in (0, 1)]  # fmt: skip
        new = min((_refined_pair(problem, measured, noise, x) for x in tries), key=lambda r: r[1])
        if new[1] >= best[1] * (1 - 1e-3):
            break
        best = new
    p = _refined_pair(problem, measured, noise, best[0], DEGREE)[0]  # at the final fit's degree
    return Crack.from_array(p[:4]), Crack.from_array(p[4:])


def _split_fit(problem: Problem, measured: np.ndarray, noise: float, one: Crack) -> tuple[Crack, Crack]:
    """The two-crack fit where the data leave it no room (:func:`room`): the best of the
    pairs one crack may stand for (:func:`_split`), each refined at most
    :data:`SCREEN_NFEV` evaluations at :data:`SURROGATE_DEGREE`, no search beside a crack
    (on experiment I's noise-free data at an assumed 1 % noise, beside two other counts:
    74 CPU-s, log evidence -34.3, against 110 and -34.1 at :data:`REFINE_DEGREE` and -24.1
    for the one crack; without the near-tip poles, 24 CPU-s and -65.8: the split halves interact)."""
    fits = [_refined_pair(problem, measured, noise, x, SURROGATE_DEGREE, SCREEN_NFEV)
            for x in _split(one, problem.plate.L)]
    p = min(fits, key=lambda r: r[1])[0]
    return Crack.from_array(p[:4]), Crack.from_array(p[4:])


def _best_single(problem: Problem, measured: np.ndarray, noise: float, one: tuple[tuple, float],
                 cracks: Sequence[Crack]) -> tuple[tuple, float]:  # fmt: skip
    """The one-crack fit and its chi-square ``one``, or the single crack refined by least
    squares (:func:`holocrack.refine.refine`) from one of ``cracks`` (the internal cracks of
    the two-crack fits) where its chi-square is lower: the GA's single fit can miss a crack
    a pair's search found, and the pair would then win by the single fit's miss, not by a
    second crack (experiment I's layout, one internal crack of configuration 6, clean: the
    GA's fit at chi-square 30324, an edge crack beside the true one at 1.2 decided)."""
    model, best = TrefftzModel(problem), one
    for c in cracks:
        crack = refine(problem, measured, c, model, noise).crack
        x = _chi2(problem, measured, noise, (crack,))
        if x < best[1]:
            best = ((crack,), x)
    return best


def room(chi2: dict[tuple[str, ...], float], kinds: tuple[str, ...], n_data: int) -> bool:
    """Whether the data leave room for the hypothesis ``kinds`` beside those of ``chi2`` (by
    their kinds) of fewer unknowns: none of those fits so close that even a perfect fit of
    ``kinds`` (chi-square 0) would hold :data:`ROOM` of its probability. A perfect fit gains
    at most half the closer fit's chi-square ``x`` in log likelihood, and its ``e`` extra
    unknowns cost at least their Schwarz penalty ``e/2 log N`` (each crack's Occam share is
    floored at it, :func:`holocrack.hypotheses.laplace_log_evidence`): no room where ``x/2 -
    e/2 log N < log ROOM`` (experiment I's noise-free data at an assumed 1 % noise: the one
    crack's chi-square 0.0035; an edge crack beside it found a fit of 0.0011, 767 CPU-s of
    search, for a hypothesis 9 nats or more behind)."""
    k = Hypothesis(kinds, 0.0).parameters
    return all(x / 2 - (k - p) / 2 * math.log(n_data) >= math.log(ROOM)
               for h, x in chi2.items() if (p := Hypothesis(h, 0.0).parameters) < k)  # fmt: skip


def _explained(chi2: dict[tuple[str, ...], float], kinds: tuple[str, ...], n_data: int) -> float:
    """The least chi-square among the hypotheses of ``chi2`` (by their kinds) other than
    ``kinds`` whose fit explains the data (:func:`fit_p_value` at least
    :data:`holocrack.adequacy.ALPHA`), of fewer unknowns or of more; infinite where none
    does. One of more unknowns counts too: a configuration of ``kinds`` could outweigh it only
    by coming near its chi-square (measured on experiment I's layout, two internal cracks of
    configuration 7, clean: the pair at chi-square 0.0, two edge cracks searched in full to
    30825 in 798 of the count's 1589 CPU-s)."""
    return min((x for h, x in chi2.items() if h != kinds
                and fit_p_value(x, n_data, Hypothesis(h, 0.0).parameters) >= ALPHA), default=math.inf)


def _unexplained(one: float, n_data: int, k: int) -> float:
    """The chi-square above which a fit of ``k`` unknowns no longer explains ``n_data`` values
    (:func:`fit_p_value` under :data:`holocrack.adequacy.ALPHA`), where the one internal
    crack's chi-square ``one`` does not explain them either; else infinite (the edge crack's
    deeper search, :func:`holocrack.edge_search.fit_edge_crack`, is then not needed)."""
    if fit_p_value(one, n_data, KINDS["internal"]) >= ALPHA:
        return math.inf
    return float(stats.chi2.isf(ALPHA, _freedom(n_data, k)))


def check_max_cracks(max_cracks: int) -> None:
    """Refuse a ``max_cracks`` that is not an integer 0, 1 or :data:`MAX_CRACKS`, by name."""
    if not isinstance(max_cracks, (int, np.integer)) or isinstance(max_cracks, bool) \
            or not 0 <= max_cracks <= MAX_CRACKS:  # fmt: skip
        raise ValueError(f"max_cracks must be 0, 1 or {MAX_CRACKS} (the hypotheses' most cracks), "
                         f"got {max_cracks!r}")


def count_cracks(problem: Problem, measured: np.ndarray, noise: float, *, seed: int = 0,
                 generations: int = 40, popsize: int = 10,
                 max_cracks: int = MAX_CRACKS) -> CrackCount:  # fmt: skip
    """Decide between no crack, one internal, one edge and two cracks (each internal or edge) on
    ``measured`` strains (n_s, 3) at ``problem.sensors``, with the noise level ``noise`` of
    eq. (19) (module notes); ``seed`` fixes the searches, ``generations`` and ``popsize``
    (times 8, the population) bound the evolution, ``max_cracks`` (0, 1 or 2) the cracks
    of a hypothesis."""
    problem.plate.check_paper("counting the cracks")
    check_level(noise)
    if not noise > 0:
        raise ValueError(f"count_cracks needs a positive noise level (the chi-square's scale), got {noise!r}")
    check_max_cracks(max_cracks)
    measured = np.asarray(measured, dtype=float)
    none, one, edge, two = (), ("internal",), ("edge",), ("internal", "internal")
    fits, chi2, cpu = {none: ()}, {}, {}
    c0 = time.process_time()
    chi2[none] = float(np.sum(weighted_residuals(uncracked_strains(problem), measured, noise) ** 2))
    cpu[none] = time.process_time() - c0
    if max_cracks >= 1:
        c0 = time.process_time()
        refined = detect(measured, problem, "ga-trefftz", seed, refine=True,
                         stops=StopRules(noise=noise)).outcome["refined"]
        fits[one] = (Crack.from_array(np.array([refined[g] for g in GENES])),)
        chi2[one], cpu[one] = _chi2(problem, measured, noise, fits[one]), time.process_time() - c0
        c0 = time.process_time()
        starts = starts_from(fits[one][0], problem.plate.L)
        crack, chi2[edge] = fit_edge_crack(problem, measured, noise, starts,
                                           _unexplained(chi2[one], measured.size, KINDS["edge"]))
        fits[edge], cpu[edge] = (crack,), time.process_time() - c0
    if max_cracks >= 2:
        c0 = time.process_time()
        fits[two] = (_two_cracks(problem, measured, noise, fits[one][0], seed, generations, popsize)
                     if room(chi2, two, measured.size)
                     else _split_fit(problem, measured, noise, fits[one][0]))  # fmt: skip
        chi2[two], cpu[two] = _chi2(problem, measured, noise, fits[two]), time.process_time() - c0
        c0 = time.process_time()
        fits[one], chi2[one] = _best_single(problem, measured, noise, (fits[one], chi2[one]), fits[two])
        cpu[one] += time.process_time() - c0
        from .several_edge import MIXED, fit_mixed  # it builds on this module's searches

        for kinds in MIXED:
            c0 = time.process_time()
            fits[kinds], chi2[kinds] = fit_mixed(problem, measured, noise, kinds, fits, seed,
                                                 _explained(chi2, kinds, measured.size),
                                                 room(chi2, kinds, measured.size))  # fmt: skip
            cpu[kinds] = time.process_time() - c0
        c0 = time.process_time()
        internal = [c for kinds in MIXED for c in fits[kinds] if isinstance(c, Crack)]
        fits[one], chi2[one] = _best_single(problem, measured, noise, (fits[one], chi2[one]), internal)
        cpu[one] += time.process_time() - c0
    hyps = []
    for k in fits:
        c0 = time.process_time()
        hyps.append(Hypothesis(k, log_evidence(problem, measured, noise, fits[k], chi2[k]), method="laplace"))
        cpu[k] += time.process_time() - c0
    return CrackCount(decide(hyps), fits, chi2, cpu, measured.size)
