"""Provenance of a computed run: which code, kernel and CPU produced it.

Every run a study computes carries ``outcome["provenance"]`` (see :func:`provenance`):

* ``version``: ``holocrack.__version__``;
* ``model``: the forward model's name (``hnn``, ``xfem``, ...);
* ``sources``: ``{file: sha256 hex}`` of the code the run executed (:func:`source_files`);
* ``kernel``: the HNN's training kernel (``c`` or ``torch``), ``None`` for other models;
* ``cpu``: the CPU's model name.

:func:`differences` compares a stored run's provenance with the code at hand, so a run store
can report runs computed by other code (or recorded before provenance existed: "unknown").
"""

from __future__ import annotations

import ast
import functools
import hashlib
import platform
from pathlib import Path

__all__ = ["current", "differences", "provenance", "source_files"]

PACKAGE = Path(__file__).resolve().parent
#: The modules every detection runs besides its model: the genetic search.
SEARCH_MODULE = "search"
#: Files a module reads besides Python code (the C kernel compiled by ``hnn_c``).
EXTRA_SOURCES = {"hnn_c": ("hnn_kernel.c",)}
#: The fields :func:`differences` compares (``kernel`` and ``cpu`` are recorded, not compared).
COMPARED = ("version", "sources")


def _imports(module: str, nested: bool) -> set[str]:
    """The ``holocrack`` modules that ``holocrack/<module>.py`` imports (relative imports)."""
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    nodes = ast.walk(tree) if nested else tree.body
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module is not None:
                found.add(node.module.split(".")[0])
            else:  # from . import hnn_c
                found.update(a.name for a in node.names if (PACKAGE / f"{a.name}.py").is_file())
    return found


def _closure(start: str, nested: bool) -> set[str]:
    """``start`` and every module it imports, transitively (at most every module once)."""
    seen: set[str] = set()
    todo = [start]
    while todo:
        module = todo.pop()
        if module in seen or not (PACKAGE / f"{module}.py").is_file():
            continue
        seen.add(module)
        todo.extend(_imports(module, nested))
    return seen


@functools.cache
def source_files(model: str) -> tuple[str, ...]:
    """The files (relative to the package) whose code a detection with ``model`` runs.

    The model's module and every module it imports, also inside functions; the search
    (:data:`SEARCH_MODULE`) and its module-level imports (its function-level imports are the
    command line's and the other models'); the non-Python sources of :data:`EXTRA_SOURCES`.
    """
    if not (PACKAGE / f"{model}.py").is_file():
        raise ValueError(f"model {model!r} has no module holocrack/{model}.py")
    modules = _closure(model, nested=True) | _closure(SEARCH_MODULE, nested=False)
    files = {f"{m}.py" for m in modules}
    for m in modules:
        files.update(EXTRA_SOURCES.get(m, ()))
    return tuple(sorted(files))


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.cache
def _cpu() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def current(model: str) -> dict:
    """The compared fields of :func:`provenance` for the code at hand: version and sources."""
    from . import __version__

    return {
        "version": __version__,
        "sources": {f: _sha256(PACKAGE / f) for f in source_files(model)},
    }


def provenance(model: str, kernel: str | None) -> dict:
    """The provenance record of a run computed here with ``model`` (and HNN ``kernel``)."""
    return {"model": model, **current(model), "kernel": kernel, "cpu": _cpu()}


def differences(stored: dict | None, model: str) -> list[str]:
    """How a stored provenance differs from the code at hand: ``[]`` when it does not.

    ``["unknown"]`` for a record without provenance; else one phrase per difference,
    e.g. ``"version 0.0.9"`` or ``"sources differ: xfem.py"``.
    """
    if not stored:
        return ["unknown"]
    now = current(model)
    out = []
    if stored.get("version") != now["version"]:
        out.append(f"version {stored.get('version')}")
    old = stored.get("sources") or {}
    changed = sorted(f for f in set(old) | set(now["sources"]) if old.get(f) != now["sources"].get(f))
    if changed:
        out.append(f"sources differ: {', '.join(changed)}")
    return out
