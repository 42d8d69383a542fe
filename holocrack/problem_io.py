"""Reading a user's detection case: a problem JSON (plate, material, load, search space,
optionally the target crack) and a sensor CSV, with errors that name the file and the field.

The problem JSON (every section and key optional; defaults are the paper's experiments)::

    {
      "plate":    {"L": 1.0},
      "material": {"lam": 1.0, "mu": 1.0, "plane": "stress"},
      "load":     {"traction": 1.0},
      "search":   {"x_min": -0.8, "x_max": 0.8, "y_min": -0.8, "y_max": 0.8,
                   "min_length": 0.1},
      "target":   {"tip_plus": [0.3, 0.0], "tip_minus": [-0.3, 0.0]},
      "noise":    {"level": 0.05}
    }

Lengths are in the plate's units (``L`` is the half side); ``traction`` defaults to ``lam``
and the search space to the paper's (:meth:`~holocrack.problem.SearchSpace.default`,
``[-0.8L, 0.8L]^2`` with minimum crack length ``0.1L``). Unknown sections or keys, and a key
given twice, are errors (a typo must not silently fall back to a default). The file is UTF-8
(a byte-order mark is allowed). ``noise.level`` is the noise the measured data carries, when
known (:func:`read_noise_level`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .checks import check_noise
from .io import atomic_write_text, read_sensors, read_text
from .problem import MIN_GAP, Crack, Plate, Problem, SearchSpace

__all__ = ["load_case", "read_noise_level", "read_problem", "write_problem"]

SECTIONS = {
    "plate": ("L",),
    "material": ("lam", "mu", "plane"),
    "load": ("traction",),
    "search": ("x_min", "x_max", "y_min", "y_max", "min_length"),
    "target": ("tip_plus", "tip_minus"),
    "noise": ("level",),
}


def _number(path: Path, where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{path}, field {where}: expected a finite number, got {value!r}")
    return float(value)


def _point(path: Path, where: str, value) -> complex:
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"{path}, field {where}: expected [x, y], got {value!r}")
    return complex(_number(path, f"{where}[0]", value[0]), _number(path, f"{where}[1]", value[1]))


def _no_duplicates(path: Path):
    """A ``json.loads`` ``object_pairs_hook`` that refuses a key given twice."""

    def hook(pairs: list[tuple[str, object]]) -> dict:
        seen: dict = {}
        for k, v in pairs:
            if k in seen:
                raise ValueError(f"{path}: key {k!r} is given twice in one object")
            seen[k] = v
        return seen

    return hook


def read_problem(path) -> tuple[Plate, SearchSpace, Crack | None]:
    """Plate, search space and (when given) target crack from a problem JSON file.

    Raises ``ValueError`` naming the file and the field for malformed JSON, unknown or
    mistyped fields, and values the constructors reject.
    """
    path = Path(str(path))
    doc = _document(path)
    get = {s: doc.get(s, {}) for s in SECTIONS}
    plate = _plate(path, get)
    search = _search(path, get, plate.L)
    target = _target(path, get["target"], plate, search) if "target" in doc else None
    return plate, search, target


def _document(path: Path) -> dict:
    """The problem JSON as a dict of known sections holding known fields."""
    text = read_text(path, "the problem")
    try:
        doc = json.loads(text, object_pairs_hook=_no_duplicates(path))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}, line {e.lineno}: not valid JSON ({e.msg})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a JSON object with sections {', '.join(SECTIONS)}")
    for section, body in doc.items():
        if section not in SECTIONS:
            raise ValueError(
                f"{path}, field {section}: unknown section; expected {', '.join(SECTIONS)}"
            )
        if not isinstance(body, dict):
            raise ValueError(f"{path}, field {section}: expected an object, got {body!r}")
        for key in body:
            if key not in SECTIONS[section]:
                raise ValueError(
                    f"{path}, field {section}.{key}: unknown field; expected "
                    f"{', '.join(SECTIONS[section])}"
                )
    return doc


def _plate(path: Path, get: dict) -> Plate:
    L = _number(path, "plate.L", get["plate"].get("L", 1.0))
    lam = _number(path, "material.lam", get["material"].get("lam", 1.0))
    mu = _number(path, "material.mu", get["material"].get("mu", 1.0))
    plane = get["material"].get("plane", "stress")
    traction = get["load"].get("traction")
    if traction is not None:
        traction = _number(path, "load.traction", traction)
    try:
        return Plate(L=L, lam=lam, mu=mu, plane=plane, traction=traction)
    except ValueError as e:
        raise ValueError(f"{path}, field plate/material/load: {e}") from None


def _search(path: Path, get: dict, L: float) -> SearchSpace:
    box = SearchSpace.default(L).to_dict()
    for key, value in get["search"].items():
        box[key] = _number(path, f"search.{key}", value)
    try:
        search = SearchSpace(**box)
    except ValueError as e:
        raise ValueError(f"{path}, field search: {e}") from None
    inner = (1.0 - MIN_GAP) * L
    if box["x_min"] < -inner or box["x_max"] > inner or box["y_min"] < -inner or box["y_max"] > inner:
        raise ValueError(
            f"{path}, field search: the search space must lie inside the plate, at least "
            f"{MIN_GAP:g} L from its boundary (within [-{inner:g}, {inner:g}]^2): a crack tip "
            f"nearer the boundary is refused"
        )
    return search


def _target(path: Path, body: dict, plate: Plate, search: SearchSpace) -> Crack:
    for key in SECTIONS["target"]:
        if key not in body:
            raise ValueError(f"{path}, field target.{key}: missing")
    try:
        target = Crack(*(_point(path, f"target.{k}", body[k]) for k in SECTIONS["target"]))
        Problem(plate, search=search).check_crack(target, "target")
    except ValueError as e:
        if str(e).startswith(str(path)):
            raise
        raise ValueError(f"{path}, field target: {e}") from None
    return target


def write_problem(path, plate: Plate, search: SearchSpace, target: Crack | None = None) -> None:
    """Write a problem JSON that :func:`read_problem` reads back to the same values."""
    doc = {
        "plate": {"L": plate.L},
        "material": {"lam": plate.lam, "mu": plate.mu, "plane": plate.plane},
        "load": {"traction": plate.traction},
        "search": search.to_dict(),
    }
    if target is not None:
        doc["target"] = {
            "tip_plus": [target.tip_plus.real, target.tip_plus.imag],
            "tip_minus": [target.tip_minus.real, target.tip_minus.imag],
        }
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")


def load_case(data, problem) -> tuple[Problem, Crack | None]:
    """The :class:`Problem` of a sensor CSV (``data``) and a problem JSON, and its target.

    A sensor outside the plate, or on the target crack, raises ``ValueError`` naming the CSV,
    its line (and field).
    """
    plate, search, target = read_problem(problem)
    sensors = read_sensors(data)
    L = plate.L
    path = Path(str(data))
    lines = [i + 1 for i, line in enumerate(read_text(path, "sensor data").splitlines())
             if line.strip()][1:]
    for k, z in enumerate(sensors.z):
        for field, v in (("x", z.real), ("y", z.imag)):
            if abs(v) > L:
                raise ValueError(
                    f"{path}, line {lines[k]}, field {field}: sensor at {float(v)!r} lies "
                    f"outside the plate [-{L}, {L}] of {problem}"
                )
    case = Problem(plate, sensors, search)
    if target is not None:
        try:
            case.check_off_crack(target, name=f"target crack of {problem}")
        except ValueError as e:
            k = int(np.argmax(case.on_crack(target)))
            raise ValueError(f"{path}, line {lines[k]}: {e}") from None
    return case, target


def read_noise_level(path) -> float | None:
    """The noise level ``m`` (eq. (19)) a problem JSON gives in ``"noise": {"level": m}``,
    ``None`` when it gives none: what the data's noise is, for the target-free stop and
    the uncertainty of the detected crack (:class:`holocrack.stops.StopRules`)."""

    read_problem(path)  # the whole file is valid
    doc = json.loads(read_text(Path(str(path)), "a problem JSON"))
    level = doc.get("noise", {}).get("level")
    if level is None:
        return None
    value = _number(Path(str(path)), "noise.level", level)
    try:
        return check_noise(value, "noise.level")
    except ValueError as e:
        raise ValueError(f"{path}, field noise.level: {e}") from None

