"""The search strategies: one registry, each strategy one object.

A strategy names its forward model, whether it searches in one stage or two (the long
range, then the short range of Fig. 3), whether its short range trains by transfer learning,
its GA parameters beyond Tab. 1, whether its best crack is refined by least squares, and how
the book draws it. The string a user gives is resolved once, at the entrance
(:func:`strategy`); everything after it reads the object. Adding a strategy is one
:func:`register` call.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from .ga import GAParameters

__all__ = ["STRATEGIES", "Strategy", "register", "strategy"]


@dataclass(frozen=True, eq=False)
class Strategy:
    """One search strategy.

    Parameters
    ----------
    name : its name (``ga-hnn``, ...), the key of :data:`STRATEGIES`.
    model : the forward model's name for :func:`holocrack.models.make_model`.
    two_stage : long range until ``N_S`` cracks have ``F < F_s`` (eq. (18)), then the short
        range (Fig. 3); ``False``: long range only (Fig. 2).
    transfer : the short range trains each mutant from its parent's state (transfer
        learning), where the model supports it (``Model.supports_transfer``).
    ga : :class:`~holocrack.ga.GAParameters` fields that differ from Tab. 1.
    model_options : the forward model's options by default (a caller's ``model_options``
        override them).
    refine : refine the best crack by least squares by default (:mod:`holocrack.refine`).
    label, colour : how the book and the plots name and draw it.
    """

    name: str
    model: str
    two_stage: bool
    transfer: bool
    label: str
    colour: str
    ga: Mapping = field(default_factory=dict)
    refine: bool = False
    model_options: Mapping = field(default_factory=dict)

    @property
    def defaults(self) -> GAParameters:
        """Tab. 1 with the strategy's own fields (:attr:`ga`)."""
        return GAParameters(**self.ga)

    def parameters(self, parameters: GAParameters | None = None, **overrides) -> GAParameters:
        """``parameters`` (default :attr:`defaults`) with keyword ``overrides``; an unknown
        field is a ``ValueError`` that lists the known ones."""
        try:
            return replace(parameters or self.defaults, **overrides)
        except TypeError as e:
            raise ValueError(f"unknown GA parameter ({e}); known: "
                             f"{', '.join(GAParameters.__dataclass_fields__)}") from None

    def options(self, given: Mapping | None = None) -> dict:
        """The forward model's options: :attr:`model_options` with the ``given`` ones."""
        return {**self.model_options, **(given or {})}

    def deltas(self, par: GAParameters) -> dict[str, float]:
        """The mutation steps (relative to L) a search with ``par`` takes, by field name."""
        return {"delta": par.delta, **({"delta_short": par.delta_short} if self.two_stage else {})}

    def __repr__(self) -> str:
        return f"Strategy({self.name!r})"


_REGISTRY: dict[str, Strategy] = {}
#: Every registered strategy by name (read-only; :func:`register` adds one).
STRATEGIES: Mapping[str, Strategy] = MappingProxyType(_REGISTRY)


def register(s: Strategy) -> Strategy:
    """Add ``s`` to :data:`STRATEGIES` (its name must be new); returns it."""
    if s.name in _REGISTRY:
        raise ValueError(f"strategy {s.name!r} is already registered")
    GAParameters(**s.ga)  # its GA fields are checked now, not at its first search
    _REGISTRY[s.name] = s
    return s


def strategy(name: str | Strategy) -> Strategy:
    """The registered strategy ``name`` (a :class:`Strategy` passes through)."""
    if isinstance(name, Strategy):
        return name
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"strategy must be one of {tuple(_REGISTRY)}, got {name!r}") from None


register(Strategy("ga-hnn", "hnn", two_stage=True, transfer=True, label="GA-HNN",
                  colour="#0072b2"))
register(Strategy("ga-xfem", "xfem", two_stage=False, transfer=False, label="GA-XFEM",
                  colour="#d55e00"))
register(Strategy("ga-xfem-modified", "xfem", two_stage=True, transfer=False,
                  label="GA-XFEM (modified)", colour="#e69f00"))
# beyond the paper: the exact model rewards restarts and least squares (the differences page);
# its lightning poles (issue 23) make random cracks as cheap as experiment I's
register(Strategy("ga-trefftz", "trefftz", two_stage=True, transfer=False,
                  label="GA-Trefftz (beyond the paper)", colour="#009e73",
                  ga=MappingProxyType({"restart": 10, "polish": True}), refine=True,
                  model_options=MappingProxyType({"poles": "auto"})))
