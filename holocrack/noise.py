"""The noise model of eq. (19) as the likelihood and the adequacy test use it.

A noise level ``m`` gives the strain component ``c`` at every sensor the standard deviation
``m rms_c``, ``rms_c`` the root mean square of the measured component over the sensors
(:func:`noise_scale`); :func:`weighted_residuals` divides by it. The least-squares
refinement (:mod:`holocrack.refine`) weighs its residuals the same way. The log-likelihood
of that noise (:func:`gaussian_loglike`), with the level given or marginalised over a
log-uniform prior, and the posterior of an unknown level (:func:`noise_summary`) are here too.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from .checks import check_noise

__all__ = ["NOISE_PRIOR", "check_level", "gaussian_loglike", "noise_scale", "noise_summary",
           "weighted_residuals"]

#: Support of the log-uniform prior of an unknown noise level ``m``.
NOISE_PRIOR = (1e-4, 1.0)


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


def noise_scale(measured: np.ndarray) -> np.ndarray:
    """The noise scale of eq. (19) per component: ``rms_c = sqrt(mean_n eps_{n,c}^2)``.

    ``measured`` (n_s, c); returns (c,), in the units of ``measured``. A noise level ``m``
    makes the standard deviation of component ``c`` at every sensor ``m rms_c``. A component
    that is zero at every sensor has no scale and is refused by name.
    """
    measured = np.asarray(measured, dtype=float)
    rms = np.sqrt(np.mean(measured**2, axis=0))
    if np.any(rms == 0.0):
        raise ValueError(
            f"measured component(s) {np.flatnonzero(rms == 0.0).tolist()} are zero at every "
            f"sensor: the noise scale of eq. (19) is undefined"
        )
    return rms


def weighted_residuals(model: np.ndarray, measured: np.ndarray, m: float = 1.0) -> np.ndarray:
    """Residuals weighted by the noise of eq. (19): ``(eps(p, z_n) - eps_n)_c / (m rms_c)``.

    ``model`` (..., n_s, c), ``measured`` (n_s, c), ``rms_c`` from :func:`noise_scale` of the
    measured values (as the refinement's, :mod:`holocrack.refine`). Returns (..., n_s c),
    dimensionless, sensor-major (sensor ``n``'s components at ``c n .. c n + c - 1``): at the
    true crack and noise level ``m`` these are independent standard normal, so their sum of
    squares is chi-square with ``n_s c`` degrees of freedom. Where every ``rms_c`` is the
    same, that sum is ``n_s c F / m^2`` with ``F`` the fitness of eq. (13).
    """
    model = np.asarray(model, dtype=float)
    measured = np.asarray(measured, dtype=float)
    if model.shape[-2:] != measured.shape:
        raise ValueError(
            f"model response shape {model.shape} does not end in the measured shape {measured.shape}"
        )
    r = (model - measured) / (m * noise_scale(measured))
    return r.reshape(*r.shape[:-2], -1)


def _log_q_tail(a: float, x: np.ndarray) -> np.ndarray:
    """``log Q(a, x)`` (upper regularised incomplete gamma) by its continued fraction
    (modified Lentz), for ``x > a + 1``, where ``Q`` itself underflows."""
    tiny = 1e-300
    b = x + 1.0 - a
    c, d = np.full_like(x, 1.0 / tiny), 1.0 / b
    h = d.copy()
    for i in range(1, 200):
        an = -i * (i - a)
        b = b + 2.0
        d = an * d + b
        d = 1.0 / np.where(np.abs(d) < tiny, tiny, d)
        c = b + an / c
        c = np.where(np.abs(c) < tiny, tiny, c)
        h = h * d * c
    return -x + a * np.log(x) - special.gammaln(a) + np.log(h)


def _log_gamma_between(a: float, x_lo: np.ndarray, x_hi: np.ndarray) -> np.ndarray:
    """``log(P(a, x_hi) - P(a, x_lo))`` without cancellation or underflow."""
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.log(special.gammainc(a, x_hi) - special.gammainc(a, x_lo))
        q_lo = special.gammaincc(a, x_lo)
        q = np.log(q_lo - special.gammaincc(a, x_hi))
    out = np.where(special.gammainc(a, x_hi) < 0.5, p, q)
    far = q_lo < 1e-250
    if np.any(far):
        out[far] = _log_q_tail(a, np.maximum(x_lo[far], a + 2.0))
    return out


def gaussian_loglike(S: np.ndarray, n: int, log_scale: float, noise: float | None) -> np.ndarray:
    """The log-likelihood of eq. (19)'s noise from ``S`` (...) the sums of squared residuals
    weighted at ``m = 1``, ``n`` components, ``log_scale = sum_n,c log rms_c``.

    ``noise=m``: the Gaussian. ``None``: marginalised over the log-uniform prior of ``m`` on
    :data:`NOISE_PRIOR`: with ``a = n/2``, ``x = S / (2 m^2)``,
    ``int m^-n e^(-S/2m^2) dm/m = (2/S)^a Gamma(a) [P(a, x(m_lo)) - P(a, x(m_hi))] / 2``.
    """
    S = np.maximum(np.asarray(S, dtype=float), 1e-300)
    base = -log_scale - 0.5 * n * math.log(2.0 * math.pi)
    if noise is not None:
        return base - 0.5 * S / noise**2 - n * math.log(noise)
    m_lo, m_hi = NOISE_PRIOR
    a = 0.5 * n
    between = _log_gamma_between(a, S / (2.0 * m_hi**2), S / (2.0 * m_lo**2))
    return (base + math.log(0.5) + a * np.log(2.0 / S) + special.gammaln(a) + between
            - math.log(math.log(m_hi / m_lo)))  # fmt: skip


def noise_summary(S: np.ndarray, n: int, noise: float | None, rng: np.random.Generator) -> dict:
    """The noise level: the given one, or the posterior of the unknown ``m`` from one draw of
    its conditional (a truncated gamma in ``S / 2m^2``) per sample of ``S`` (k,)."""
    if noise is not None:
        return {"given": True, "m": float(noise), "prior": None}
    m_lo, m_hi = NOISE_PRIOR
    S, a = np.asarray(S, dtype=float), 0.5 * n
    x_lo, x_hi = S / (2.0 * m_hi**2), S / (2.0 * m_lo**2)
    u = rng.random(S.size)
    p_lo, p_hi = special.gammainc(a, x_lo), special.gammainc(a, x_hi)
    q_lo, q_hi = special.gammaincc(a, x_lo), special.gammaincc(a, x_hi)
    x = np.where(p_lo < 0.5, special.gammaincinv(a, p_lo + u * (p_hi - p_lo)),
                 special.gammainccinv(a, q_lo - u * (q_lo - q_hi)))  # fmt: skip
    m = np.clip(np.sqrt(S / (2.0 * x)), m_lo, m_hi)
    q16, q50, q84 = np.quantile(m, [0.16, 0.5, 0.84])
    return {"given": False, "m": float(q50), "m_16": float(q16), "m_84": float(q84),
            "prior": f"log-uniform on [{m_lo:g}, {m_hi:g}], marginalised"}  # fmt: skip
