"""Detection beyond the paper: target-free stops, the least-squares refinement and the
linearised uncertainty of the tips."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

import holocrack as hc
from holocrack import detect
from holocrack.problem import Crack, Plate, Problem, SearchSpace
from holocrack.refine import CHI2_95_2D, Residuals, refine, uncertainty
from holocrack.run import GENES
from holocrack.stops import PAPER_STOPS, StopRules, stop_reason
from holocrack.trefftz import TrefftzModel


@pytest.mark.parametrize(
    ("history", "rules", "expected"),
    [
        ([1.0, 0.5, 0.2, 0.1, 0.0999, 0.0998], StopRules(stagnation=2, rel_tol=0.01), "stagnation"),
        ([1.0, 0.5, 0.2, 0.1, 0.05, 0.02], StopRules(stagnation=2, rel_tol=0.01), None),
        ([1.0, 1.0], StopRules(stagnation=2), None),  # too short to tell
        ([1.0, 0.5, 0.5, 0.5], PAPER_STOPS, None),
        ([0.1, 0.003], StopRules(stagnation=None, noise=0.05), "noise"),
        ([0.1, 0.004], StopRules(stagnation=None, noise=0.05), None),
    ],
)
def test_stop_rules_on_constructed_histories(history, rules, expected):
    assert stop_reason(history, rules, n_components=30) == expected


def test_noise_threshold_is_the_mean_plus_two_deviations_of_the_true_crack_fitness():
    f_t = StopRules(noise=0.05).threshold(30)
    assert f_t == pytest.approx(0.05**2 * (1 + 2 * math.sqrt(2 / 26)))
    assert StopRules().threshold(30) is None
    with pytest.raises(ValueError, match=r"StopRules.rel_tol must be in \(0, 1\), got 2"):
        StopRules(rel_tol=2)


def _toy(sigma: float = 0.01):
    """A linear model r = J dp with a known J, at a horizontal crack."""
    rng = np.random.default_rng(3)
    J = rng.standard_normal((30, 4))
    problem = hc.experiment(1, load_data=False).problem
    return J, problem, sigma, np.array([0.3, 0.0, -0.3, 0.0])


def test_covariance_of_a_linear_toy_problem_is_its_closed_form():
    J, problem, sigma, p = _toy()
    u = uncertainty(np.zeros(30), J, problem, noise=sigma, p=p)
    cov = sigma**2 * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(u.cov, cov, rtol=1e-12)
    np.testing.assert_allclose(u.std, np.sqrt(np.diag(cov)), rtol=1e-12)
    # horizontal crack: length = x+ - x-, centre x = (x+ + x-)/2, angle = (y+ - y-)/length
    var_len = cov[0, 0] + cov[2, 2] - 2 * cov[0, 2]
    assert u.derived["length"] == pytest.approx(math.sqrt(var_len), rel=1e-12)
    var_xc = (cov[0, 0] + cov[2, 2] + 2 * cov[0, 2]) / 4
    assert u.derived["x_c"] == pytest.approx(math.sqrt(var_xc), rel=1e-12)
    var_angle = (cov[1, 1] + cov[3, 3] - 2 * cov[1, 3]) / 0.6**2
    assert u.derived["angle"] == pytest.approx(math.sqrt(var_angle), rel=1e-12)
    major, minor, _ = u.ellipses[0]
    lam = np.linalg.eigvalsh(cov[:2, :2])
    assert (minor, major) == pytest.approx(tuple(np.sqrt(CHI2_95_2D * lam)), rel=1e-12)
    # and it is the scatter of the least-squares estimates under that noise
    rng = np.random.default_rng(4)
    est = np.array([np.linalg.lstsq(J, sigma * rng.standard_normal(30), rcond=None)[0]
                    for _ in range(4000)])
    np.testing.assert_allclose(est.std(axis=0), u.std, rtol=0.05)
    assert u.identifiable and not u.estimated


def test_sigma_is_estimated_from_the_residual_when_unknown():
    J, problem, _, p = _toy()
    r = np.full(30, 0.02)
    u = uncertainty(r, J, problem, noise=None, p=p)
    assert u.estimated and u.sigma == pytest.approx(math.sqrt(30 * 0.02**2 / 26))


def test_sensors_that_cannot_see_the_crack_say_so():
    J = np.ones((3, 4))  # one sensor, three residuals for four unknowns
    u = uncertainty(np.zeros(3), J, hc.experiment(1, load_data=False).problem, noise=0.01)
    assert not u.identifiable and np.all(np.isnan(u.std))
    assert "cannot determine the crack" in u.reason and "condition number" in u.reason


def test_refinement_recovers_a_known_crack_from_exact_data():
    exp = hc.experiment(3, load_data=False)
    model = TrefftzModel(exp.problem, degree=28)
    exact = model.evaluate([exp.crack]).strains[0]
    start = Crack(exp.crack.tip_plus + 0.03 - 0.02j, exp.crack.tip_minus + 0.02j)
    ref = refine(exp.problem, exact, start, model)
    assert np.max(np.abs(ref.crack.as_array() - exp.crack.as_array())) < 1e-6
    assert ref.fitness < 1e-14


def test_refinement_keeps_the_start_when_it_would_leave_the_box():
    problem = Problem(Plate(), hc.experiment(1).problem.sensors, SearchSpace(0.0, 0.8, -0.8, 0.8, 0.1))
    exp = hc.experiment(1)
    ref = refine(problem, exp.problem.sensors.strains, Crack(0.3 + 0.01j, 0.05), TrefftzModel(problem))
    assert problem.search.admits(ref.crack)


def test_predicted_deviations_match_the_scatter_over_noise_draws():
    """Experiment I at m = 5 %, 30 draws: the linearised standard deviations of the four
    tip coordinates agree with the empirical scatter of the refined tips within 1.5."""
    exp = hc.experiment(1)
    model = TrefftzModel(exp.problem, degree=20)
    rng = np.random.default_rng(0)
    tips, pred = [], []
    for _ in range(30):
        noisy = hc.add_noise(exp.problem.sensors.strains, 0.05, rng)
        ref = refine(exp.problem, noisy, exp.crack, model, noise=0.05)
        tips.append(ref.crack.as_array())
        pred.append(ref.uncertainty.std)
    ratio = np.std(tips, axis=0, ddof=1) / np.median(pred, axis=0)
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio


def test_scatter_interval_holds_99_percent_of_sample_deviations():
    """The chance range of s / sigma (chi-square) against a Monte Carlo of 30 draws."""
    from holocrack.companion.beyond import scatter_interval

    low, high = scatter_interval(30)
    s = np.random.default_rng(3).standard_normal((40000, 30)).std(axis=1, ddof=1)
    assert abs(np.mean((s > low) & (s < high)) - 0.99) < 0.002
    assert abs(np.mean(s <= low) - 0.005) < 0.0015
    # tabulated chi-square quantiles, 29 degrees of freedom: 13.121 (0.5 %), 52.336 (99.5 %)
    assert abs(low - np.sqrt(13.121 / 29)) < 2e-4 and abs(high - np.sqrt(52.336 / 29)) < 2e-4
    # 4 degrees of freedom, 95 %: 0.4844 and 11.143
    low, high = scatter_interval(5, 0.95)
    assert abs(low - np.sqrt(0.4844 / 4)) < 2e-4 and abs(high - np.sqrt(11.143 / 4)) < 2e-4
    with pytest.raises(ValueError, match="draws must be at least 2"):
        scatter_interval(1)


def test_uncertainty_validation_in_workers_equals_serial_and_draws_apart():
    """Worker processes give the serial table to the bit; every case of the list draws
    its own noise (the same case listed twice scatters differently)."""
    from holocrack.companion.beyond import uncertainty_validation

    args = (["exp1", "exp1"], [0.05], 3)
    serial = uncertainty_validation(*args, processes=1)
    pooled = uncertainty_validation(*args, processes=2)
    pd.testing.assert_frame_equal(serial, pooled)
    first, second = serial.empirical.to_numpy().reshape(2, 4)
    assert np.all(np.abs(first / second - 1) > 1e-6)


def test_detection_without_a_target_stops_by_itself_and_refines():
    exp = hc.experiment(1)
    run = detect(None, exp.problem, "ga-trefftz", 0)
    o = run.outcome
    assert o["stop"] in ("stagnation", "noise") and o["generations"] < 300
    ref = o["refined"]
    found = Crack.from_array([ref[g] for g in ("x_plus", "y_plus", "x_minus", "y_minus")])
    assert hc.detection_error(found, exp.crack) <= 0.005
    assert ref["uncertainty"]["identifiable"]
    # the paper's benchmarks keep their stops: with a target, no stagnation rule
    run = detect(None, exp.problem, "ga-xfem", 0, target=exp.crack, max_generations=3)
    assert run.outcome["stop"] in ("radius", "max_generations") and "refined" not in run.outcome


def test_the_noise_stop_waits_for_a_second_start_that_finds_the_same_crack():
    """Issue 22: the first crack below the noise floor (at 15 % noise often in generation 0)
    ends no search; a second start must end at the same crack; every start's crack is kept."""
    exp = hc.experiment(1)
    run = detect(None, exp.problem, "ga-trefftz", 3, noise=0.05, max_generations=60)
    o = run.outcome
    floor = StopRules(noise=0.05).threshold(exp.problem.sensors.strains.size)
    assert o["stop"] == "noise" and o["generations"] >= 20 and o["restarts"] >= 1
    below = run.generations.generation[run.generations.best_fitness < floor]
    assert below.min() < o["generations"] - 5  # the first start was below it long before
    assert o["stops"]["min_generations"] == 20
    best = Crack.from_array([o[g] for g in GENES])
    first = Crack.from_array([o["candidates"][0][g] for g in GENES])
    assert o["candidates"][0]["fitness"] == o["best_fitness"]
    assert abs(first.tip_plus - best.tip_plus) + abs(first.tip_minus - best.tip_minus) == 0
    with pytest.raises(ValueError, match="StopRules.min_generations must be a non-negative"):
        StopRules(min_generations=-1)


