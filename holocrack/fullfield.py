"""Full-field strain maps (a DIC result, an FE code's node export) read into sensors
(beyond the paper, issue 21).

A node map is a text table, one node a line: the node's position and its in-plane strains.
Files differ in how they say it, and :func:`read_node_map` reads what they say or is told:

* the separator: ``,``, ``;``, a tab or blanks, detected from the first data line;
* comment lines: those starting with ``comment`` (``#``); the header is the first other
  line, or the last comment line before the data when that names the columns;
* the columns, by name: ``x, y`` and the strains ``eps_xx, eps_yy`` and a shear, matched
  case-blind against common spellings (:data:`ALIASES`: ``exx``, ``E11``, ``LE11``,
  ``strain_xx``...), or given as ``columns`` (ours -> the file's);
* the strain unit: ``absolute`` or ``percent``, stated, or read from the header (``%``,
  ``[%]``, ``pct``); with no unit stated or in the header, absolute, and a strain above
  :data:`PLAUSIBLE_STRAIN` is refused as implausible (a per-cent file read as absolute);
* the shear: ``engineering`` (``gamma_xy = 2 eps_xy``, what holocrack uses) or ``tensor``
  (``eps_xy``), stated, or read from the column's name where the name says it (``gamma``:
  engineering, ``tensor``: tensor); a name that does not say it (``exy``, ``E12``) is
  refused with the option that settles it, since a factor 2 in the shear is silent.

Positions are in the file's length unit: ``origin`` (subtracted) and ``scale`` (divided by)
carry them into the problem's coordinates (the plate's centre at 0, lengths in L).
:func:`select` picks the sensors: the nodes nearest to a grid over the map or to given
points, or every n-th node, thinned to a minimum distance. :func:`thin` keeps at most ``n``
of a detection's sensors spread over them (``detect --max-sensors``). Gauge lengths and
rosettes are not modelled: a sensor is the strain at one node.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .io import read_text
from .problem import Sensors

__all__ = ["ALIASES", "MAX_SENSORS", "PLAUSIBLE_STRAIN", "SHEAR_NAMES", "NodeMap", "read_node_map",
           "select", "thin"]  # fmt: skip

#: Our column -> the names it is found under (lower case; blanks, punctuation, bracketed
#: units and the words tensor, engineering, percent removed).
ALIASES: dict[str, tuple[str, ...]] = {
    "x": ("x", "xcoord", "coordx", "coorx", "x0", "posx", "xpos"),
    "y": ("y", "ycoord", "coordy", "coory", "y0", "posy", "ypos"),
    "eps_xx": ("epsxx", "exx", "e11", "le11", "strainxx", "epsx", "ex", "eptoxx"),
    "eps_yy": ("epsyy", "eyy", "e22", "le22", "strainyy", "epsy", "ey", "eptoyy"),
    "shear": ("gammaxy", "gxy", "epsxy", "exy", "e12", "le12", "strainxy", "eptoxy"),
}
#: The most sensors a detection uses by default: more are thinned (:func:`thin`). The
#: Trefftz model's cost is a fit plus a part per point, so 400 sensors cost a few times 100
#: (``make bench`` prints the ratios), and the GA's cracks rarely pass through a sensor (on
#: a dense map they do, and such a crack has no strains).
MAX_SENSORS = 400
#: The largest strain read as absolute without a unit stated: linear elasticity ends far below.
PLAUSIBLE_STRAIN = 0.05
#: The separators detected, in the order tried.
SEPARATORS = (";", ",", "\t")


@dataclass(frozen=True)
class NodeMap:
    """A node map read (:func:`read_node_map`): positions ``z`` (n,) complex in the problem's
    coordinates, ``strains`` (n, 3) absolute ``eps_xx, eps_yy, gamma_xy`` (engineering
    shear), and ``conventions``: how each was read (the separator, the header's line, the
    columns, the strain unit and the shear, each with ``stated`` or ``detected``)."""

    z: np.ndarray
    strains: np.ndarray
    conventions: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.z)


def _key(name: str) -> str:
    """A column name as :data:`ALIASES` spells it: lower case, units and punctuation gone."""
    name = re.sub(r"[\[(].*?[\])]", "", name.lower())
    for word in ("%", "percent", "pct", "tensor", "engineering"):
        name = name.replace(word, "")
    return re.sub(r"[^a-z0-9]", "", name)


def _split(line: str, sep: str | None) -> list[str]:
    return [f.strip() for f in (next(csv.reader([line], delimiter=sep)) if sep else line.split())]


def _separator(line: str) -> str | None:
    """The separator of a data line: the first of :data:`SEPARATORS` in it, else blanks."""
    return next((s for s in SEPARATORS if s in line), None)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _header(path: Path, lines: list[tuple[int, str]], comment: str, sep: str | None
            ) -> tuple[int, list[str], list[tuple[int, str]]]:  # fmt: skip
    """The header's line number, its names, and the data lines after it."""
    body = [(i, t) for i, t in lines if not t.lstrip().startswith(comment)]
    if not body:
        raise ValueError(f"{path}: no data lines (every line is empty or a comment {comment!r})")
    first_no, first = body[0]
    if not all(_is_number(f) for f in _split(first, sep)):
        return first_no, _split(first, sep), body[1:]
    named = [(i, t) for i, t in lines if i < first_no and t.lstrip().startswith(comment)]
    if named:  # "# x; y; exx; ..." right above the numbers
        i, t = named[-1]
        return i, _split(t.lstrip()[len(comment):], sep), body
    raise ValueError(f"{path}, line {first_no}: no header naming the columns before the first "
                     f"data line; expected names such as x, y, eps_xx, eps_yy, gamma_xy")


