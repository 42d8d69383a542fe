"""Strain gauges of finite length and rosettes (issue 21, part 3).

A gauge along the unit direction ``t = exp(i theta)`` reads the normal strain along ``t``,
``eps_theta = eps_xx cos^2 theta + eps_yy sin^2 theta + gamma_xy sin theta cos theta``
(engineering shear), averaged over its length ``l``. A rosette is ``k`` gauges at angles
``theta_1 .. theta_k`` centred on one point; from three or more independent angles its
readings give the strain tensor by least squares (:func:`to_tensor`; exactly for the
rectangular ``(0, 45, 90)`` and delta ``(0, 60, 120)`` rosettes).

The average over the length is exact from the displacements at the gauge's ends: the
integral of ``d(u . t) / ds`` along the gauge is ``(u(b) - u(a)) . t``, so a gauge reads
``Re(conj(t) (u(b) - u(a))) / l`` (:func:`gauge_readings`). A rigid motion reads zero, and a
crack under the gauge opens it as it opens a bonded gauge. :mod:`holocrack.gauge_model`
wraps any forward model with displacements so that it reports what rosettes read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Rosettes", "arm_ends", "check_tensor_rosette", "gauge_readings", "rosette_matrix",
           "to_tensor"]


def rosette_matrix(angles_deg: Sequence[float]) -> np.ndarray:
    """``M`` (k, 3) with ``M @ (eps_xx, eps_yy, gamma_xy)`` the normal strains along the
    ``k`` directions ``angles_deg`` (degrees from the x axis)."""
    th = np.radians(np.asarray(angles_deg, dtype=float))
    return np.stack([np.cos(th) ** 2, np.sin(th) ** 2, np.sin(th) * np.cos(th)], axis=1)


def check_tensor_rosette(angles_deg: Sequence[float]) -> np.ndarray:
    """:func:`rosette_matrix` of ``angles_deg``; raises ``ValueError`` where the angles do not
    determine the strain tensor (fewer than three independent directions)."""
    M = rosette_matrix(angles_deg)
    if np.linalg.matrix_rank(M) < 3:
        raise ValueError(f"rosette angles {list(angles_deg)} do not determine the strain tensor: "
                         f"they need three directions, no two equal modulo 180 degrees")
    return M


def to_tensor(readings: np.ndarray, angles_deg: Sequence[float]) -> np.ndarray:
    """The strain tensors (..., 3) ``eps_xx, eps_yy, gamma_xy`` that rosettes of
    ``angles_deg`` with gauge ``readings`` (..., k) imply, by least squares
    (:func:`check_tensor_rosette` refuses angles that do not determine it)."""
    return np.asarray(readings, dtype=float) @ np.linalg.pinv(check_tensor_rosette(angles_deg)).T


@dataclass(frozen=True)
class Rosettes:
    """The gauges at every sensor: ``angles`` (degrees from the x axis, one gauge each) and
    their ``length`` (the plate's length units; 0 reads the strain at the point)."""

    angles: tuple[float, ...]
    length: float

    def __post_init__(self) -> None:
        angles = tuple(float(a) for a in self.angles)
        if not angles or not all(math.isfinite(a) for a in angles):
            raise ValueError(f"Rosettes.angles must be finite numbers (degrees), got {self.angles!r}")
        if isinstance(self.length, bool) or not (math.isfinite(self.length) and self.length >= 0):
            raise ValueError(f"Rosettes.length must be a non-negative length, got {self.length!r}")
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "length", float(self.length))


def arm_ends(z: np.ndarray, rosettes: Rosettes) -> tuple[np.ndarray, np.ndarray]:
    """The start and end points (n_s, k) of every gauge centred on the sensors ``z`` (n_s,):
    ``z -+ (l / 2) t``."""
    t = np.exp(1j * np.radians(np.asarray(rosettes.angles)))[None, :]
    half = 0.5 * rosettes.length * t
    z = np.asarray(z, dtype=complex)[:, None]
    return z - half, z + half


def gauge_readings(u_start: np.ndarray, u_end: np.ndarray, rosettes: Rosettes) -> np.ndarray:
    """The readings (..., n_s, k) of gauges of length ``l > 0`` from the complex
    displacements ``u_x + i u_y`` at their starts and ends (..., n_s, k):
    ``Re(conj(t) (u(b) - u(a))) / l``."""
    if not rosettes.length > 0:
        raise ValueError("gauge_readings needs gauges of positive length (length 0 reads the "
                         "strain at the point)")
    t = np.exp(1j * np.radians(np.asarray(rosettes.angles)))
    return np.real(np.conj(t) * (u_end - u_start)) / rosettes.length
