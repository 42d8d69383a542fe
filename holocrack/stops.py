"""Stops that need no target (beyond the paper: a user's data has no target crack)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .checks import check_integer, check_noise

__all__ = ["FUTILE_STARTS", "PAPER_STOPS", "StopRules", "stagnant", "stop_reason"]

#: Target-free, a search with restarts ends after this many fresh starts in a row stalled
#: above the best fitness so far (``StopRules.stagnation`` with ``GAParameters.restart``).
FUTILE_STARTS = 3


@dataclass(frozen=True)
class StopRules:
    """Stops that need no target.

    :data:`PAPER_STOPS` turns both off: the paper's benchmarks stop on the termination
    radius (or their fixed generations) as before.

    Parameters
    ----------
    stagnation : stop when the best fitness has improved by less than the relative
        ``rel_tol`` over the last ``stagnation`` generations (``None``: off); with
        ``GAParameters.restart``, when a fresh start stalls at the best fitness so far
        (within ``rel_tol``: the same minimum found twice) or :data:`FUTILE_STARTS` starts
        in a row stall higher, in other basins.
    rel_tol : that relative improvement (0.01).
    noise : the noise level ``m`` of the data, when known (eq. (19)): stop when the best
        fitness falls below the level the noise allows, ``F_t = m^2 (1 + 2 sqrt(2 / nu))``
        with ``nu = 3 n_s - 4`` (the fitness of the true crack against data with this noise
        is about ``m^2`` times a chi-square of ``nu`` degrees over ``nu``: ``F_t`` is its
        mean plus two standard deviations); also the noise the refinement's uncertainty
        uses. The noise stop waits for ``min_generations``, and with
        ``GAParameters.restart`` for a second start that finds the same crack
        (:class:`holocrack.search.Search`): the first crack below the floor is not
        necessarily the only one, nor the best.
    min_generations : the noise stop ends no search before this generation (20).
    """

    stagnation: int | None = 20
    rel_tol: float = 0.01
    noise: float | None = None
    min_generations: int = 20

    def __post_init__(self) -> None:
        check_integer("StopRules.stagnation", self.stagnation, 1, optional=True)
        check_integer("StopRules.min_generations", self.min_generations, 0)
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
    if rules.stagnation is not None and stagnant(history, rules.stagnation, rules.rel_tol):
        return "stagnation"
    return None


def stagnant(history: Sequence[float], k: int, rel_tol: float) -> bool:
    """True when the last of ``history`` is less than ``rel_tol`` (relative) below the
    finite value ``k`` entries before it."""
    if len(history) <= k:
        return False
    old = history[-1 - k]
    return math.isfinite(old) and old - history[-1] <= rel_tol * old