#: The names ``columns`` may give the shear column under.
SHEAR_NAMES = ("shear", "gamma_xy", "eps_xy")


def _given(given: dict[str, str]) -> dict[str, str]:
    """``columns`` with the shear under one name; an unknown name refused."""
    out = {}
    for ours, theirs in given.items():
        key = "shear" if ours in SHEAR_NAMES else ours
        if key not in ALIASES:
            raise ValueError(f"columns: unknown column {ours!r}; expected x, y, eps_xx, eps_yy and "
                             f"the shear as one of {', '.join(SHEAR_NAMES)}")
        out[key] = theirs
    return out


def _columns(path: Path, line: int, names: list[str], given: dict[str, str]) -> dict[str, int]:
    """Our column -> its index in the file's header."""
    keys = [_key(n) for n in names]
    out = {}
    for ours, spellings in ALIASES.items():
        if ours in given:
            if given[ours] not in names:
                raise ValueError(f"{path}, line {line}: column {given[ours]!r} (given for {ours}) is not "
                                 f"in the header ({', '.join(names)})")
            out[ours] = names.index(given[ours])
            continue
        found = [k for k, key in enumerate(keys) if key in spellings]
        if len(found) != 1:
            many = ", ".join(names[k] for k in found)
            what = f"{len(found)} columns ({many})" if found else "no column"
            raise ValueError(f"{path}, line {line}: {what} for {ours} among {', '.join(names)}; "
                             f"name it with --columns {ours}=NAME")
        out[ours] = found[0]
    return out


def _unit(names: list[str], cols: dict[str, int], stated: str | None) -> tuple[float, str]:
    """The factor to absolute strain and how it was known."""
    if stated is not None:
        return (0.01 if stated == "percent" else 1.0), f"{stated} (stated)"
    marks = [n for k, n in enumerate(names) if k in (cols["eps_xx"], cols["eps_yy"], cols["shear"])
             and re.search(r"%|pct|percent", n.lower())]
    if marks:
        return 0.01, f"percent (detected: {', '.join(marks)})"
    return 1.0, "absolute (no unit in the header; --strain-unit percent if the values are in %)"


def _shear(path: Path, line: int, name: str, stated: str | None) -> tuple[float, str]:
    """The factor to engineering shear and how it was known."""
    if stated is not None:
        return (2.0 if stated == "tensor" else 1.0), f"{stated} (stated)"
    key = name.lower()
    if "tensor" in key:
        return 2.0, f"tensor (detected: {name})"
    if "gamma" in key or "engineering" in key or _key(name) == "gxy":
        return 1.0, f"engineering (detected: {name})"
    raise ValueError(f"{path}, line {line}: the shear column {name!r} does not say whether it is "
                     f"the tensor shear eps_xy or the engineering shear gamma_xy = 2 eps_xy; give "
                     f"--shear tensor or --shear engineering")


