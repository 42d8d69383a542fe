"""Crack detection by genetic optimization: GA-XFEM, GA-XFEM (modified), GA-HNN, GA-Trefftz.

Paper, section "Crack detection problem". The genes of a crack are its tips
``p = {z+, z-}`` (eq. (12)), both inside the convex search space ``P``,
crack length at least ``P.min_length``; the fitness is eq. (13) on the sensor
strains (or displacements). The search calls only the :class:`~holocrack.responses.Model`
protocol, so the same code drives the HNN, the XFEM and the reference FE.

Strategies
----------
``ga-xfem``
    The reference GA of Waisman et al. 2010 (Fig. 2), one stage: long-range
    generations until a termination criterion holds.
``ga-xfem-modified``
    The two-stage search of GA-HNN with the XFEM model and no transfer learning.
``ga-hnn``
    Long-range generations with fresh HNNs until ``N_S`` cracks have ``F < F_s``
    (eq. (18)), then the short-range search of Fig. 3: every one of
    the ``N_S`` best cracks gets ``N_D`` mutated duplicates, trained by transfer learning from
    the parent's networks; the ``N_S`` best of inputs and duplicates go on.
``ga-trefftz`` (beyond the paper)
    The two-stage search of GA-HNN with the Trefftz model (:mod:`holocrack.trefftz`),
    deterministic, so there is nothing to transfer, and two additions that the exact model
    makes worth their cost (``GAParameters.defaults``): when ``restart`` generations lower the
    best fitness by less than 1 %, the best crack is polished by least squares
    (:func:`holocrack.refine.refine`); when it stalls again, the search restarts from the best
    ``N_I`` of ``SCREEN x N_I`` random cracks, itself polished, the best crack so far kept
    aside. Measured (noise-free, seeds 0-4, 300 generations): the paper's search alone met the
    radius in 1 and 2 of 5 runs on the random cracks r06 and r09, settling in other basins of
    the fitness; with both additions in 5 of 5.

One long-range generation (population of ``N`` evaluated cracks, sorted by fitness)
-----------------------------------------------------------------------------------
``N' = N - N_Delta`` cracks survive into the next one: the ``N_P = ceil(N' / (1 + N_O/N_P))``
fittest are kept as parents with their fitness (and trained weights) and the ``N_R = N - N_P``
others are removed; ``N_O = N' - N_P`` offspring come from arithmetic crossover of random
distinct parent pairs (eq. (16), one ``beta ~ U[0, 1]`` per child for both tips) and
are then mutated with probability ``P_M`` (eq. (17)). With Tab. 1
(``N_I = 9``, ``N_Delta = 1``, ``N_O/N_P = 1``) that is ``N = 9``: 4 parents, 5 removed,
4 offspring, 8 survive. Every ``T`` generations (generations ``1 + kT``, ``k >= 1``: the first
refill is in generation 6, as Fig. 7) random cracks refill the population back
to ``N_I`` (the sawtooth 9, 8, 7, 6, 5, 4, 9, 8, ...); they are drawn and evaluated in the
same batch as that generation's offspring. Parameters are checked so that at least two
parents and one child exist at the bottom of every tooth.

Decisions (where the paper is silent, or the paper and the authors' code disagree)
----------------------------------------------------------------------------------
* **Mutation perturbs each tip coordinate independently**: ``z+ += d1 + i d2``,
  ``z- += d3 + i d4``, ``d_k ~ U[-delta_M, delta_M]`` (the authors' code; it also draws each
  coordinate with probability ``P_M``, we draw per crack, as the text). Read literally,
  eq. (17) moves both tips by the same ``d1 + i d2``: a pure translation, which could
  never change a crack's length or angle, so the short-range search (mutation only) could
  not refine anything but the position.
* **delta_M = 0.1 L** in both ranges, as Tab. 1 (the short range mutates
  "according to eq. (17)"; ``delta_short`` sets it apart). The authors' code uses 0.2 in
  the long range and the termination radius, ``0.05 x 2a = 0.03 L``, in the short range,
  which needs the target. Measured (GA-HNN, seeds 0-4, C kernel): with 0.03 L experiment III
  does not converge at seeds 2 and 3 within 300 generations. The 200-epoch HNN's fitness is
  lowest about 0.07 L from the target there (HNN ``F`` 0.002 at the crack found, 0.004-0.009
  at the target; XFEM 6.9e-4 and 7.8e-5), and short-range steps of at most 0.03 L per
  coordinate never reach the radius from it. With 0.1 L all ten runs of experiments I and
  III converge (median 76 and 180 generations; their CPU times are in the book's efficiency
  chapter, computed from the run store). The price is paid where
  the model is accurate: GA-XFEM (modified) needs 52 / 273 median generations / evaluations
  on I and 80 / 481 on III with 0.1 L, 35 / 182 and 49 / 265 with 0.03 L.
* **Termination radius** ``radius = 0.1`` (times the target's half length ``a``): a run
  converges when some crack's tips lie within ``0.1 a`` of the target's (either tip order).
  The paper writes 0.05a; the authors' code, which made the figures, uses 0.05 x crack
  length = 0.1a. ``radius=None`` turns the criterion off (the noise study's fixed 50
  generations). The fitness threshold ``F_t`` (eq. (15)) has no value in the
  paper; ``f_target=None`` (default) turns it off, so benchmarks stop on the radius and
  detections of unknown data on ``max_generations``.
* **max_generations = 300** (the authors' code: 60): GA-XFEM on experiment I needs up to
  ~220 generations at some seeds before a crack lies within the radius.
* **Short-range epochs**: 50 with transfer learning (the authors' code), fresh ``epochs``
  (the model's default, 200 for the HNN) everywhere else.
* **Elites are never mutated** and **no crack is evaluated twice**: every evaluated crack
  is cached by its exact genes (fitness, trained state); an offspring equal to a cached
  crack takes the cached values and costs no evaluation.
* **Inadmissible cracks are redrawn**, never dropped or clamped: a crossover child shorter
  than ``min_length`` is redrawn (new parents and ``beta``; the box is convex, so crossover
  never leaves it); a mutation leaving ``P`` or the minimum length redraws its deltas.
* **Initial population**: tips uniform in ``P``, redrawn below ``min_length``; no maximum
  length (the authors' code also caps it at ``L``, the paper does not).
* **Seeds**: one ``numpy.random.SeedSequence(seed)`` per run, spawned into three
  generators: the initial population (so it is the same for every strategy at a seed, as
  the paper's comparison), the GA (parents, ``beta``, mutation, refill, and the per-crack
  seeds handed to the model, i.e. the HNN's boundary points and initial weights), and the
  measurement noise (eq. (19)). A run is a pure function of its inputs.

Records
-------
:class:`Run` holds per generation (``Run.generations``): phase (``long``/``short``),
population size, best fitness, evaluations of that generation and in total, cumulative CPU
seconds (``time.process_time``) and wall seconds; the whole population per generation
(``Run.population``: tips, fitness, generation of evaluation, origin); and the outcome
(``Run.outcome``): best crack and fitness, converged, stop reason, generations, evaluations,
CPU and wall seconds, switch generation, detection error E (eq. (20)).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from .models import make_model
from .objective import add_noise, detection_error, fitness
from .problem import Crack, Problem, SearchSpace, Sensors
from .responses import Model
from .run import GENES, Run
from .trefftz import TrefftzModel

__all__ = [
    "PAPER_STOPS",
    "STRATEGIES",
    "StopRules",
    "GAParameters",
    "Run",
    "check_noise",
    "check_seed",
    "detect",
    "model_name",
    "random_cracks",
    "stop_reason",
]

STRATEGIES = ("ga-hnn", "ga-xfem", "ga-xfem-modified", "ga-trefftz")
MAX_DRAWS = 10_000
#: Relative improvement of the best fitness below which the search counts as stalled
#: (``GAParameters.restart``).
RESTART_TOL = 0.01
#: A fresh start draws this many times ``N_I`` random cracks and keeps the best ``N_I``.
SCREEN = 10
#: Target-free, a search ends after this many fresh starts in a row stalled above the best
#: fitness so far (``StopRules.stagnation`` with ``GAParameters.restart``).
FUTILE_STARTS = 3
#: The most least-squares refinements one polish chains (``GAParameters.polish``).
POLISH_ROUNDS = 4
#: The GA-Trefftz defaults beyond Tab. 1 (``GAParameters.defaults``).
TREFFTZ_SEARCH = {"restart": 10, "polish": True}
#: ``GAParameters`` fields added after the paper's runs were stored (``GAParameters.record``).
_LATER = ("restart", "polish")
#: The largest noise level ``m`` accepted (eq. (19); 1 is 100 %).
MAX_NOISE = 1.0


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an ``int``; ``ValueError`` naming ``name`` unless a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {seed!r}")
    return int(seed)


def check_noise(noise, name: str = "noise") -> float:
    """``noise`` as a ``float``; ``ValueError`` naming ``name`` unless in ``[0, MAX_NOISE]``."""
    if (isinstance(noise, bool) or not isinstance(noise, int | float | np.integer | np.floating)
            or not 0.0 <= noise <= MAX_NOISE):
        raise ValueError(f"{name} must be a noise level m in [0, {MAX_NOISE:g}] (eq. (19), "
                         f"0.05 is 5 %), got {noise!r}")
    return float(noise)


def _integer(name: str, value, minimum: int, optional: bool = False) -> None:
    if optional and value is None:
        return
    if (isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating)
            or not math.isfinite(value) or int(value) != value or value < minimum):
        what = "a positive" if minimum == 1 else "a non-negative"
        raise ValueError(f"GAParameters.{name} must be {what} integer{' (or None)' if optional else ''}, "
                         f"got {value!r}")


def model_name(strategy: str) -> str:
    """The forward model a strategy uses by default: ``hnn``, ``xfem`` or ``trefftz``."""
    _check_strategy(strategy)
    return {"ga-hnn": "hnn", "ga-trefftz": "trefftz"}.get(strategy, "xfem")


def _check_strategy(strategy: str) -> None:
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")


@dataclass(frozen=True)
class GAParameters:
    """Genetic search parameters (Tab. 1; lengths relative to the plate half side L).

    Parameters
    ----------
    n_initial, period : ``N_I`` (9) and the refill period ``T`` (5).
    n_delta, offspring_ratio : ``N_Delta = N_R - N_O`` (1) and ``N_O/N_P`` (1).
    p_mutation, delta : ``P_M`` (0.5) and ``delta_M / L`` (0.1), eq. (17).
    f_switch, n_survivors, n_duplicates : ``F_s`` (0.007; ``None``: never switch to the
        short range), ``N_S`` (3), ``N_D`` (2).
    delta_short : short-range mutation magnitude / L (0.1, see the module notes).
    epochs, epochs_short : model epochs (at least 1), fresh (``None``: the model's default)
        and with transfer learning (50).
    f_target : ``F_t`` of eq. (15), ``None`` for none.
    radius : termination radius / target half length (0.1), ``None`` for none.
    max_generations : the last generation (300; generation 0 is the initial population).
    data : ``"strains"`` or ``"displacements"``, what eq. (13) compares.
    long_only : stop where the short range would begin (stop reason ``switch``), for the
        long-range epoch study of Fig. 5.
    restart : beyond the paper: after ``restart`` generations that lowered the best fitness
        by less than :data:`RESTART_TOL` (relative) in all, the search starts again (polished
        first, with ``polish``), the best crack so far kept aside (it is the result unless a
        later one beats it); the fresh start is the best ``N_I`` of ``SCREEN x N_I`` random
        cracks. ``None``: never.
    polish : beyond the paper (needs ``restart``): at a fresh start, and once when the search
        stalls before it restarts, the best crack is refined by least squares
        (:func:`holocrack.refine.refine`, strains) and takes the place of the worst when it
        is better.
    """

    n_initial: int = 9
    period: int = 5
    n_delta: int = 1
    offspring_ratio: float = 1.0
    p_mutation: float = 0.5
    delta: float = 0.1
    f_switch: float = 0.007
    n_survivors: int = 3
    n_duplicates: int = 2
    delta_short: float = 0.1
    epochs: int | None = None
    epochs_short: int | None = 50
    f_target: float | None = None
    radius: float | None = 0.1
    max_generations: int = 300
    data: str = "strains"
    long_only: bool = False
    restart: int | None = None
    polish: bool | None = None

    def __post_init__(self) -> None:
        for name in ("n_initial", "period", "n_survivors", "n_duplicates"):
            _integer(name, getattr(self, name), 1)
        for name in ("n_delta", "max_generations"):
            _integer(name, getattr(self, name), 0)
        for name in ("epochs", "epochs_short", "restart"):
            _integer(name, getattr(self, name), 1, optional=True)
        if self.polish is not None and not isinstance(self.polish, bool):
            raise ValueError(f"GAParameters.polish must be True, False or None, got {self.polish!r}")
        if self.polish and self.restart is None:
            raise ValueError("GAParameters.polish acts when the search stalls, which "
                             "GAParameters.restart defines: give restart too")
        for name in ("offspring_ratio", "delta", "delta_short", "p_mutation",
                     "f_switch", "f_target", "radius"):
            v = getattr(self, name)
            optional = name in ("f_switch", "f_target", "radius")
            if optional and v is None:
                continue
            if (isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating)
                    or not math.isfinite(v) or v < 0 or (v == 0 and name != "p_mutation")):
                what = "in [0, 1]" if name == "p_mutation" else "a positive number"
                raise ValueError(f"GAParameters.{name} must be {what}"
                                 f"{' (or None)' if optional else ''}, got {v!r}")
        if self.p_mutation > 1.0:
            raise ValueError(f"GAParameters.p_mutation must be in [0, 1], got {self.p_mutation!r}")
        if self.data not in ("strains", "displacements"):
            raise ValueError(
                f"GAParameters.data must be 'strains' or 'displacements', got {self.data!r}"
            )
        bottom = self.n_initial - (self.period + 1) * self.n_delta
        parents, children = self.split(bottom)
        if parents < 2 or children < 1:
            raise ValueError(
                f"GAParameters: n_initial={self.n_initial}, period={self.period}, "
                f"n_delta={self.n_delta}, offspring_ratio={self.offspring_ratio} leave "
                f"{parents} parents and {children} offspring at the bottom of the sawtooth; "
                f"crossover needs at least 2 and 1"
            )

    @classmethod
    def defaults(cls, strategy: str) -> GAParameters:
        """Tab. 1 for the paper's strategies; for ``ga-trefftz`` Tab. 1 with
        :data:`TREFFTZ_SEARCH` (the exact model rewards restarts and least squares)."""
        _check_strategy(strategy)
        return cls(**TREFFTZ_SEARCH) if strategy == "ga-trefftz" else cls()

    def record(self) -> dict:
        """The parameters as a dict for keys and records; ``restart`` and ``polish`` only when
        set, so the records of the paper's runs (made before they existed) keep theirs."""
        d = asdict(self)
        return {k: v for k, v in d.items() if k not in _LATER or v is not None}

    def split(self, n_next: int) -> tuple[int, int]:
        """``(N_P, N_O)`` for ``n_next = N - N_Delta`` survivors: ``N_P = ceil(n'/(1+r))``."""
        parents = math.ceil(n_next / (1.0 + self.offspring_ratio) - 1e-9)
        return parents, n_next - parents

    def refills(self, generation: int) -> bool:
        """True for the generations that refill the population to ``N_I`` (``1 + kT``)."""
        return generation > 1 and (generation - 1) % self.period == 0


def random_cracks(n: int, search: SearchSpace, rng: np.random.Generator) -> list[Crack]:
    """``n`` cracks with both tips uniform in the search box, redrawn below ``min_length``.

    Raises ``ValueError`` when ``MAX_DRAWS`` draws give no admissible crack (a box that
    barely holds ``min_length``).
    """
    out: list[Crack] = []
    lo = np.array([search.x_min, search.y_min, search.x_min, search.y_min])
    hi = np.array([search.x_max, search.y_max, search.x_max, search.y_max])
    misses = 0
    while len(out) < n:
        g = rng.uniform(lo, hi)
        if math.hypot(g[0] - g[2], g[1] - g[3]) >= search.min_length:
            out.append(Crack.from_array(g))
            misses = 0
        else:
            misses += 1
            if misses >= MAX_DRAWS:
                raise ValueError(
                    f"search space {search}: {MAX_DRAWS} random cracks in a row were shorter "
                    f"than min_length = {search.min_length}; the box barely holds such a crack "
                    f"(lower min_length or widen the box)"
                )
    return out


def _admissible(g: np.ndarray, search: SearchSpace) -> bool:
    return bool(
        search.x_min <= g[0] <= search.x_max
        and search.x_min <= g[2] <= search.x_max
        and search.y_min <= g[1] <= search.y_max
        and search.y_min <= g[3] <= search.y_max
        and math.hypot(g[0] - g[2], g[1] - g[3]) >= search.min_length
    )


def _mutate(
    g: np.ndarray, delta: float, search: SearchSpace, rng: np.random.Generator
) -> np.ndarray:
    """Eq. (17) with independent deltas per tip coordinate, redrawn until admissible."""
    for _ in range(MAX_DRAWS):
        m = g + rng.uniform(-delta, delta, size=4)
        if _admissible(m, search):
            return m
    raise RuntimeError(f"no admissible mutation of {g} with delta {delta} in {MAX_DRAWS} draws")


def _crossover(
    parents: list[np.ndarray], search: SearchSpace, rng: np.random.Generator
) -> np.ndarray:
    """Eq. (16) of a random distinct parent pair, redrawn until long enough."""
    for _ in range(MAX_DRAWS):
        i, j = rng.choice(len(parents), size=2, replace=False)
        beta = rng.uniform()
        child = beta * parents[i] + (1.0 - beta) * parents[j]
        if _admissible(child, search):
            return child
    raise RuntimeError(f"no admissible crossover child in {MAX_DRAWS} draws")


@dataclass
class _Member:
    genes: tuple[float, float, float, float]
    fitness: float
    state: Any
    born: int
    origin: str

    @property
    def key(self) -> float:
        return self.fitness if math.isfinite(self.fitness) else math.inf


class _Evaluator:
    """Evaluates cracks through the model, never the same genes twice."""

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
    ) -> list[_Member]:
        keys = [tuple(float(v) for v in g) for g in genes]
        new: dict[tuple, Any] = {}
        for k, key in enumerate(keys):
            if key not in self.cache and key not in new:
                new[key] = None if warm is None else warm[k]
        if new:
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
        return [
            _Member(key, self.cache[key][0], self.cache[key][1], self.cache[key][2], origin)
            for key, origin in zip(keys, origins, strict=True)
        ]


