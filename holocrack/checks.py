"""Input checks shared by the search, the studies and the command line.

Each check raises ``ValueError`` naming the parameter and what was expected, before any
evaluation: a search that cannot succeed is refused, never run.
"""

from __future__ import annotations

import math

import numpy as np

from .problem import Crack, Problem, Sensors

__all__ = ["MAX_NOISE", "check_integer", "check_noise", "check_searchable", "check_seed",
           "measured_values"]

#: The largest noise level ``m`` accepted (eq. (19); 1 is 100 %).
MAX_NOISE = 1.0


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an ``int``; ``ValueError`` naming ``name`` unless a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {seed!r}")
    return int(seed)


def check_noise(noise, name: str = "noise") -> float:
    """``noise`` as a ``float``; ``ValueError`` naming ``name`` unless in ``[0, MAX_NOISE]``."""
    if (isinstance(noise, bool) or not isinstance(noise, int | float | np.integer | np.floating)
            or not 0.0 <= noise <= MAX_NOISE):
        raise ValueError(f"{name} must be a noise level m in [0, {MAX_NOISE:g}] (eq. (19), "
                         f"0.05 is 5 %), got {noise!r}")
    return float(noise)


def check_integer(name: str, value, minimum: int, optional: bool = False) -> None:
    """``ValueError`` naming ``name`` unless ``value`` is an integer ``>= minimum`` (or
    ``None`` when ``optional``); integral floats pass."""
    if optional and value is None:
        return
    if (isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating)
            or not math.isfinite(value) or int(value) != value or value < minimum):
        what = "a positive" if minimum == 1 else "a non-negative"
        raise ValueError(f"{name} must be {what} integer{' (or None)' if optional else ''}, "
                         f"got {value!r}")


def measured_values(measurements, problem: Problem, data: str) -> np.ndarray:
    """The measured ``data`` (``"strains"`` (n_s, 3) or ``"displacements"`` (n_s, 2)) as a
    finite, not all-zero float array; ``measurements`` may be an array, a :class:`Sensors`
    or ``None`` (the problem's sensors)."""
    if measurements is None:
        measurements = problem.sensors
    if isinstance(measurements, Sensors):
        measurements = measurements.strains if data == "strains" else measurements.displacements
        if measurements is None:
            raise ValueError(f"the sensors carry no measured {data}")
    values = np.asarray(measurements, dtype=float)
    width = 3 if data == "strains" else 2
    if values.shape != (problem.sensors.n, width):
        raise ValueError(
            f"measured {data} must have shape ({problem.sensors.n}, {width}) for the problem's "
            f"sensors, got {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        i, j = np.argwhere(~np.isfinite(values))[0]
        raise ValueError(f"measured {data} are not finite at sensor {i}, column {j}: {values[i, j]}")
    if not np.any(values):
        raise ValueError(f"measured {data} are all zero: the fitness (eq. (13)) is undefined")
    return values


def check_searchable(problem: Problem, deltas: dict[str, float], target: Crack | None,
                     radius: float | None) -> None:
    """Refuse, before any evaluation, a search that cannot find or tell apart any crack.

    ``deltas``: the mutation steps the search takes, by ``GAParameters`` field name, relative
    to L; ``radius``: the termination radius (``None``: off).
    """
    plate, search = problem.plate, problem.search
    if plate.traction == 0:
        raise ValueError("Plate.traction is 0: an unloaded plate has zero strain for every crack, "
                         "so the fitness is 1 for all of them and the search cannot tell them apart")
    sides = {"x": search.x_max - search.x_min, "y": search.y_max - search.y_min}
    for axis, side in sides.items():
        for name, d in deltas.items():
            if side < d * plate.L:
                raise ValueError(
                    f"search space {search}: its {axis} side {side:g} is narrower than the "
                    f"mutation step GAParameters.{name} x L = {d * plate.L:g}; admissible mutations "
                    f"would be too rare (widen the box or lower {name})"
                )
    if target is not None and radius is not None and not search.admits(target):
        raise ValueError(
            f"target {target} is outside the search space {search} or shorter than its "
            f"min_length: no admissible crack can meet the radius stop (GAParameters.radius); "
            f"search with radius=None, or widen the search space"
        )
