"""The record store of a study: one JSON per run, named by its key.

The result of a run is written atomically to ``<directory>/<key>.json`` (the whole
:class:`~holocrack.run.Run`, mode ``0o666`` less the umask) the moment it is returned; a
finished run is read back instead of recomputed. A stored record that cannot be read
(truncated, not JSON) or whose content is another run than its name says is named on stderr,
moved aside to ``<key>.json.corrupt`` and recomputed. Stored runs that other code computed
(:mod:`holocrack.provenance`) are reported, kept and not recomputed.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from .io import atomic_write_text
from .provenance import differences
from .run import Run
from .spec import RunSpec

__all__ = ["ASIDE", "MAX_ASIDE", "Collector", "Failure", "check_writable", "read_record",
           "report_provenance"]

#: Suffix of a stored record moved aside as unreadable or not its key's run.
ASIDE = ".corrupt"
#: At most this many records moved aside per key (``.corrupt``, ``.corrupt.1``, ...).
MAX_ASIDE = 100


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


def _move_aside(path: Path) -> Path:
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
    why = _mismatch(run.outcome, key, spec)
    return (run, "") if why is None else (None, why)


def read_record(path: Path, key: str, spec: RunSpec) -> Run | None:
    """The stored run at ``path``; ``None`` (moved aside, named on stderr) when it is not valid."""
    run, why = _parse(path, key, spec)
    if run is not None:
        return run
    try:
        aside = _move_aside(path)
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
            atomic_write_text(path, text + "\n")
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
