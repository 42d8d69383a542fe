"""A study's run specifications and their keys.

Each run is keyed by its *full* parameter set: the SHA-256 of a canonical JSON (sorted keys,
exact floats) of the strategy, seed, noise, every :class:`~holocrack.ga.GAParameters` field
after defaults, the model options, and the case itself (plate, search space, sensor
positions, measured values, target) -- not file names, so a moved file is the same run and
an edited one is a new run. Model defaults are not part of the key: each record carries its
provenance instead (:mod:`holocrack.provenance`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from .checks import check_noise, check_seed
from .experiments import experiment as load_experiment
from .ga import GAParameters
from .problem import Crack, Problem
from .problem_io import load_case
from .stops import StopRules
from .strategies import Strategy
from .strategies import strategy as resolve

__all__ = ["EXPERIMENTS", "RunSpec", "load_spec_case", "run_key", "spec_key"]

#: The numbers of the paper's experiments a spec can name.
EXPERIMENTS = (1, 2, 3)


@dataclass(frozen=True)
class RunSpec:
    """One detection run of a study.

    The case is ``experiment`` (1, 2 or 3, the shipped data) or the pair ``data`` (sensor
    CSV) and ``problem`` (problem JSON, see :mod:`holocrack.problem_io`). ``strategy`` is a
    name of :data:`~holocrack.strategies.STRATEGIES`; ``ga`` overrides its
    :class:`GAParameters`; ``model`` goes to the strategy's model constructor; ``stops``
    (beyond the paper) the fields of :class:`~holocrack.stops.StopRules`, the target-free
    stops (``None``: :func:`~holocrack.detection.detect`'s default; part of the run's key
    only when given, so the paper's runs keep theirs).

    Fields of the wrong type are refused by name: ``experiment`` is an integer of
    :data:`EXPERIMENTS` (not ``True``, ``1.0`` or ``"1"``, which would key another run),
    ``data`` and ``problem`` are paths, ``ga`` and ``model`` dicts.
    """

    strategy: str = "ga-hnn"
    seed: int = 0
    experiment: int | None = 1
    data: str | None = None
    problem: str | None = None
    noise: float = 0.0
    ga: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)
    stops: dict | None = None

    def __post_init__(self) -> None:
        self._check_types()
        if self.stops is not None:
            try:
                StopRules(**self.stops)
            except TypeError as e:
                raise ValueError(f"RunSpec.stops: {e}") from None
        try:
            resolve(self.strategy)
        except ValueError as e:
            raise ValueError(f"RunSpec.{e}") from None
        if (self.experiment is None) == (self.data is None and self.problem is None):
            raise ValueError("RunSpec needs either experiment or both data and problem")
        if self.experiment is None and (self.data is None or self.problem is None):
            raise ValueError("RunSpec needs both data (CSV) and problem (JSON)")
        check_seed(self.seed, "RunSpec.seed")
        check_noise(self.noise, "RunSpec.noise")
        try:
            self.parameters()
        except ValueError as e:
            raise ValueError(f"RunSpec.ga: {e}") from None

    def _check_types(self) -> None:
        """``ValueError`` naming the field of a value of the wrong type."""
        e = self.experiment
        if e is not None and (isinstance(e, bool) or not isinstance(e, int | np.integer)
                              or e not in EXPERIMENTS):
            raise ValueError(f"RunSpec.experiment must be one of {EXPERIMENTS} (an integer) or "
                             f"None, got {e!r}")
        for name in ("data", "problem"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str | os.PathLike):
                raise ValueError(f"RunSpec.{name} must be a path (str) or None, got {value!r}")
        for name in ("ga", "model"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"RunSpec.{name} must be a dict, got {getattr(self, name)!r}")
        if self.stops is not None and not isinstance(self.stops, dict):
            raise ValueError(f"RunSpec.stops must be a dict or None, got {self.stops!r}")
        if not isinstance(self.strategy, str):
            raise ValueError(f"RunSpec.strategy must be a strategy's name, got {self.strategy!r}")

    @property
    def resolved(self) -> Strategy:
        """The :class:`~holocrack.strategies.Strategy` this spec names."""
        return resolve(self.strategy)

    def parameters(self) -> GAParameters:
        """The run's GA parameters: its strategy's defaults with the spec's overrides."""
        return self.resolved.parameters(**self.ga)

    def stop_rules(self) -> StopRules | None:
        """Its :class:`StopRules`, ``None`` for detect's default."""
        return None if self.stops is None else StopRules(**self.stops)


def load_spec_case(spec: RunSpec) -> tuple[Problem, Crack | None]:
    """The problem (with measured data) and target of a spec's case."""
    if spec.experiment is not None:
        exp = load_experiment(spec.experiment)
        if exp.problem.sensors.strains is None:
            raise ValueError(f"experiment {spec.experiment} has no measured data (make reference)")
        return exp.problem, exp.crack
    return load_case(spec.data, spec.problem)


def _canonical(problem: Problem, target: Crack | None, spec: RunSpec) -> dict:
    s = problem.sensors
    return {
        "strategy": spec.strategy,
        "seed": int(spec.seed),
        "noise": float(spec.noise),
        "ga": spec.parameters().record(),
        "model": {"name": spec.resolved.model, **spec.model},
        "plate": problem.plate.to_dict(),
        "search": problem.search.to_dict(),
        "sensors": [[z.real, z.imag] for z in s.z.tolist()],
        "strains": None if s.strains is None else s.strains.tolist(),
        "displacements": None if s.displacements is None else s.displacements.tolist(),
        "target": None if target is None else target.as_array().tolist(),
    } | ({} if spec.stops is None else {"stops": asdict(StopRules(**spec.stops))})


def spec_key(problem: Problem, target: Crack | None, spec: RunSpec) -> str:
    """The key of ``spec`` whose case is ``problem`` and ``target`` (:func:`run_key`)."""
    text = json.dumps(_canonical(problem, target, spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def run_key(spec: RunSpec) -> str:
    """The hex SHA-256 of the canonical JSON of the spec's full parameter set."""
    return spec_key(*load_spec_case(spec), spec)
