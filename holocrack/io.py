"""Reading sensor data with errors that name the file, the line and the field; atomic writes."""

from __future__ import annotations

import csv
import math
import os
import tempfile
from array import array
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .problem import Sensors

__all__ = ["atomic_write_text", "check_output", "json_ready", "read_sensors", "read_text",
           "write_sensors"]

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


def json_ready(value):
    """``value`` with every non-finite float as ``None`` (valid JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    return value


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


def _bad_utf8(path: Path) -> ValueError:
    """The error for a file that is not UTF-8: its first bad byte, offset and line (read
    whole, on this error's path only)."""
    raw = Path(path).read_bytes()
    start = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    try:
        raw[start:].decode("utf-8")
    except UnicodeDecodeError as e:
        at = start + e.start
        line = raw[:at].count(b"\n") + 1
        return ValueError(f"{path}: sensor data is not UTF-8 text (byte 0x{raw[at]:02x} at offset "
                          f"{at}, line {line}); save the file as UTF-8")  # fmt: skip
    return ValueError(f"{path}: sensor data is not UTF-8 text; save the file as UTF-8")


def _rows(path: Path):
    """``(line number, fields)`` of the CSV's non-blank rows, streamed (UTF-8, a byte-order
    mark dropped; lines ended by LF, CRLF or a lone CR); ``ValueError`` naming the file when
    it cannot be read, is not UTF-8 or is not CSV."""
    try:
        f = open(path, encoding="utf-8-sig", newline="")
    except OSError as e:
        raise ValueError(f"{path}: cannot read sensor data ({e.strerror})") from None
    with f:
        reader = csv.reader(f)
        try:
            for row in reader:
                if any(field.strip() for field in row):
                    yield reader.line_num, row
        except UnicodeDecodeError:
            raise _bad_utf8(path) from None
        except csv.Error as e:
            raise ValueError(f"{path}, line {reader.line_num}: not CSV ({e})") from None


def _header(path: Path, fields: list[str]) -> list[str]:
    """The column names, checked: every required one, none of those used given twice."""
    header = [h.strip() for h in fields]
    used = REQUIRED + DISPLACEMENT
    twice = [c for c in used if header.count(c) > 1]
    if twice:
        raise ValueError(f"{path}, line 1: column(s) {', '.join(repr(c) for c in twice)} given "
                         f"twice; each column once")  # fmt: skip
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ValueError(
            f"{path}, line 1: missing column(s) {', '.join(missing)}; expected a header with "
            f"{', '.join(REQUIRED)} (and optionally {', '.join(DISPLACEMENT)})"
        )
    return header


def _values(path: Path, lineno: int, row: list[str], header: list[str], index: dict) -> list[float]:
    """The numbers of one data row, checked: its field count, each a finite number."""
    if len(row) != len(header):
        raise ValueError(
            f"{path}, line {lineno}: {len(row)} fields, expected {len(header)} ({', '.join(header)})"
        )
    rec = []
    for c, i in index.items():
        raw = row[i].strip()
        try:
            v = float(raw)
        except ValueError:
            raise ValueError(f"{path}, line {lineno}, field {c}: {raw!r} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"{path}, line {lineno}, field {c}: {raw!r} is not finite")
        rec.append(v)
    return rec


def _check_once(path: Path, xy: np.ndarray, lines: np.ndarray) -> None:
    """Refuse a sensor position given twice, naming the first such line and the earlier one."""
    order = np.lexsort((lines, xy[:, 1], xy[:, 0]))
    same = np.flatnonzero(np.all(xy[order[1:]] == xy[order[:-1]], axis=1))
    if same.size:
        later = order[1:][same]
        k = int(np.argmin(lines[later]))
        i, j = int(order[same[k]]), int(later[k])
        raise ValueError(
            f"{path}, line {lines[j]}: a sensor at ({float(xy[j, 0])!r}, {float(xy[j, 1])!r}) is "
            f"already on line {lines[i]}; each sensor position once"
        )


def read_sensors(path) -> Sensors:
    """Sensors from a CSV with a header naming at least ``x, y, eps_xx, eps_yy, gamma_xy``.

    ``u_x, u_y`` columns, when present, give the measured displacements; other columns
    (``id``) are ignored. The file is streamed (a row at a time into one float array, about
    8 bytes a value). Raises ``ValueError`` naming the file, the line and the field for a
    missing or doubled column, a malformed or non-finite number, a sensor position given
    twice, or all-zero strains.
    """
    path = Path(str(path))
    rows = _rows(path)
    first = next(rows, None)
    if first is None:
        raise ValueError(f"{path}: empty file, expected a header with {', '.join(REQUIRED)}")
    header = _header(path, first[1])
    has_u = all(c in header for c in DISPLACEMENT)
    index = {c: header.index(c) for c in REQUIRED + (DISPLACEMENT if has_u else ())}
    values, lines = array("d"), array("q")
    for lineno, row in rows:
        values.extend(_values(path, lineno, row, header, index))
        lines.append(lineno)
    if not values:
        raise ValueError(f"{path}: no sensor rows after the header")
    a = np.frombuffer(values, dtype=float).reshape(-1, len(index))
    _check_once(path, a[:, :2], np.frombuffer(lines, dtype=np.int64))
    strains = a[:, 2:5].copy()
    if not np.any(strains):
        raise ValueError(f"{path}: all strains are zero; the fitness (eq. (13)) is undefined")
    return Sensors(a[:, 0] + 1j * a[:, 1], strains, a[:, 5:7].copy() if has_u else None)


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
