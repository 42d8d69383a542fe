"""Reading sensor data with errors that name the file, the line and the field; atomic writes."""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .problem import Sensors

__all__ = ["atomic_write_text", "check_output", "read_sensors", "read_text", "write_sensors"]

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


def check_output(path: str | os.PathLike, option: str, types: Sequence[str] | None = None) -> Path:
    """``path`` as a file that can be written, checked before anything is computed.

    Raises ``ValueError`` naming ``option`` for a directory, a missing or unwritable folder,
    or (with ``types``, extensions without the dot) an unknown file type.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a directory; expected a file name")
    if types is not None and p.suffix.lower().lstrip(".") not in types:
        raise ValueError(f"{option} {path}: unknown file type {p.suffix or '(no extension)'!r}; "
                         f"expected one of {', '.join('.' + t for t in types)}")
    if not p.parent.is_dir():
        raise ValueError(f"{option} {path}: the folder {p.parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".check")
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise ValueError(f"{option} {path}: cannot write in {p.parent} ({e.strerror})") from None
    return p


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of ``path`` (a byte-order mark is dropped).

    Raises ``ValueError`` naming the file and ``what`` it should hold when it cannot be read
    or is not UTF-8.
    """
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except OSError as e:
        raise ValueError(f"{path}: cannot read {what} ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ValueError(
            f"{path}: {what} is not UTF-8 text (byte 0x{e.object[e.start]:02x} at offset "
            f"{e.start}); save the file as UTF-8"
        ) from None


def read_sensors(path) -> Sensors:
    """Sensors from a CSV with a header naming at least ``x, y, eps_xx, eps_yy, gamma_xy``.

    ``u_x, u_y`` columns, when present, give the measured displacements; other columns
    (``id``) are ignored. Raises ``ValueError`` naming the file, the line and the field for a
    missing column, a malformed or non-finite number, a sensor position given twice, or
    all-zero strains.
    """
    path = Path(str(path))
    text = read_text(path, "sensor data")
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
    at: dict[tuple[float, float], int] = {}  # sensor position -> its line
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
        position = (rec[0], rec[1])
        if position in at:
            raise ValueError(
                f"{path}, line {lineno}: a sensor at ({rec[0]!r}, {rec[1]!r}) is already on line "
                f"{at[position]}; each sensor position once"
            )
        at[position] = lineno
        values.append(rec)
    if not values:
        raise ValueError(f"{path}: no sensor rows after the header")
    a = np.array(values)
    strains = a[:, 2:5]
    if not np.any(strains):
        raise ValueError(f"{path}: all strains are zero; the fitness (eq. (13)) is undefined")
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
