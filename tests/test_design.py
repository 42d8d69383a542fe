"""Where to put the sensors (holocrack.design, ``holocrack design``): the greedy step's
determinant-lemma gain equals the direct log det; the proposed layout beats experiment I's
on other random cracks; bad options refused by name."""

from __future__ import annotations

import json

import numpy as np
import pytest

from holocrack import design
from holocrack.cli import main
from holocrack.experiments import experiment
from holocrack.problem_io import write_problem

EXP1 = experiment(1, load_data=False).problem


def test_the_gain_is_the_log_det_increase():
    """``log det(M + A^T A) - log det M`` by the lemma, against numpy's log det."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(4, 7, 3, 4))
    M = np.stack([a.T @ a + 0.1 * np.eye(4) for a in rng.normal(size=(4, 6, 4))])
    gains = design._gains(J, np.linalg.inv(M))
    direct = np.array([np.mean([np.linalg.slogdet(M[k] + J[k, c].T @ J[k, c])[1]
                                - np.linalg.slogdet(M[k])[1] for k in range(4)]) for c in range(7)])
    np.testing.assert_allclose(gains, direct, rtol=1e-12)


def test_the_proposal_beats_experiment_one_on_other_cracks():
    cracks = design.design_cracks(EXP1.search, 12, 0)
    sensors = design.propose(EXP1.plate, EXP1.search, 10, cracks)
    assert len(set(sensors)) == 10
    check = design.design_cracks(EXP1.search, 20, 1)
    ours = design.tip_spread(EXP1.plate, EXP1.search, sensors, check, 0.05)
    theirs = design.tip_spread(EXP1.plate, EXP1.search, EXP1.sensors.z, check, 0.05)
    assert np.isfinite(ours).all() and np.nanmedian(ours) < 0.85 * np.nanmedian(theirs)
    # the spread scales with the noise level (linearised: exactly)
    np.testing.assert_allclose(design.tip_spread(EXP1.plate, EXP1.search, sensors, check[:3], 0.10),
                               2 * ours[:3], rtol=1e-9)


def test_design_command_and_its_refusals(tmp_path, capsys):
    prob = tmp_path / "p.json"
    write_problem(prob, EXP1.plate, EXP1.search)
    out = tmp_path / "d.csv"
    assert main(["design", "--problem", str(prob), "--sensors", "4", "--cracks", "4", "--grid", "9",
                 "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["sensors"]) == 4 and doc["spread"]["cracks"] == 4
    assert out.read_text().splitlines()[0] == "x,y" and len(out.read_text().splitlines()) == 5
    for argv, message in ((["--sensors", "0"], "--sensors must be at least 1"),
                          (["--sensors", "3", "--noise", "0"], "--noise must be a level"),
                          (["--sensors", "3", "--grid", "1"], "--grid at least 2"),
                          (["--sensors", "100", "--grid", "9"], "between 1 and the 81 candidates")):
        assert main(["design", "--problem", str(prob), *argv]) == 2
        assert message in capsys.readouterr().err
    with pytest.raises(ValueError, match="at least one crack"):
        design.propose(EXP1.plate, EXP1.search, 2, [])
