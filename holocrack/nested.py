"""Generic machinery of :mod:`holocrack.posterior`: nested sampling of a batched
log-likelihood, importance sampling about modes, folding of a symmetry, modes.

Nothing here knows about cracks: a log-likelihood is any function of a population of
points (n, d) -> (n,) (``-inf`` where a point is not admitted), so the tests use closed-form
toys.

* :func:`nested_sample`: dynesty's static nested sampler (multi-ellipsoid bounds, uniform
  proposals inside them; Speagle 2020) over a prior given by its transform of the unit cube
  (:func:`box` for the uniform prior on a box), with a budget of evaluations and a seed;
  its proposals are drawn and evaluated as one population per block (:class:`BlockSampler`),
  the initial live points as one population too. A point with
  ``-inf`` is outside the prior's support: nested sampling keeps it as a hard constraint,
  so the samples are exact and the evidence is that of the whole prior (the caller divides
  by the admitted fraction).
* :func:`importance_sample`: importance sampling of a log-likelihood around given modes (of
  a cheaper one), with a Student-t mixture proposal.
* :func:`canonical`, :func:`fold`: one representative of a point and its image under an
  involution ``swap`` (the exchange of the two tips of a crack).
* :func:`find_modes`: modes of equal-weight samples by single linkage (connected components
  of the graph joining samples nearer than a scale), the distance the smaller over both
  images of ``swap``; each mode folded to one image, with its probability, mean and
  covariance (:class:`Mode`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import dynesty
import numpy as np
from dynesty.internal_samplers import SamplerReturn, UniformBoundSampler
from dynesty.utils import get_random_generator, unitcheck
from scipy import special
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import cdist

__all__ = [
    "BLOCK", "BlockSampler", "DLOGZ", "ENLARGE", "LogLike", "MAX_EVALUATIONS", "MIN_PROBABILITY",
    "IS_DOF", "IS_INFLATE", "Mode", "NLIVE", "Samples", "Transform", "box", "canonical",
    "find_modes", "fold", "importance_sample", "nested_sample",
]  # fmt: skip

#: A log-likelihood of a population: points (n, d) -> (n,), ``-inf`` where not admitted.
LogLike = Callable[[np.ndarray], np.ndarray]
#: Sampler defaults: live points, stopping tolerance on the remaining log-evidence (nats)
#: and the budget of log-likelihood evaluations.
NLIVE, DLOGZ, MAX_EVALUATIONS = 100, 0.5, 60_000
#: Fixed enlargement of dynesty's ellipsoids (by volume), bootstrap off: with 100 live points
#: in 4 dimensions the bootstrap's enlargement is very large (dynesty warns) and took 2 to 3
#: times the evaluations on experiment I for the same posterior and evidence.
ENLARGE = 1.5
#: Proposals evaluated together (one population per block of :class:`BlockSampler`).
BLOCK = 16
#: Importance sampling's proposal about each mode: Student t of these degrees of freedom
#: and this factor on the mode's covariance (heavier and wider than the mode).
IS_DOF, IS_INFLATE = 5.0, 2.0
#: The smallest probability a mode of :func:`find_modes` keeps.
MIN_PROBABILITY = 0.01


class BlockSampler(UniformBoundSampler):
    """dynesty's uniform sampling within its bounds, the proposals drawn and evaluated in
    blocks of ``block`` as one population (``loglike``, batched).

    A call consumes the stream of evaluated proposals in order and returns the first above
    the current threshold ``loglstar``, drawing and evaluating a new block when the stream
    runs dry: rejection sampling from the bounds, as dynesty's own ``unif``, the rest of a
    block kept for the next calls (a proposal drawn under an older, larger bound and a lower
    threshold is still uniform within the constrained prior once it passes the current
    threshold -- what dynesty's queue relies on). Random numbers come from the sampler's own
    generator, so a run is reproducible from its seed.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.loglike: LogLike = kwargs["loglike"]
        self.block = int(kwargs.get("block", BLOCK))
        self._stream: list[tuple[np.ndarray, np.ndarray, float]] = []

    def _draw(self, args) -> tuple[np.ndarray, int]:
        """A block of proposals inside the unit cube, and how many were drawn."""
        bound, nonbounded = args.kwargs["bound"], args.kwargs.get("nonbounded")
        rstate = get_random_generator(args.rseed)
        kept, drawn = [], 0
        while len(kept) < self.block:
            u = bound.samples(self.block, rstate=rstate)
            drawn += len(u)
            kept.extend(x for x in u if unitcheck(x, nonbounded))
            if drawn >= 1000 * self.block and len(kept) < self.block:
                if kept:
                    break
                raise RuntimeError(f"dynesty's bounds held no point of the unit cube in {drawn} draws")
        return np.array(kept[: self.block]), drawn

    def sample(self, args) -> SamplerReturn:  # a method: the stream lives in the instance
        ncall, drawn = 0, 0
        while True:
            while self._stream:
                u, v, logl = self._stream.pop(0)
                if logl > args.loglstar:
                    return SamplerReturn(u=u, v=v, logl=logl, ncalls=ncall, evaluation_history=[],
                                         tuning_info=None, proposal_stats={"n_proposals": drawn})
            u, n = self._draw(args)
            v = np.array([args.prior_transform(x) for x in u])
            logl = np.asarray(self.loglike(v), dtype=float)
            ncall, drawn = ncall + len(u), drawn + n
            self._stream = list(zip(u, v, logl))


@dataclass
class Samples:
    """Weighted posterior samples: ``points`` (n, d), ``logwt`` (n,) log weights whose
    log-sum is ``log_evidence``, ``logl`` (n,); ``evaluations`` of the log-likelihood;
    ``converged`` False where the budget ended the run before its tolerance."""

    points: np.ndarray
    logwt: np.ndarray
    logl: np.ndarray
    log_evidence: float
    log_evidence_error: float
    evaluations: int
    converged: bool

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights (n,)."""
        w = np.exp(self.logwt - np.max(self.logwt))
        return w / np.sum(w)

    @property
    def ess(self) -> float:
        """Kish's effective sample size ``1 / sum w^2``."""
        return float(1.0 / np.sum(self.weights**2))

    def equal(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Indices (k,) of ``n`` (default: as many as the samples) equal-weight samples, by
        systematic resampling of the weights."""
        n = len(self.points) if n is None else int(n)
        edges = np.cumsum(self.weights)
        idx = np.searchsorted(edges, (rng.random() + np.arange(n)) / n * edges[-1])
        return np.minimum(idx, len(self.points) - 1)


class _Counted:
    """``loglike`` with a count of the points it evaluated."""

    def __init__(self, loglike: LogLike) -> None:
        self.loglike, self.evaluations = loglike, 0

    def __call__(self, points: np.ndarray) -> np.ndarray:
        points = np.atleast_2d(np.asarray(points, dtype=float))
        self.evaluations += len(points)
        return np.asarray(self.loglike(points), dtype=float)


def _single(loglike: LogLike) -> Callable[[np.ndarray], float]:
    """The one-point form dynesty calls outside the blocks (the unit-cube phase)."""
    return lambda v: float(loglike(np.asarray(v, dtype=float)[None, :])[0])


def _check_budget(nlive: int, dlogz: float, max_evaluations: int) -> None:
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, (int, np.integer)) \
            or max_evaluations <= 0:
        raise ValueError(f"max_evaluations must be a positive integer, got {max_evaluations!r}")
    if isinstance(nlive, bool) or not isinstance(nlive, (int, np.integer)) or nlive < 10:
        raise ValueError(f"nlive must be an integer of at least 10, got {nlive!r}")
    if not (isinstance(dlogz, (int, float)) and math.isfinite(dlogz) and dlogz > 0):
        raise ValueError(f"dlogz must be a positive number, got {dlogz!r}")


Transform = Callable[[np.ndarray], np.ndarray]


def box(lo: np.ndarray, hi: np.ndarray) -> Transform:
    """The prior transform of the uniform prior on the box ``[lo, hi]`` (each (d,)): unit
    cube points (n, d) -> ``lo + u (hi - lo)``."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(hi > lo):
        raise ValueError(f"the prior box needs lo < hi, (d,) each; got {lo} and {hi}")
    return lambda u: lo + np.asarray(u, dtype=float) * (hi - lo)


def nested_sample(
    loglike: LogLike, transform: Transform, ndim: int, *, nlive: int = NLIVE,
    dlogz: float = DLOGZ, max_evaluations: int = MAX_EVALUATIONS, seed: int = 0,
) -> Samples:
    """Nested sampling of ``loglike`` (batched, (n, d) -> (n,)) over the prior whose
    ``transform`` (batched, unit cube (n, d) -> (n, d), e.g. :func:`box`) maps the uniform
    distribution on the unit cube to, with dynesty (module notes), reproducible from ``seed``.

    Stops when the remaining evidence is below ``dlogz`` (nats) or after about
    ``max_evaluations`` log-likelihood evaluations (``converged`` False). ``log_evidence`` is
    that of the prior (normalised).
    """
    _check_budget(nlive, dlogz, max_evaluations)
    rng = np.random.default_rng(seed)
    count = _Counted(loglike)
    u0 = rng.random((int(nlive), int(ndim)))
    v0 = transform(u0)
    live = (u0, v0, count(v0))
    if not np.any(np.isfinite(live[2])):
        raise ValueError("no initial live point has a finite log-likelihood: is the prior empty?")
    sampler = dynesty.NestedSampler(
        _single(count), lambda u: transform(u[None, :])[0], int(ndim), nlive=int(nlive),
        bound="multi", sample=BlockSampler(ndim=int(ndim), loglike=count), rstate=rng,
        live_points=live, first_update={"min_ncall": int(nlive), "min_eff": 100.0}, bootstrap=0,
        enlarge=ENLARGE,
    )
    sampler.run_nested(dlogz=float(dlogz), maxcall=int(max_evaluations), print_progress=False)
    res = sampler.results
    return Samples(np.asarray(res.samples), np.asarray(res.logwt), np.asarray(res.logl),
                   float(res.logz[-1]), float(res.logzerr[-1]), count.evaluations,
                   bool(sampler.ncall < max_evaluations))  # fmt: skip


def _t_logpdf(x: np.ndarray, mean: np.ndarray, cov: np.ndarray, dof: float) -> np.ndarray:
    """Log density of the multivariate Student t at points (n, d)."""
    d = mean.size
    inv, (_, logdet) = np.linalg.inv(cov), np.linalg.slogdet(cov)
    m2 = np.einsum("ni,ij,nj->n", x - mean, inv, x - mean)
    return (special.gammaln((dof + d) / 2) - special.gammaln(dof / 2) - d / 2 * math.log(dof * math.pi)
            - logdet / 2 - (dof + d) / 2 * np.log1p(m2 / dof))  # fmt: skip


def _floored(cov: np.ndarray) -> np.ndarray:
    """``cov`` with its eigenvalues raised to at least 1e-6 of the largest (and 1e-14)."""
    vals, vecs = np.linalg.eigh(cov)
    vals = np.maximum(vals, 1e-6 * max(float(vals[-1]), 0.0) + 1e-14)
    return (vecs * vals) @ vecs.T


def importance_sample(
    loglike: LogLike, modes: Sequence[Mode], n: int, rng: np.random.Generator, *,
    log_volume: float, swap: Sequence[int] | None = None, dof: float = IS_DOF,
    inflate: float = IS_INFLATE,
) -> Samples:
    """Importance sampling of ``loglike`` around ``modes`` (from a cheaper likelihood).

    Proposal: the mixture over the modes (weights their probabilities, at least 5 % each)
    of Student t with ``dof`` degrees of freedom about each mean, covariance ``inflate``
    times the mode's; with ``swap``, symmetrised (each draw swapped with probability 1/2,
    the density the mean of both orders). Prior: uniform of volume ``exp(log_volume)`` where
    ``loglike`` is finite. ``log_evidence`` is ``log mean(L prior / q)``, its error the
    relative standard error of that mean.
    """
    probs = np.array([max(m.probability, 0.05) for m in modes])
    probs /= probs.sum()
    covs = [inflate * _floored(m.cov) for m in modes]
    comp = rng.choice(len(modes), size=int(n), p=probs)
    d = modes[0].mean.size
    z = rng.standard_normal((int(n), d)) / np.sqrt(rng.chisquare(dof, int(n)) / dof)[:, None]
    pts = np.array([modes[k].mean + np.linalg.cholesky(covs[k]) @ zk for k, zk in zip(comp, z)])
    if swap is not None:
        flip = rng.random(int(n)) < 0.5
        pts[flip] = pts[flip][:, list(swap)]
    views = [pts] if swap is None else [pts, pts[:, list(swap)]]
    logq = special.logsumexp([np.log(pk) + _t_logpdf(v, m.mean, c, dof) - math.log(len(views))
                              for v in views for pk, m, c in zip(probs, modes, covs)], axis=0)
    logl = np.asarray(loglike(pts), dtype=float)
    logwt = logl - log_volume - logq - math.log(n)
    logz = float(special.logsumexp(logwt))
    w = np.exp(logwt - logz)
    err = math.sqrt(max(float(np.sum(w**2)) - 1.0 / n, 0.0))  # relative s.e. of the mean
    return Samples(pts, logwt, logl, logz, err, int(n), True)


def canonical(points: np.ndarray, swap: Sequence[int]) -> np.ndarray:
    """Each point (n, d) or its ``swap``-ed copy, whichever is lexicographically larger: for
    the tips, ``x+ >= x-``, ties broken by ``y+ >= y-``."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    alt = points[:, list(swap)]
    diff = points - alt
    first = np.argmax(diff != 0.0, axis=1)
    keep = diff[np.arange(len(points)), first] >= 0.0
    return np.where(keep[:, None], points, alt)


def fold(points: np.ndarray, swap: Sequence[int], reference: np.ndarray) -> np.ndarray:
    """Each point (n, d) or its ``swap``-ed copy, whichever is nearer ``reference`` (d,)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    alt = points[:, list(swap)]
    near = np.linalg.norm(points - reference, axis=1) <= np.linalg.norm(alt - reference, axis=1)
    return np.where(near[:, None], points, alt)


@dataclass
class Mode:
    """A mode of the posterior: its ``probability`` (weight fraction), ``mean`` (d,) and
    ``cov`` (d, d) of its samples ``points`` (m, d), folded to one order, with ``counts``."""

    probability: float
    mean: np.ndarray
    cov: np.ndarray
    points: np.ndarray
    counts: np.ndarray
    swap: tuple[int, ...] | None = None

    def mahalanobis2(self, q: np.ndarray) -> float:
        """Squared Mahalanobis distance of ``q`` (d,) to the mode, the smaller over both
        orders when the mode has a ``swap``."""
        q = np.asarray(q, dtype=float)
        cands = [q] if self.swap is None else [q, q[list(self.swap)]]
        inv = np.linalg.pinv(self.cov)
        return float(min((c - self.mean) @ inv @ (c - self.mean) for c in cands))


def _distances(points: np.ndarray, swap: Sequence[int] | None) -> np.ndarray:
    d = cdist(points, points)
    return d if swap is None else np.minimum(d, cdist(points, points[:, list(swap)]))


def _merge_small(labels: np.ndarray, counts: np.ndarray, d: np.ndarray, min_count: float):
    """Labels with every component under ``min_count`` samples merged into its nearest."""
    while True:
        ids = np.unique(labels)
        sizes = np.array([counts[labels == i].sum() for i in ids])
        if ids.size < 2 or sizes.min() >= min_count:
            return labels
        small = ids[np.argmin(sizes)]
        inside = labels == small
        nearest = np.argmin(np.where(inside[None, :], np.inf, d[inside]).min(axis=0))
        labels = np.where(inside, labels[nearest], labels)


def _mode(points: np.ndarray, counts: np.ndarray, total: int, swap) -> Mode:
    """A :class:`Mode` of one component: folded to its mean (twice), in canonical order."""
    if swap is not None:
        ref = points[np.argmax(counts)]
        for _ in range(3):
            points = fold(points, swap, ref)
            ref = np.average(points, axis=0, weights=counts)
        if not np.array_equal(canonical(ref, swap)[0], ref):
            points = points[:, list(swap)]
    mean = np.average(points, axis=0, weights=counts)
    cov = np.atleast_2d(np.cov(points.T, fweights=counts)) if counts.sum() > 1 else \
        np.zeros((points.shape[1],) * 2)
    return Mode(float(counts.sum() / total), mean, cov, points, counts,
                None if swap is None else tuple(swap))  # fmt: skip


def find_modes(
    points: np.ndarray, scale: float, swap: Sequence[int] | None = None,
    min_probability: float = MIN_PROBABILITY,
) -> list[Mode]:
    """Modes of equal-weight samples ``points`` (n, d), most probable first.

    Single linkage: the connected components of the graph joining samples nearer than
    ``scale`` (the distance the smaller over both orders when ``swap`` is given, so a sample
    and its swapped copy are one crack); components holding less than ``min_probability``
    are merged into the nearest other.
    """
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number, got {scale!r}")
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    key = pts if swap is None else canonical(pts, swap)
    uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    d = _distances(uniq, swap)
    _, labels = connected_components(d < scale, directed=False)
    labels = _merge_small(labels, counts, d, min_probability * len(pts))
    modes = [_mode(uniq[labels == i], counts[labels == i], len(pts), swap)
             for i in np.unique(labels)]  # fmt: skip
    return sorted(modes, key=lambda m: -m.probability)

