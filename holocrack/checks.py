"""Input checks shared by the search, the studies and the command line.

Each check raises ``ValueError`` naming the parameter and what was expected, before any
evaluation: a search that cannot succeed is refused, never run.
"""

from __future__ import annotations

import math

import numpy as np
import psutil

from .problem import Crack, Problem, Sensors, strain_from_stress

__all__ = ["CHECKED_FROM", "MAX_NOISE", "SCALE_LIMIT", "UNKNOWNS", "available_memory", "check_count",
           "check_integer", "check_memory", "check_noise", "check_scale", "check_searchable",
           "check_seed", "measured_values"]  # fmt: skip

#: The largest noise level ``m`` accepted (eq. (19); 1 is 100 %).
MAX_NOISE = 1.0
#: Memory estimates (bytes) from which :func:`check_memory` asks the system.
CHECKED_FROM = 2.0**28
#: The unknowns of a crack: the x and y of its two tips (eq. (12)).
UNKNOWNS = 4
#: Measured strains whose RMS is more than this factor above or below the uncracked plate's
#: under the problem's load and material (:func:`check_scale`) are refused: the shipped cases
#: (experiments I-III, the 18 of :mod:`holocrack.cases`) lie within 0.98 and 2.43, per cent
#: data at about 100, microstrain at 1e6.
SCALE_LIMIT = 30.0
#: Units that data off by about that power of ten are likely in.
_UNITS = {2: "per cent? divide by 100", 3: "per mille? divide by 1000",
          4: "basis points? divide by 1e4", 6: "microstrain? multiply by 1e-6",
          9: "nanostrain? multiply by 1e-9"}  # fmt: skip


def available_memory() -> float:
    """Bytes of memory available to this process now (psutil)."""
    return float(psutil.virtual_memory().available)


def check_memory(need: float, what: str, hint: str) -> None:
    """Refuse, naming ``what`` and the ``hint`` of how to need less, a computation whose
    estimate ``need`` (bytes) exceeds the memory available now (:func:`available_memory`):
    a clear error instead of a process the system kills without a word. Estimates below
    :data:`CHECKED_FROM` pass unasked (asking the system costs about 0.1 ms)."""
    if need < CHECKED_FROM:
        return
    have = available_memory()
    if need > have:
        raise ValueError(f"{what} needs about {need / 2**30:.1f} GiB, more than the "
                         f"{have / 2**30:.1f} GiB available; {hint}")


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
    check_count(values, f"the measured {data}")
    return values


def check_count(values: np.ndarray | None, source: str) -> None:
    """Refuse data (n_s, c) with no more values than a crack has unknowns
    (:data:`UNKNOWNS`), named by ``source``."""
    if values is not None and np.size(values) <= UNKNOWNS:
        least = UNKNOWNS // max(1, np.size(values) // max(1, len(values))) + 1
        raise ValueError(f"{source}: {len(values)} sensor(s) give {np.size(values)} values, "
                         f"fewer than the {UNKNOWNS} unknowns of a crack (the x and y of its two "
                         f"tips): these data cannot determine a crack; give at least {least} "
                         f"sensors (more to tell the crack from the noise)")  # fmt: skip


def _rms(x: np.ndarray) -> float:
    """The root mean square of ``x``, without overflow or underflow of the squares."""
    top = float(np.max(np.abs(x)))
    return top * math.sqrt(float(np.mean((x / top) ** 2))) if top > 0 else 0.0


def check_scale(problem: Problem, measured: np.ndarray | None, source: str) -> None:
    """Refuse measured strains (n_s, 3) off the plate's scale by more than
    :data:`SCALE_LIMIT`, named by ``source``: their RMS against that of the uncracked
    plate's uniform strains under its load and material (``sigma_yy = T``,
    :func:`~holocrack.problem.strain_from_stress`; a crack changes them by a factor of a
    few). Data that are not finite or all zero are left to :func:`measured_values`."""
    if measured is None or not np.all(np.isfinite(measured)) or not np.any(measured):
        return
    plate = problem.plate
    expected = _rms(np.array(strain_from_stress(plate, 0.0, plate.traction, 0.0)))
    got = _rms(np.asarray(measured, dtype=float))
    ratio = got / expected if expected > 0 else math.inf
    if 1 / SCALE_LIMIT <= ratio <= SCALE_LIMIT:
        return
    power = round(math.log10(ratio)) if 0 < ratio < math.inf else None
    hint = _UNITS.get(power, f"off by about 1e{power}")
    raise ValueError(
        f"{source}: the measured strains (RMS {got:.3g}) are {ratio:.3g} times the strains this "
        f"plate's load and material give (RMS {expected:.3g}, the uncracked plate under its "
        f"load), more than a factor {SCALE_LIMIT:g} off: the data are likely in other units "
        f"than plain strain ({hint}; strain is a plain number: 0.001 is 0.1 % or 1000 "
        f"microstrain), or the problem JSON's load or material is not theirs")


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