@pytest.mark.parametrize(
    ("level", "message"),
    [
        (-1, "field noise.level: noise.level must be a noise level m in [0, 1]"),
        ("x", "field noise.level: expected a finite number, got 'x'"),
    ],
)
def test_a_bad_noise_level_in_the_problem_json_is_named(tmp_path, level, message):
    import json

    from holocrack.problem_io import read_noise_level, write_problem

    exp = hc.experiment(1)
    path = tmp_path / "p.json"
    write_problem(path, exp.problem.plate, exp.problem.search)
    assert read_noise_level(path) is None
    doc = json.loads(path.read_text())
    doc["noise"] = {"level": level}
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=re.escape(f"{path}, {message}")):
        read_noise_level(path)
    doc["noise"] = {"level": 0.05}
    path.write_text(json.dumps(doc))
    assert read_noise_level(path) == 0.05


def test_the_command_line_on_data_without_a_target(tmp_path, capsys):
    import shutil

    from holocrack import cli
    from holocrack.experiments import data_path
    from holocrack.problem_io import write_problem

    exp = hc.experiment(1)
    data, prob = tmp_path / "d.csv", tmp_path / "p.json"
    shutil.copy(str(data_path(1)), data)
    write_problem(prob, exp.problem.plate, exp.problem.search)
    rc = cli.main(["detect", "--data", str(data), "--problem", str(prob), "--strategy",
                   "ga-trefftz", "--plot", str(tmp_path / "c.png")])
    out = capsys.readouterr().out
    assert rc == 0 and "stop          stagnation" in out
    assert "refined       z+ = (" in out and " +- " in out and "95 % region of z+" in out
    assert (tmp_path / "c.png").stat().st_size > 10_000
    rc = cli.main(["detect", "--data", str(data), "--problem", str(prob), "--strategy",
                   "ga-trefftz", "--json"])
    doc = __import__("json").loads(capsys.readouterr().out)
    assert doc["target"] is None and len(doc["refined"]["uncertainty"]["cov"]) == 4


