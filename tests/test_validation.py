"""Bad input at every entrance gives a clear message (never a traceback, a hang or a silent
wrong answer): the command line, the problem JSON, the sensor CSV and the Python API."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import holocrack as hc
from holocrack import checks, cli, cli_detect, detect
from holocrack.ga import GAParameters
from holocrack.io import read_sensors, write_sensors
from holocrack.objective import add_noise
from holocrack.problem import Plate, Problem, SearchSpace
from holocrack.problem_io import load_case, read_problem, write_problem
from holocrack.xfem import XFEMModel

E1 = hc.experiment(1)


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


@pytest.mark.parametrize("argv, message", [
    (["--model", "xfem", "--mesh-size", "0.7"], "XFEM mesh_size must be in (0, 0.25]"),
    (["--model", "xfem", "--mesh-size", "1e6"], "XFEM mesh_size must be in (0, 0.25]"),
    (["--model", "xfem", "--mesh-size", "0"], "XFEM mesh_size must be in (0, 0.25]"),
    (["--model", "xfem", "--mesh-size", "0.0005"], "the sparse solve of 4000 x 4000 elements needs about"),
    (["--model", "xfem", "--epochs", "5"], "--epochs applies to --model hnn, not to --model xfem"),
    (["--model", "hnn", "--mesh-size", "0.1"], "--mesh-size applies to --model xfem, not to"),
    (["--model", "xfem", "--kernel", "c"], "--kernel applies to --model hnn"),
    (["--model", "fem", "--compile"], "--compile applies to --model hnn"),
    (["--seed", "99999999999999999999999"], "--seed must be an integer in [0, 2^64)"),
    (["--seed", "-1"], "--seed must be an integer in [0, 2^64), got -1"),
    (["--threads", "0"], "--threads must be at least 1, got 0"),
    (["--epochs", "0"], "--epochs must be at least 1, got 0"),
    (["--model", "xfem", "--crack=-0.8,0.8,0.4,0.8"], "sensor 0 at (-0.8, 0.8) lies on the --crack"),
    (["--model", "fem", "--crack=-0.8,0.8,0.4,0.8"], "sensor 0 at (-0.8, 0.8) lies on the --crack"),
    (["--model", "hnn", "--crack=-0.8,0.8,0.4,0.8"], "sensor 0 at (-0.8, 0.8) lies on the --crack"),
])
def test_forward_refuses(capsys, argv, message):
    rc, out, err = _cli(capsys, "forward", "--experiment", "1", *argv)
    assert rc == 2 and out == ""
    assert message in err


def test_forward_without_a_c_compiler_says_so(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("HOLOCRACK_CACHE", str(tmp_path / "cache"))
    from holocrack import hnn_c

    hnn_c.load.cache_clear()
    try:
        rc, _, err = _cli(capsys, "forward", "--experiment", "1", "--kernel", "c", "--epochs", "1")
    finally:
        hnn_c.load.cache_clear()
    assert rc == 2 and "error:" in err and "no-such-cc" in err


def test_reference_to_an_unwritable_folder(capsys, tmp_path):
    (tmp_path / "f").write_text("")
    rc, _, err = _cli(capsys, "reference", "--out", str(tmp_path / "f" / "out"))
    assert rc == 1 and err.startswith("holocrack reference: error: ") and "cannot write" in err


@pytest.mark.parametrize("argv, message", [
    (["--noise", "nan"], "--noise must be a noise level m in [0, 1] (eq. (19), 0.05 is 5 %), "
                         "got nan"),
    (["--noise", "-0.05"], "--noise must be a noise level m in [0, 1]"),
    (["--noise", "5"], "--noise must be a noise level m in [0, 1]"),
    (["--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    (["--max-generations", "-2"], "--max-generations must be at least 0, got -2"),
    (["--plot", "{tmp}"], "--plot {tmp}: is a directory; expected a file name"),
    (["--plot", "{tmp}/no/x.png"], "--plot {tmp}/no/x.png: the folder {tmp}/no does not exist"),
    (["--plot", "{tmp}/x.xyz"], "--plot {tmp}/x.xyz: unknown file type '.xyz'; expected one of"),
    (["--plot", "{tmp}/x"], "--plot {tmp}/x: unknown file type '(no extension)'"),
    (["--plot", "/proc/x.png"], "--plot /proc/x.png: cannot write in /proc"),
    (["--records", "{tmp}"], "--records {tmp}: is a directory; expected a file name"),
    (["--records", "{tmp}/f/r.json"], "--records {tmp}/f/r.json: the folder {tmp}/f does not exist"),
])
def test_detect_refuses_before_searching(capsys, tmp_path, argv, message):
    (tmp_path / "f").write_text("")
    argv = [a.format(tmp=tmp_path) for a in argv]
    rc, out, err = _cli(capsys, "detect", "--experiment", "1", *argv)
    assert rc == 2 and out == ""
    assert err.startswith("holocrack detect: error: ") and message.format(tmp=tmp_path) in err


def test_a_failed_write_after_the_search_keeps_the_result(capsys, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli_detect, "plot_detection", broken)
    records = tmp_path / "run.json"
    rc, out, err = _cli(capsys, "detect", "--experiment", "1", "--strategy", "ga-xfem",
                        "--max-generations", "1", "--json", "--plot", str(tmp_path / "p.png"),
                        "--records", str(records))
    assert rc == 1
    assert json.loads(out)["generations"] == 1  # the result is printed
    assert records.is_file()  # the other output is written
    assert (f"--plot {tmp_path / 'p.png'}: cannot write (No space left on device); the result "
            f"above is complete") in err


# -- the problem JSON and the sensor CSV ------------------------------------------------------


@pytest.mark.parametrize("text, message", [
    ('{"plate": {"L": 1.0, "L": 2.0}}', "key 'L' is given twice in one object"),
    ('{"search": {"min_length": 0.1}, "search": {}}', "key 'search' is given twice"),
    ('{"search": {"x_min": -0.1, "x_max": 0.1, "y_min": -0.1, "y_max": 0.1, "min_length": 0.5}}',
     "SearchSpace holds no crack of min_length 0.5: the box's diagonal is 0.282843"),
])
def test_problem_json_refuses(tmp_path, text, message):
    path = tmp_path / "p.json"
    path.write_text(text)
    with pytest.raises(ValueError) as e:
        read_problem(path)
    assert str(e.value).startswith(f"{path}") and message in str(e.value)


def test_non_utf8_and_bom(tmp_path):
    write_sensors(tmp_path / "s.csv", E1.problem.sensors)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "s.csv").read_bytes())
    np.testing.assert_array_equal(read_sensors(bom).strains, E1.problem.sensors.strains)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("id,x,y,eps_xx,eps_yy,gamma_xy # \u00e9\n".encode("latin-1"))
    with pytest.raises(ValueError) as e:
        read_sensors(latin)
    assert str(e.value).startswith(f"{latin}: sensor data is not UTF-8 text (byte 0xe9 at offset")
    (tmp_path / "p.json").write_bytes(b'{"plate": {"L": 1.0}} \xff')
    with pytest.raises(ValueError, match="p.json: the problem is not UTF-8 text"):
        read_problem(tmp_path / "p.json")


def test_a_column_given_twice_is_refused(tmp_path):
    write_sensors(tmp_path / "s.csv", E1.problem.sensors)
    lines = (tmp_path / "s.csv").read_text().splitlines()
    lines = [f"{line},{line.split(',')[3]}" for line in lines]  # eps_xx once more
    (tmp_path / "s.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError) as e:
        read_sensors(tmp_path / "s.csv")
    assert str(e.value) == f"{tmp_path / 's.csv'}, line 1: column(s) 'eps_xx' given twice; each column once"


def test_a_large_sensor_csv_is_streamed_within_its_size(tmp_path):
    """20,000 rows: the reader's peak Python memory stays below the file's size."""
    import tracemalloc

    n = 20_000
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.9, 0.9, (n, 2))
    big = hc.Sensors(xy[:, 0] + 1j * xy[:, 1], rng.standard_normal((n, 3)))
    write_sensors(tmp_path / "big.csv", big)
    size = (tmp_path / "big.csv").stat().st_size
    tracemalloc.start()
    got = read_sensors(tmp_path / "big.csv")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_array_equal(got.strains, big.strains)
    assert peak < size, (peak, size)


@pytest.mark.parametrize("edit, message", [
    (lambda lines: lines + [lines[3]], "line 12: a sensor at (0.0, 0.8) is already on line 4"),
    (lambda lines: lines + ["11,0.0,0.8,0.1,0.2,0.3,0.0,0.0"], "line 12: a sensor at (0.0, 0.8) is already "
                                                      "on line 4"),
])
def test_duplicated_or_conflicting_sensors_are_refused(tmp_path, edit, message):
    write_sensors(tmp_path / "s.csv", E1.problem.sensors)
    lines = (tmp_path / "s.csv").read_text().splitlines()
    (tmp_path / "s.csv").write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(ValueError) as e:
        read_sensors(tmp_path / "s.csv")
    assert str(e.value) == f"{tmp_path / 's.csv'}, {message}; each sensor position once"


def test_a_sensor_on_the_target_crack_is_refused(tmp_path):
    target = hc.Crack(complex(-0.4, 0.8), complex(0.3, 0.8))
    write_sensors(tmp_path / "s.csv", E1.problem.sensors)
    write_problem(tmp_path / "p.json", E1.problem.plate, E1.problem.search, target)
    with pytest.raises(ValueError) as e:
        load_case(tmp_path / "s.csv", tmp_path / "p.json")
    assert str(e.value).startswith(f"{tmp_path / 's.csv'}, line 3: sensor 1 at (-0.4, 0.8) lies on "
                                   f"the target crack of {tmp_path / 'p.json'}")


# -- the Python API ---------------------------------------------------------------------------

FAST = {"max_generations": 1}


@pytest.mark.parametrize("change, message", [
    ({"measurements": np.full((10, 3), np.nan)}, "measured strains are not finite at sensor 0, column 0"),
    ({"measurements": np.zeros((10, 3))}, "measured strains are all zero"),
    ({"noise": float("nan")}, "noise must be a noise level m in [0, 1]"),
    ({"noise": -0.05}, "noise must be a noise level m in [0, 1]"),
    ({"seed": 1.7}, "seed must be a non-negative integer, got 1.7"),
    ({"seed": -1}, "seed must be a non-negative integer, got -1"),
    ({"seed": True}, "seed must be a non-negative integer, got True"),
    ({"epochs": 0}, "GAParameters.epochs must be a positive integer (or None), got 0"),
    ({"n_initial": None}, "GAParameters.n_initial must be a positive integer, got None"),
    ({"delta": "0.1"}, "GAParameters.delta must be a positive number, got '0.1'"),
    ({"radius_": 1}, "detect: unknown GA parameter"),
    ({"search": SearchSpace(-0.5, 0.5, 0.0, 1e-6, 0.1)},
     "its y side 1e-06 is narrower than the mutation step GAParameters.delta x L = 0.1"),
    ({"search": SearchSpace(-0.05, 0.05, -0.05, 0.05, 0.1414), "target": None},
     "random cracks in a row were shorter than min_length = 0.1414"),
    ({"plate": Plate(traction=0.0)}, "Plate.traction is 0: an unloaded plate has zero strain"),
    ({"target": hc.Crack(0.95 + 0j, 0.5 + 0j)}, "no admissible crack can meet the radius stop"),
    ({"target": hc.Crack(0.01 + 0j, -0.01 + 0j)}, "or shorter than its min_length"),
])
def test_detect_refuses_before_evaluating(change, message):
    change = dict(change)
    p = E1.problem
    problem = Problem(change.pop("plate", p.plate), p.sensors,
                      change.pop("search", SearchSpace(-0.8, 0.8, -0.8, 0.8, 0.1)))
    kwargs = {"target": E1.crack, "strategy": "ga-xfem", **FAST, **change}
    measurements = kwargs.pop("measurements", None)
    with pytest.raises(ValueError) as e:
        detect(measurements, problem, **kwargs)
    assert message in str(e.value)


def test_f_switch_none_never_switches():
    run = detect(None, E1.problem, "ga-xfem-modified", 0, target=E1.crack, max_generations=2,
                 f_switch=None)
    assert run.outcome["switch_generation"] is None
    assert (run.generations["phase"] == "long").all()


def test_the_api_refuses_a_point_on_the_crack_for_every_model():
    z = np.array([0.1 + 0.0j, 0.5 + 0.5j])
    model = XFEMModel(E1.problem)
    with pytest.raises(ValueError, match=r"point 0 at \(0.1, 0\) lies on the crack 0"):
        model.evaluate([E1.crack], points=z)
    p = replace(E1.problem, sensors=hc.Sensors(np.array([0.2 + 0.0j, 0.5 + 0.5j])))
    with pytest.raises(ValueError, match=r"sensor 0 at \(0.2, 0\) lies on the crack 0"):
        XFEMModel(p).evaluate([E1.crack])


def test_ga_parameters_reject_bad_values():
    with pytest.raises(ValueError, match="GAParameters.epochs_short must be a positive integer"):
        GAParameters(epochs_short=0)
    with pytest.raises(ValueError, match=r"GAParameters.p_mutation must be in \[0, 1\], got 1.5"):
        GAParameters(p_mutation=1.5)


# -- data that cannot determine a crack, or are on the wrong scale (issue 20) ------------------


def _user_case(tmp_path, strains: np.ndarray, n: int | None = None, level: float | None = None,
               target: bool = False) -> tuple[str, str]:
    """Experiment I's first ``n`` sensors with ``strains`` as a user's CSV and problem JSON."""
    s = E1.problem.sensors
    n = len(s.z) if n is None else n
    data, prob = tmp_path / "s.csv", tmp_path / "p.json"
    write_sensors(data, hc.Sensors(s.z[:n], strains[:n]))
    write_problem(prob, E1.problem.plate, E1.problem.search, E1.crack if target else None)
    if level is not None:
        doc = json.loads(prob.read_text())
        doc["noise"] = {"level": level}
        prob.write_text(json.dumps(doc))
    return str(data), str(prob)


@pytest.fixture
def no_search(monkeypatch):
    """``detect`` of the command line fails the test: what is refused is refused before."""

    def searched(*args, **kwargs):
        raise AssertionError("the search started")

    monkeypatch.setattr(cli_detect, "detect", searched)


def test_one_sensor_is_refused_before_the_search(capsys, tmp_path, no_search):
    data, prob = _user_case(tmp_path, E1.problem.sensors.strains, n=1)
    rc, out, err = _cli(capsys, "detect", "--data", data, "--problem", prob)
    assert rc == 2 and out == ""
    assert err == (f"holocrack detect: error: {data}: 1 sensor(s) give 3 values, fewer than "
                   f"the 4 unknowns of a crack (the x and y of its two tips): these data cannot "
                   f"determine a crack; give at least 2 sensors (more to tell the crack from the "
                   f"noise)\n")


def test_the_api_refuses_what_the_command_line_refuses():
    """detect itself: one sensor, microstrain data, a refine that is not a bool."""
    p = E1.problem
    one = Problem(p.plate, hc.Sensors(p.sensors.z[:1], p.sensors.strains[:1]), p.search)
    with pytest.raises(ValueError, match=r"^the measured strains: 1 sensor\(s\) give 3 values, "
                                         r"fewer than the 4 unknowns of a crack"):
        detect(None, one, "ga-trefftz", max_generations=0)
    with pytest.raises(ValueError, match=r"^detect: measurements: the measured strains .* are "
                                         r"9.8\de\+05 times .*microstrain\? multiply by 1e-6"):
        detect(p.sensors.strains * 1e6, p, "ga-trefftz", max_generations=0)
    with pytest.raises(ValueError, match="detect: refine must be True, False or None"):
        detect(None, p, "ga-trefftz", refine="no", max_generations=0)


@pytest.mark.parametrize("factor, hint", [
    (100.0, "(per cent? divide by 100;"),
    (1e6, "(microstrain? multiply by 1e-6;"),
    (1e154, "(off by about 1e154;"),
    (1e300, "(off by about 1e300;"),
    (1e-300, "(off by about 1e-300;"),
    (1e-2, "(off by about 1e-2;"),
])
def test_strains_on_a_wrong_scale_are_refused_before_the_search(capsys, tmp_path, no_search,
                                                               factor, hint):
    data, prob = _user_case(tmp_path, E1.problem.sensors.strains * factor)
    with np.errstate(all="raise"):  # no overflow nor underflow on the way
        rc, out, err = _cli(capsys, "detect", "--data", data, "--problem", prob)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"holocrack detect: error: {data}: the measured strains (RMS ")
    assert f"more than a factor {checks.SCALE_LIMIT:g} off: the data are likely in other " \
           f"units than plain strain {hint}" in err
    assert "or the problem JSON's load or material is not theirs" in err


def test_every_shipped_case_is_on_the_scale_of_its_plate():
    """Within the band by far: the largest ratio (a crack nearly the box diagonal) is 2.43."""
    from holocrack.cases import CASES, case_paths

    problems = [(f"experiment {n}", hc.experiment(n).problem) for n in (1, 2, 3)]
    problems += [(name, load_case(*case_paths(name))[0]) for name in CASES]
    assert len(problems) == 21
    for name, problem in problems:
        checks.check_scale(problem, problem.sensors.strains, name)
        # a tenth of the band either way still passes: the band is far from every case
        for factor in (checks.SCALE_LIMIT / 10, 10 / checks.SCALE_LIMIT):
            scaled = replace(problem, sensors=hc.Sensors(problem.sensors.z,
                                                         problem.sensors.strains * factor))
            checks.check_scale(scaled, scaled.sensors.strains, name)


def test_records_are_strict_json_when_the_sensors_cannot_determine_the_crack(capsys, tmp_path,
                                                                            monkeypatch):
    """An uncertainty the sensors cannot determine is NaN: ``--records`` writes null."""
    from holocrack import refine
    from holocrack.run import Run

    monkeypatch.setattr(refine, "COND_LIMIT", 1.0)  # every Jacobian is too ill-conditioned
    path = tmp_path / "run.json"
    rc, out, _ = _cli(capsys, "detect", "--experiment", "1", "--strategy", "ga-trefftz",
                      "--max-generations", "2", "--records", str(path))
    assert rc == 0 and "no uncertainty: the sensors cannot determine the crack" in out

    def refuse(name):
        raise AssertionError(f"{name} is not JSON")

    doc = json.loads(path.read_text(), parse_constant=refuse)
    u = doc["outcome"]["refined"]["uncertainty"]
    assert u["identifiable"] is False and u["std"] == [None] * 4
    run = Run.from_json(path.read_text())
    assert run.outcome["best_fitness"] == doc["outcome"]["best_fitness"]
    assert len(run.population) == len(doc["population"]["fitness"])


def test_the_problem_jsons_noise_level_is_used_with_a_target_too(capsys, tmp_path):
    rng = np.random.default_rng(3)
    strains = add_noise(E1.problem.sensors.strains, 0.05, rng)
    data, prob = _user_case(tmp_path, strains, level=0.05, target=True)
    rc, out, _ = _cli(capsys, "detect", "--data", data, "--problem", prob, "--max-generations",
                      "30", "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["noise"] == {"level": 0.05, "source": "given"}
    u = doc["refined"]["uncertainty"]
    assert u["sigma"] == 0.05 and u["sigma_estimated"] is False  # not the residual's estimate
    assert doc["stops"]["noise"] == 0.05 and doc["detection_error"] is not None
    rc, out, _ = _cli(capsys, "detect", "--data", data, "--problem", prob, "--max-generations",
                      "30")
    assert "noise         level m = 0.05, given with the data (problem JSON)" in out
    assert "noise level m = 0.05, given)" in out


def test_a_trefftz_evaluation_larger_than_the_memory_is_refused(monkeypatch):
    """The estimate (BYTES_PER_TERM per crack, point and basis term at the largest degree)
    against the memory available: refused by name before any allocation (estimates below
    CHECKED_FROM pass unasked)."""
    from holocrack import checks as ck
    from holocrack.trefftz import BYTES_PER_TERM, TrefftzModel

    monkeypatch.setattr(ck, "available_memory", lambda: 2.0**20)  # 1 MiB left
    z = np.linspace(-0.9, 0.9, 30_000) + 0.5j
    need = BYTES_PER_TERM * 2 * z.size * 49
    assert need > ck.CHECKED_FROM
    need /= 2**30
    with pytest.raises(ValueError, match=rf"^the Trefftz model at 30000 points for 2 crack\(s\) "
                                         rf"needs about {need:.1f} GiB, more than the 0.0 GiB "
                                         rf"available; evaluate fewer points"):
        TrefftzModel(E1.problem).evaluate([E1.crack, E1.crack], points=z)


@pytest.mark.parametrize("make, message", [
    (lambda: Plate(lam=-5.0), r"Plate.lam=-5.0 with mu=1.0 is not an elastic material: its bulk "
                              r"modulus lam \+ 2 mu / 3 is not positive"),
    (lambda: hc.experiment(1.0), r"experiment must be one of \(1, 2, 3\), got 1.0"),
    (lambda: hc.experiment(True), r"experiment must be one of \(1, 2, 3\), got True"),
    (lambda: E1.problem.check_crack(hc.Crack(0.999 + 0j, -0.999 + 0j)),
     r"crack tip \(0.999\+0j\) is 0.001 from the plate's boundary, less than 0.02 L: no model "
     r"resolves so thin a ligament; a crack through the boundary is an edge crack"),
])
def test_silent_inputs_are_refused_by_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()
    Plate(lam=-0.6)  # just above -2 mu / 3: Poisson's ratio near -1, an elastic material


def test_a_saved_run_is_strict_json(tmp_path):
    """Run.save writes a NaN (an uncertainty the sensors cannot determine) as null."""
    run = detect(None, E1.problem, "ga-trefftz", max_generations=0, refine=False)
    run.outcome["best_fitness_std"] = float("nan")
    run.save(tmp_path / "r.json")
    text = (tmp_path / "r.json").read_text()
    assert "NaN" not in text and json.loads(text)["outcome"]["best_fitness_std"] is None
    assert hc.Run.from_json(text).outcome["x_plus"] == run.outcome["x_plus"]