def read_node_map(path, sep: str | None = "auto", comment: str = "#",
                  columns: dict[str, str] | None = None, strain_unit: str | None = None,
                  shear: str | None = None, origin: tuple[float, float] = (0.0, 0.0),
                  scale: float = 1.0) -> NodeMap:  # fmt: skip
    """The node map in ``path`` (module notes). ``sep``: ``"auto"`` or the separator
    (``None``: blanks); ``columns``: our name (``x, y, eps_xx, eps_yy, gamma_xy``) -> the
    file's; ``strain_unit``: ``"absolute"``, ``"percent"`` or ``None`` (from the header);
    ``shear``: ``"engineering"``, ``"tensor"`` or ``None`` (from the column's name).
    Raises ``ValueError`` naming the file, the line and the field for what it cannot read."""
    path = Path(str(path))
    if strain_unit not in (None, "absolute", "percent"):
        raise ValueError(f"strain_unit must be 'absolute', 'percent' or None, got {strain_unit!r}")
    if shear not in (None, "engineering", "tensor"):
        raise ValueError(f"shear must be 'engineering', 'tensor' or None, got {shear!r}")
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive length (the file's units per L), got {scale!r}")
    lines = [(i + 1, t) for i, t in enumerate(read_text(path, "a node map").splitlines()) if t.strip()]
    data = [t for _, t in lines if not t.lstrip().startswith(comment)]
    sep = _separator(data[-1] if data else "") if sep == "auto" else sep
    line, names, rows = _header(path, lines, comment, sep)
    cols = _columns(path, line, names, _given(dict(columns or {})))
    unit, unit_how = _unit(names, cols, strain_unit)
    factor, shear_how = _shear(path, line, names[cols["shear"]], shear)
    order = ("x", "y", "eps_xx", "eps_yy", "shear")
    values = np.empty((len(rows), 5))
    for k, (no, text) in enumerate(rows):
        fields = _split(text, sep)
        if len(fields) != len(names):
            raise ValueError(f"{path}, line {no}: {len(fields)} fields, expected {len(names)} "
                             f"({', '.join(names)})")
        for j, ours in enumerate(order):
            raw = fields[cols[ours]]
            if not _is_number(raw) or not math.isfinite(float(raw)):
                raise ValueError(f"{path}, line {no}, field {names[cols[ours]]}: {raw!r} is not a "
                                 f"finite number")
            values[k, j] = float(raw)
    strains = values[:, 2:5] * unit
    strains[:, 2] *= factor
    if strain_unit is None and unit == 1.0 and np.abs(strains).max() > PLAUSIBLE_STRAIN:
        k = int(np.unravel_index(np.abs(strains).argmax(), strains.shape)[0])
        raise ValueError(f"{path}, line {rows[k][0]}: a strain of {np.abs(values[k, 2:5]).max():g} is "
                         f"not plausible as absolute strain (above {PLAUSIBLE_STRAIN:g}); give "
                         f"--strain-unit percent if the file is in per cent, --strain-unit absolute to "
                         f"read it as it is")
    z = ((values[:, 0] - origin[0]) + 1j * (values[:, 1] - origin[1])) / scale
    how = {"separator": {None: "blanks", "\t": "tab"}.get(sep, repr(sep)),
           "header": f"line {line}: {', '.join(names)}",
           "columns": ", ".join(f"{o} = {names[cols[o]]}" for o in order),
           "strain unit": unit_how, "shear": shear_how,
           "positions": f"(file - ({origin[0]:g}, {origin[1]:g})) / {scale:g}"}
    return NodeMap(z, strains, how)


def _thin(z: np.ndarray, order: np.ndarray, min_distance: float) -> np.ndarray:
    """The nodes of ``order`` kept, in order, each at least ``min_distance`` from those kept
    (cells of that size hash the kept ones: each node is checked against 9 cells)."""
    if min_distance <= 0:
        return np.asarray(order, dtype=int)
    cells: dict[tuple[int, int], list[int]] = {}
    kept = []
    for i in order:
        cx, cy = int(z[i].real // min_distance), int(z[i].imag // min_distance)
        near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for j in cells.get((cx + dx, cy + dy), ())]
        if all(abs(z[j] - z[i]) >= min_distance for j in near):
            cells.setdefault((cx, cy), []).append(int(i))
            kept.append(int(i))
    return np.array(kept, dtype=int)


def _nearest(tree: cKDTree, points: np.ndarray, tolerance: float, what: str) -> np.ndarray:
    """The node nearest to each point, refused where it is farther than ``tolerance``."""
    d, k = tree.query(np.c_[points.real, points.imag])
    far = np.flatnonzero(d > tolerance)
    if len(far):
        p = points[far[0]]
        raise ValueError(f"{what} ({p.real:g}, {p.imag:g}): the nearest node is {d[far[0]]:.3g} away "
                         f"(more than {tolerance:.3g}); the map does not cover it")
    return np.array(list(dict.fromkeys(k.tolist())), dtype=int)


def select(nodes: NodeMap, grid: tuple[int, int] | None = None, points: np.ndarray | None = None,
           every: int | None = None, min_distance: float = 0.0) -> Sensors:
    """Sensors from ``nodes``: the nearest node to each point of an ``nx x ny`` ``grid`` over
    the map's extent (cell centres), to each of ``points`` (complex, the problem's
    coordinates), or ``every`` n-th node; one of the three. Then thinned so that no two are
    closer than ``min_distance``. A grid point or a point with no node within half a cell
    (a point: within ``min_distance``, else the map's node spacing) is refused by name."""
    if sum(v is not None for v in (grid, points, every)) != 1:
        raise ValueError("select: give exactly one of grid, points or every")
    z = nodes.z
    tree = cKDTree(np.c_[z.real, z.imag])
    spacing = float(np.median(tree.query(np.c_[z.real, z.imag], k=2)[0][:, 1])) if nodes.n > 1 else 0.0
    if grid is not None:
        nx, ny = grid
        if nx < 1 or ny < 1:
            raise ValueError(f"select: grid must be at least 1 x 1, got {nx} x {ny}")
        x0, x1, y0, y1 = z.real.min(), z.real.max(), z.imag.min(), z.imag.max()
        gx = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        gy = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        targets = (gx[None, :] + 1j * gy[:, None]).ravel()
        cell = 0.5 * max((x1 - x0) / nx, (y1 - y0) / ny) + spacing
        chosen = _nearest(tree, targets, cell, "grid point")
    elif points is not None:
        chosen = _nearest(tree, np.asarray(points, dtype=complex), max(min_distance, 2 * spacing),
                          "point")
    else:
        if every < 1:
            raise ValueError(f"select: every must be at least 1, got {every}")
        chosen = np.arange(0, nodes.n, every)
    chosen = _thin(z, chosen, min_distance)
    return Sensors(z[chosen], nodes.strains[chosen])


def thin(sensors: Sensors, n: int) -> Sensors:
    """At most ``n`` of ``sensors`` spread over them: in each cell of a ``k x k`` grid over
    their extent (``k = floor(sqrt(n))``), the sensor nearest the cell's centre, cells
    without a sensor skipped (a map masked along the crack, a specimen that is not
    square); ``sensors`` themselves when there are no more than ``n``. Thinning keeps each
    kept sensor's own values, displacements included (no averaging, so no smoothing bias
    near the crack); the detection's spread grows as the data it uses shrink. Sensors along
    a line keep about ``k`` of them."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 4:
        raise ValueError(f"thin: n must be an integer of at least 4 sensors, got {n!r}")
    if sensors.n <= n:
        return sensors
    k = math.isqrt(n)
    z = sensors.z
    x0, x1, y0, y1 = z.real.min(), z.real.max(), z.imag.min(), z.imag.max()
    w, h = max(x1 - x0, 1e-300) / k, max(y1 - y0, 1e-300) / k
    ix = np.minimum(((z.real - x0) / w).astype(int), k - 1)
    iy = np.minimum(((z.imag - y0) / h).astype(int), k - 1)
    centre = (x0 + (ix + 0.5) * w) + 1j * (y0 + (iy + 0.5) * h)
    cell = iy * k + ix
    order = np.lexsort((np.abs(z - centre), cell))  # by cell, nearest the centre first
    first = order[np.r_[True, cell[order][1:] != cell[order][:-1]]]
    keep = np.sort(first)
    u = None if sensors.displacements is None else sensors.displacements[keep]
    return Sensors(z[keep], sensors.strains[keep], u)
