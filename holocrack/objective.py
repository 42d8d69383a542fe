"""Fitness, measurement noise and detection error of the paper's crack detection problem."""

from __future__ import annotations

import numpy as np

from .problem import Crack

__all__ = ["add_noise", "detection_error", "fitness"]


def fitness(model: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Relative squared misfit (eq. (13)).

    ``F = sum_n ||eps(p, z_n) - eps_n||^2 / sum_n ||eps_n||^2``

    Parameters
    ----------
    model : (..., n_s, c) model response at the sensors (strains, c = 3, or displacements).
    measured : (n_s, c) measured values.

    Returns
    -------
    (...) dimensionless fitness, 0 for a perfect match.
    """
    model = np.asarray(model, dtype=float)
    measured = np.asarray(measured, dtype=float)
    if model.shape[-2:] != measured.shape:
        raise ValueError(
            f"model response shape {model.shape} does not end in the measured shape {measured.shape}"
        )
    den = float(np.sum(measured**2))
    if den == 0.0:
        raise ValueError("measured values are all zero: the fitness (eq. (13)) is undefined")
    return np.sum((model - measured) ** 2, axis=(-2, -1)) / den


def add_noise(measured: np.ndarray, m: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise of level ``m`` scaled by each component's RMS over the sensors.

    Eq. (19): ``eps_n = eps_n^ref + Y m sqrt(mean_n (eps_n^ref)^2)``, ``Y ~ N(0, 1)``
    drawn independently per sensor and component. ``m = 0.05`` is 5 % noise. Literally so:
    a component zero at every sensor (an uncracked plate's shear) stays zero, where the
    weighting of residuals (:func:`holocrack.noise.noise_scale`) gives it the largest
    component's scale.
    """
    measured = np.asarray(measured, dtype=float)
    rms = np.sqrt(np.mean(measured**2, axis=0))
    return measured + rng.standard_normal(measured.shape) * m * rms


def detection_error(found: Crack, target: Crack) -> float:
    """Crack detection error (eq. (20)), the smaller over the two tip orders.

    ``E = |z+_T - z+_F| + |z-_T - z-_F|`` (length units).
    """
    same = abs(target.tip_plus - found.tip_plus) + abs(target.tip_minus - found.tip_minus)
    swapped = abs(target.tip_plus - found.tip_minus) + abs(target.tip_minus - found.tip_plus)
    return float(min(same, swapped))
