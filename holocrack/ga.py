"""The genetic algorithm's parameters (Tab. 1) and operators (eqs. (16), (17)).

The genes of a crack are its tips ``p = {z+, z-}`` (eq. (12)) as ``(x+, y+, x-, y-)``, both
inside the convex search space ``P``, the crack at least ``P.min_length`` long. Inadmissible
cracks are redrawn, never dropped or clamped; every redraw loop is bounded by
:data:`MAX_DRAWS` and says so when it hits the bound.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .checks import check_integer
from .problem import Crack, SearchSpace

__all__ = ["MAX_DRAWS", "GAParameters", "admissible", "crossover", "mutate", "random_cracks"]

#: The most draws of one random crack, mutation or crossover child before giving up.
MAX_DRAWS = 10_000
#: ``GAParameters`` fields added after the paper's runs were stored (``GAParameters.record``).
_LATER = ("restart", "polish")
_OPTIONAL = ("f_switch", "f_target", "radius")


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
    delta_short : short-range mutation magnitude / L (0.1, the book's differences page).
    epochs, epochs_short : model epochs (at least 1), fresh (``None``: the model's default)
        and with transfer learning (50).
    f_target : ``F_t`` of eq. (15), ``None`` for none.
    radius : termination radius / target half length (0.1), ``None`` for none.
    max_generations : the last generation (300; generation 0 is the initial population).
    data : ``"strains"`` or ``"displacements"``, what eq. (13) compares.
    long_only : stop where the short range would begin (stop reason ``switch``), for the
        long-range epoch study of Fig. 5.
    restart : beyond the paper: after ``restart`` generations that lowered the best fitness
        by less than ``holocrack.search.RESTART_TOL`` (relative) in all, the search starts
        again (polished first, with ``polish``), the best crack so far kept aside; the fresh
        start is the best ``N_I`` of ``SCREEN x N_I`` random cracks. ``None``: never.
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
        self._check_integers()
        self._check_reals()
        if self.polish is not None and not isinstance(self.polish, bool):
            raise ValueError(f"GAParameters.polish must be True, False or None, got {self.polish!r}")
        if self.polish and self.restart is None:
            raise ValueError("GAParameters.polish acts when the search stalls, which "
                             "GAParameters.restart defines: give restart too")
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

    def _check_integers(self) -> None:
        for name in ("n_initial", "period", "n_survivors", "n_duplicates"):
            check_integer(f"GAParameters.{name}", getattr(self, name), 1)
        for name in ("n_delta", "max_generations"):
            check_integer(f"GAParameters.{name}", getattr(self, name), 0)
        for name in ("epochs", "epochs_short", "restart"):
            check_integer(f"GAParameters.{name}", getattr(self, name), 1, optional=True)

    def _check_reals(self) -> None:
        for name in ("offspring_ratio", "delta", "delta_short", "p_mutation", *_OPTIONAL):
            v = getattr(self, name)
            optional = name in _OPTIONAL
            if optional and v is None:
                continue
            if (isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating)
                    or not math.isfinite(v) or v < 0 or (v == 0 and name != "p_mutation")):
                what = "in [0, 1]" if name == "p_mutation" else "a positive number"
                raise ValueError(f"GAParameters.{name} must be {what}"
                                 f"{' (or None)' if optional else ''}, got {v!r}")
        if self.p_mutation > 1.0:
            raise ValueError(f"GAParameters.p_mutation must be in [0, 1], got {self.p_mutation!r}")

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


def admissible(g: np.ndarray, search: SearchSpace) -> bool:
    """Both tips of the genes ``g`` (4,) in the box, the crack at least ``min_length`` long."""
    return bool(
        search.x_min <= g[0] <= search.x_max
        and search.x_min <= g[2] <= search.x_max
        and search.y_min <= g[1] <= search.y_max
        and search.y_min <= g[3] <= search.y_max
        and math.hypot(g[0] - g[2], g[1] - g[3]) >= search.min_length
    )


def mutate(g: np.ndarray, delta: float, search: SearchSpace, rng: np.random.Generator) -> np.ndarray:
    """Eq. (17) with independent deltas ``U[-delta, delta]`` per tip coordinate, redrawn until
    admissible (at most :data:`MAX_DRAWS` draws)."""
    for _ in range(MAX_DRAWS):
        m = g + rng.uniform(-delta, delta, size=4)
        if admissible(m, search):
            return m
    raise RuntimeError(f"no admissible mutation of {g} with delta {delta} in {MAX_DRAWS} draws")


def crossover(parents: list[np.ndarray], search: SearchSpace, rng: np.random.Generator) -> np.ndarray:
    """Eq. (16) of a random distinct parent pair, redrawn until long enough (at most
    :data:`MAX_DRAWS` draws)."""
    for _ in range(MAX_DRAWS):
        i, j = rng.choice(len(parents), size=2, replace=False)
        beta = rng.uniform()
        child = beta * parents[i] + (1.0 - beta) * parents[j]
        if admissible(child, search):
            return child
    raise RuntimeError(f"no admissible crossover child in {MAX_DRAWS} draws")
