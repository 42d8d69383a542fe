"""The study definitions: which :class:`~holocrack.spec.RunSpec` each figure needs.

The strategies a figure compares are module constants (:data:`EFFICIENCY_STRATEGIES`,
:data:`NOISE_STRATEGIES`) and a keyword of the spec functions, so a new strategy joins a
study by one entry.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..cases import case_paths
from ..spec import RunSpec
from ..strategies import strategy as resolve

__all__ = [
    "EFFICIENCY_STRATEGIES",
    "NOISE_STRATEGIES",
    "case_specs",
    "efficiency_specs",
    "epoch_specs",
    "model_options",
    "noise_specs",
    "single_spec",
    "user_specs",
]

#: The strategies of Figs. 8 and 9 (CPU time and generations), in the legend's order.
EFFICIENCY_STRATEGIES: tuple[str, ...] = ("ga-hnn", "ga-xfem", "ga-xfem-modified")
#: The strategies of Fig. 10 (noise sensitivity).
NOISE_STRATEGIES: tuple[str, ...] = ("ga-hnn", "ga-xfem")


def single_spec(
    strategy: str, experiment: int, seed: int, model: dict, ga: dict, noise: float = 0.0
) -> RunSpec:
    """One run: ``strategy`` on ``experiment`` at ``seed``, model options and GA overrides."""
    return RunSpec(strategy=strategy, seed=int(seed), experiment=int(experiment),
                   noise=float(noise), ga=dict(ga), model=dict(model))


def model_options(strategy: str, models: dict[str, dict]) -> dict:
    """The options of the forward model of ``strategy`` (its :attr:`~holocrack.strategies.Strategy.model`)
    from ``models``, keyed by model name (``{"hnn": {...}, "xfem": {...}}``); ``{}`` if absent."""
    return dict(models.get(resolve(strategy).model, {}))


def epoch_specs(
    experiment: int, epochs: Sequence[int], runs: int, hnn: dict, ga: dict
) -> list[RunSpec]:
    """Fig. 5 of the paper: GA-HNN runs at each fresh-training epoch count.

    Seeds ``0 .. runs-1`` at every epoch value, so each value sees the same ``runs``
    initial populations (the population is drawn from the seed alone).
    """
    return [
        single_spec("ga-hnn", experiment, s, {**hnn, "epochs": int(e)}, ga)
        for e in epochs for s in range(runs)
    ]


def efficiency_specs(
    experiments: Sequence[int], runs: int, models: dict[str, dict], ga: dict,
    strategies: Sequence[str] = EFFICIENCY_STRATEGIES,
) -> list[RunSpec]:
    """Figs. 8 and 9 of the paper: ``runs`` seeds per experiment and strategy, the same
    seeds (initial populations) for every strategy; ``models``: options by model name."""
    return [
        single_spec(strategy, n, s, model_options(strategy, models), ga)
        for n in experiments
        for strategy in strategies
        for s in range(runs)
    ]


def noise_specs(
    experiment: int, levels: Sequence[float], runs: int, generations: int,
    models: dict[str, dict], strategies: Sequence[str] = NOISE_STRATEGIES,
) -> list[RunSpec]:
    """Fig. 10 of the paper: a fixed number of generations (the radius criterion off),
    ``runs`` seeds per noise level ``m`` and strategy; ``models``: options by model name."""
    ga = {"radius": None, "max_generations": int(generations)}
    return [
        single_spec(strategy, experiment, s, model_options(strategy, models), ga, m)
        for strategy in strategies
        for m in levels
        for s in range(runs)
    ]


def case_specs(
    names: Sequence[str], seeds: dict[str, int], models: dict[str, dict], ga: dict
) -> list[RunSpec]:
    """The generalisation study (beyond the paper): every case of :mod:`holocrack.cases`
    (its shipped reference-FE data and problem JSON) under each strategy of ``seeds`` at
    seeds ``0 .. seeds[strategy] - 1``; ``models``: options by model name."""

    specs = []
    for strategy, n in seeds.items():
        for name in names:
            data, problem = case_paths(name)
            specs += [
                RunSpec(strategy=strategy, seed=s, experiment=None, data=str(data),
                        problem=str(problem), ga=dict(ga), model=model_options(strategy, models))
                for s in range(int(n))
            ]  # fmt: skip
    return specs


def user_specs(names: Sequence[str], levels: Sequence[float], seeds: int,
               strategy: str = "ga-trefftz") -> list[RunSpec]:
    """Detections as a user with no target runs them (beyond the paper): every case of
    :mod:`holocrack.cases` at each noise level ``m``, seeds ``0 .. seeds - 1``, the radius
    stop off and the target-free stops of :class:`~holocrack.stops.StopRules` with the
    noise level known; the refinement is the strategy's default (on for GA-Trefftz). The
    target is used only to score the result."""

    specs = []
    for name in names:
        data, problem = case_paths(name)
        specs += [
            RunSpec(strategy=strategy, seed=s, experiment=None, data=str(data),
                    problem=str(problem), noise=float(m), ga={"radius": None},
                    stops={"noise": float(m) or None})
            for m in levels for s in range(int(seeds))
        ]  # fmt: skip
    return specs
