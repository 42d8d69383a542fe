"""The record store of a study: one JSON per run, named by its key.

The result of a run is written atomically to ``<directory>/<key>.json`` (the whole
:class:`~holocrack.run.Run`, mode ``0o666`` less the umask) the moment it is returned; a
finished run is read back instead of recomputed. Each record carries the SHA-256 of its
content (the field ``sha256``, :func:`checksum`; records saved before it have none). A stored
record that cannot be read (truncated, not JSON), whose content is another run than its name
says, that disagrees with itself (its best fitness not finite, or not the least of its
generations' and its population's; its best crack not the population's fittest; its last
generation, evaluations or detection error not its tables' or its target's) or whose content
no longer has its checksum (any field edited by hand) is named on stderr, moved aside to
``<key>.json.corrupt`` and recomputed. Stored runs that other code computed
(:mod:`holocrack.provenance`) are reported, kept and not recomputed.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io import atomic_write_text
from .objective import detection_error
from .problem import Crack
from .provenance import differences
from .run import GENES, Run
from .spec import RunSpec

__all__ = ["ASIDE", "CHECKSUM", "MAX_ASIDE", "Collector", "Failure", "check_writable", "checksum",
           "move_aside", "read_record", "report_provenance", "seal"]

#: Suffix of a stored record moved aside as unreadable or not its key's run.
ASIDE = ".corrupt"
#: At most this many records moved aside per key (``.corrupt``, ``.corrupt.1``, ...).
MAX_ASIDE = 100
#: The field of a stored record that holds the SHA-256 of the rest of it.
CHECKSUM = "sha256"
#: What the reasons of an edited record end with.
_EDITED = "(an edited record?)"
#: How a sealed record ends: its checksum, the last field of its JSON object.
_SEALED = re.compile(r'(, )?"' + CHECKSUM + r'": "([0-9a-f]{64})"\}$')
#: The most characters that :data:`_SEALED` matches (where, at the record's end, it is sought).
_SEAL_LENGTH = len(f', "{CHECKSUM}": "') + 64 + 2


def checksum(text: str) -> str:
    """The hex SHA-256 of a record's JSON ``text`` (without its checksum, as written)."""
    return hashlib.sha256(text.encode()).hexdigest()


def seal(text: str) -> str:
    """The record of JSON object ``text`` with its :func:`checksum` as its last field, as it
    is stored (reading it needs no second parse: the checksum is of the text before it)."""
    body = text.rstrip()
    if not body.endswith("}"):
        raise ValueError("seal: a record is one JSON object")
    sep = "" if body[:-1].rstrip().endswith("{") else ", "
    return f'{body[:-1]}{sep}"{CHECKSUM}": "{checksum(body)}"}}'


def _unsealed(text: str) -> str | None:
    """Why the record ``text`` no longer has its checksum; ``None`` when it has, or has none."""
    body = text.rstrip()
    m = _SEALED.search(body, max(0, len(body) - _SEAL_LENGTH))
    if m is None:
        return None  # saved before records carried one: only the checks against itself
    if checksum(body[:m.start()] + "}") != m.group(2):
        return f"its content no longer has its checksum ({CHECKSUM}) {_EDITED}"
    return None


@dataclass(frozen=True)
class Failure:
    """A run of a study that produced no saved record: its spec, key and why."""

    spec: RunSpec
    key: str
    reason: str


def _mismatch(outcome, key: str, spec: RunSpec) -> str | None:
    """Why a stored outcome is not the run of ``key`` and ``spec``; ``None`` when it is."""
    if not isinstance(outcome, dict):
        return "not a run record (no outcome object)"
    if outcome.get("key") != key:
        return f"holds the run {outcome.get('key')!r}, not {key} (a record copied or renamed?)"
    expected = {"strategy": spec.strategy, "seed": int(spec.seed), "noise": float(spec.noise),
                "parameters": spec.parameters().record()}
    wrong = [k for k, v in expected.items() if outcome.get(k) != v]
    if wrong:
        return f"its {', '.join(wrong)} differ from the run of its key (an edited record?)"
    return None


def _inconsistent(run: Run) -> str | None:
    """Why the stored ``run`` disagrees with itself; ``None`` when it does not."""
    o = run.outcome
    best = o.get("best_fitness")
    if isinstance(best, bool) or not isinstance(best, int | float) or not math.isfinite(best):
        return f"its best_fitness {best!r} is not a finite number {_EDITED}"
    try:
        gens = run.generations["best_fitness"].to_numpy(dtype=float)
        fit = run.population["fitness"].to_numpy(dtype=float)
        genes = run.population[list(GENES)].to_numpy(dtype=float)
        crack = np.array([o[g] for g in GENES], dtype=float)
        last, total = run.generations["generation"].iloc[-1], run.generations["total_evaluations"]
    except (KeyError, IndexError, TypeError, ValueError) as e:
        return f"not a run record ({type(e).__name__}: {e})"
    if not fit.size:
        return "not a run record (an empty population table)"
    if not best == gens.min() == fit.min():
        return (f"its best_fitness {best!r} is not the least of its generations' "
                f"({gens.min()!r}) and its population's ({fit.min()!r}) {_EDITED}")
    if not (genes[fit == best] == crack).all(axis=1).any():
        return f"its best crack is not its population's fittest {_EDITED}"
    if last != o.get("generations") or total.iloc[-1] != o.get("evaluations"):
        return f"its generations or evaluations differ from its generation table {_EDITED}"
    return _wrong_error(o)


