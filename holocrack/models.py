"""Model factory: the forward models by name, all behind :class:`holocrack.responses.Model`."""

from __future__ import annotations

from .problem import Problem
from .responses import Model

__all__ = ["MODELS", "make_model"]

MODELS = ("hnn", "xfem", "fem", "trefftz")


def make_model(name: str, problem: Problem, **options) -> Model:
    """The forward model ``name`` (``hnn``, ``xfem``, ``fem`` or ``trefftz``) for ``problem``.

    ``options`` go to the model's constructor (e.g. ``epochs`` for the HNN, ``mesh_size``
    for XFEM, ``degree`` for the Trefftz model).
    """
    if name == "hnn":
        from .hnn import HNNModel

        return HNNModel(problem, **options)
    if name == "xfem":
        from .xfem import XFEMModel

        return XFEMModel(problem, **options)
    if name == "fem":
        from .fem import FEModel

        return FEModel(problem, **options)
    if name == "trefftz":
        from .trefftz import TrefftzModel

        return TrefftzModel(problem, **options)
    raise ValueError(f"model must be one of {MODELS}, got {name!r}")
