"""The noise model of eq. (19), with the forward model's own error, as the likelihood and
the adequacy test use it.

A noise level ``m`` gives the strain component ``c`` at every sensor the standard deviation
``m rms_c``, ``rms_c`` the root mean square of the measured component over the sensors
(:func:`noise_scale`). The forward model is not exact either: at the true crack its strains
differ from the data (measured on the calibration study's reference FE data, issue 22: up to
0.26 % of the strains' RMS where the Trefftz fit of a tip near the plate's edge stops at its
largest degree). That error is a second, independent Gaussian term of standard deviation
``e ms^(1/2)`` on every value, ``ms = mean_c rms_c^2`` the mean square of all measured values
and ``e`` the model's relative error at the crack (:func:`model_error`: the Trefftz model's
own estimate, the change of its strains between its last two degrees, at least
:data:`MODEL_ERROR`; :func:`estimated_error`). So each value has the variance (:func:`noise_sigma`)::

    sigma_c^2 = (m rms_c)^2 + e^2 ms.

Without the second term a component small at every sensor weighs a model error of 1e-3 of
the strains as many noise deviations at 1 % noise, and the posterior's region excludes the
truth (the calibration page shows by how much). :func:`weighted_residuals` divides by
``sigma``; the least-squares refinement (:mod:`holocrack.refine`, the paper's weighting)
does not add the model's term. The log-likelihood (:func:`gaussian_loglike`), with the level
given or marginalised over a log-uniform prior, and the posterior of an unknown level
(:func:`noise_summary`) are here too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import special

from .checks import check_noise

__all__ = ["MODEL_ERROR", "NOISE_PRIOR", "check_level", "check_model_error", "gaussian_loglike",
           "estimated_error", "noise_scale", "noise_sigma", "noise_summary",
           "weighted_residuals"]  # fmt: skip

#: Support of the log-uniform prior of an unknown noise level ``m``.
NOISE_PRIOR = (1e-4, 1.0)
#: The least relative model error ``e``: the Trefftz model's tolerance on eq. (13)'s fitness
#: between its last two degrees (:data:`holocrack.trefftz.TOL`, 1e-6) as a relative RMS.
MODEL_ERROR = 1e-3


def check_level(noise: float | None, name: str = "noise") -> None:
    """``noise`` must be ``None`` (unknown) or a level ``m`` of eq. (19) in (0, 1]
    (``0.05`` is 5 %): a likelihood needs a positive level. Anything else is refused by
    ``name`` (the range check is :func:`holocrack.checks.check_noise`'s)."""
    if noise is None:
        return
    try:
        level = check_noise(noise, name)
    except ValueError:
        level = 0.0
    if level == 0.0:
        raise ValueError(f"{name} must be a level m in (0, 1] (eq. (19)) or None, got {noise!r}")


def check_model_error(error: float, name: str = "model_error") -> float:
    """``error``, a relative model error ``e`` in [0, 1); refused by ``name`` otherwise."""
    if isinstance(error, bool) or not isinstance(error, (int, float)) \
            or not (math.isfinite(error) and 0.0 <= error < 1.0):
        raise ValueError(f"{name} must be a relative model error in [0, 1), got {error!r}")
    return float(error)


def noise_scale(measured: np.ndarray) -> np.ndarray:
    """The noise scale of eq. (19) per component: ``rms_c = sqrt(mean_n eps_{n,c}^2)``.

    ``measured`` (n_s, c); returns (c,), in the units of ``measured``. A noise level ``m``
    makes the standard deviation of component ``c`` at every sensor ``m rms_c``. A component
    that is zero at every sensor (the shear strain of an uncracked plate in tension, which
    eq. (19)'s noise leaves zero: :func:`holocrack.objective.add_noise`) takes the largest
    component's scale, so that a model that puts strain there is weighed, not refused. All
    components zero are refused. Where a component holds noise alone (a real gauge's shear on
    an uncracked plate), its RMS is the noise's and eq. (19)'s scale ``m`` times too small.
    """
    measured = np.asarray(measured, dtype=float)
    rms = np.sqrt(np.mean(measured**2, axis=0))
    if not np.any(rms > 0.0):
        raise ValueError("measured values are zero at every sensor: the noise scale of eq. (19) "
                         "is undefined")
    return np.where(rms > 0.0, rms, rms.max())


def estimated_error(states: Sequence, n: int, floor: float = MODEL_ERROR) -> np.ndarray:
    """The relative model error ``e`` (n,) of each of ``n`` cracks' fits from their model's
    ``states`` (:attr:`holocrack.responses.Responses.states`): ``sqrt(change)``, the Trefftz
    model's change of the strains between its last two degrees (eq. (13)'s fitness,
    :class:`holocrack.trefftz.TrefftzState`), at least ``floor``; ``floor`` for a model
    without that estimate (or without one state a crack)."""
    floor = check_model_error(floor, "floor")
    if len(states) != n:
        return np.full(n, floor)
    change = np.array([getattr(s, "change", 0.0) for s in states], dtype=float)
    return np.maximum(np.sqrt(np.where(np.isfinite(change), change, 1.0)), floor)


def noise_sigma(rms: np.ndarray, m: float | np.ndarray, error: float | np.ndarray = 0.0) -> np.ndarray:
    """The standard deviation of each value: ``sqrt((m rms_c)^2 + e^2 ms)`` (module notes).

    ``rms`` (c,) from :func:`noise_scale`; ``m`` and ``error`` scalars or arrays that
    broadcast against each other; returns (..., c)."""
    m, e = np.asarray(m, dtype=float)[..., None], np.asarray(error, dtype=float)[..., None]
    return np.sqrt((m * rms) ** 2 + e**2 * np.mean(rms**2))


def weighted_residuals(model: np.ndarray, measured: np.ndarray, m: float = 1.0,
                       error: float = 0.0) -> np.ndarray:  # fmt: skip
    """Residuals weighted by the noise and model error: ``(eps(p, z_n) - eps_n)_c / sigma_c``.

    ``model`` (..., n_s, c), ``measured`` (n_s, c), ``sigma_c`` from :func:`noise_sigma` of
    the measured values' :func:`noise_scale`, the level ``m`` and the relative model error
    ``error`` (0: eq. (19) alone, the refinement's weighting). Returns (..., n_s c),
    dimensionless, sensor-major (sensor ``n``'s components at ``c n .. c n + c - 1``): at the
    true crack these are independent standard normal, so their sum of squares is chi-square
    with ``n_s c`` degrees of freedom. Where ``error`` is 0 and every ``rms_c`` the same,
    that sum is ``n_s c F / m^2`` with ``F`` the fitness of eq. (13).
    """
    model = np.asarray(model, dtype=float)
    measured = np.asarray(measured, dtype=float)
    if model.shape[-2:] != measured.shape:
        raise ValueError(
            f"model response shape {model.shape} does not end in the measured shape {measured.shape}"
        )
    r = (model - measured) / noise_sigma(noise_scale(measured), m, error)
    return r.reshape(*r.shape[:-2], -1)


def _levels(n: int) -> np.ndarray:
    """The nodes of the trapezoidal rule in ``log m`` over :data:`NOISE_PRIOR`: spaced at
    most half the conditional's width ``1 / sqrt(2 n)`` (and 0.02), where the rule on a
    Gaussian inside the prior is exact to about 1e-8. A conditional cut off at either end of
    the prior is integrated less well (data that ask for ``m`` below 1e-4 without a model
    error, or above 1, a crack far from the data: errors of 1e-2 to a few tenths of a nat,
    growing with ``n``), where the likelihood is either at its cap or negligible."""
    lo, hi = (math.log(v) for v in NOISE_PRIOR)
    h = min(0.02, 0.5 / math.sqrt(2.0 * n))
    return np.linspace(lo, hi, int(math.ceil((hi - lo) / h)) + 1)


def _conditional(sq: np.ndarray, rms: np.ndarray, error: np.ndarray, n_s: int,
                 m: float | np.ndarray) -> np.ndarray:  # fmt: skip
    """``log L`` of sums of squared residuals per component ``sq`` (k, c) at levels ``m``
    (scalar, or (K,) giving (k, K)), the model errors ``error`` (k,)."""
    if np.ndim(m):
        sig2 = noise_sigma(rms, np.asarray(m)[None, :], error[:, None]) ** 2  # (k, K, c)
        sq = sq[:, None, :]
    else:
        sig2 = noise_sigma(rms, m, error) ** 2  # (k, c)
    return np.sum(-0.5 * sq / sig2 - 0.5 * n_s * np.log(2.0 * math.pi * sig2), axis=-1)


def gaussian_loglike(sq: np.ndarray, rms: np.ndarray, error: np.ndarray | float, n_s: int,
                     noise: float | None) -> np.ndarray:  # fmt: skip
    """The log-likelihood of the noise and model error (module notes) from ``sq`` (k, c), the
    sums over the ``n_s`` sensors of the squared residuals ``(eps(p) - eps)^2`` of each
    component, ``rms`` (c,) the measured values' :func:`noise_scale`, ``error`` the relative
    model error of each crack (k,) (or one for all).

    ``noise=m``: the Gaussian, ``sum_c [-sq_c / (2 sigma_c^2) - n_s/2 log(2 pi sigma_c^2)]``.
    ``None``: marginalised over the log-uniform prior of ``m`` on :data:`NOISE_PRIOR`, by the
    trapezoidal rule in ``log m`` (:func:`_levels`); with ``error = 0`` that is the closed
    form ``(2/S)^a Gamma(a) [P(a, S/2 m_lo^2) - P(a, S/2 m_hi^2)] / 2`` (``a = n_s c / 2``,
    ``S`` the sum of squares weighted by ``rms_c``), which the tests check.
    """
    sq = np.atleast_2d(np.asarray(sq, dtype=float))
    error = np.broadcast_to(np.asarray(error, dtype=float), sq.shape[:1])
    if noise is not None:
        return _conditional(sq, rms, error, n_s, float(noise))
    lm = _levels(n_s * sq.shape[1])
    g = _conditional(sq, rms, error, n_s, np.exp(lm))
    w = np.full(lm.size, lm[1] - lm[0])
    w[[0, -1]] *= 0.5
    return special.logsumexp(g, b=w, axis=1) - math.log(lm[-1] - lm[0])


def noise_summary(sq: np.ndarray, rms: np.ndarray, error: np.ndarray, n_s: int,
                  noise: float | None, rng: np.random.Generator) -> dict:  # fmt: skip
    """The noise level: the given one, or the posterior of the unknown ``m`` from one draw of
    its conditional (on the nodes of :func:`_levels`, interpolated in its cumulative
    distribution) per sample's sums of squares ``sq`` (k, c) and model errors (k,)."""
    if noise is not None:
        return {"given": True, "m": float(noise), "prior": None}
    sq = np.atleast_2d(np.asarray(sq, dtype=float))
    lm = _levels(n_s * sq.shape[1])
    g = _conditional(sq, rms, np.asarray(error, dtype=float), n_s, np.exp(lm))
    p = np.exp(g - g.max(axis=1, keepdims=True))
    cdf = np.concatenate([np.zeros((len(p), 1)), np.cumsum(0.5 * (p[:, 1:] + p[:, :-1]), axis=1)],
                         axis=1)  # fmt: skip
    u = rng.random(len(p)) * cdf[:, -1]
    m = np.exp([np.interp(ui, c, lm) for ui, c in zip(u, cdf)])
    m_lo, m_hi = NOISE_PRIOR
    q16, q50, q84 = np.quantile(m, [0.16, 0.5, 0.84])
    return {"given": False, "m": float(q50), "m_16": float(q16), "m_84": float(q84),
            "prior": f"log-uniform on [{m_lo:g}, {m_hi:g}], marginalised"}  # fmt: skip
