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
``[-0.8L, 0.8L]^2`` with minimum crack length ``0.1L``).

A user's specimen (beyond the paper, issue 21; examples in ``holocrack/data/examples/``)::

    {
      "units":    {"length": "mm", "stress": "MPa"},
      "plate":    {"width": 100, "height": 150, "thickness": 2},
      "material": {"E": 70000, "nu": 0.33, "plane": "stress"},
      "edges":    {"top":    {"grip": {"kind": "clamped", "force": 6000}},
                   "bottom": {"grip": {"kind": "fixed"}}}
    }

``plate``: ``width`` and ``height`` (the plate ``[-width/2, width/2] x [-height/2,
height/2]``, its centre at 0) instead of ``L``, and ``thickness``. ``material``: ``E`` and
``nu`` instead of ``lam`` and ``mu``. ``edges`` instead of ``load``: per edge (``top``,
``bottom``, ``left``, ``right``; an edge not named is free) one of ``{"traction":
{"normal": s, "shear": t}}`` (stress; :class:`holocrack.loads.Traction`), ``{"force":
{"normal": N, "shear": S}}`` (force; divided by the edge's length and the thickness) or
``{"grip": {"kind": "fixed" | "clamped" | "sliding", "displacement": d | "force": N}}``
(:class:`holocrack.loads.Grip`; its force divided by the thickness). ``units`` names the
length and stress units (a force is in stress x length^2): results are printed in them
(:func:`read_units`); the numbers are used as given.

Strain-gauge rosettes: ``"gauges": {"angles": [0, 45, 90], "length": 3}`` makes every
sensor a rosette of gauges at those angles (degrees from the x axis), each ``length`` long
(the plate's length unit) and centred on the sensor; the CSV's strains are then the
tensors the readings imply (:func:`holocrack.rosettes.to_tensor`), and every model reports
what such rosettes read (:class:`holocrack.gauge_model.GaugeAveraged`). Unknown sections or keys, and a key
given twice, are errors (a typo must not silently fall back to a default). The file is UTF-8
(a byte-order mark is allowed). ``noise.level`` is the noise the measured data carries, when
known (:func:`read_noise_level`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .checks import check_noise
from .io import atomic_write_text, read_sensors, read_text
from .loads import EDGES, Grip, Loads, Traction, edge_length
from .problem import MIN_GAP, Crack, Plate, Problem, SearchSpace
from .rosettes import Rosettes, arm_ends, check_tensor_rosette

__all__ = ["Units", "load_case", "read_noise_level", "read_problem", "read_units",
           "write_problem"]


@dataclass(frozen=True)
class Units:
    """The names of a problem's length and stress units (``None``: not named)."""

    length: str | None = None
    stress: str | None = None

    @property
    def sif(self) -> str:
        """The unit of a stress intensity factor: stress x sqrt(length)."""
        if self.length is None and self.stress is None:
            return "stress x sqrt(length)"
        return f"{self.stress or 'stress'} sqrt({self.length or 'length'})"

SECTIONS = {
    "units": ("length", "stress"),
    "plate": ("L", "width", "height", "thickness"),
    "material": ("lam", "mu", "E", "nu", "plane"),
    "load": ("traction",),
    "edges": EDGES,
    "search": ("x_min", "x_max", "y_min", "y_max", "min_length"),
    "target": ("tip_plus", "tip_minus"),
    "noise": ("level",),
    "gauges": ("angles", "length"),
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
    search = _search(path, get, plate)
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
    """The plate of the sections ``plate``, ``material``, ``load`` and ``edges``."""
    L, H, thickness = _size(path, get["plate"])
    lam, mu = _elastic(path, get["material"])
    plane = get["material"].get("plane", "stress")
    if get["load"] and get["edges"]:
        raise ValueError(f"{path}, field load: give either load (the paper's tension) or edges "
                         f"(every edge's load), not both")
    traction = get["load"].get("traction")
    if traction is not None:
        traction = _number(path, "load.traction", traction)
    loads = _loads(path, get["edges"], L, H, thickness) if get["edges"] else None
    try:
        return Plate(L=L, lam=lam, mu=mu, plane=plane, traction=traction, H=H, loads=loads)
    except ValueError as e:
        raise ValueError(f"{path}, field plate/material/{'edges' if loads else 'load'}: {e}") from None


def _size(path: Path, body: dict) -> tuple[float, float | None, float | None]:
    """Half width, half height (``None``: square) and thickness of the ``plate`` section."""
    if "L" in body and ("width" in body or "height" in body):
        raise ValueError(f"{path}, field plate.L: give either L (the half side) or width and "
                         f"height, not both")
    thickness = body.get("thickness")
    if thickness is not None:
        thickness = _positive_number(path, "plate.thickness", thickness)
    if "L" in body or not ("width" in body or "height" in body):
        return _positive_number(path, "plate.L", body.get("L", 1.0)), None, thickness
    for key in ("width", "height"):
        if key not in body:
            raise ValueError(f"{path}, field plate.{key}: missing (width and height go together)")
    width, height = (_positive_number(path, f"plate.{k}", body[k]) for k in ("width", "height"))
    return width / 2.0, height / 2.0, thickness


def _positive_number(path: Path, where: str, value) -> float:
    v = _number(path, where, value)
    if v <= 0:
        raise ValueError(f"{path}, field {where}: expected a positive number, got {value!r}")
    return v


def _elastic(path: Path, body: dict) -> tuple[float, float]:
    """Lame's ``lam, mu`` of the ``material`` section, given as such or as ``E, nu``."""
    lame, engineering = {"lam", "mu"} & set(body), {"E", "nu"} & set(body)
    if lame and engineering:
        raise ValueError(f"{path}, field material: give either lam and mu or E and nu, not "
                         f"{' and '.join(sorted(lame | engineering))}")
    if not engineering:
        return tuple(_number(path, f"material.{k}", body.get(k, 1.0)) for k in ("lam", "mu"))
    for key in ("E", "nu"):
        if key not in body:
            raise ValueError(f"{path}, field material.{key}: missing (E and nu go together)")
    E = _positive_number(path, "material.E", body["E"])
    nu = _number(path, "material.nu", body["nu"])
    if not -1.0 < nu < 0.5:
        raise ValueError(f"{path}, field material.nu: Poisson's ratio must lie in (-1, 0.5), got "
                         f"{nu!r}")
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def _loads(path: Path, body: dict, L: float, H: float | None, thickness: float | None) -> Loads:
    """The :class:`Loads` of the ``edges`` section (an edge not named is free)."""
    H = L if H is None else H
    out = {}
    for edge, spec in body.items():
        where = f"edges.{edge}"
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in (
                "traction", "force", "grip"):
            raise ValueError(f"{path}, field {where}: expected one of {{\"traction\": ...}}, "
                             f"{{\"force\": ...}} or {{\"grip\": ...}}, got {spec!r}")
        kind, value = next(iter(spec.items()))
        if not isinstance(value, dict):
            raise ValueError(f"{path}, field {where}.{kind}: expected an object, got {value!r}")
        out[edge] = _edge_load(path, f"{where}.{kind}", kind, value, edge_length(edge, L, H),
                               thickness)
    return Loads(**out)


def _edge_load(path: Path, where: str, kind: str, body: dict, length: float,
               thickness: float | None) -> Traction | Grip:
    """One edge's :class:`Traction` or :class:`Grip`; forces divided by the thickness (and by
    the edge's length for a traction)."""
    allowed = ("kind", "displacement", "force") if kind == "grip" else ("normal", "shear")
    for key in body:
        if key not in allowed:
            raise ValueError(f"{path}, field {where}.{key}: unknown field; expected "
                             f"{', '.join(allowed)}")
    values = {k: _number(path, f"{where}.{k}", v) for k, v in body.items() if k != "kind"}
    if kind == "force" or "force" in values:
        if thickness is None:
            raise ValueError(f"{path}, field {where}: a force needs plate.thickness (it is "
                             f"spread over the edge's cross-section)")
        if kind == "force":
            values = {k: v / (length * thickness) for k, v in values.items()}
        else:
            values["force"] /= thickness
    try:
        if kind == "grip":
            return Grip(body.get("kind"), **values)
        return Traction(**values)
    except ValueError as e:
        raise ValueError(f"{path}, field {where}: {e}") from None


def _search(path: Path, get: dict, plate: Plate) -> SearchSpace:
    box = SearchSpace.default(plate.L, plate.H).to_dict()
    for key, value in get["search"].items():
        box[key] = _number(path, f"search.{key}", value)
    try:
        search = SearchSpace(**box)
    except ValueError as e:
        raise ValueError(f"{path}, field search: {e}") from None
    gap = MIN_GAP * plate.L
    x, y = plate.L - gap, plate.H - gap
    if box["x_min"] < -x or box["x_max"] > x or box["y_min"] < -y or box["y_max"] > y:
        raise ValueError(
            f"{path}, field search: the search space must lie inside the plate, at least "
            f"{MIN_GAP:g} L from its boundary (within [-{x:g}, {x:g}] x [-{y:g}, {y:g}]): a "
            f"crack tip nearer the boundary is refused"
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
    doc = {"plate": {"L": plate.L} if plate.H == plate.L else
           {"width": 2.0 * plate.L, "height": 2.0 * plate.H},
           "material": {"lam": plate.lam, "mu": plate.mu, "plane": plate.plane}}
    if plate.loads is None:
        doc["load"] = {"traction": plate.traction}
    else:  # a jaw's force is per unit thickness: written with a thickness of 1
        doc["edges"] = plate.loads.to_dict()
        if any(g.force is not None for g in plate.loads.grips.values()):
            doc["plate"]["thickness"] = 1.0
    doc["search"] = search.to_dict()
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
    path = Path(str(data))
    lines = [i + 1 for i, line in enumerate(read_text(path, "sensor data").splitlines())
             if line.strip()][1:]
    for k, z in enumerate(sensors.z):
        for field, v, half in (("x", z.real, plate.L), ("y", z.imag, plate.H)):
            if abs(v) > half:
                raise ValueError(
                    f"{path}, line {lines[k]}, field {field}: sensor at {float(v)!r} lies "
                    f"outside the plate's [-{half}, {half}] in {field} of {problem}"
                )
    case = Problem(plate, sensors, search)
    rosettes = _gauges(Path(str(problem)))
    if rosettes is not None:
        start, end = arm_ends(sensors.z, rosettes)
        outside = ~(plate.contains(start) & plate.contains(end))
        if np.any(outside):
            k = int(np.argwhere(outside)[0, 0])
            raise ValueError(f"{path}, line {lines[k]}: this sensor's gauges, {rosettes.length:g} "
                             f"long (gauges of {problem}), reach outside the plate "
                             f"{case.plate_box}")
        case = replace(case, rosettes=rosettes)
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



def read_units(path) -> Units:
    """The unit names a problem JSON gives in ``"units": {"length": ..., "stress": ...}``."""
    read_problem(path)  # the whole file is valid
    body = json.loads(read_text(Path(str(path)), "a problem JSON")).get("units", {})
    for key, value in body.items():
        if not isinstance(value, str) or not value.strip():
            raise ValueError(f"{path}, field units.{key}: expected a unit's name (e.g. \"mm\", "
                             f"\"MPa\"), got {value!r}")
    return Units(body.get("length"), body.get("stress"))


def _gauges(path: Path) -> Rosettes | None:
    """The rosettes of the problem JSON's ``gauges`` section, ``None`` without one."""
    body = json.loads(read_text(path, "a problem JSON")).get("gauges")
    if body is None:
        return None
    for key in SECTIONS["gauges"]:
        if key not in body:
            raise ValueError(f"{path}, field gauges.{key}: missing")
    angles = body["angles"]
    if not isinstance(angles, list):
        raise ValueError(f"{path}, field gauges.angles: expected a list of angles (degrees), got "
                         f"{angles!r}")
    values = [_number(path, f"gauges.angles[{i}]", a) for i, a in enumerate(angles)]
    length = _number(path, "gauges.length", body["length"])
    try:
        rosettes = Rosettes(tuple(values), length)
        check_tensor_rosette(rosettes.angles)
    except ValueError as e:
        raise ValueError(f"{path}, field gauges: {e}") from None
    return rosettes
