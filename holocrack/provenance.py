"""Provenance of a computed run: which code, kernel and CPU produced it.

Every run a study computes carries ``outcome["provenance"]`` (see :func:`provenance`):

* ``version``: ``holocrack.__version__``;
* ``model``: the forward model's name (``hnn``, ``xfem``, ...);
* ``modules``: the modules the run's computation entered: the package (whose ``__init__``
  imports the search) and the module of every forward model built while it ran, measured by
  :func:`holocrack.models.built_models`;
* ``sources``: ``{file: sha256 hex}``, paths relative to the package, of those modules and
  of every module they import, at module level or inside a function, transitively, in any
  subfolder (:func:`source_files`), and the non-Python files they read (the C kernel);
* ``kernel``: the HNN's training kernel (``c`` or ``torch``), ``None`` for other models;
* ``cpu``: the CPU's model name.

:func:`differences` compares a stored run's provenance with the code at hand (the same
modules' closure now), so a run store can report runs computed by other code (or recorded
before provenance existed: "unknown").
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import platform
from collections.abc import Iterable, Iterator
from pathlib import Path

from .models import MODELS
from .version import __version__

__all__ = ["current", "differences", "module_file", "provenance", "source_files"]

PACKAGE = Path(__file__).resolve().parent
ROOT = __name__.rsplit(".", 1)[0]
#: Files a module reads besides Python code (the C kernel that ``hnn_c`` compiles).
EXTRA_SOURCES = {f"{ROOT}.hnn_c": ("hnn_kernel.c",)}
#: The fields :func:`differences` compares (``kernel`` and ``cpu`` are recorded, not compared).
COMPARED = ("version", "sources")


def module_file(name: str) -> Path | None:
    """The source file of the package's module ``name`` (``holocrack.a.b``), ``None`` when
    it is not one of the package's modules."""
    parts = name.split(".")
    if parts[0] != ROOT:
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _parents(name: str) -> list[str]:
    """``holocrack.a.b`` -> ``[holocrack, holocrack.a, holocrack.a.b]``: importing a module
    runs every enclosing package's ``__init__``."""
    parts = name.split(".")
    return [".".join(parts[: k + 1]) for k in range(len(parts))]


def _statements(body: list[ast.stmt]) -> Iterator[ast.AST]:
    """Every statement of ``body`` and of the blocks nested in it (an import is a statement:
    no expression need be walked)."""
    for node in body:
        yield node
        for block in ("body", "orelse", "finalbody", "handlers", "cases"):
            yield from _statements(getattr(node, block, ()))


@functools.cache
def _imports(name: str) -> frozenset[str]:
    """The package's modules that module ``name`` imports, anywhere in its code."""
    path = module_file(name)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in _statements(ast.parse(path.read_text()).body):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                if node.level else node.module
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)  # from pkg import module
    return frozenset(p for n in found for p in _parents(n) if module_file(p) is not None)


@functools.cache
def source_files(modules: tuple[str, ...]) -> tuple[str, ...]:
    """The files (relative to the package) of ``modules`` and every module they import,
    transitively, with the non-Python sources of :data:`EXTRA_SOURCES`."""
    seen: set[str] = set()
    todo = [p for m in modules for p in _parents(m)]
    while todo:
        name = todo.pop()
        if name in seen or module_file(name) is None:
            continue
        seen.add(name)
        todo.extend(_imports(name))
    files = {module_file(m).relative_to(PACKAGE).as_posix() for m in seen}
    for m in seen:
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


def current(modules: Iterable[str]) -> dict:
    """The compared fields of :func:`provenance` for the code at hand: version and sources
    (each file hashed once a process: the code it loaded)."""
    entries = tuple(sorted(set(modules) | {ROOT}))
    return {"version": __version__, "sources": dict(_sources(entries))}


@functools.cache
def _sources(entries: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    return tuple((f, _sha256(PACKAGE / f)) for f in source_files(entries))


def provenance(model: str, modules: Iterable[str], kernel: str | None) -> dict:
    """The provenance record of a run computed here with ``model`` (and HNN ``kernel``)
    whose computation entered ``modules`` (module names)."""
    entries = sorted(set(modules) | {ROOT})
    return {"model": model, "modules": entries, **current(entries), "kernel": kernel,
            "cpu": _cpu()}


def _stored_modules(stored: dict) -> list[str]:
    """The modules a stored provenance names; records made before ``modules`` existed: the
    package and their model's module."""
    if "modules" in stored:
        return list(stored["modules"])
    model = MODELS.get(stored.get("model"), (ROOT,))[0]
    return [ROOT, model]


def differences(stored: dict | None) -> list[str]:
    """How a stored provenance differs from the code at hand: ``[]`` when it does not.

    ``["unknown"]`` for a record without provenance; else one phrase per difference,
    e.g. ``"version 0.0.9"`` or ``"sources differ: xfem.py"``.
    """
    if not stored:
        return ["unknown"]
    now = current(_stored_modules(stored))
    out = []
    if stored.get("version") != now["version"]:
        out.append(f"version {stored.get('version')}")
    old = stored.get("sources") or {}
    changed = sorted(f for f in set(old) | set(now["sources"]) if old.get(f) != now["sources"].get(f))
    if changed:
        out.append(f"sources differ: {', '.join(changed)}")
    return out
