"""The command line: ``python -m holocrack forward``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

import holocrack as hc


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "holocrack", *args], capture_output=True, text=True)


def test_forward_json_is_one_object_with_sensor_strains_and_sifs():
    p = _run("forward", "--experiment", "2", "--epochs", "20", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert len(out["sensors"]) == 16
    exp = hc.experiment(2)
    z = np.array([s["x"] + 1j * s["y"] for s in out["sensors"]])
    np.testing.assert_allclose(z, exp.problem.sensors.z)
    assert 0.5 < out["K_I"][0] < 1.5 and abs(out["K_II"][0]) < 0.2
    assert out["loss"] > 0 and out["cpu_seconds"] > 0
    assert out["fitness_vs_reference"] < 0.2


def test_forward_xfem_matches_the_shipped_reference():
    p = _run("forward", "--experiment", "3", "--model", "xfem", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["fitness_vs_reference"] < 2e-4
    assert out["loss"] is None


def test_forward_refuses_a_bad_crack_with_a_clear_message():
    p = _run("forward", "--experiment", "1", "--crack", "0.1,0.2,0.3")
    assert p.returncode == 2
    assert "X1,Y1,X2,Y2" in p.stderr and "Traceback" not in p.stderr
    p = _run("forward", "--experiment", "1", "--crack", "0.1,0.2,1.5,0.0", "--model", "xfem")
    assert p.returncode == 2
    assert "not strictly inside the plate" in p.stderr and "Traceback" not in p.stderr


def test_forward_on_a_users_data_puts_the_measured_strains_beside_the_models(tmp_path, capsys):
    """``forward --data --problem`` (issue 21): the model's strains at the CSV's sensors beside
    the measured ones, F between them (eq. (13)), the crack from --crack or the JSON's
    target; experiment I's data through the user's route give experiment I's numbers."""
    from holocrack.cli import main
    from holocrack.io import write_sensors
    from holocrack.objective import fitness
    from holocrack.problem_io import write_problem

    exp = hc.experiment(1)
    data, prob = tmp_path / "d.csv", tmp_path / "p.json"
    write_sensors(data, exp.problem.sensors)
    write_problem(prob, exp.problem.plate, exp.problem.search, exp.crack)
    assert main(["forward", "--data", str(data), "--problem", str(prob), "--model", "trefftz",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    model = np.array([[s[c] for c in ("eps_xx", "eps_yy", "gamma_xy")] for s in out["sensors"]])
    measured = np.array([[s[f"measured_{c}"] for c in ("eps_xx", "eps_yy", "gamma_xy")]
                         for s in out["sensors"]])
    np.testing.assert_array_equal(measured, exp.problem.sensors.strains)
    assert out["fitness_vs_reference"] == fitness(model, measured) < 1e-6
    assert main(["forward", "--experiment", "1", "--model", "trefftz", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["K_I"] == out["K_I"]
    assert main(["forward", "--data", str(data), "--model", "trefftz"]) == 2
    assert "go together" in capsys.readouterr().err
    write_problem(prob, exp.problem.plate, exp.problem.search)  # no target
    assert main(["forward", "--data", str(data), "--problem", str(prob)]) == 2
    assert "--crack X1,Y1,X2,Y2 is needed" in capsys.readouterr().err
