"""Studies: keys, read back instead of recomputed, resume after a kill, process count."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from holocrack import detect
from holocrack.experiments import experiment
from holocrack.io import write_sensors
from holocrack.problem_io import write_problem
from holocrack.provenance import differences
from holocrack.study import RunSpec, load_spec_case, outcomes, run_key, run_study

SPECS = [RunSpec("ga-xfem", seed, ga={"max_generations": 4}) for seed in range(3)]
TIMING = ("cpu_seconds", "wall_seconds")


def _same(a, b):
    oa = {k: v for k, v in a.outcome.items() if k not in TIMING}
    ob = {k: v for k, v in b.outcome.items() if k not in TIMING}
    assert oa == ob
    assert a.population.equals(b.population)
    cols = [c for c in a.generations.columns if c not in TIMING]
    assert a.generations[cols].equals(b.generations[cols])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("reference")
    return d, run_study(SPECS, d, processes=1, progress=False)


def test_keys(tmp_path):
    k = run_key(SPECS[0])
    assert len(k) == 64 and k == run_key(RunSpec("ga-xfem", 0, ga={"max_generations": 4}))
    others = [
        RunSpec("ga-xfem", 1, ga={"max_generations": 4}),
        RunSpec("ga-xfem-modified", 0, ga={"max_generations": 4}),
        RunSpec("ga-xfem", 0, ga={"max_generations": 5}),
        RunSpec("ga-xfem", 0, noise=0.05, ga={"max_generations": 4}),
        RunSpec("ga-xfem", 0, ga={"max_generations": 4}, model={"mesh_size": 0.1}),
        RunSpec("ga-xfem", 0, experiment=2, ga={"max_generations": 4}),
    ]
    assert len({k, *map(run_key, others)}) == 7
    # the full parameter set: a default spelled out is the same run
    assert run_key(RunSpec("ga-xfem", 0)) == run_key(RunSpec("ga-xfem", 0, ga={"delta": 0.1}))
    # against the strategy's own defaults: GA-Trefftz's restarts are part of its key
    tre = RunSpec("ga-trefftz", 0)
    assert run_key(tre) == run_key(RunSpec("ga-trefftz", 0, ga={"polish": True, "restart": 10}))
    assert run_key(tre) != run_key(RunSpec("ga-trefftz", 0, ga={"polish": False}))
    # a user case is keyed by content, not by file name
    e = experiment(1)
    for name in ("a", "b"):
        write_sensors(tmp_path / f"{name}.csv", e.problem.sensors)
        write_problem(tmp_path / f"{name}.json", e.problem.plate, e.problem.search, e.crack)
    a, b = (RunSpec("ga-xfem", 0, experiment=None, data=str(tmp_path / f"{n}.csv"),
                    problem=str(tmp_path / f"{n}.json")) for n in ("a", "b"))
    assert run_key(a) == run_key(b) == run_key(RunSpec("ga-xfem", 0))
    with pytest.raises(ValueError, match="either experiment"):
        RunSpec("ga-xfem", 0, experiment=1, data="x.csv", problem="x.json")
    with pytest.raises(ValueError, match="max_generations"):
        RunSpec("ga-xfem", 0, ga={"max_generations": -1})


def test_read_back_not_recomputed(reference):
    d, runs = reference
    files = sorted(d.glob("*.json"))
    assert len(files) == 3
    stamp = {f: f.stat().st_mtime_ns for f in files}
    t0 = time.perf_counter()
    again = run_study(SPECS, d, processes=2, progress=False)
    assert time.perf_counter() - t0 < 2.0
    assert {f: f.stat().st_mtime_ns for f in files} == stamp
    for a, b in zip(runs, again, strict=True):
        assert a.outcome == b.outcome
    table = outcomes(runs)
    assert table.seed.tolist() == [0, 1, 2] and (table["ga.max_generations"] == 4).all()
    assert table.key.tolist() == [run_key(s) for s in SPECS]


def test_resume_after_kill_and_process_count(reference, tmp_path):
    _, ref = reference
    code = (
        "import sys; from holocrack.study import RunSpec, run_study; "
        "run_study([RunSpec('ga-xfem', s, ga={'max_generations': 4}) for s in range(3)], "
        "sys.argv[1], processes=1, progress=False)"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    # its own session: the kill takes the study and its spawn worker at once
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob("*.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, "the study ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = sorted(tmp_path.glob("*.json"))
    assert 1 <= len(done) < 3
    stamp = {f: f.stat().st_mtime_ns for f in done}
    # resume with two processes: only the missing runs are computed, the same numbers
    runs = run_study(SPECS, tmp_path, processes=2, progress=False)
    assert {f: f.stat().st_mtime_ns for f in done} == stamp
    assert len(list(tmp_path.glob("*.json"))) == 3
    for a, b in zip(ref, runs, strict=True):
        _same(a, b)


PAPER_STORE = Path(__file__).resolve().parents[1] / "results" / "paper"
#: The stored GA-XFEM run with the fewest evaluations (129) of the committed paper store.
STORED = RunSpec("ga-xfem", 4, experiment=3, model={"mesh_size": 0.06})


def test_a_stored_paper_run_is_read_back_untouched_and_recomputes_to_round_off(capsys):
    path = PAPER_STORE / f"{run_key(STORED)}.json"
    stamp = path.stat().st_mtime_ns
    (stored,) = run_study([STORED], PAPER_STORE, progress=False)
    assert path.stat().st_mtime_ns == stamp and not list(PAPER_STORE.glob("*.corrupt*"))
    # the committed store records the code that computed it; a run that other code computed
    # is reported, never silently taken for this code's
    prov = stored.outcome["provenance"]
    assert prov["model"] == "xfem" and "xfem.py" in prov["sources"]
    changed = differences(prov)
    report = capsys.readouterr().err
    assert ("1 of 1 stored runs, other code" in report) == bool(changed), report
    problem, target = load_spec_case(STORED)
    run = detect(None, problem, STORED.strategy, STORED.seed, target=target,
                 model_options=STORED.model)
    for k, v in stored.outcome.items():
        if k in TIMING or k in ("key", "provenance"):
            continue
        if isinstance(v, float | list):
            assert run.outcome[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
        else:
            assert run.outcome[k] == v, k
    cols = ["generation", "x_plus", "y_plus", "x_minus", "y_minus", "fitness"]
    np.testing.assert_allclose(run.population[cols].to_numpy(), stored.population[cols].to_numpy(),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("fields, message", [
    ({"experiment": True}, "RunSpec.experiment must be one of (1, 2, 3) (an integer) or None, "
                           "got True"),
    ({"experiment": 1.0}, "RunSpec.experiment must be one of (1, 2, 3) (an integer) or None, "
                          "got 1.0"),
    ({"experiment": "1"}, "RunSpec.experiment must be one of (1, 2, 3) (an integer) or None, "
                          "got '1'"),
    ({"experiment": 4}, "RunSpec.experiment must be one of (1, 2, 3)"),
    ({"experiment": None, "data": 3, "problem": "p.json"},
     "RunSpec.data must be a path (str) or None, got 3"),
    ({"ga": None}, "RunSpec.ga must be a dict, got None"),
    ({"model": [("epochs", 5)]}, "RunSpec.model must be a dict, got [('epochs', 5)]"),
    ({"stops": 20}, "RunSpec.stops must be a dict or None, got 20"),
])
def test_a_spec_of_the_wrong_type_is_refused_by_name(fields, message):
    """``True`` and ``1.0`` equal 1 and would compute experiment I's run under another spec."""
    with pytest.raises(ValueError) as e:
        RunSpec("ga-xfem", 0, **fields)
    assert str(e.value) == message or str(e.value).startswith(message)
    assert RunSpec("ga-xfem", 0, experiment=np.int64(2)).experiment == 2