def test_a_refinement_that_steps_through_a_sensor_steps_back():
    """Found on the collinear pair's grid data: the GA's least-squares polish stepped the crack
    exactly through the sensor at (0.48, 0.16), where no model has a strain, and the
    detection ended in a ValueError. Such a step is now outside the problem (a residual of
    BLOCKED): the solver steps back and the detection completes."""
    from holocrack.multi_cases import load, problem

    _, strains, _ = load("collinear")
    p = problem("grid", strains["grid"])
    run = detect(strains["grid"], p, "ga-trefftz", 0, refine=True, stops=StopRules(noise=0.01))
    best = Crack.from_array(np.array([run.outcome["refined"][g] for g in GENES]))
    assert not np.any(p.on_crack(best))
    # the refinement lowers the misfit it minimises, the residuals weighted by eq. (19)'s scale
    # (F of eq. (13) weighs them otherwise, and may rise by a little)
    model, res = TrefftzModel(p), Residuals(TrefftzModel(p), strains["grid"], p.plate.L)
    start = Crack.from_array(np.array([run.outcome[g] for g in GENES]))
    weighted = [np.sum(res.weigh(model.evaluate([c], outputs=("strains",)).strains) ** 2)
                for c in (best, start)]
    assert weighted[0] <= weighted[1] * (1 + 1e-9)
