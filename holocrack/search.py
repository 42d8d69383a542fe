"""One genetic search: its population, its steps and its records (Figs. 2 and 3).

One long-range generation (a population of ``N`` evaluated cracks, sorted by fitness):
``N' = N - N_Delta`` cracks survive into the next one: the ``N_P = ceil(N' / (1 + N_O/N_P))``
fittest are kept as parents with their fitness (and trained weights) and the ``N_R = N - N_P``
others are removed; ``N_O = N' - N_P`` offspring come from arithmetic crossover of random
distinct parent pairs (eq. (16), one ``beta ~ U[0, 1]`` per child for both tips) and are then
mutated with probability ``P_M`` (eq. (17)). With Tab. 1 (``N_I = 9``, ``N_Delta = 1``,
``N_O/N_P = 1``) that is ``N = 9``: 4 parents, 5 removed, 4 offspring, 8 survive. Every ``T``
generations (generations ``1 + kT``, ``k >= 1``: the first refill is in generation 6, as
Fig. 7) random cracks refill the population back to ``N_I`` (the sawtooth 9, 8, 7, 6, 5, 4,
9, 8, ...), drawn and evaluated in the same batch as that generation's offspring.

A two-stage strategy switches to the short range when ``N_S`` cracks have ``F < F_s``
(eq. (18)): every one of the ``N_S`` best cracks gets ``N_D`` mutated duplicates (trained by
transfer learning from the parent's state where the strategy and model do); the ``N_S``
best of inputs and duplicates go on. Beyond the paper (``GAParameters.restart`` and
``polish``): a stalled search is polished by least squares and restarted from a screened
random population, the best crack so far kept aside. The decisions where the paper is
silent are listed on the book's differences page.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .evaluation import Evaluator, Member, ranked
from .ga import GAParameters, crossover, mutate, random_cracks
from .problem import Crack, Problem
from .refine import refine
from .run import GENES
from .stops import FUTILE_STARTS, StopRules, stagnant, stop_reason
from .strategies import Strategy

__all__ = ["AGREE", "FRESH_POLISHED", "POLISH_ROUNDS", "RESTART_TOL", "SCREEN", "Search", "distinct"]

#: Relative improvement of the best fitness below which the search counts as stalled
#: (``GAParameters.restart``).
RESTART_TOL = 0.01
#: A fresh start draws this many times ``N_I`` random cracks and keeps the best ``N_I``.
SCREEN = 10
#: The most least-squares refinements one polish chains (``GAParameters.polish``).
POLISH_ROUNDS = 4
#: The distinct cracks of a fresh start's screened population that are refined.
FRESH_POLISHED = 3
#: Two starts found the same crack when their best cracks' tips lie within this many half
#: lengths of each other (either tip order), the termination radius of the benchmarks.
AGREE = 0.1


def _within(member: Member, target: Crack, r: float) -> bool:
    p, m = complex(*member.genes[:2]), complex(*member.genes[2:])
    t1, t2 = target.tip_plus, target.tip_minus
    return (abs(p - t1) <= r and abs(m - t2) <= r) or (abs(p - t2) <= r and abs(m - t1) <= r)


def _same_crack(a: Member, b: Member) -> bool:
    """Whether two members are the same crack (:data:`AGREE`)."""
    crack = Crack.from_array(b.genes)
    return _within(a, crack, AGREE * crack.a)


def distinct(members: list[Member]) -> list[Member]:
    """The distinct cracks of ``members`` (:data:`AGREE`), each the fittest of its kind, best
    first."""
    out: list[Member] = []
    for m in ranked(members):
        if not any(_same_crack(m, o) for o in out):
            out.append(m)
    return out


class Search:
    """One genetic search of ``strategy`` with parameters ``par`` through ``evaluate``.

    ``rng`` draws everything random after generation 0; ``target`` (when known) gives the
    radius stop, ``rules`` the target-free stops; ``clocks`` the ``time.process_time()`` and
    ``time.perf_counter()`` the run's times count from; ``callback`` sees each generation's row.
    """

    def __init__(self, strategy: Strategy, problem: Problem, par: GAParameters,
                 evaluate: Evaluator, rng: np.random.Generator, *, target: Crack | None,
                 rules: StopRules, clocks: tuple[float, float],
                 callback: Callable[[dict], None] | None = None) -> None:
        self.strategy, self.problem, self.par, self.evaluate, self.rng = (
            strategy, problem, par, evaluate, rng)
        self.transfer = strategy.transfer and bool(getattr(evaluate.model, "supports_transfer", False))
        self.target, self.rules, self.clocks, self.callback = target, rules, clocks, callback
        self.radius = None if target is None or par.radius is None else par.radius * target.a
        self.phase, self.generation, self.switch, self.hit = "long", 0, None, None
        self.restarts, self.kept, self.futile = 0, None, 0  # restarts, best kept aside
        self.minima: list[Member] = []  # the best crack of every start that ended
        self.segment = 0  # index in gen_rows of the generation the current start began
        self.mark, self.polished, self.resume = 0, False, "long"  # stall window, polish
        self.gen_rows: list[dict] = []
        self.pop_rows: list[dict] = []

    def start(self, init_rng: np.random.Generator) -> None:
        """Generation 0: the initial population."""
        par = self.par
        initial = [c.as_array() for c in random_cracks(par.n_initial, self.problem.search, init_rng)]
        self.pop = ranked(self.evaluate(initial, ["initial"] * len(initial), 0, epochs=par.epochs))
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
        the short range, or begin a polish or a restart."""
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
        if reason == "noise" and not self.settled():
            reason = None  # below the noise floor, but too early, or found by one start alone
        if reason is not None:
            return reason
        if self.generation >= par.max_generations:
            return "max_generations"
        if self.stalled():
            return self.after_stall()
        n_good = 0 if par.f_switch is None else sum(m.key < par.f_switch for m in pop)
        if self.phase == "long" and self.strategy.two_stage and n_good >= par.n_survivors:
            if par.long_only:
                return "switch"
            self.phase, self.switch = "short", self.switch or self.generation + 1
        return None

    def after_stall(self) -> str | None:
        """A stalled search is polished once, then ends (target-free, a futile start) or
        restarts."""
        if self.par.polish and not self.polished:
            self.resume, self.phase = self.phase, "polish"
            return None
        if self.rules.stagnation is not None and self.futile_start():
            return "stagnation"
        self.restart()
        return None

    def settled(self) -> bool:
        """Whether the noise stop may end the search: after ``StopRules.min_generations``,
        and with restarts once an earlier start ended at the same crack below the floor."""
        if self.generation < self.rules.min_generations:
            return False
        if self.par.restart is None:
            return True
        floor = self.rules.threshold(self.evaluate.measured.size)
        return any(m.key < floor and _same_crack(self.pop[0], m) for m in self.minima)

    def stalled(self) -> bool:
        """True when the last ``restart`` generations (since the last polish or fresh start)
        lowered the best fitness by less than :data:`RESTART_TOL`."""
        if self.par.restart is None:
            return False
        best = [r["best_fitness"] for r in self.gen_rows[self.mark:]]
        return stagnant(best, self.par.restart, RESTART_TOL)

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
        self.minima.append(self.pop[0])
        self.phase, self.restarts = "restart", self.restarts + 1

    def best(self) -> Member:
        """The best crack of the run: the population's, or one kept aside at a restart."""
        if self.kept is not None and self.kept.key < self.pop[0].key:
            return self.kept
        return self.pop[0]

    def _refined(self, member: Member) -> Member | None:
        """``member`` refined by least squares (:func:`holocrack.refine.refine`), each round
        refreezing the model's degree at its start, evaluated; ``None`` where it is not
        better by :data:`RESTART_TOL`."""
        crack, fit = Crack.from_array(member.genes), member.key
        for _ in range(POLISH_ROUNDS):
            ref = refine(self.problem, self.evaluate.measured, crack, self.evaluate.model)
            self.evaluate.evaluations += ref.extra["evaluations"]
            if not ref.fitness < fit * (1.0 - RESTART_TOL):
                break
            crack, fit = ref.crack, ref.fitness
        if fit == member.key:
            return None
        return self.evaluate([crack.as_array()], ["refined"], self.generation)[0]

    def polish(self) -> None:
        """The best crack refined (:meth:`_refined`) takes the place of the worst, when it is
        better than the best; the phase it interrupted goes on in the same generation."""
        new = self._refined(self.pop[0])
        if new is not None and new.key < self.pop[0].key:
            self.pop = ranked(self.pop[:-1] + [new])
        self.phase, self.polished, self.mark = self.resume, True, len(self.gen_rows)

    def fresh_start(self) -> None:
        """The generation after a restart: the best ``N_I`` of ``SCREEN x N_I`` random cracks,
        the long range again. With ``polish``, the best :data:`FRESH_POLISHED` distinct of
        them are refined, each taking the place of the worst when better than it was (a
        narrow basin, a short crack's, is reached from a screened crack beside it, not
        always from the best), then the best is polished."""
        par = self.par
        genes = [c.as_array() for c in random_cracks(par.n_initial * SCREEN, self.problem.search,
                                                     self.rng)]  # fmt: skip
        self.pop = ranked(self.evaluate(genes, ["restart"] * len(genes), self.generation,
                                        epochs=par.epochs))[: par.n_initial]  # fmt: skip
        self.segment = len(self.gen_rows)
        self.resume = "long"
        if not par.polish:
            self.phase, self.mark = "long", self.segment
            return
        for m in distinct(self.pop)[1:FRESH_POLISHED]:
            new = self._refined(m)
            if new is not None:
                self.pop = ranked(self.pop[:-1] + [new])
        self.polish()

    def long_range(self) -> None:
        """Elitism, crossover, mutation and (every ``T`` generations) refill (Fig. 2)."""
        par, rng, search, L = self.par, self.rng, self.problem.search, self.problem.plate.L
        n_parents, n_children = par.split(len(self.pop) - par.n_delta)
        parents = self.pop[:n_parents]
        pg = [np.array(m.genes) for m in parents]
        children = []
        for _ in range(n_children):
            child = crossover(pg, search, rng)
            if rng.uniform() < par.p_mutation:
                child = mutate(child, par.delta * L, search, rng)
            children.append(child)
        origins = ["offspring"] * n_children
        if par.refills(self.generation):
            fresh = random_cracks(par.n_initial - n_parents - n_children, search, rng)
            children += [c.as_array() for c in fresh]
            origins += ["refill"] * len(fresh)
        self.pop = ranked(parents + self.evaluate(children, origins, self.generation,
                                                  epochs=par.epochs))  # fmt: skip

    def short_range(self) -> None:
        """``N_D`` mutated duplicates of each of the ``N_S`` best, with transfer (Fig. 3)."""
        par, step = self.par, self.par.delta_short * self.problem.plate.L
        inputs = self.pop[: par.n_survivors]
        mutants, warm = [], []
        for m in inputs:
            for _ in range(par.n_duplicates):
                mutants.append(mutate(np.array(m.genes), step, self.problem.search, self.rng))
                warm.append(m.state)
        evaluated = self.evaluate(
            mutants, ["mutant"] * len(mutants), self.generation,
            warm=warm if self.transfer else None,
            epochs=par.epochs_short if self.transfer else par.epochs,
        )
        self.pop = ranked(inputs + evaluated)

    def run(self) -> str:
        """Generations until the stop test ends the search (at most ``max_generations``, or
        the stop says why); returns the stop reason."""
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
