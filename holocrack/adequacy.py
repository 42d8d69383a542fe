"""Model adequacy after a detection: does one straight crack explain the measured strains?
(beyond the paper, issue 22).

A search always returns a best crack; whether it explains the data is another question.
With the noise model of eq. (19) -- standard deviation ``m rms_c`` on component ``c`` at
every sensor, the weighting of the likelihood (:func:`holocrack.noise.weighted_residuals`,
the same as :mod:`holocrack.posterior` and :mod:`holocrack.refine`) -- the squared weighted
residuals of the best fit sum to a chi-square with ``dof = 3 n_s - 4`` degrees of freedom
(four tip coordinates fitted) when the model is right:

* ``p_value = chi2.sf(chi2, dof)`` (scipy) and ``adequate = p_value >= alpha``, ``alpha``
  :data:`ALPHA` = 0.01: a correct model is called inadequate once in a hundred detections,
  rarer than the usual 5 % because the noise level itself is only known roughly (an
  assumed or slightly wrong ``m`` moves the statistic) and a false alarm sends a user
  looking for a second crack that is not there.
* The forward model's own error (:mod:`holocrack.noise`): every value's variance is
  ``(m rms_c)^2 + e^2 ms``, ``e`` the fit's relative model error (``model_error``, at least
  :data:`~holocrack.noise.MODEL_ERROR`; :func:`fit_adequacy` takes the model's own estimate
  at the crack), as in the posterior's likelihood: without it, a model error of 1e-3 of the
  strains on a component small at every sensor is a false alarm at 1 % noise.
* Noise level: the given ``m``, or, when unknown, an assumed plausible sensor noise
  (``assumed``, default :data:`ASSUMED_NOISE` = 10 %). It is not estimated from the same
  residuals: that estimate makes ``chi2 = dof`` by construction, and the test says nothing.
* Outliers: per sensor, the norm of its three weighted residuals (in noise standard
  deviations); a sensor is an outlier where that norm exceeds the median over the sensors
  by more than :data:`OUTLIER_Z` robust scales (1.4826 times the median absolute deviation):
  a robust rule, since the faulty sensor itself inflates a mean and a standard deviation;
  and whose squared norm is unlikely at the noise level (its chi-square tail with three
  degrees of freedom below ``alpha / n_s``): the median absolute deviation of ten norms is
  itself so noisy that a sensor two standard deviations off would stand out by it alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from .noise import MODEL_ERROR, check_level, check_model_error, estimated_error, weighted_residuals
from .problem import Crack, Problem
from .responses import Model

__all__ = ["ALPHA", "ASSUMED_NOISE", "Adequacy", "N_PARAMETERS", "OUTLIER_Z", "adequacy",
           "fit_adequacy"]  # fmt: skip

#: Significance level of the chi-square test (module notes).
ALPHA = 0.01
#: Noise level assumed when none is given: a plausible strain-sensor noise, 10 %.
ASSUMED_NOISE = 0.10
#: Robust z-score above which a sensor is an outlier.
OUTLIER_Z = 3.5
#: The fitted parameters, the tips ``(x+, y+, x-, y-)``.
N_PARAMETERS = 4
#: Possible causes of an inadequate fit, in the message.
CAUSES = ("another crack", "an edge crack", "other supports or loads", "a faulty sensor",
          "a wrong noise level")  # fmt: skip


@dataclass
class Adequacy:
    """The adequacy of a fit (module notes): ``chi2`` of the weighted residuals with ``dof``
    degrees of freedom, its ``p_value``, ``adequate`` (``p_value >= alpha``), the ``noise``
    level used and whether it was ``noise_given``; the relative ``model_error`` ``e`` the
    weighting added (:mod:`holocrack.noise`); ``sensor_residuals`` (n_s,) the weighted
    residual norm per sensor; ``outliers``, each ``{"sensor", "x", "y", "residual"}``
    (residual in noise standard deviations); ``message`` for a user."""

    adequate: bool
    p_value: float
    chi2: float
    dof: int
    alpha: float
    noise: float
    noise_given: bool
    model_error: float
    sensor_residuals: np.ndarray
    outliers: list[dict] = field(default_factory=list)
    message: str = ""

    def to_dict(self) -> dict:
        """JSON-ready values."""
        return {
            "adequate": self.adequate, "p_value": self.p_value, "chi2": self.chi2,
            "dof": self.dof, "alpha": self.alpha, "noise": self.noise,
            "noise_given": self.noise_given, "model_error": self.model_error,
            "outliers": [dict(o) for o in self.outliers],
            "message": self.message,
        }  # fmt: skip


def _outliers(problem: Problem, norms: np.ndarray, z: float, alpha: float) -> list[dict]:
    """Sensors whose residual norm exceeds the median by ``z`` robust scales and is unlikely
    at the noise level itself (the tail of its chi-square with 3 degrees of freedom below
    ``alpha / n_s``: a robust scale of ten norms is itself noisy), worst first."""
    med = float(np.median(norms))
    scale = 1.4826 * float(np.median(np.abs(norms - med)))
    if scale == 0.0:
        scale = np.finfo(float).tiny
    unlikely = stats.chi2.sf(norms**2, 3) < alpha / norms.size
    idx = np.flatnonzero(((norms - med) / scale > z) & unlikely)
    idx = idx[np.argsort(-norms[idx])]
    zs = problem.sensors.z
    return [{"sensor": int(i), "x": float(zs[i].real), "y": float(zs[i].imag),
             "residual": float(norms[i])} for i in idx]  # fmt: skip


def _message(a: Adequacy) -> str:
    level = f"{a.noise:.3g} ({'given' if a.noise_given else 'assumed'})"
    stat = f"chi2 = {a.chi2:.1f} for {a.dof} degrees of freedom, p = {a.p_value:.2g}"
    named = "; ".join(f"sensor {o['sensor']} at ({o['x']:g}, {o['y']:g}): residual "
                      f"{o['residual']:.1f} sigma" for o in a.outliers)  # fmt: skip
    if not a.adequate:
        text = (f"The model does not explain the data: {stat} < alpha = {a.alpha:g} at noise "
                f"level {level}. Possible causes: {', '.join(CAUSES)}.")
        return text + (f" Outlier sensors: {named}." if named else " No single sensor stands out.")
    text = f"The model explains the data: {stat} >= alpha = {a.alpha:g} at noise level {level}."
    if a.p_value > 1.0 - a.alpha:
        text += " The residuals are smaller than that noise predicts: the noise is likely lower."
    return text + (f" Yet these sensors stand out: {named}." if named else "")


def adequacy(
    problem: Problem, model: np.ndarray, measured: np.ndarray | None = None,
    noise: float | None = None, *, assumed: float = ASSUMED_NOISE, alpha: float = ALPHA,
    outlier_z: float = OUTLIER_Z, model_error: float = MODEL_ERROR,
) -> Adequacy:
    """The adequacy of the best fit's ``model`` strains (n_s, 3) against the ``measured``
    ones (n_s, 3; default: those ``problem.sensors`` carry), module notes.

    ``noise``: the level ``m`` of eq. (19) in (0, 1], or ``None`` (then ``assumed``, also in
    (0, 1]); ``alpha`` in (0, 1); ``outlier_z`` > 0 the robust z-score of an outlier;
    ``model_error`` the fit's relative model error ``e`` in [0, 1) (module notes).
    """
    check_level(noise)
    check_level(assumed, "assumed")
    if assumed is None:
        raise ValueError("assumed must be a level m in (0, 1] (eq. (19)), got None")
    if not (isinstance(alpha, (int, float)) and 0.0 < alpha < 1.0):
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if not (isinstance(outlier_z, (int, float)) and math.isfinite(outlier_z) and outlier_z > 0):
        raise ValueError(f"outlier_z must be a positive number, got {outlier_z!r}")
    measured = problem.sensors.strains if measured is None else np.asarray(measured, dtype=float)
    if measured is None:
        raise ValueError("adequacy needs measured strains: pass measured or sensors with strains")
    m = float(assumed if noise is None else noise)
    e = check_model_error(model_error)
    r = weighted_residuals(model, measured, m, e)
    if r.ndim != 1:
        raise ValueError(f"model must be the strains of one crack, (n_s, 3); got {np.shape(model)}")
    dof = r.size - N_PARAMETERS
    if dof <= 0:
        raise ValueError(f"{r.size} components leave no degree of freedom after {N_PARAMETERS} "
                         f"fitted parameters")  # fmt: skip
    chi2 = float(np.sum(r**2))
    p = float(stats.chi2.sf(chi2, dof))
    norms = np.linalg.norm(r.reshape(measured.shape), axis=1)
    out = Adequacy(p >= alpha, p, chi2, dof, float(alpha), m, noise is not None, e, norms,
                   _outliers(problem, norms, float(outlier_z), float(alpha)))  # fmt: skip
    out.message = _message(out)
    return out


def fit_adequacy(problem: Problem, model: Model, crack: Crack, measured: np.ndarray | None = None,
                 noise: float | None = None, **options) -> Adequacy:  # fmt: skip
    """:func:`adequacy` of ``crack``'s fit by the forward ``model`` (its strains at
    ``problem``'s sensors and its own error estimate there, :func:`holocrack.noise.estimated_error`);
    ``options`` those of :func:`adequacy` (``model_error`` the least error)."""
    r = model.evaluate([crack], outputs=("strains",))
    floor = options.pop("model_error", MODEL_ERROR)
    return adequacy(problem, r.strains[0], measured, noise,
                    model_error=float(estimated_error(r.states, 1, floor)[0]), **options)  # fmt: skip
