"""Answers a user can trust (issue 22): the command line's defaults, warnings first, the noise
level in use, the fit without an outlier sensor, the posterior, and the data the search saw."""

from __future__ import annotations

import json

import numpy as np
import pytest

from holocrack import cli, detect, experiment
from holocrack.assessment import assess, reported_crack
from holocrack.io import write_sensors
from holocrack.objective import add_noise, detection_error
from holocrack.problem import Crack, Sensors
from holocrack.problem_io import write_problem
from holocrack.stops import StopRules

EXP1 = experiment(1)


def _case(tmp_path, strains: np.ndarray, level: float | None):
    """A user's CSV and problem JSON of experiment I's sensors with ``strains``."""
    data, prob = tmp_path / "d.csv", tmp_path / "p.json"
    write_sensors(data, Sensors(EXP1.problem.sensors.z, strains))
    write_problem(prob, EXP1.problem.plate, EXP1.problem.search)
    if level is not None:
        doc = json.loads(prob.read_text())
        doc["noise"] = {"level": level}
        prob.write_text(json.dumps(doc))
    return str(data), str(prob)


def _cli(capsys, *argv: str) -> tuple[int, str]:
    rc = cli.main(["detect", *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out


def test_a_faulty_sensor_is_said_first_named_and_left_out(tmp_path, capsys):
    """One sensor off by 30 % at 1 % noise: the fit is not explained, the sensor is named
    with its position, and the fit without it explains the other sensors."""
    rng = np.random.default_rng(7)
    strains = add_noise(EXP1.problem.sensors.strains, 0.01, rng)
    strains[3] *= 1.3
    data, prob = _case(tmp_path, strains, 0.01)
    rc, out = _cli(capsys, "--data", data, "--problem", prob, "--max-generations", "60")
    lines = out.splitlines()
    assert rc == 0 and lines[0].startswith("WARNING: The model does not explain the data")
    z = EXP1.problem.sensors.z[3]
    assert f"sensor 3 at ({z.real:g}, {z.imag:g})" in lines[0]
    assert "strategy      ga-trefftz" in out  # the default on a user's data
    assert "noise         level m = 0.01, given with the data (problem JSON)" in out
    without = next(line for line in lines if line.startswith("without"))
    assert "sensors 3:" in without and "explains the other sensors" in without


def test_json_carries_the_adequacy_and_the_noise_in_use(tmp_path, capsys):
    data, prob = _case(tmp_path, EXP1.problem.sensors.strains, None)
    rc, out = _cli(capsys, "--data", data, "--problem", prob, "--max-generations", "30",
                   "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["strategy"] == "ga-trefftz" and doc["warnings"] == []
    assert doc["noise"] == {"level": None, "source": "unknown"}
    a = doc["adequacy"]
    assert a["adequate"] and a["noise"] == 0.10 and not a["noise_given"] and a["dof"] == 26
    assert doc["posterior"] is None and doc["converged"] in (True, False)


def test_the_posterior_on_the_command_line(tmp_path, capsys):
    rc, out = _cli(capsys, "--experiment", "1", "--strategy", "ga-trefftz", "--noise", "0.05",
                   "--posterior", "--json", "--plot", str(tmp_path / "p.png"))
    doc = json.loads(out)
    post = doc["posterior"]
    assert rc == 0 and post["identifiable"] and len(post["modes"]) == 1
    mode = post["modes"][0]
    assert mode["probability"] > 0.95 and np.shape(mode["cov"]) == (4, 4)
    assert post["evaluations"] > 0 and post["cpu_seconds"] > 0
    assert doc["noise"] == {"level": 0.05, "source": "added"}
    assert (tmp_path / "p.png").stat().st_size > 10_000
    assert (tmp_path / "p_corner.png").stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["--posterior-budget", "0"], "--posterior-budget must be a positive integer"),
    (["--assumed-noise", "0"], "--assumed-noise must be a level m in (0, 1]"),
    (["--assumed-noise", "1.5"], "--assumed-noise must be a level m in (0, 1]"),
    (["--model-error", "-0.1"], "--model-error must be a relative model error in [0, 1), got -0.1"),
    (["--model-error", "1"], "--model-error must be a relative model error in [0, 1), got 1.0"),
    (["--max-sensors", "3"], "--max-sensors must be at least 4 (a crack has 4 unknowns), got 3"),
])
def test_bad_assessment_options_are_refused_by_name(capsys, argv, message):
    rc = cli.main(["detect", "--experiment", "1", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err


def test_the_assessment_sees_the_data_the_search_saw():
    """The command line draws --noise as detect does (the seed's third stream): a search on
    those data without noise is the search with the noise, crack for crack."""
    m, seed, stops = 0.05, 4, StopRules(noise=0.05)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])
    noisy = add_noise(EXP1.problem.sensors.strains, m, rng)
    a = detect(None, EXP1.problem, "ga-trefftz", seed, noise=m, stops=stops, max_generations=25)
    b = detect(noisy, EXP1.problem, "ga-trefftz", seed, stops=stops, max_generations=25)
    assert a.outcome["refined"]["x_plus"] == b.outcome["refined"]["x_plus"]
    assert a.population.equals(b.population)
    report = assess(a, EXP1.problem, noisy, m, noise_source="added")
    assert report.crack.as_array().tolist() == reported_crack(b).as_array().tolist()
    assert report.adequacy.adequate and report.to_dict()["noise"]["source"] == "added"
    with pytest.raises(ValueError, match="noise_source must be one of"):
        assess(a, EXP1.problem, noisy, m, noise_source="guessed")


def test_a_target_for_scoring_only_reports_E_without_setting_the_stop(tmp_path, capsys):
    """``--score-only`` (issue 21): the problem's target does not set the radius stop (the
    search runs as without a target) and E against it is reported, equal to eq. (20) of the
    reported crack; without a target the option is refused by name."""
    data, prob = _case(tmp_path, EXP1.problem.sensors.strains, None)
    doc = json.loads(open(prob).read())
    t = EXP1.crack
    doc["target"] = {"tip_plus": [t.tip_plus.real, t.tip_plus.imag],
                     "tip_minus": [t.tip_minus.real, t.tip_minus.imag]}
    scored_prob = tmp_path / "target.json"
    scored_prob.write_text(json.dumps(doc))
    rc, out = _cli(capsys, "--data", data, "--problem", str(scored_prob), "--score-only",
                   "--max-generations", "25", "--json")
    res = json.loads(out)
    assert rc == 0 and res["stop"] != "radius" and res["detection_error"] is None
    scored = Crack(complex(*res["score"]["tip_plus"]), complex(*res["score"]["tip_minus"]))
    assert scored == t and res["score"]["stop"] is False
    best = Crack(complex(res["x_plus"], res["y_plus"]), complex(res["x_minus"], res["y_minus"]))
    assert res["score"]["detection_error"] == pytest.approx(detection_error(best, t), rel=1e-12)
    assert res["score"]["refined_detection_error"] < 0.05
    rc, out = _cli(capsys, "--data", data, "--problem", str(scored_prob), "--score-only",
                   "--max-generations", "25")
    assert rc == 0 and "against the target, given for scoring only" in out
    rc = cli.main(["detect", "--data", data, "--problem", prob, "--score-only"])
    assert rc == 2 and "--score-only needs a problem JSON" in capsys.readouterr().err
