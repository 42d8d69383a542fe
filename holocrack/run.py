"""The record of one detection run: its outcome and its generation and population tables."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from .io import atomic_write_text, json_ready
from .objective import detection_error
from .problem import Crack

__all__ = ["GENES", "Run"]

#: The genes of a crack (eq. (12)): its tips ``z+`` and ``z-``.
GENES = ("x_plus", "y_plus", "x_minus", "y_minus")


@dataclass
class Run:
    """A detection run: its outcome and its records (pandas DataFrames).

    ``outcome``: strategy, seed, noise, best crack (``x_plus, y_plus, x_minus, y_minus``),
    ``best_fitness``, ``converged``, ``stop`` (``radius``, ``fitness`` or
    ``max_generations``; ``stagnation`` or ``noise`` for the target-free stops of
    :class:`~holocrack.stops.StopRules`, ``switch`` for a long-range-only run),
    ``generations`` (index of the last one), ``evaluations``,
    ``unconverged_evaluations`` (those the model flagged as not meeting its own accuracy
    check, :attr:`~holocrack.responses.Responses.converged`), ``cpu_seconds``,
    ``wall_seconds``, ``switch_generation`` (first short-range generation, ``None`` if
    none), ``detection_error`` (E, eq. (20), of the best crack; ``None``
    without a target), ``target`` (genes or ``None``), ``hit`` (genes of the
    fittest crack within the termination radius when the run stopped on it, else ``None``:
    with an inaccurate model it need not be the best crack) and ``parameters`` (the GA's);
    ``restarts`` (the fresh starts, with ``GAParameters.restart``),
    ``stops`` (the target-free stop rules, when not the paper's) and ``refined`` (the
    least-squares refinement of the best crack and its uncertainty,
    :mod:`holocrack.refine`) when the run used them.
    """

    outcome: dict
    generations: pd.DataFrame
    population: pd.DataFrame

    @property
    def best(self) -> Crack:
        return Crack.from_array([self.outcome[g] for g in GENES])

    def truncated(self, generation: int) -> Run:
        """The run as the same search with ``max_generations = generation`` would have
        recorded it: a search is a pure function of its inputs and ``max_generations`` only
        ends it, so its first ``generation`` generations are those of this run. ``self`` when
        it stopped by then. The best crack is the fittest recorded up to ``generation``
        (elitism and the crack kept aside at a restart make that the search's); CPU and wall
        seconds and evaluations are the records' at ``generation``; ``refined`` (not
        computed) and ``unconverged_evaluations`` (not recorded per generation) are left out.
        """
        o = self.outcome
        if isinstance(generation, bool) or not isinstance(generation, int) or generation < 0:
            raise ValueError(f"generation must be a non-negative integer, got {generation!r}")
        if o["generations"] <= generation:
            return self
        gens = self.generations[self.generations.generation <= generation]
        pop = self.population[self.population.generation <= generation]
        best = pop.loc[pop.fitness.idxmin()]
        last = gens.iloc[-1]
        short = gens.generation[gens.phase == "short"]
        crack = Crack.from_array(best[list(GENES)].to_numpy(dtype=float))
        out = {k: v for k, v in o.items() if k not in ("refined", "unconverged_evaluations")}
        out |= {g: float(best[g]) for g in GENES} | {
            "best_fitness": float(best.fitness), "converged": False, "stop": "max_generations",
            "generations": generation, "evaluations": int(last.total_evaluations),
            "cpu_seconds": float(last.cpu_seconds), "wall_seconds": float(last.wall_seconds),
            "switch_generation": int(short.iloc[0]) if len(short) else None, "hit": None,
            "detection_error": None if o["target"] is None
            else detection_error(crack, Crack.from_array(o["target"])),
            "parameters": {**o["parameters"], "max_generations": generation},
        }  # fmt: skip
        if "restarts" in o:
            out["restarts"] = int(pop[pop.origin == "restart"].born.nunique())
        return Run(out, gens.reset_index(drop=True), pop.reset_index(drop=True))

    def to_json(self) -> str:
        """One JSON document (exact floats) that :meth:`from_json` reads back."""
        return json.dumps(
            {
                "outcome": self.outcome,
                "generations": self.generations.to_dict(orient="list"),
                "population": self.population.to_dict(orient="list"),
            }
        )

    @classmethod
    def from_json(cls, text: str) -> Run:
        doc = json.loads(text)
        frames = (pd.DataFrame(doc["generations"]), pd.DataFrame(doc["population"]))
        return cls(doc["outcome"], *frames)

    def save(self, path) -> None:
        """Write :meth:`to_json` atomically to ``path`` as strict JSON: a non-finite number
        (the NaN of an uncertainty the sensors cannot determine) as ``null``, which
        :meth:`from_json` reads back as ``None`` (NaN in a table)."""
        doc = json_ready(json.loads(self.to_json()))
        atomic_write_text(path, json.dumps(doc, allow_nan=False) + "\n")
