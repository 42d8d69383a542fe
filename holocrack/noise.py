"""The noise model of eq. (19) as the likelihood and the adequacy test use it.

A noise level ``m`` gives the strain component ``c`` at every sensor the standard deviation
``m rms_c``, ``rms_c`` the root mean square of the measured component over the sensors
(:func:`noise_scale`); :func:`weighted_residuals` divides by it. The least-squares
refinement (:mod:`holocrack.refine`) weighs its residuals the same way.
"""

from __future__ import annotations

import numpy as np

from .checks import check_noise

__all__ = ["check_level", "noise_scale", "weighted_residuals"]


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