def _wrong_error(o: dict) -> str | None:
    """Why the detection error of outcome ``o`` is not its best crack's against its target."""
    try:
        expected = None if o.get("target") is None else detection_error(
            Crack.from_array([o[g] for g in GENES]), Crack.from_array(o["target"]))
    except (KeyError, TypeError, ValueError) as e:
        return f"not a run record ({type(e).__name__}: {e})"
    if o.get("detection_error") != expected:
        return (f"its detection_error {o.get('detection_error')!r} is not its best crack's "
                f"({expected!r}) {_EDITED}")
    return None


def move_aside(path: Path) -> Path:
    """Rename ``path`` to the first free ``<name>.corrupt[.n]``; returns the new path."""
    for n in range(MAX_ASIDE):
        aside = path.with_name(path.name + ASIDE + (f".{n}" if n else ""))
        if not aside.exists():
            os.replace(path, aside)
            return aside
    raise ValueError(f"{path}: {MAX_ASIDE} records are already moved aside; clean up {path.parent}")


def _parse(path: Path, key: str, spec: RunSpec) -> tuple[Run | None, str]:
    """The run at ``path`` and ``""``, or ``None`` and why it is not valid."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        return None, f"cannot be read ({getattr(e, 'strerror', None) or e})"
    try:
        run = Run.from_json(text)
    except json.JSONDecodeError as e:
        return None, f"truncated or not JSON ({e.msg} at line {e.lineno}, column {e.colno})"
    except (KeyError, TypeError, ValueError) as e:
        return None, f"not a run record ({type(e).__name__}: {e})"
    why = _mismatch(run.outcome, key, spec) or _inconsistent(run) or _unsealed(text)
    return (run, "") if why is None else (None, why)


def read_record(path: Path, key: str, spec: RunSpec) -> Run | None:
    """The stored run at ``path``; ``None`` (moved aside, named on stderr) when it is not valid."""
    run, why = _parse(path, key, spec)
    if run is not None:
        return run
    try:
        aside = move_aside(path)
    except OSError as e:
        raise ValueError(f"{path}: {why}; it cannot be moved aside ({e.strerror})") from None
    print(f"{path}: {why}; moved aside to {aside.name}, recomputing the run", file=sys.stderr)
    return None


def report_provenance(directory: Path, stored: list[tuple[RunSpec, Run]]) -> None:
    """Print (stderr) how many stored runs other code computed, or have no provenance."""
    counts: Counter[str] = Counter()
    for _, run in stored:
        for d in differences(run.outcome.get("provenance")):
            counts[d] += 1
    for d, n in sorted(counts.items()):
        what = "provenance unknown (recorded without one)" if d == "unknown" else f"other code: {d}"
        print(f"run store {directory}: {n} of {len(stored)} stored runs, {what}; kept, not "
              f"recomputed (make figures FRESH=1, or a new store, recomputes them)", file=sys.stderr)


def check_writable(directory: Path) -> None:
    """Raise ``ValueError`` naming ``directory`` unless a record can be written there."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".write-test.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise ValueError(f"{directory}: cannot write the run store ({e.strerror or e})") from None


class Collector:
    """Saves each returned run the moment it arrives; collects the failures.

    ``jobs`` maps keys to objects with a ``spec``; ``runs`` receives the saved runs; ``bar``
    is a progress bar (``update(1)`` per settled run).
    """

    def __init__(self, directory: Path, jobs: dict, runs: dict[str, Run], bar):
        self.directory, self.jobs, self.runs, self.bar = directory, jobs, runs, bar
        self.failures: list[Failure] = []
        self.settled: set[str] = set()

    def done(self, key: str, text: str) -> None:
        """Save the returned run (its JSON ``text``); a failed write is a failure that keeps
        the run in ``runs``."""
        self.runs[key] = Run.from_json(text)
        path = self.directory / f"{key}.json"
        try:
            atomic_write_text(path, seal(text) + "\n")
        except OSError as e:
            self.failed(key, f"computed, but {path} cannot be written ({e.strerror}); "
                             f"the run is in StudyError.runs")
            return
        self.settled.add(key)
        self.bar.update(1)

    def failed(self, key: str, reason: str) -> None:
        """Record that the run of ``key`` failed, and why."""
        self.failures.append(Failure(self.jobs[key].spec, key, reason))
        self.settled.add(key)
        self.bar.update(1)