def _sorted(members: list[_Member]) -> list[_Member]:
    return sorted(members, key=lambda m: m.key)


def _within(member: _Member, target: Crack, r: float) -> bool:
    p, m = complex(*member.genes[:2]), complex(*member.genes[2:])
    t1, t2 = target.tip_plus, target.tip_minus
    return (abs(p - t1) <= r and abs(m - t2) <= r) or (abs(p - t2) <= r and abs(m - t1) <= r)


def _measured(measurements, problem: Problem, data: str) -> np.ndarray:
    if measurements is None:
        measurements = problem.sensors
    if isinstance(measurements, Sensors):
        measurements = measurements.strains if data == "strains" else measurements.displacements
        if measurements is None:
            raise ValueError(f"the sensors carry no measured {data}")
    values = np.asarray(measurements, dtype=float)
    width = 3 if data == "strains" else 2
    if values.shape != (problem.sensors.n, width):
        raise ValueError(
            f"measured {data} must have shape ({problem.sensors.n}, {width}) for the problem's "
            f"sensors, got {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        i, j = np.argwhere(~np.isfinite(values))[0]
        raise ValueError(f"measured {data} are not finite at sensor {i}, column {j}: {values[i, j]}")
    if not np.any(values):
        raise ValueError(f"measured {data} are all zero: the fitness (eq. (13)) is undefined")
    return values


def _check_searchable(problem: Problem, par: GAParameters, two_stage: bool,
                      target: Crack | None) -> None:
    """Refuse, before any evaluation, a search that cannot find or tell apart any crack."""
    plate, search = problem.plate, problem.search
    if plate.traction == 0:
        raise ValueError("Plate.traction is 0: an unloaded plate has zero strain for every crack, "
                         "so the fitness is 1 for all of them and the search cannot tell them apart")
    sides = {"x": search.x_max - search.x_min, "y": search.y_max - search.y_min}
    deltas = {"delta": par.delta, **({"delta_short": par.delta_short} if two_stage else {})}
    for axis, side in sides.items():
        for name, d in deltas.items():
            if side < d * plate.L:
                raise ValueError(
                    f"search space {search}: its {axis} side {side:g} is narrower than the "
                    f"mutation step GAParameters.{name} x L = {d * plate.L:g}; admissible mutations "
                    f"would be too rare (widen the box or lower {name})"
                )
    if target is not None and par.radius is not None and not search.admits(target):
        raise ValueError(
            f"target {target} is outside the search space {search} or shorter than its "
            f"min_length: no admissible crack can meet the radius stop (GAParameters.radius); "
            f"search with radius=None, or widen the search space"
        )


@dataclass(frozen=True)
class StopRules:
    """Stops that need no target (beyond the paper: a user's data has no target crack).

    :data:`PAPER_STOPS` turns both off: the paper's benchmarks stop on the termination
    radius (or their fixed generations) as before.

    Parameters
    ----------
    stagnation : stop when the best fitness has improved by less than the relative
        ``rel_tol`` over the last ``stagnation`` generations (``None``: off); with
        ``GAParameters.restart``, when a fresh start stalls at the best fitness so far
        (within ``rel_tol``: the same minimum found twice) or ``FUTILE_STARTS`` starts in a
        row stall higher, in other basins.
    rel_tol : that relative improvement (0.01).
    noise : the noise level ``m`` of the data, when known (eq. (19)): stop when the best
        fitness falls below the level the noise allows, ``F_t = m^2 (1 + 2 sqrt(2 / nu))``
        with ``nu = 3 n_s - 4`` (the fitness of the true crack against data with this noise
        is about ``m^2`` times a chi-square of ``nu`` degrees over ``nu``: ``F_t`` is its
        mean plus two standard deviations); also the noise the refinement's uncertainty
        uses.
    """

    stagnation: int | None = 20
    rel_tol: float = 0.01
    noise: float | None = None

    def __post_init__(self) -> None:
        _integer("StopRules.stagnation", self.stagnation, 1, optional=True)
        if not (isinstance(self.rel_tol, int | float) and 0 < self.rel_tol < 1):
            raise ValueError(f"StopRules.rel_tol must be in (0, 1), got {self.rel_tol!r}")
        if self.noise is not None:
            check_noise(self.noise, "StopRules.noise")

    def threshold(self, n_components: int) -> float | None:
        """``F_t`` for ``n_components`` measured values, ``None`` without a noise level."""
        if not self.noise:
            return None
        nu = max(n_components - 4, 1)
        return self.noise**2 * (1.0 + 2.0 * math.sqrt(2.0 / nu))


PAPER_STOPS = StopRules(stagnation=None)


def stop_reason(history: Sequence[float], rules: StopRules, n_components: int) -> str | None:
    """``"noise"`` or ``"stagnation"`` when ``rules`` stop a run whose best fitness per
    generation is ``history`` (generation 0 first), else ``None``."""
    best = history[-1]
    f_t = rules.threshold(n_components)
    if f_t is not None and best < f_t:
        return "noise"
    if rules.stagnation is not None and _stagnant(history, rules.stagnation, rules.rel_tol):
        return "stagnation"
    return None


def _stagnant(history: Sequence[float], k: int, rel_tol: float) -> bool:
    """True when the last of ``history`` is less than ``rel_tol`` (relative) below the
    finite value ``k`` entries before it."""
    if len(history) <= k:
        return False
    old = history[-1 - k]
    return math.isfinite(old) and old - history[-1] <= rel_tol * old


class _Search:
    """One genetic search: its population, its steps and its records (module notes)."""

    def __init__(self, strategy, problem, par, evaluate, rng, transfer, target, rules,
                 callback, clocks):  # fmt: skip
        self.strategy, self.problem, self.par, self.evaluate, self.rng = (
            strategy, problem, par, evaluate, rng)
        self.two_stage, self.transfer = strategy != "ga-xfem", transfer
        self.target, self.rules, self.callback, self.clocks = target, rules, callback, clocks
        self.radius = None if target is None or par.radius is None else par.radius * target.a
        self.phase, self.generation, self.switch, self.hit = "long", 0, None, None
        self.restarts, self.kept, self.futile = 0, None, 0  # restarts, best kept aside
        self.segment = 0  # index in gen_rows of the generation the current start began
        self.mark, self.polished, self.resume = 0, False, "long"  # stall window, polish
        self.gen_rows: list[dict] = []
        self.pop_rows: list[dict] = []

    def start(self, init_rng: np.random.Generator) -> None:
        """Generation 0: the initial population."""
        par = self.par
        initial = [c.as_array() for c in random_cracks(par.n_initial, self.problem.search,
                                                       init_rng)]  # fmt: skip
        self.pop = _sorted(self.evaluate(initial, ["initial"] * len(initial), 0,
                                         epochs=par.epochs))  # fmt: skip
        self.record(0)

    def record(self, before: int) -> None:
        """The population and the generation's row; the callback sees the row."""
        g, phase, pop, ev = self.generation, self.phase, self.pop, self.evaluate
        for rank, m in enumerate(pop):
            self.pop_rows.append(
                {"generation": g, "phase": phase, "rank": rank,
                 **dict(zip(GENES, m.genes, strict=True)), "fitness": m.fitness, "born": m.born,
                 "origin": m.origin}
            )  # fmt: skip
        c0, t0 = self.clocks
        row = {
            "generation": g, "phase": phase, "size": len(pop), "best_fitness": pop[0].fitness,
            "evaluations": ev.evaluations - before, "total_evaluations": ev.evaluations,
            "cpu_seconds": time.process_time() - c0, "wall_seconds": time.perf_counter() - t0,
        }  # fmt: skip
        self.gen_rows.append(row)
        if self.callback is not None:
            self.callback(row)

    def stop_test(self) -> str | None:
        """Why the search ends after this generation (``None``: it goes on); may switch to
        the short range."""
        par, pop = self.par, self.pop
        self.hit = next((m for m in pop if self.radius is not None
                         and _within(m, self.target, self.radius)), None)  # fmt: skip
        if self.hit is not None:
            return "radius"
        if par.f_target is not None and pop[0].key < par.f_target:
            return "fitness"
        history = [row["best_fitness"] for row in self.gen_rows[self.segment:]]
        # with restarts, stagnation is a fresh start that ends no better (below)
        rules = self.rules if par.restart is None else replace(self.rules, stagnation=None)
        reason = stop_reason(history, rules, self.evaluate.measured.size)
        if reason is not None:
            return reason
        if self.generation >= par.max_generations:
            return "max_generations"
        if self.stalled():
            if par.polish and not self.polished:
                self.resume, self.phase = self.phase, "polish"
                return None
            if self.rules.stagnation is not None and self.futile_start():
                return "stagnation"
            self.restart()
            return None
        n_good = 0 if par.f_switch is None else sum(m.key < par.f_switch for m in pop)
        if self.phase == "long" and self.two_stage and n_good >= par.n_survivors:
            if par.long_only:
                return "switch"
            self.phase, self.switch = "short", self.switch or self.generation + 1
        return None

    def stalled(self) -> bool:
        """True when the last ``restart`` generations (since the last polish or fresh start)
        lowered the best fitness by less than :data:`RESTART_TOL`."""
        if self.par.restart is None:
            return False
        best = [r["best_fitness"] for r in self.gen_rows[self.mark:]]
        return _stagnant(best, self.par.restart, RESTART_TOL)

    def futile_start(self) -> bool:
        """Whether a stalled search should end rather than start again (target-free stops):
        this start stalled at the best fitness so far (within ``rel_tol``: the same minimum
        found twice), or :data:`FUTILE_STARTS` starts in a row stalled higher."""
        if self.kept is None:
            return False
        best, kept, tol = self.pop[0].key, self.kept.key, self.rules.rel_tol
        if abs(best - kept) <= tol * kept:
            return True
        self.futile = 0 if best < kept else self.futile + 1
        return self.futile >= FUTILE_STARTS

    def restart(self) -> None:
        """Keep the best crack aside and start again in the long range with a fresh random
        population, drawn and evaluated in the next generation (:meth:`run`)."""
        self.kept = self.best()
        self.phase, self.restarts = "restart", self.restarts + 1

    def best(self) -> _Member:
        """The best crack of the run: the population's, or one kept aside at a restart."""
        if self.kept is not None and self.kept.key < self.pop[0].key:
            return self.kept
        return self.pop[0]

    def polish(self) -> None:
        """The best crack refined by least squares (:func:`holocrack.refine.refine`) takes
        the place of the worst, when it is better than the best; the phase it interrupted goes
        on in the same generation."""
        from .refine import refine

        crack, fit = Crack.from_array(self.pop[0].genes), self.pop[0].key
        for _ in range(POLISH_ROUNDS):  # each round refreezes the model's degree at its start
            ref = refine(self.problem, self.evaluate.measured, crack, self.evaluate.model)
            self.evaluate.evaluations += ref.extra["evaluations"]
            if not ref.fitness < fit * (1.0 - RESTART_TOL):
                break
            crack, fit = ref.crack, ref.fitness
        new = self.evaluate([crack.as_array()], ["refined"], self.generation)
        self.pop = _sorted(self.pop[:-1] + new) if new[0].key < self.pop[0].key else self.pop
        self.phase, self.polished, self.mark = self.resume, True, len(self.gen_rows)

    def fresh_start(self) -> None:
        """The generation after a restart: the best ``N_I`` of ``SCREEN x N_I`` random cracks
        (polished with ``polish``), the long range again."""
        par = self.par
        genes = [c.as_array() for c in random_cracks(par.n_initial * SCREEN, self.problem.search,
                                                     self.rng)]  # fmt: skip
        self.pop = _sorted(self.evaluate(genes, ["restart"] * len(genes), self.generation,
                                         epochs=par.epochs))[: par.n_initial]  # fmt: skip
        self.segment = len(self.gen_rows)
        self.resume = "long"
        if par.polish:
            self.polish()
        else:
            self.phase, self.mark = "long", self.segment

    def long_range(self) -> None:
        """Elitism, crossover, mutation and (every ``T`` generations) refill (Fig. 2)."""
        par, rng, search, L = self.par, self.rng, self.problem.search, self.problem.plate.L
        n_parents, n_children = par.split(len(self.pop) - par.n_delta)
        parents = self.pop[:n_parents]
        pg = [np.array(m.genes) for m in parents]
        children = []
        for _ in range(n_children):
            child = _crossover(pg, search, rng)
            if rng.uniform() < par.p_mutation:
                child = _mutate(child, par.delta * L, search, rng)
            children.append(child)
        origins = ["offspring"] * n_children
        if par.refills(self.generation):
            fresh = random_cracks(par.n_initial - n_parents - n_children, search, rng)
            children += [c.as_array() for c in fresh]
            origins += ["refill"] * len(fresh)
        self.pop = _sorted(parents + self.evaluate(children, origins, self.generation,
                                                   epochs=par.epochs))  # fmt: skip

    def short_range(self) -> None:
        """``N_D`` mutated duplicates of each of the ``N_S`` best, with transfer (Fig. 3)."""
        par, step = self.par, self.par.delta_short * self.problem.plate.L
        inputs = self.pop[: par.n_survivors]
        mutants, warm = [], []
        for m in inputs:
            for _ in range(par.n_duplicates):
                mutants.append(_mutate(np.array(m.genes), step, self.problem.search, self.rng))
                warm.append(m.state)
        evaluated = self.evaluate(
            mutants, ["mutant"] * len(mutants), self.generation,
            warm=warm if self.transfer else None,
            epochs=par.epochs_short if self.transfer else par.epochs,
        )
        self.pop = _sorted(inputs + evaluated)

    def run(self) -> str:
        """Generations until the stop test ends the search; returns the stop reason."""
        while (stop := self.stop_test()) is None:
            self.generation += 1
            before = self.evaluate.evaluations
            if self.phase == "polish":
                self.polish()
            step = {"long": self.long_range, "short": self.short_range,
                    "restart": self.fresh_start}[self.phase]  # fmt: skip
            step()
            self.record(before)
        return stop


def _refined(problem: Problem, measured: np.ndarray, best: Crack, model: Model,
             noise: float | None, target: Crack | None) -> dict:
    """The :func:`holocrack.refine.refine` of the search's best crack, as a record."""
    from .refine import refine

    c0 = time.process_time()
    if not isinstance(model, TrefftzModel):
        model = TrefftzModel(problem)
    ref = refine(problem, measured, best, model, noise=noise)
    return {
        **dict(zip(GENES, ref.crack.as_array().tolist(), strict=True)),
        "fitness": ref.fitness, "iterations": ref.iterations, "status": ref.status,
        "uncertainty": ref.uncertainty.to_dict(),
        "detection_error": None if target is None else detection_error(ref.crack, target),
        "cpu_seconds": time.process_time() - c0,
    }  # fmt: skip


def detect(
    measurements: np.ndarray | Sensors | None,
    problem: Problem,
    strategy: str = "ga-hnn",
    seed: int = 0,
    *,
    model: Model | None = None,
    model_options: dict | None = None,
    target: Crack | None = None,
    noise: float = 0.0,
    parameters: GAParameters | None = None,
    stops: StopRules | None = None,
    refine: bool | None = None,
    callback: Callable[[dict], None] | None = None,
    **overrides,
) -> Run:
    """Detect the crack whose model response best matches ``measurements``.

    Thread counts are left as they are; the paper's single-CPU timings need
    ``torch.set_num_threads(1)`` and ``OMP_NUM_THREADS=1`` before numpy is imported
    (an idle OpenBLAS pool inflates the XFEM's ``time.process_time`` about threefold);
    :mod:`holocrack.study` workers do both, the CLI sets torch's.

    Parameters
    ----------
    measurements : measured strains (n_s, 3) (or displacements (n_s, 2) with
        ``data="displacements"``) at ``problem.sensors``; a :class:`Sensors` or ``None``
        (the problem's sensors) also work.
    problem : plate, sensor positions and search space.
    strategy : one of :data:`STRATEGIES` (module notes).
    seed : fixes everything random (module notes).
    model : the forward model; by default
        ``make_model(model_name(strategy), problem, **model_options)``.
    target : the true crack, when known: the radius termination and E.
    noise : level ``m`` of eq. (19) added to the measurements (0.05 is 5 %).
    parameters, overrides : :class:`GAParameters` (default Tab. 1), with
        keyword overrides, e.g. ``max_generations=50``.
    stops : the stops that need no target (:class:`StopRules`); by default
        :data:`PAPER_STOPS` with a target (the paper's benchmarks are unchanged) and
        ``StopRules(noise=noise or None)`` without one.
    refine : refine the best crack by least squares and give its uncertainty
        (:mod:`holocrack.refine`, with the Trefftz model unless the search's model is one;
        strains only); by default on for ``ga-trefftz`` and off for the paper's strategies.
        The record is ``outcome["refined"]``; the search's own fields are unchanged.
    callback : called with each generation's record (a dict) as it completes.
    """
    _check_strategy(strategy)
    seed, noise = check_seed(seed), check_noise(noise)
    try:
        par = replace(parameters or GAParameters.defaults(strategy), **overrides)
    except TypeError as e:
        raise ValueError(f"detect: unknown GA parameter ({e}); known: "
                         f"{', '.join(GAParameters.__dataclass_fields__)}") from None
    if par.polish and par.data != "strains":
        raise ValueError("detect: GAParameters.polish refines on strains; use polish=False "
                         "with data='displacements'")
    _check_searchable(problem, par, strategy != "ga-xfem", target)
    if stops is None:
        stops = PAPER_STOPS if target is not None else StopRules(noise=noise or None)
    refine = strategy == "ga-trefftz" if refine is None else bool(refine)
    if refine and par.data != "strains":
        raise ValueError("detect: the refinement fits strains; use refine=False with "
                         "data='displacements'")
    c0, t0 = time.process_time(), time.perf_counter()
    init_rng, rng, noise_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    measured = _measured(measurements, problem, par.data)
    if noise:
        measured = add_noise(measured, noise, noise_rng)
    if model is None:
        model = make_model(model_name(strategy), problem, **(model_options or {}))
    if par.polish and not isinstance(model, TrefftzModel):
        raise ValueError(f"detect: GAParameters.polish refines by least squares through the "
                         f"search's model, which needs the Trefftz model, not "
                         f"{type(model).__name__}; use polish=False or ga-trefftz")
    transfer = strategy == "ga-hnn" and bool(getattr(model, "supports_transfer", False))
    evaluate = _Evaluator(model, measured, par.data, rng)
    ga = _Search(strategy, problem, par, evaluate, rng, transfer, target, stops, callback,
                 (c0, t0))  # fmt: skip
    ga.start(init_rng)
    stop = ga.run()
    best = ga.best()
    if not math.isfinite(best.fitness):
        raise RuntimeError(
            f"no crack of {evaluate.evaluations} evaluated in {ga.generation} generations has a "
            f"finite fitness (the model failed on every one): no detection to report"
        )
    outcome = {
        "strategy": strategy,
        "seed": int(seed),
        "noise": float(noise),
        **dict(zip(GENES, best.genes, strict=True)),
        "best_fitness": best.fitness,
        "converged": stop != "max_generations",
        "stop": stop,
        "generations": ga.generation,
        "evaluations": evaluate.evaluations,
        "unconverged_evaluations": evaluate.unconverged,
        "cpu_seconds": time.process_time() - c0,
        "wall_seconds": time.perf_counter() - t0,
        "switch_generation": ga.switch,
        **({"restarts": ga.restarts} if par.restart is not None else {}),
        "detection_error": None if target is None else detection_error(
            Crack.from_array(best.genes), target
        ),
        "target": None if target is None else target.as_array().tolist(),
        "hit": None if ga.hit is None else list(ga.hit.genes),
        "parameters": par.record(),
    }
    if stops != PAPER_STOPS:
        outcome["stops"] = asdict(stops)
    if refine:
        known = stops.noise if stops.noise is not None else (noise or None)
        outcome["refined"] = _refined(problem, measured, Crack.from_array(best.genes), model,
                                      known, target)  # fmt: skip
    return Run(outcome, pd.DataFrame(ga.gen_rows), pd.DataFrame(ga.pop_rows))
