"""Local refinement of a detected crack and the uncertainty of its tips.

Beyond the paper. The genetic search (:mod:`holocrack.search`) ends near the crack; this
module polishes it and says how well the sensors determine it.

* :func:`refine`: nonlinear least squares on the four tip coordinates ``p = (x+, y+, x-,
  y-)`` (``scipy.optimize.least_squares``, trust-region reflective within the search box)
  over the sensor strain residuals. The residuals are weighted by the noise model of eq.
  (19), ``sigma_c = m rms_c`` for strain component ``c`` (its RMS over the
  sensors), so that their sum of squares is ``F / m^2`` up to the normalisation of eq.
  (13). The Jacobian is by central differences, the nine cracks of one step
  evaluated as one population; a model with an automatic resolution is frozen at the one it
  chose for the starting crack, so that the residuals are smooth in ``p``.
* :func:`uncertainty`: the linearised covariance ``C = s^2 (J^T J)^-1`` of the tips at the
  refined crack, ``s`` the noise level ``m`` when given, else estimated from the residual
  (``s^2 = |r|^2 / (3 n_s - 4)``); the standard deviation per coordinate, a 95 % ellipse per
  tip, and the same for length, angle and centre by the delta method. Where ``J`` is
  ill-conditioned (the sensors cannot see the crack) the result says so: ``identifiable``
  is False and no standard deviation is reported as if it meant something.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .noise import noise_scale
from .problem import Crack, Problem
from .responses import Model

__all__ = ["CHI2_95_2D", "COND_LIMIT", "Refinement", "Residuals", "Uncertainty", "refine", "uncertainty"]

#: The 95 % quantile of the chi-square distribution with two degrees of freedom: the
#: squared Mahalanobis radius of a tip's 95 % ellipse.
CHI2_95_2D = -2.0 * math.log(0.05)
#: Condition number of the weighted Jacobian above which the tips count as not identifiable.
COND_LIMIT = 1e8
#: Central-difference step of the Jacobian, times L: large against the model's numerical
#: noise (an ill-conditioned degree-48 fit varies at 1e-5 L), small against the crack.
STEP = 1e-3
#: Bound on the least-squares iterations (function evaluations).
MAX_NFEV = 200
#: Each weighted residual of a crack through a sensor (module notes of :func:`refine`):
#: far above any misfit of a crack off the sensors.
BLOCKED = 1e3
#: Tolerances of ``least_squares`` (cost, step and gradient): tight, since a solver that
#: stops early keeps the tips near their start and understates the scatter.
TOL = 1e-12


@dataclass
class Uncertainty:
    """Linearised uncertainty of a crack's tips.

    ``cov`` (4, 4) covariance of ``(x+, y+, x-, y-)`` (length^2); ``std`` (4,); ``ellipses``
    per tip ``(semi_major, semi_minor, angle_rad)`` of the 95 % region; ``derived``: standard
    deviations of ``length``, ``angle`` (rad) and the centre ``x_c, y_c``; ``sigma`` the
    noise level used and whether it was ``estimated``; ``cond`` the condition number of the
    weighted Jacobian; ``identifiable`` False where it exceeds :data:`COND_LIMIT` or a
    standard deviation exceeds the search box, with ``reason``.
    """

    cov: np.ndarray
    std: np.ndarray
    ellipses: list[tuple[float, float, float]]
    derived: dict[str, float]
    sigma: float
    estimated: bool
    cond: float
    identifiable: bool
    reason: str = ""

    def to_dict(self) -> dict:
        """JSON-ready: every number a float, NaN where not identifiable."""
        return {
            "cov": self.cov.tolist(), "std": self.std.tolist(),
            "ellipses_95": [list(e) for e in self.ellipses], "derived_std": self.derived,
            "sigma": self.sigma, "sigma_estimated": self.estimated, "cond": self.cond,
            "identifiable": self.identifiable, "reason": self.reason,
        }  # fmt: skip


@dataclass
class Refinement:
    """The refined crack, its misfit F (eq. (13)), the solver's report and the
    uncertainty; ``start`` the crack it started from."""

    start: Crack
    crack: Crack
    fitness: float
    iterations: int
    status: str
    uncertainty: Uncertainty
    extra: dict = field(default_factory=dict)


class Residuals:
    """Weighted residuals ``(eps(p) - eps_meas) / (m rms_c)`` (with ``m = 1``) and their
    central-difference Jacobian, one population per call."""

    def __init__(self, model: Model, measured: np.ndarray, L: float) -> None:
        self.model, self.measured = model, np.asarray(measured, dtype=float)
        self.rms = noise_scale(self.measured)  # eq. (19)'s scale, a zero component's the largest
        self.h = STEP * L
        self.evaluations = 0

    def _strains(self, ps: list[np.ndarray]) -> np.ndarray:
        self.evaluations += len(ps)
        return self.model.evaluate([Crack.from_array(p) for p in ps],
                                   outputs=("strains",)).strains

    def weigh(self, strains: np.ndarray) -> np.ndarray:
        return ((strains - self.measured) / self.rms).reshape(strains.shape[0], -1)

    def steps(self, p: np.ndarray) -> list[np.ndarray]:
        """The cracks of one call of :meth:`both`: ``p`` and its central-difference steps."""
        return [p] + [p + s * self.h * e for e in np.eye(4) for s in (1.0, -1.0)]

    def both(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.weigh(self._strains(self.steps(p)))
        jac = (w[1::2] - w[2::2]).T / (2.0 * self.h)
        return w[0], jac


def _fitness(r: np.ndarray, res: Residuals) -> float:
    """F of eq. (13) from weighted residuals."""
    n = res.measured.shape[0]
    return float(np.sum((r.reshape(n, 3) * res.rms) ** 2) / np.sum(res.measured**2))


def refine(
    problem: Problem, measured: np.ndarray, start: Crack, model: Model,
    noise: float | None = None,
) -> Refinement:
    """Least-squares refinement of ``start`` within the search box (module notes).

    ``measured`` (n_s, 3) strains at ``problem.sensors``; ``noise`` the level ``m`` of eq.
    (19) when known (the uncertainty then uses it, else estimates it). A refined
    crack shorter than the minimum length, or one whose misfit is not below the start's, is
    not taken: the start is kept and ``status`` says why. A crack that passes through a
    sensor, or within the Jacobian's step of one (no model has a strain there), is outside
    the problem: the solver sees a residual of :data:`BLOCKED` there and steps back.
    """
    s = problem.search
    lo = np.array([s.x_min, s.y_min, s.x_min, s.y_min])
    hi = np.array([s.x_max, s.y_max, s.x_max, s.y_max])
    res = Residuals(model.frozen(start), measured, problem.plate.L)
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def blocked(p) -> bool:
        return any(np.any(problem.on_crack(Crack.from_array(q))) for q in res.steps(p))

    def both(p):
        key = np.asarray(p, dtype=float).tobytes()
        if key not in cache:
            cache.clear()
            p = np.asarray(p, dtype=float)
            n = res.measured.size
            cache[key] = (np.full(n, BLOCKED), np.zeros((n, 4))) if blocked(p) else res.both(p)
        return cache[key]

    p0 = np.clip(start.as_array(), lo, hi)
    sol = least_squares(lambda p: both(p)[0], p0, jac=lambda p: both(p)[1], bounds=(lo, hi),
                        method="trf", x_scale="jac", ftol=TOL, xtol=TOL, gtol=TOL,
                        max_nfev=MAX_NFEV)  # fmt: skip
    r0 = both(p0)[0]
    crack, status = Crack.from_array(sol.x), sol.message
    if not s.admits(crack):
        crack, status = start, f"refined crack not admissible ({sol.message}); start kept"
    elif np.sum(sol.fun**2) > np.sum(r0**2):
        crack, status = start, "refinement did not lower the misfit; start kept"
    if sol.status == 0:
        status = f"stopped at the bound of {MAX_NFEV} evaluations: {status}"
    r, J = both(crack.as_array())
    unc = uncertainty(r, J, problem, noise, crack.as_array())
    if blocked(crack.as_array()):  # the start, kept: its residuals without the Jacobian's steps
        r = res.weigh(res._strains([crack.as_array()]))[0]
        unc.identifiable, unc.reason = False, (f"the crack passes within the Jacobian's step "
                                               f"({STEP:g} L) of a sensor: no linearised uncertainty")
    return Refinement(start, crack, _fitness(r, res), int(sol.nfev), status, unc,
                      {"evaluations": res.evaluations})  # fmt: skip


def _derived_jacobian(p: np.ndarray) -> np.ndarray:
    """d(length, angle, x_c, y_c) / d(x+, y+, x-, y-), (4, 4)."""
    dx, dy = p[0] - p[2], p[1] - p[3]
    ell2 = dx * dx + dy * dy
    ell = math.sqrt(ell2)
    return np.array([
        [dx / ell, dy / ell, -dx / ell, -dy / ell],
        [-dy / ell2, dx / ell2, dy / ell2, -dx / ell2],
        [0.5, 0.0, 0.5, 0.0],
        [0.0, 0.5, 0.0, 0.5],
    ])  # fmt: skip


def _ellipse(cov2: np.ndarray) -> tuple[float, float, float]:
    vals, vecs = np.linalg.eigh(cov2)
    vals = np.clip(vals, 0.0, None)
    major = vecs[:, 1]
    return (float(math.sqrt(CHI2_95_2D * vals[1])), float(math.sqrt(CHI2_95_2D * vals[0])),
            float(math.atan2(major[1], major[0])))  # fmt: skip


def uncertainty(
    r: np.ndarray, J: np.ndarray, problem: Problem, noise: float | None = None, p=None,
) -> Uncertainty:
    """Linearised covariance of the tips from weighted residuals ``r`` (3 n_s,) and their
    Jacobian ``J`` (3 n_s, 4) at the crack of genes ``p`` (needed for the length, angle and
    centre; without it ``derived`` is empty)."""
    nu = r.size - 4
    if noise is not None and noise > 0:
        sigma, estimated = float(noise), False
    else:
        sigma, estimated = (float(math.sqrt(np.sum(r**2) / nu)) if nu > 0 else math.nan), True
    sv = np.linalg.svd(J, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    box = problem.search
    width = max(box.x_max - box.x_min, box.y_max - box.y_min)
    reason = ""
    if not math.isfinite(cond) or cond > COND_LIMIT:
        reason = (f"the sensors cannot determine the crack: the Jacobian of the residuals has "
                  f"condition number {cond:.1e} (limit {COND_LIMIT:.0e})")
        nan = np.full((4, 4), np.nan)
        return Uncertainty(nan, np.full(4, np.nan), [(math.nan,) * 3] * 2,
                           dict.fromkeys(("length", "angle", "x_c", "y_c"), math.nan),
                           sigma, estimated, cond, False, reason)  # fmt: skip
    cov = sigma**2 * np.linalg.inv(J.T @ J)
    std = np.sqrt(np.diag(cov))
    if np.any(std > width):
        reason = (f"a tip coordinate's standard deviation ({np.max(std):.3g}) exceeds the "
                  f"search box ({width:.3g}): the sensors barely see the crack")
    ellipses = [_ellipse(cov[:2, :2]), _ellipse(cov[2:, 2:])]
    derived = {}
    if p is not None:
        G = _derived_jacobian(np.asarray(p, dtype=float))
        d = np.sqrt(np.diag(G @ cov @ G.T))
        derived = dict(zip(("length", "angle", "x_c", "y_c"), map(float, d)))
    return Uncertainty(cov, std, ellipses, derived, sigma, estimated, cond, not reason, reason)
