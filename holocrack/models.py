"""Model factory: the forward models by name, all behind :class:`holocrack.responses.Model`."""

from __future__ import annotations

import inspect

from .problem import Problem
from .responses import Model

__all__ = ["MODELS", "make_model"]

MODELS = ("hnn", "xfem", "fem", "trefftz")


def _model_class(name: str) -> type:
    if name == "hnn":
        from .hnn import HNNModel

        return HNNModel
    if name == "xfem":
        from .xfem import XFEMModel

        return XFEMModel
    if name == "fem":
        from .fem import FEModel

        return FEModel
    if name == "trefftz":
        from .trefftz import TrefftzModel

        return TrefftzModel
    raise ValueError(f"model must be one of {MODELS}, got {name!r}")


def make_model(name: str, problem: Problem, **options) -> Model:
    """The forward model ``name`` (``hnn``, ``xfem``, ``fem`` or ``trefftz``) for ``problem``.

    ``options`` go to the model's constructor (e.g. ``epochs`` for the HNN, ``mesh_size``
    for XFEM, ``degree`` for the Trefftz model); one it does not take is a ``ValueError``
    that names it and the options the model has.
    """
    cls = _model_class(name)
    params = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
    known = [k for k, p in params.items() if k not in ("self", "problem")
             and p.kind is not p.VAR_KEYWORD]
    unknown = sorted(set(options) - set(known))
    if unknown and not takes_any:
        raise ValueError(f"model {name!r} takes no option {', '.join(unknown)}; its options: "
                         f"{', '.join(known)}")
    return cls(problem, **options)
