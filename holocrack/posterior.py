"""The posterior of a crack's tips given the measured strains (beyond the paper, issue 22).

The detection problem (paper, eq. (12)-(13)) asks for the crack ``p = (x+, y+, x-, y-)``
that minimises the misfit. Under the noise model of eq. (19) -- independent Gaussian noise
of standard deviation ``m rms_c`` on component ``c`` at every sensor, ``rms_c`` the RMS of
the measured component over the sensors (:func:`holocrack.noise.noise_scale`, the
weighting of :mod:`holocrack.refine`) -- the misfit is a log-likelihood, and this module
gives the whole posterior instead of one minimiser.

Likelihood. Each value has the variance ``sigma_c^2 = (m rms_c)^2 + e^2 ms`` of eq. (19)'s
noise and the forward model's error (:mod:`holocrack.noise`: ``e`` the model's own estimate
of its relative error at the crack, at least ``model_error``, default
:data:`~holocrack.noise.MODEL_ERROR` = 1e-3; ``ms`` the mean square of the measured values).
With ``sq_c`` the sum over the ``n_s`` sensors of the squared residuals of component ``c``::

    log L(p | m) = sum_c [-sq_c / (2 sigma_c^2) - n_s/2 log(2 pi sigma_c^2)].

Noise level. Given (``noise=m`` in (0, 1]): as above. Unknown (``noise=None``): ``m`` has
the log-uniform prior on :data:`NOISE_PRIOR` = [1e-4, 1] and is marginalised numerically
(:func:`gaussian_loglike`); its posterior is reported from the conditional of ``m`` at each
sample (:func:`noise_summary`).

Prior. Uniform over the admissible cracks: both tips in the search box ``P``, length at
least ``min_length``, not through a sensor (:meth:`Problem.on_crack`). The likelihood is
symmetric in the tip order, so the nested sampler explores the half ``x+ >= x-`` (onto
which :func:`ordered_transform` maps the unit cube one to one: the same evidence, half the
modes); a crack too short or through a sensor gets log-likelihood ``-inf``, which nested
sampling keeps as a hard constraint of the prior (exact samples), and the evidence is
divided by the admissible fraction (:func:`admissible_fraction`).

Sampling, in two stages.

1. Explore (:func:`holocrack.nested.nested_sample`): dynesty's nested sampling of a cheap
   likelihood, the Trefftz model at the fixed degree ``explore`` (default
   :data:`EXPLORE_DEGREE`, about 1 ms a crack in a population of :data:`CHUNK`), with a
   budget of evaluations (``max_evaluations``): it finds the modes wherever they are. Its
   likelihood adds the least model error only, not the cheap model's own (several per cent
   at degree 16), which would widen its posterior far beyond the accurate one's.
2. Correct (:func:`holocrack.nested.importance_sample`): importance sampling of the
   accurate likelihood (``model``, default the automatic degree) from a Student-t mixture
   about the explored modes (:data:`IS_SAMPLES` draws; once more about its own modes where
   fewer than a quarter are effective). The samples, the evidence and its error are those of
   this stage, so a cheap model that is biased near the data (a crack near the plate's
   edge needs a higher degree) costs effective samples, not correctness; ``ess`` says how
   many are left. Modes the exploration missed stay missed: ``candidates`` (the search's
   minima) are checked against the modes.

Modes (:func:`holocrack.nested.find_modes`). The orders ``(z+, z-)`` and ``(z-, z+)`` are one
crack: the equal-weight samples are linked when ``min(|p - q|, |p - swap(q)|)`` (the distance
of eq. (20)) is below :data:`MODE_SCALE` times ``L``, the connected components are the
modes (those under 1 % merged into the nearest), each folded to the order nearest its mean
and reported in canonical order (``x+ >= x-``, ties by ``y``). ``identifiable``: one mode
holds at least :data:`IDENTIFIABLE` (95 %) of the probability, and the sampler met its
tolerance within the budget with at least :data:`MIN_ESS` effective samples (else the
``warnings`` say which failed).

Region (:meth:`Posterior.contains`): ``region="mode"`` (default) tests the squared
Mahalanobis distance of a crack to its nearest mode (over both tip orders) against the
chi-square quantile with 4 degrees of freedom (9.49 at 95 %): the Gaussian approximation of
each mode; ``region="posterior"``, the highest-density region of the modes' Gaussian mixture,
its density threshold the quantile over the samples themselves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import special, stats

from .models import make_model
from .nested import (
    DLOGZ,
    MAX_EVALUATIONS,
    NLIVE,
    Mode,
    Samples,
    Transform,
    find_modes,
    importance_sample,
    nested_sample,
)
from .noise import (
    MODEL_ERROR,
    NOISE_PRIOR,
    check_level,
    check_model_error,
    estimated_error,
    gaussian_loglike,
    noise_scale,
    noise_summary,
)
from .problem import Crack, Problem
from .responses import Model

__all__ = [
    "CrackLikelihood", "CrackMode", "ESCALATE", "EXPLORE_DEGREE", "IDENTIFIABLE", "IS_SAMPLES", "MIN_ESS",
    "MODE_SCALE",
    "NOISE_PRIOR", "Posterior", "TIP_SWAP", "admissible_fraction", "crack_loglike",
    "gaussian_loglike", "noise_summary", "ordered_transform", "posterior",
]  # fmt: skip

#: Fixed Trefftz degree of the likelihood the sampler explores with (near experiment I's
#: crack its strains are within 2 % of their RMS of those at the automatic degree).
EXPLORE_DEGREE = 16
#: Higher exploration degrees tried in turn when the importance sampling of the accurate
#: model keeps fewer than :data:`MIN_ESS` effective samples: at low noise the default
#: degree's error (several per cent of the strains' RMS on some cracks) exceeds the noise,
#: its posterior lies elsewhere and the importance weights collapse.
ESCALATE = (28,)
#: Cracks per population of a Trefftz evaluation: about the fastest per crack (2 to 3 times
#: faster than one at a time; populations of 64 and more are slower again).
CHUNK = 16
#: Linkage scale of the modes, times L.
MODE_SCALE = 0.05
#: Probability of the one mode of an identifiable posterior; default level of the regions.
IDENTIFIABLE, LEVEL = 0.95, 0.95
#: Effective samples below which the modes' statistics are not trusted (not identifiable).
MIN_ESS = 100
#: Draws of the importance sampling of the accurate likelihood, and the fraction of them
#: as effective samples below which it is redone about its own modes.
IS_SAMPLES, IS_REFIT = 1000, 0.25
#: The tip swap ``(x+, y+, x-, y-) -> (x-, y-, x+, y+)`` as a permutation of coordinates.
TIP_SWAP = (2, 3, 0, 1)


def admissible_fraction(problem: Problem) -> float:
    """Fraction of the box ``P^2`` whose cracks are at least ``min_length`` long: with tips
    uniform on a ``w x h`` box and ``d <= min(w, h)``, ``P(|z+ - z-| < d) =
    (pi d^2 w h - 4/3 d^3 (w + h) + d^4 / 2) / (w h)^2``; else by Monte Carlo (seed 0)."""
    s = problem.search
    w, h, d = s.x_max - s.x_min, s.y_max - s.y_min, s.min_length
    if d <= min(w, h):
        return 1.0 - (math.pi * d * d * w * h - 4.0 / 3.0 * d**3 * (w + h) + d**4 / 2) / (w * h) ** 2
    u = np.random.default_rng(0).random((1_000_000, 4)) * [w, h, w, h]
    return float(np.mean(np.hypot(u[:, 0] - u[:, 2], u[:, 1] - u[:, 3]) >= d))


def _box(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    s = problem.search
    return (np.array([s.x_min, s.y_min, s.x_min, s.y_min]),
            np.array([s.x_max, s.y_max, s.x_max, s.y_max]))  # fmt: skip


class CrackLikelihood:
    """``log L(p)`` (module notes) of a population of tips ``p`` (n, 4) -> (n,), by one
    ``model.evaluate`` of its admissible cracks; ``-inf`` for the others (outside the box,
    shorter than ``min_length``, or through a sensor). Each crack's model error is the
    model's own estimate at it (:func:`holocrack.noise.estimated_error`, at least
    ``model_error``), or with ``estimate=False`` that least one alone (the exploration's
    cheap model: its own error, several per cent at degree 16, would widen its posterior far
    beyond the accurate one's, and the importance weights would collapse). With ``record``,
    the sums of squares per component and the model error of every evaluated point are kept
    in :attr:`seen` (by the point's bytes)."""

    def __init__(self, problem: Problem, measured: np.ndarray, model: Model,
                 noise: float | None, record: bool = False,
                 model_error: float = MODEL_ERROR, estimate: bool = True) -> None:  # fmt: skip
        self.problem, self.model, self.noise, self.estimate = problem, model, noise, estimate
        self.measured = np.asarray(measured, dtype=float)
        self.rms, self.floor = noise_scale(self.measured), check_model_error(model_error)
        self.lo, self.hi = _box(problem)
        self.record, self.seen, self.evaluations = record, {}, 0

    def admissible(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: in the box, at least ``min_length`` long and off every sensor."""
        ok = np.all((points >= self.lo) & (points <= self.hi), axis=1)
        ok &= np.hypot(points[:, 0] - points[:, 2], points[:, 1] - points[:, 3]) \
            >= self.problem.search.min_length
        for i in np.flatnonzero(ok):
            ok[i] = not np.any(self.problem.on_crack(Crack.from_array(points[i])))
        return ok

    def misfit(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The sums over the sensors of the squared residuals of each component (n, 3),
        ``inf`` where inadmissible, and each crack's relative model error (n,)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        sq = np.full((len(points), self.measured.shape[1]), np.inf)
        error = np.full(len(points), self.floor)
        where = np.flatnonzero(self.admissible(points))
        for start in range(0, where.size, CHUNK):  # populations of CHUNK: faster than larger
            chunk = where[start : start + CHUNK]
            cracks = [Crack.from_array(p) for p in points[chunk]]
            r = self.model.evaluate(cracks, outputs=("strains",))
            self.evaluations += len(cracks)
            sq[chunk] = np.sum((r.strains - self.measured) ** 2, axis=1)
            if self.estimate:
                error[chunk] = estimated_error(r.states, len(cracks), self.floor)
        if self.record:
            self.seen.update((p.tobytes(), (q, e)) for p, q, e in zip(points, sq, error))
        return sq, error

    def __call__(self, points: np.ndarray) -> np.ndarray:
        sq, error = self.misfit(points)
        out = np.full(len(sq), -np.inf)
        fin = np.all(np.isfinite(sq), axis=1)
        out[fin] = gaussian_loglike(sq[fin], self.rms, error[fin], self.measured.shape[0],
                                    self.noise)  # fmt: skip
        return out


def crack_loglike(problem: Problem, measured: np.ndarray, model: Model | None = None,
                  noise: float | None = None,
                  model_error: float = MODEL_ERROR) -> CrackLikelihood:  # fmt: skip
    """The batched log-likelihood of the tips (:class:`CrackLikelihood`), by default with
    the Trefftz model at its automatic degree."""
    check_level(noise)
    return CrackLikelihood(problem, measured, model or make_model("trefftz", problem), noise,
                           model_error=model_error)  # fmt: skip


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class CrackMode:
    """A mode of the crack posterior (:class:`holocrack.nested.Mode` of the tips).

    ``mean`` (4,) ``(x+, y+, x-, y-)`` and ``cov`` (4, 4) (length^2); ``length`` the full
    length ``|z+ - z-|``, ``angle`` of ``z+ - z-`` (rad, in (-pi/2, pi/2] for the canonical
    order), ``centre`` (2,) ``(x_c, y_c)``: posterior means over the mode's samples, with
    their standard deviations (the angle's from deviations wrapped about its circular mean).
    """

    mode: Mode
    length: float
    length_std: float
    angle: float
    angle_std: float
    centre: np.ndarray
    centre_std: np.ndarray

    @classmethod
    def of(cls, mode: Mode) -> CrackMode:
        p, w = mode.points, mode.counts / mode.counts.sum()
        dx, dy = p[:, 0] - p[:, 2], p[:, 1] - p[:, 3]
        length = np.hypot(dx, dy)
        ang = np.arctan2(dy, dx)
        mean_ang = math.atan2(np.sum(w * np.sin(ang)), np.sum(w * np.cos(ang)))
        dev = _wrap(ang - mean_ang)
        centre = 0.5 * (p[:, :2] + p[:, 2:])
        c = np.sum(w[:, None] * centre, axis=0)
        ell = float(np.sum(w * length))
        return cls(mode, ell, float(np.sqrt(np.sum(w * (length - ell) ** 2))), mean_ang,
                   float(np.sqrt(np.sum(w * dev**2))), c,
                   np.sqrt(np.sum(w[:, None] * (centre - c) ** 2, axis=0)))  # fmt: skip

    @property
    def crack(self) -> Crack:
        """The mean crack."""
        return Crack.from_array(self.mode.mean)

    def to_dict(self) -> dict:
        x1, y1, x2, y2 = map(float, self.mode.mean)
        return {
            "probability": self.mode.probability, "x_plus": x1, "y_plus": y1, "x_minus": x2,
            "y_minus": y2, "std": np.sqrt(np.diag(self.mode.cov)).tolist(),
            "cov": self.mode.cov.tolist(), "length": self.length, "length_std": self.length_std,
            "angle": self.angle, "angle_std": self.angle_std, "centre": self.centre.tolist(),
            "centre_std": self.centre_std.tolist(), "samples": int(self.mode.counts.sum()),
        }  # fmt: skip


def _gauss_logpdf(mode: Mode, q: np.ndarray) -> np.ndarray:
    """log N(q; mean, cov) of points (k, 4), each in its tip order nearer the mode."""
    cov = mode.cov + 1e-12 * np.eye(4)
    inv = np.linalg.inv(cov)
    best = np.full(len(q), np.inf)
    for c in (q, q[:, list(TIP_SWAP)]):
        dq = c - mode.mean
        best = np.minimum(best, np.einsum("ki,ij,kj->k", dq, inv, dq))
    return -0.5 * best - 0.5 * np.linalg.slogdet(2.0 * math.pi * cov)[1]


@dataclass
class Posterior:
    """The posterior of the tips (module notes): ``modes`` most probable first;
    ``identifiable``; ``log_evidence`` (nats, of the admissible uniform prior) with its
    error; ``evaluations`` of the forward model; ``cpu_seconds`` (process time);
    ``evaluations_accurate`` of them by the accurate model (the rest by the cheap one);
    ``converged`` False where the budget ended the sampler first; ``ess`` the effective
    sample size of the final samples; ``noise`` given or estimated; ``samples`` (k, 4) equal
    weight, each folded to its mode's order; ``warnings``."""

    modes: list[CrackMode]
    identifiable: bool
    log_evidence: float
    log_evidence_error: float
    evaluations: int
    evaluations_accurate: int
    cpu_seconds: float
    converged: bool
    ess: float
    noise: dict
    samples: np.ndarray
    warnings: list[str] = field(default_factory=list)

    def mahalanobis2(self, crack: Crack) -> np.ndarray:
        """Squared Mahalanobis distance of ``crack`` to each mode (over both tip orders)."""
        return np.array([m.mode.mahalanobis2(crack.as_array()) for m in self.modes])

    def contains(self, crack: Crack, level: float = LEVEL, region: str = "mode") -> bool:
        """Whether ``crack`` lies in the ``level`` region of its nearest mode (``"mode"``:
        squared Mahalanobis distance within the chi-square quantile, 4 dof) or of the whole
        posterior (``"posterior"``: Gaussian-mixture density above its ``1 - level``
        quantile over the samples)."""
        if not 0.0 < level < 1.0:
            raise ValueError(f"level must be in (0, 1), got {level!r}")
        if region == "mode":
            return bool(np.min(self.mahalanobis2(crack)) <= stats.chi2.ppf(level, 4))
        if region != "posterior":
            raise ValueError(f"region must be 'mode' or 'posterior', got {region!r}")

        def density(q):
            logs = [math.log(m.mode.probability) + _gauss_logpdf(m.mode, q) for m in self.modes]
            return special.logsumexp(np.array(logs), axis=0)

        threshold = np.quantile(density(self.samples), 1.0 - level)
        return bool(density(crack.as_array()[None, :])[0] >= threshold)

    def to_dict(self) -> dict:
        """JSON-ready values (floats, lists, bools)."""
        return {
            "modes": [m.to_dict() for m in self.modes], "identifiable": self.identifiable,
            "log_evidence": self.log_evidence, "log_evidence_error": self.log_evidence_error,
            "evaluations": self.evaluations, "evaluations_accurate": self.evaluations_accurate,
            "cpu_seconds": self.cpu_seconds,
            "converged": self.converged, "ess": self.ess, "noise": self.noise,
            "warnings": list(self.warnings),
        }  # fmt: skip


def _missed(candidates: Sequence[Crack], like: CrackLikelihood, best: float,
            modes: list[CrackMode]) -> list[str]:  # fmt: skip
    """Warnings for candidate cracks (the search's distinct minima) as likely as the best
    sample, within 3 nats, but outside the 99.9 % region of every mode."""
    if not candidates:
        return []
    logl = like(np.array([c.as_array() for c in candidates]))
    limit = stats.chi2.ppf(0.999, 4)
    out = []
    for k, (c, v) in enumerate(zip(candidates, logl)):
        if v >= best - 3.0 and all(m.mode.mahalanobis2(c.as_array()) > limit for m in modes):
            out.append(f"candidate {k} {c} has log-likelihood {v:.1f} (best sample {best:.1f}) "
                       f"but lies outside every mode: the sampler may have missed its basin; "
                       f"rerun with more live points or a larger budget")  # fmt: skip
    return out


def ordered_transform(lo: np.ndarray, hi: np.ndarray) -> Transform:
    """The uniform prior on the tips in the box with ``x+ >= x-``, as a transform of the unit
    cube: ``x+ = x_min + w sqrt(u_0)``, ``x- = x_min + (x+ - x_min) u_2`` (uniform on the
    triangle, one to one), ``y+-`` linear. The likelihood is symmetric in the tip order, so
    this prior has the evidence of the whole box and half its modes."""
    w = hi - lo

    def transform(u: np.ndarray) -> np.ndarray:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        xp = lo[0] + w[0] * np.sqrt(u[:, 0])
        return np.stack([xp, lo[1] + w[1] * u[:, 1], lo[2] + (xp - lo[2]) * u[:, 2],
                         lo[3] + w[3] * u[:, 3]], axis=1)  # fmt: skip

    return transform


def _modes(s: Samples, problem: Problem, rng: np.random.Generator) -> tuple[list[Mode], np.ndarray]:
    """The modes of weighted samples (:func:`find_modes` of an equal-weight resample) and the
    resampled indices."""
    idx = s.equal(rng)
    return find_modes(s.points[idx], MODE_SCALE * problem.plate.L, TIP_SWAP), idx


def _accurate(like: CrackLikelihood, cheap: Samples, problem: Problem,
              rng: np.random.Generator) -> Samples:  # fmt: skip
    """Importance sampling of the accurate likelihood about the cheap posterior's modes
    (:func:`holocrack.nested.importance_sample`, :data:`IS_SAMPLES` draws), once more about
    its own modes where it kept fewer than :data:`IS_REFIT` of them as effective samples."""
    lo, hi = _box(problem)
    log_volume = float(np.sum(np.log(hi - lo))) + math.log(admissible_fraction(problem))
    modes = _modes(cheap, problem, rng)[0]
    for _ in range(2):
        s = importance_sample(like, modes, IS_SAMPLES, rng, log_volume=log_volume, swap=TIP_SWAP)
        if s.ess >= IS_REFIT * IS_SAMPLES:
            break
        modes = _modes(s, problem, rng)[0]
    return s


def _degrees(explore: int | None) -> list[int | None]:
    """The exploration degrees to try in turn: ``explore``, then the higher ones of
    :data:`ESCALATE`, then the accurate model itself (``None``)."""
    if explore is None:
        return [None]
    return [explore, *(d for d in ESCALATE if d > explore), None]


def _warnings(s: Samples, explored: Samples, max_evaluations: int, dlogz: float) -> list[str]:
    out = []
    if not explored.converged:
        out.append(f"the budget of {max_evaluations} evaluations ended the sampler before its "
                   f"tolerance dlogz={dlogz}: modes may be missing, the evidence is approximate")
    if s.ess < MIN_ESS:
        out.append(f"only {s.ess:.0f} effective samples (fewer than {MIN_ESS}): the modes' "
                   f"statistics are not to be trusted")
    return out


def posterior(
    problem: Problem, measured: np.ndarray | None = None, *, noise: float | None = None,
    model: Model | None = None, explore: int | None = EXPLORE_DEGREE, nlive: int = NLIVE,
    dlogz: float = DLOGZ, max_evaluations: int = MAX_EVALUATIONS, seed: int = 0,
    candidates: Sequence[Crack] | None = None, model_error: float = MODEL_ERROR,
) -> Posterior:
    """The posterior of the tips given ``measured`` strains (n_s, 3) at ``problem.sensors``
    (default: those the sensors carry), module notes.

    ``noise``: the level ``m`` of eq. (19) in (0, 1], or ``None`` (unknown, marginalised);
    ``model``: the accurate forward model (default Trefftz, automatic degree); ``explore``:
    the fixed Trefftz degree the nested sampler explores with (``None``: the accurate model
    throughout, no importance sampling); ``nlive``, ``dlogz``, ``max_evaluations`` (a
    positive integer, the nested sampler's budget), ``seed``: the samplers'; ``candidates``:
    cracks the search found (a likely one outside every mode is reported in ``warnings``);
    ``model_error``: the least relative model error ``e`` in [0, 1) (module notes).
    """
    c0 = time.process_time()
    check_level(noise)
    measured = problem.sensors.strains if measured is None else measured
    if measured is None:
        raise ValueError("posterior needs measured strains: pass measured or sensors with strains")
    accurate = CrackLikelihood(problem, measured, model or make_model("trefftz", problem), noise, True,
                               model_error)  # fmt: skip
    rng = np.random.default_rng(seed)
    evaluations = 0
    for degree in _degrees(explore):  # a cheap model too far from the data: explore closer
        cheap = accurate if degree is None else CrackLikelihood(
            problem, measured, make_model("trefftz", problem, degree=degree), noise,
            model_error=model_error, estimate=False)
        explored = nested_sample(cheap, ordered_transform(*_box(problem)), 4, nlive=nlive,
                                 dlogz=dlogz, max_evaluations=max_evaluations, seed=seed)
        evaluations += cheap.evaluations if cheap is not accurate else 0
        if cheap is accurate:
            s = explored
            s.log_evidence -= math.log(admissible_fraction(problem))
        else:
            s = _accurate(accurate, explored, problem, rng)
        if s.ess >= MIN_ESS:
            break
    found, idx = _modes(s, problem, rng)
    modes = [CrackMode.of(m) for m in found]
    seen = [accurate.seen.get(p.tobytes()) for p in s.points[idx]]
    seen = [v for v in seen if v is not None and np.all(np.isfinite(v[0]))]
    warnings = _warnings(s, explored, max_evaluations, dlogz)
    warnings += _missed(candidates or [], accurate, float(np.max(s.logl)), modes)
    return Posterior(
        modes, modes[0].mode.probability >= IDENTIFIABLE and explored.converged
        and s.ess >= MIN_ESS, s.log_evidence, s.log_evidence_error,
        evaluations + accurate.evaluations, accurate.evaluations, time.process_time() - c0,
        explored.converged, s.ess,
        noise_summary(np.array([v[0] for v in seen]), accurate.rms,
                      np.array([v[1] for v in seen]), accurate.measured.shape[0], noise, rng),
        np.concatenate([np.repeat(m.mode.points, m.mode.counts, axis=0) for m in modes]),
        warnings,
    )
