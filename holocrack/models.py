"""Model factory: the forward models by name, all behind :class:`holocrack.responses.Model`."""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

from .gauge_model import GaugeAveraged
from .problem import Problem
from .responses import Model

__all__ = ["MODELS", "built_models", "make_model", "model_class", "warm_up"]

#: The module and class of each forward model. A model's module is imported when it is first
#: asked for, so a run imports (and its provenance names) only the model it uses, and torch
#: or gmsh load only where they are needed.
MODELS = {
    "hnn": ("holocrack.hnn", "HNNModel"),
    "xfem": ("holocrack.xfem", "XFEMModel"),
    "fem": ("holocrack.fem", "FEModel"),
    "trefftz": ("holocrack.trefftz", "TrefftzModel"),
}
_BUILT: list[set[str]] = []  # the open measurements of built_models


@contextmanager
def built_models() -> Iterator[set[str]]:
    """Measure which models a computation builds: yields a set that receives the module name
    of every model :func:`make_model` builds meanwhile (what a run's provenance names)."""
    seen: set[str] = set()
    _BUILT.append(seen)
    try:
        yield seen
    finally:
        _BUILT.remove(seen)


def _module(name: str) -> ModuleType:
    if name not in MODELS:
        raise ValueError(f"model must be one of {tuple(MODELS)}, got {name!r}")
    return importlib.import_module(MODELS[name][0])


def model_class(name: str) -> type:
    """The class of the forward model ``name``."""
    return getattr(_module(name), MODELS[name][1])


def make_model(name: str, problem: Problem, **options) -> Model:
    """The forward model ``name`` (``hnn``, ``xfem``, ``fem`` or ``trefftz``) for ``problem``.

    ``options`` go to the model's constructor (e.g. ``epochs`` for the HNN, ``mesh_size``
    for XFEM, ``degree`` for the Trefftz model); one it does not take is a ``ValueError``
    that names it and the options the model has. Where the problem's sensors are rosettes
    of finite length (``problem.rosettes``), the model reports what they read
    (:class:`holocrack.gauge_model.GaugeAveraged`).
    """
    cls = model_class(name)
    params = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
    known = [k for k, p in params.items() if k not in ("self", "problem")
             and p.kind is not p.VAR_KEYWORD]
    unknown = sorted(set(options) - set(known))
    if unknown and not takes_any:
        raise ValueError(f"model {name!r} takes no option {', '.join(unknown)}; its options: "
                         f"{', '.join(known)}")
    model = cls(problem, **options)
    for seen in _BUILT:
        seen.add(cls.__module__)
    if problem.rosettes is not None and problem.rosettes.length > 0:
        model = GaugeAveraged(model, problem, problem.rosettes)
        for seen in _BUILT:
            seen.add(GaugeAveraged.__module__)
    return model


def warm_up(name: str, **options) -> None:
    """Build what the model ``name`` compiles once per process (the HNN's training kernel),
    before a timed run; ``options`` are the model's (those ``warm_up`` takes are used)."""
    module = _module(name)
    fn = getattr(module, "warm_up", None)
    if fn is not None:
        takes = inspect.signature(fn).parameters
        fn(**{k: v for k, v in options.items() if k in takes})
