"""The search's evaluations: cracks through the model, each genes once (a cache)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .objective import fitness
from .problem import Crack
from .responses import Model

__all__ = ["Evaluator", "Member", "ranked"]


@dataclass
class Member:
    """One evaluated crack of a population: genes ``(x+, y+, x-, y-)``, fitness (eq. (13)),
    the model's state (an HNN's trained weights, for transfer learning), the generation it
    was evaluated in and its origin (``initial``, ``offspring``, ``mutant``, ...)."""

    genes: tuple[float, float, float, float]
    fitness: float
    state: Any
    born: int
    origin: str

    @property
    def key(self) -> float:
        """The fitness, ``inf`` where it is not finite (a failed evaluation ranks last)."""
        return self.fitness if math.isfinite(self.fitness) else math.inf


def ranked(members: list[Member]) -> list[Member]:
    """``members`` sorted by fitness, best first (stable)."""
    return sorted(members, key=lambda m: m.key)


class Evaluator:
    """Evaluates cracks through the model, never the same genes twice.

    ``measured``: the data eq. (13) compares, (n_s, 3) strains or (n_s, 2) displacements;
    ``data``: which; ``rng``: draws the per-crack seeds handed to the model.
    """

    def __init__(self, model: Model, measured: np.ndarray, data: str, rng: np.random.Generator):
        self.model, self.measured, self.data, self.rng = model, measured, data, rng
        self.cache: dict[tuple, tuple[float, Any, int]] = {}
        self.evaluations = 0
        self.unconverged = 0  # evaluations whose model flagged its own accuracy check

    def __call__(
        self,
        genes: Sequence[np.ndarray],
        origins: Sequence[str],
        generation: int,
        warm: Sequence[Any] | None = None,
        epochs: int | None = None,
    ) -> list[Member]:
        """The members of ``genes``; only genes not evaluated before reach the model, as one
        population (``warm``: a parent state per crack, for transfer learning)."""
        keys = [tuple(float(v) for v in g) for g in genes]
        new: dict[tuple, Any] = {}
        for k, key in enumerate(keys):
            if key not in self.cache and key not in new:
                new[key] = None if warm is None else warm[k]
        if new:
            self._evaluate(new, generation, epochs)
        return [Member(key, *self.cache[key], origin) for key, origin in zip(keys, origins, strict=True)]

    def _evaluate(self, new: dict[tuple, Any], generation: int, epochs: int | None) -> None:
        todo = list(new)
        seeds = self.rng.integers(0, 2**31 - 1, size=len(todo)).tolist()
        states = list(new.values())
        resp = self.model.evaluate(
            [Crack.from_array(k) for k in todo],
            warm_start=states if any(s is not None for s in states) else None,
            epochs=epochs,
            seed=seeds,
            outputs=(self.data,),
        )
        values = resp.strains if self.data == "strains" else resp.displacements
        F = fitness(values, self.measured)
        for j, key in enumerate(todo):
            state = resp.states[j] if resp.states else None
            self.cache[key] = (float(F[j]), state, generation)
        self.evaluations += len(todo)
        self.unconverged += int(np.sum(~np.asarray(resp.converged, dtype=bool)))
