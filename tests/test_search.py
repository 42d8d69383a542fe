"""The genetic crack detection: operators, schedule, records, reproducibility, real runs.

All detections drive the real XFEM (about 0.07 s per crack) or a small real HNN.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from holocrack import detect
from holocrack.cli import add_detect_arguments, run_detect
from holocrack.experiments import experiment
from holocrack.ga import GAParameters, crossover, mutate, random_cracks
from holocrack.hnn import HNNModel
from holocrack.io import write_sensors
from holocrack.problem import Crack, SearchSpace
from holocrack.problem_io import load_case, read_problem, write_problem
from holocrack.run import GENES, Run
from holocrack.strategies import strategy
from holocrack.xfem import XFEMModel

SEARCH = SearchSpace.square(0.8, 0.1)


class Counting:
    """A real model that records every call (cracks, warm starts, epochs)."""

    def __init__(self, model):
        self.model = model
        self.problem = model.problem
        self.supports_transfer = model.supports_transfer
        self.calls: list[dict] = []

    def evaluate(self, cracks, **kw):
        self.calls.append({"cracks": [c.as_array() for c in cracks], **kw})
        return self.model.evaluate(cracks, **kw)


@pytest.fixture(scope="module")
def exp1():
    e = experiment(1)
    assert e.problem.sensors.strains is not None
    return e


@pytest.fixture(scope="module")
def xfem_run(exp1):
    """GA-XFEM (modified) on experiment I, seed 0, with the model calls recorded."""
    model = Counting(XFEMModel(exp1.problem))
    run = detect(None, exp1.problem, "ga-xfem-modified", 0, model=model, target=exp1.crack)
    return run, model


def test_parameters_table_and_schedule():
    p = GAParameters()
    assert (p.n_initial, p.period, p.n_delta, p.offspring_ratio) == (9, 5, 1, 1.0)
    assert (p.p_mutation, p.delta, p.f_switch, p.n_survivors, p.n_duplicates) == (
        0.5, 0.1, 0.007, 3, 2)
    # N = 9: 8 survive, 4 parents kept, 5 removed, 4 offspring; down to 3 at the tooth bottom
    assert [p.split(n) for n in (8, 7, 6, 5, 4, 3)] == [(4, 4), (4, 3), (3, 3), (3, 2), (2, 2),
                                                        (2, 1)]
    assert [g for g in range(1, 20) if p.refills(g)] == [6, 11, 16]
    with pytest.raises(ValueError, match="parents"):
        GAParameters(n_initial=6)
    with pytest.raises(ValueError, match="p_mutation"):
        GAParameters(p_mutation=1.5)
    with pytest.raises(ValueError, match="data"):
        GAParameters(data="stress")


def test_random_cracks_admissible_and_seeded():
    a = random_cracks(500, SEARCH, np.random.default_rng(3))
    b = random_cracks(500, SEARCH, np.random.default_rng(3))
    assert all(SEARCH.admits(c) for c in a)
    assert [c.as_array().tolist() for c in a] == [c.as_array().tolist() for c in b]
    g = np.array([c.as_array() for c in a])
    # uniform in the box: all four coordinates span it
    assert g.min() < -0.75 and g.max() > 0.75


def test_crossover_is_arithmetic_and_redrawn():
    rng = np.random.default_rng(0)
    # crossing parents: children near beta = 1/2 are too short and must be redrawn
    p1 = np.array([0.3, 0.0, -0.3, 0.0])
    p2 = np.array([-0.3, 0.02, 0.3, 0.02])
    betas = []
    for _ in range(2000):
        c = crossover([p1, p2], SEARCH, rng)
        assert SEARCH.admits(Crack.from_array(c))
        # eq. crossover: one beta for all four coordinates (either parent order)
        b = (c - p2) / (p1 - p2)
        if not np.allclose(b, b[0]):
            b = (c - p1) / (p2 - p1)
        assert np.allclose(b, b[0]) and 0 <= b[0] <= 1
        betas.append(b[0])
    betas = np.array(betas)
    short = np.abs(2 * betas - 1) * 0.6 < 0.1
    assert not short.any() and betas.min() < 0.05 and betas.max() > 0.95


def test_mutation_is_per_tip_bounded_and_admissible():
    rng = np.random.default_rng(1)
    g = np.array([0.78, 0.78, 0.7, 0.72])  # near the corner: many draws leave P
    m = np.array([mutate(g, 0.1, SEARCH, rng) for _ in range(2000)])
    assert np.all(np.abs(m - g) <= 0.1)
    assert all(SEARCH.admits(Crack.from_array(x)) for x in m)
    # independent deltas per tip: the length and the angle change (eq. mutation read
    # literally, one delta for both tips, would keep both)
    d = m[:, :2] - m[:, 2:]
    assert np.std(np.hypot(d[:, 0], d[:, 1])) > 0.02
    assert np.std(m[:, 0] - g[0] - (m[:, 2] - g[2])) > 0.02


def test_detection_converges_with_the_sawtooth(xfem_run, exp1):
    run, _ = xfem_run
    o = run.outcome
    assert o["converged"] and o["stop"] == "radius"
    r = 0.1 * exp1.crack.a
    last = run.population[run.population.generation == o["generations"]]
    t1, t2 = exp1.crack.tip_plus, exp1.crack.tip_minus
    tips = [(complex(*g[:2]), complex(*g[2:])) for g in last[list(GENES)].to_numpy()]
    assert any(
        max(abs(p - t1), abs(m - t2)) <= r or max(abs(p - t2), abs(m - t1)) <= r for p, m in tips
    )
    # the outcome names the fittest crack within the radius
    hp, hm = complex(*o["hit"][:2]), complex(*o["hit"][2:])
    assert max(abs(hp - t1), abs(hm - t2)) <= r or max(abs(hp - t2), abs(hm - t1)) <= r
    inside = [i for i, (p, m) in enumerate(tips)
              if max(abs(p - t1), abs(m - t2)) <= r or max(abs(p - t2), abs(m - t1)) <= r]
    fit = last.fitness.to_numpy()
    genes = [tuple(g) for g in last[list(GENES)].to_numpy()]
    assert fit[genes.index(tuple(o["hit"]))] == min(fit[i] for i in inside)
    before_last = run.population[run.population.generation == o["generations"] - 1]
    tips = [(complex(*g[:2]), complex(*g[2:])) for g in before_last[list(GENES)].to_numpy()]
    assert not any(
        max(abs(p - t1), abs(m - t2)) <= r or max(abs(p - t2), abs(m - t1)) <= r for p, m in tips
    )
    g = run.generations
    long = g[g.phase == "long"]
    sizes = long["size"].tolist()
    expected = [9, 8, 7, 6, 5, 4, 9, 8, 7, 6, 5, 9, 8, 7, 6, 5][: len(sizes)]
    assert sizes == expected
    short = g[g.phase == "short"]
    assert o["switch_generation"] == short.generation.iloc[0]
    assert set(short["size"]) == {9} and set(short["evaluations"]) == {6}
    # the switch: N_S cracks below F_s in the last long-range population
    before = run.population[run.population.generation == o["switch_generation"] - 1]
    assert (before.fitness < 0.007).sum() >= 3
    assert o["detection_error"] < 0.2 and o["best_fitness"] < 1e-3
    assert np.all(np.diff(g.best_fitness) <= 0)  # elitism
    assert np.all(np.diff(g.cpu_seconds) >= 0) and g.total_evaluations.iloc[-1] == o["evaluations"]


def test_never_reevaluated_and_elites_keep_fitness(xfem_run):
    run, model = xfem_run
    sent = [tuple(c) for call in model.calls for c in call["cracks"]]
    assert len(sent) == len(set(sent)) == run.outcome["evaluations"]
    pop = run.population
    genes = [tuple(r) for r in pop[list(GENES)].to_numpy()]
    assert set(genes) == set(sent)
    # a crack's fitness and birth generation never change
    per = pop.groupby(list(GENES)).agg(f=("fitness", "nunique"), b=("born", "nunique"))
    assert (per.f == 1).all() and (per.b == 1).all()
    # every population member is admissible
    assert all(SEARCH.admits(Crack.from_array(g)) for g in set(genes))
    # offspring mutation probability ~ P_M: a mutated child leaves the parents' segment
    assert set(pop.origin) >= {"initial", "offspring", "refill", "mutant"}


def test_reproducible_and_same_initial_population(exp1, xfem_run):
    run, _ = xfem_run
    again = detect(None, exp1.problem, "ga-xfem-modified", 0, target=exp1.crack,
                   max_generations=8)
    cols = ["generation", "phase", *GENES, "fitness", "born", "origin"]
    n = len(again.population)
    assert again.population[cols].equals(run.population[cols].iloc[:n])
    one = detect(None, exp1.problem, "ga-xfem", 0, target=exp1.crack, max_generations=0)
    hnn = detect(None, exp1.problem, "ga-hnn", 0, target=exp1.crack, max_generations=0,
                 model=HNNModel(exp1.problem, epochs=5, n_boundary=40))
    g0 = run.population[run.population.generation == 0]
    for other in (one, hnn):
        p0 = other.population
        assert sorted(map(tuple, p0[list(GENES)].to_numpy())) == sorted(
            map(tuple, g0[list(GENES)].to_numpy()))
    other_seed = detect(None, exp1.problem, "ga-xfem", 1, max_generations=0)
    assert not np.array_equal(other_seed.population[list(GENES)].to_numpy(),
                              one.population[list(GENES)].to_numpy())


def test_ga_hnn_short_range_uses_transfer_learning(exp1):
    model = Counting(HNNModel(exp1.problem, epochs=8, n_boundary=40))
    run = detect(None, exp1.problem, "ga-hnn", 2, model=model, max_generations=2,
                 f_switch=10.0, epochs_short=3)
    assert run.outcome["switch_generation"] == 1
    assert list(run.generations.phase) == ["long", "short", "short"]
    first, *short = model.calls
    assert first["warm_start"] is None and first["epochs"] is None
    assert len(first["seed"]) == 9 and len(set(first["seed"])) == 9
    for call in short:
        assert call["epochs"] == 3 and len(call["warm_start"]) == 6
        assert all(s is not None for s in call["warm_start"])
    # each mutant is a duplicate of one of the three best: within delta_short of it
    pop1 = run.population[run.population.generation == 1]
    parents = pop1[pop1.origin != "mutant"][list(GENES)].to_numpy()
    for m in pop1[pop1.origin == "mutant"][list(GENES)].to_numpy():
        assert np.min(np.max(np.abs(parents - m), axis=1)) <= 0.1 + 1e-12
    # the same numbers with an XFEM model and the modified strategy: no warm starts
    xf = Counting(XFEMModel(exp1.problem))
    detect(None, exp1.problem, "ga-xfem-modified", 2, model=xf, max_generations=1, f_switch=10.0)
    assert all(c["warm_start"] is None for c in xf.calls)


def test_noise_is_seeded(exp1):
    kw = dict(max_generations=0, target=exp1.crack)
    clean = detect(None, exp1.problem, "ga-xfem", 4, **kw)
    a = detect(None, exp1.problem, "ga-xfem", 4, noise=0.1, **kw)
    b = detect(None, exp1.problem, "ga-xfem", 4, noise=0.1, **kw)
    assert a.population.fitness.tolist() == b.population.fitness.tolist()
    # the same initial population (own generator), other fitness values
    ga, gc = (sorted(map(tuple, r.population[list(GENES)].to_numpy())) for r in (a, clean))
    assert ga == gc
    assert not set(a.population.fitness) & set(clean.population.fitness)


def test_fixed_generations_without_radius_and_json_roundtrip(exp1, tmp_path):
    run = detect(None, exp1.problem, "ga-xfem", 1, target=exp1.crack, radius=None,
                 max_generations=7)
    assert run.outcome["stop"] == "max_generations" and not run.outcome["converged"]
    assert run.outcome["hit"] is None
    assert run.generations.generation.tolist() == list(range(8))
    assert math.isfinite(run.outcome["detection_error"])
    run.save(tmp_path / "run.json")
    back = Run.from_json((tmp_path / "run.json").read_text())
    assert back.outcome == run.outcome
    assert back.population.equals(run.population) and back.generations.equals(run.generations)
    assert back.best == run.best


def _write_case(tmp_path, exp, target=True):
    data, prob = tmp_path / "data.csv", tmp_path / "problem.json"
    write_sensors(data, exp.problem.sensors)
    write_problem(prob, exp.problem.plate, exp.problem.search, exp.crack if target else None)
    return data, prob


def test_problem_json_roundtrip_and_errors(exp1, tmp_path):
    data, prob = _write_case(tmp_path, exp1)
    plate, search, target = read_problem(prob)
    assert plate == exp1.problem.plate and search == exp1.problem.search and target == exp1.crack
    problem, t = load_case(data, prob)
    assert np.array_equal(problem.sensors.strains, exp1.problem.sensors.strains)
    bad = tmp_path / "bad.json"
    for text, msg in [
        ('{"material": {"lam": "one"}}', r"bad.json, field material.lam: expected a finite"),
        ('{"plate": {"L": 1, "l": 2}}', r"field plate.l: unknown field"),
        ('{"loads": {}}', r"field loads: unknown section"),
        ('{"search": {"x_min": 0.5, "x_max": 0.1}}', r"field search"),
        ('{"target": {"tip_plus": [2, 0], "tip_minus": [0, 0]}}', r"field target"),
        ('{"plate": ', r"bad.json, line 1: not valid JSON"),
    ]:
        bad.write_text(text)
        with pytest.raises(ValueError, match=msg):
            read_problem(bad)
    small = tmp_path / "small.json"
    small.write_text('{"plate": {"L": 0.5}, "search": {"x_min": -0.4, "x_max": 0.4, '
                     '"y_min": -0.4, "y_max": 0.4, "min_length": 0.05}}')
    with pytest.raises(ValueError, match=r"data.csv, line 2, field x: sensor at -0.8"):
        load_case(data, small)


def _cli(*argv):
    parser = argparse.ArgumentParser()
    add_detect_arguments(parser)
    return run_detect(parser.parse_args(list(argv)))


def test_cli(exp1, tmp_path, capsys):
    data, prob = _write_case(tmp_path, exp1)
    png, rec = tmp_path / "crack.png", tmp_path / "run.json"
    rc = _cli("--data", str(data), "--problem", str(prob), "--strategy", "ga-xfem",
              "--max-generations", "3", "--seed", "5", "--json", "--plot", str(png),
              "--records", str(rec))
    out = capsys.readouterr()
    assert rc == 0
    o = json.loads(out.out)
    assert o["generations"] <= 3 and o["strategy"] == "ga-xfem" and o["seed"] == 5
    assert o["detection_error"] is not None
    assert png.stat().st_size > 10_000 and Run.from_json(rec.read_text()).outcome["seed"] == 5
    assert "gen" in out.err  # the progress bar
    assert _cli("--experiment", "1", "--strategy", "ga-xfem", "--max-generations", "1") == 0
    assert "converged" in capsys.readouterr().out
    assert _cli("--data", str(data)) == 2
    assert "--data needs --problem" in capsys.readouterr().err
    (tmp_path / "p.json").write_text('{"load": {"traction": null, "x": 1}}')
    assert _cli("--data", str(data), "--problem", str(tmp_path / "p.json")) == 2
    assert "p.json, field load.x: unknown field" in capsys.readouterr().err


def test_restart_and_polish_parameters_are_checked_and_keep_the_paper_records():
    assert "restart" not in GAParameters().record() and "polish" not in GAParameters().record()
    assert strategy("ga-hnn").defaults == GAParameters()
    tre = strategy("ga-trefftz").defaults
    assert (tre.restart, tre.polish) == (10, True) and tre.record()["polish"] is True
    for bad, message in (({"restart": 0}, "GAParameters.restart must be a positive integer"),
                         ({"polish": "yes"}, "GAParameters.polish must be True, False or None"),
                         ({"polish": True}, "give restart too")):
        with pytest.raises(ValueError, match=message):
            GAParameters(**bad)


@pytest.fixture(scope="module")
def restarted(exp1):
    """GA-Trefftz on experiment I with a short stall window, no target, a cheap fixed degree."""
    return detect(None, exp1.problem, "ga-trefftz", 3, refine=False, restart=2,
                  max_generations=10, f_switch=None, model_options={"degree": 12})


def test_a_stalled_search_restarts_polished_and_reports_the_best_of_all(restarted, exp1):
    o, pop = restarted.outcome, restarted.population
    assert o["stop"] in ("stagnation", "max_generations") and o["restarts"] >= 1
    # the reported crack is the best of every population, kept aside across restarts
    assert o["best_fitness"] == pop.fitness.min()
    # every fresh start is the best N_I of SCREEN x N_I random cracks, then polished
    fresh = pop[pop.origin == "restart"]
    assert fresh.generation.nunique() >= 1 and (pop.groupby("generation").size() <= 9).all()
    refined = pop[pop.origin == "refined"]
    assert len(refined) >= 1
    # a polished crack is better than every crack of its generation's screen
    for g in refined.generation.unique():
        same = pop[pop.generation == g]
        assert same[same.origin == "refined"].fitness.min() == same.fitness.min()
    again = detect(None, exp1.problem, "ga-trefftz", 3, refine=False, restart=2,
                   max_generations=10, f_switch=None, model_options={"degree": 12})
    assert again.outcome["best_fitness"] == o["best_fitness"]
    assert again.outcome["evaluations"] == o["evaluations"]



def test_ga_trefftz_converges_on_the_short_corner_crack():
    """The shipped case short_corner (0.1 L long, 0.3 L from two edges; its basin is narrow):
    GA-Trefftz meets the termination radius on at least two of seeds 0-2, the search's best
    crack 4e-4 L from the target (the reference FE's data: the Trefftz model's F there is
    6e-9); seed 0 ran to 300 generations in a long crack along the left edge (F 6.5e-5, 8
    restarts), as 1 of seeds 0-5 does. With the polynomials alone and a fresh start that
    polished its best screened crack only, seeds 0-2 all ran to 300 generations (E 0.03-0.69 L)."""
    from holocrack.cases import case

    problem, crack = case("short_corner")
    outcomes = [detect(None, problem, "ga-trefftz", seed, target=crack, refine=False).outcome
                for seed in (0, 1, 2)]
    hits = [o["converged"] and o["stop"] == "radius" and o["detection_error"] < 1e-3 for o in outcomes]
    assert sum(hits) >= 2


def test_a_run_truncated_is_the_shorter_run(exp1):
    kw = dict(target=exp1.crack, refine=False, restart=2, radius=None,
              model_options={"degree": 12})
    long = detect(None, exp1.problem, "ga-trefftz", 0, max_generations=16, **kw)
    short = detect(None, exp1.problem, "ga-trefftz", 0, max_generations=9, **kw)
    cut = long.truncated(9)
    assert long.outcome["restarts"] > short.outcome["restarts"] >= 1
    for k in (*GENES, "best_fitness", "stop", "converged", "generations", "evaluations",
              "switch_generation", "restarts", "detection_error", "parameters"):
        assert cut.outcome[k] == short.outcome[k], k
    cols = ["generation", "rank", *GENES, "fitness", "born", "origin"]
    assert cut.population[cols].equals(short.population[cols])
    assert long.truncated(16) is long and "unconverged_evaluations" not in cut.outcome
    with pytest.raises(ValueError, match="generation must be a non-negative integer"):
        long.truncated(-1)


def test_polish_needs_the_trefftz_model(exp1):
    with pytest.raises(ValueError, match=r"polish refines by least squares through the search's "
                                         r"model, which needs one that supports it \(the Trefftz "
                                         r"model\), not XFEMModel"):
        detect(None, exp1.problem, "ga-xfem-modified", 0, restart=5, polish=True)
