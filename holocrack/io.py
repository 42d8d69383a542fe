"""Reading sensor data with errors that name the file, the line and the field; atomic writes."""

from __future__ import annotations

import csv
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .problem import Sensors

__all__ = ["atomic_write_text", "read_sensors", "write_sensors"]

REQUIRED = ("x", "y", "eps_xx", "eps_yy", "gamma_xy")
DISPLACEMENT = ("u_x", "u_y")


def _umask() -> int:
    """The process's file mode creation mask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename: never half-written.

    The file gets the mode of a plain ``open(path, "w")``: ``0o666`` less the umask.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_sensors(path) -> Sensors:
    """Sensors from a CSV with a header naming at least ``x, y, eps_xx, eps_yy, gamma_xy``.

    ``u_x, u_y`` columns, when present, give the measured displacements; other columns
    (``id``) are ignored. Raises ``ValueError`` naming the file, the line and the field for a
    missing column, a malformed or non-finite number, or all-zero strains.
    """
    path = Path(str(path))
    try:
        text = path.read_text()
    except OSError as e:
        raise ValueError(f"{path}: cannot read sensor data ({e.strerror})") from None
    rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    if not rows:
        raise ValueError(f"{path}: empty file, expected a header with {', '.join(REQUIRED)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ValueError(
            f"{path}, line 1: missing column(s) {', '.join(missing)}; expected a header with "
            f"{', '.join(REQUIRED)} (and optionally {', '.join(DISPLACEMENT)})"
        )
    has_u = all(c in header for c in DISPLACEMENT)
    cols = REQUIRED + (DISPLACEMENT if has_u else ())
    index = {c: header.index(c) for c in cols}
    values = []
    lines = [i + 1 for i, line in enumerate(text.splitlines()) if line.strip()]
    for lineno, row in zip(lines[1:], rows[1:]):
        if len(row) != len(header):
            raise ValueError(
                f"{path}, line {lineno}: {len(row)} fields, expected {len(header)} ({', '.join(header)})"
            )
        rec = []
        for c in cols:
            raw = row[index[c]].strip()
            try:
                v = float(raw)
            except ValueError:
                raise ValueError(f"{path}, line {lineno}, field {c}: {raw!r} is not a number") from None
            if not math.isfinite(v):
                raise ValueError(f"{path}, line {lineno}, field {c}: {raw!r} is not finite")
            rec.append(v)
        values.append(rec)
    if not values:
        raise ValueError(f"{path}: no sensor rows after the header")
    a = np.array(values)
    strains = a[:, 2:5]
    if not np.any(strains):
        raise ValueError(f"{path}: all strains are zero; the fitness (eq. obj_function) is undefined")
    return Sensors(a[:, 0] + 1j * a[:, 1], strains, a[:, 5:7] if has_u else None)


def write_sensors(path, sensors: Sensors) -> None:
    """Write ``id, x, y, eps_xx, eps_yy, gamma_xy[, u_x, u_y]`` atomically (17 digits)."""
    has_u = sensors.displacements is not None
    header = ["id", "x", "y", *REQUIRED[2:], *(DISPLACEMENT if has_u else ())]
    lines = [",".join(header)]
    for i in range(sensors.n):
        vals = [sensors.z[i].real, sensors.z[i].imag, *sensors.strains[i]]
        if has_u:
            vals += list(sensors.displacements[i])
        lines.append(",".join([str(i + 1)] + [repr(float(v)) for v in vals]))
    atomic_write_text(path, "\n".join(lines) + "\n")
