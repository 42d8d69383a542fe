"""Studies under faults: a killed worker, workers that cannot start, a truncated, copied or
edited record, an unwritable store, the umask, provenance, a Dask cluster equal to processes,
and a job whose arrays a Dask message left misaligned."""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from holocrack import executors, study
from holocrack.io import atomic_write_text
from holocrack.records import CHECKSUM, seal
from holocrack.study import RunSpec, StudyError, run_key, run_study

SPECS = [RunSpec("ga-xfem", seed, ga={"max_generations": 3}) for seed in range(3)]
TIMING = ("cpu_seconds", "wall_seconds")

KILLER = '''
import os
import sys

if os.environ.get("HOLOCRACK_TEST_NO_TORCH"):  # a broken install: import torch fails
    sys.modules["torch"] = None
if os.environ.get("HOLOCRACK_TEST_KILL_SEED"):  # the run of that seed kills its worker
    import holocrack.executors as _study

    _detect, _seed = _study.detect, int(os.environ["HOLOCRACK_TEST_KILL_SEED"])
    _marker = os.environ.get("HOLOCRACK_TEST_KILL_ONCE")

    def _killing(*args, **kwargs):
        if args[3] == _seed and not (_marker and os.path.exists(_marker)):
            if _marker:
                open(_marker, "w").close()
            os.kill(os.getpid(), 9)
        return _detect(*args, **kwargs)

    _study.detect = _killing
'''


def _edited(text: str, sealed: bool = False, **fields) -> str:
    """The record ``text`` with outcome ``fields`` changed by hand, without its checksum
    (``sealed``: with the checksum of the edited text, as other code would have saved it)."""
    doc = json.loads(text)
    doc.pop(CHECKSUM, None)
    doc["outcome"].update(fields)
    return seal(json.dumps(doc)) if sealed else json.dumps(doc)


def _record(run) -> dict:
    """A run without its timings (and the CPU of its machine), for comparisons."""
    o = {k: v for k, v in run.outcome.items() if k not in TIMING}
    g = run.generations.drop(columns=list(TIMING))
    return {"outcome": o, "generations": g.to_dict(orient="list"),
            "population": run.population.to_dict(orient="list")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("reference")
    return d, run_study(SPECS, d, processes=1, progress=False)


@pytest.fixture
def faults(tmp_path, monkeypatch):
    """A ``sitecustomize`` for the workers: the run of seed ``$HOLOCRACK_TEST_KILL_SEED`` kills
    its worker (once, with ``$HOLOCRACK_TEST_KILL_ONCE``); ``$HOLOCRACK_TEST_NO_TORCH``."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(KILLER)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    return monkeypatch


def test_records_carry_provenance(reference):
    _, runs = reference
    p = runs[0].outcome["provenance"]
    assert p["model"] == "xfem" and p["version"] and p["kernel"] is None and p["cpu"]
    assert {"xfem.py", "search.py", "problem.py"} <= set(p["sources"])
    assert all(len(h) == 64 for h in p["sources"].values())


def test_provenance_differences_are_reported_not_recomputed(reference, tmp_path, capsys):
    d, _ = reference
    for f in d.glob("*.json"):
        shutil.copy(f, tmp_path)
    a, b = (tmp_path / f"{run_key(s)}.json" for s in SPECS[:2])
    doc = json.loads(a.read_text())
    del doc["outcome"]["provenance"], doc[CHECKSUM]  # as the records made before either
    a.write_text(json.dumps(doc))
    doc = json.loads(b.read_text())
    doc["outcome"]["provenance"]["sources"]["xfem.py"] = "0" * 64
    b.write_text(_edited(json.dumps(doc), sealed=True))  # as other code saved it
    stamp = {f: f.stat().st_mtime_ns for f in tmp_path.glob("*.json")}
    run_study(SPECS, tmp_path, processes=1, progress=False)
    err = capsys.readouterr().err
    assert "1 of 3 stored runs, provenance unknown" in err
    assert "1 of 3 stored runs, other code: sources differ: xfem.py" in err
    assert "FRESH=1" in err
    assert {f: f.stat().st_mtime_ns for f in tmp_path.glob("*.json")} == stamp


@pytest.mark.parametrize("damage, message", [
    (lambda text, other: text[: len(text) // 2], "truncated or not JSON ("),
    (lambda text, other: "", "truncated or not JSON (Expecting value at line 1, column 1)"),
    (lambda text, other: "[1, 2]", "not a run record"),
    (lambda text, other: other, "holds the run"),
    (lambda text, other: text.replace('"seed": 1,', '"seed": 7,'), "its seed differ"),
    # edited by hand: checked against itself (also without a checksum, as the committed
    # store's records), and any other field against its checksum
    (lambda text, other: _edited(text, best_fitness=0.0),
     "its best_fitness 0.0 is not the least of its generations' ("),
    (lambda text, other: _edited(text, sealed=True, best_fitness=0.0),
     "its best_fitness 0.0 is not the least of its generations' ("),
    (lambda text, other: _edited(text, best_fitness=float("nan")),
     "its best_fitness nan is not a finite number (an edited record?)"),
    (lambda text, other: _edited(text, evaluations=3),
     "its generations or evaluations differ from its generation table"),
    (lambda text, other: _edited(text, detection_error=0.0),
     "its detection_error 0.0 is not its best crack's ("),
    (lambda text, other: text.replace('"converged": false', '"converged": true'),
     "its content no longer has its checksum (sha256) (an edited record?)"),
])
def test_a_bad_record_is_named_moved_aside_and_recomputed(reference, tmp_path, capsys, damage,
                                                          message):
    d, ref = reference
    for f in d.glob("*.json"):
        shutil.copy(f, tmp_path)
    path = tmp_path / f"{run_key(SPECS[1])}.json"
    other = (tmp_path / f"{run_key(SPECS[0])}.json").read_text()
    path.write_text(damage(path.read_text(), other))
    runs = run_study(SPECS, tmp_path, processes=1, progress=False)
    err = capsys.readouterr().err
    assert f"{path}: {message}" in err and "moved aside to" in err
    assert (tmp_path / f"{path.name}.corrupt").is_file()
    assert [_record(r) for r in runs] == [_record(r) for r in ref]
    assert json.loads(path.read_text())["outcome"]["key"] == run_key(SPECS[1])


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_records_follow_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        atomic_write_text(tmp_path / "r.json", "{}\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == mode


@pytest.mark.parametrize("kind, message", [
    ("file", "the run store must be a directory"),
    ("under-a-file", "cannot write the run store (Not a directory)"),
])
def test_an_unwritable_store_is_refused_before_computing(tmp_path, kind, message):
    (tmp_path / "f").write_text("")
    store = tmp_path / "f" if kind == "file" else tmp_path / "f" / "store"
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as e:
        run_study(SPECS[:1], store, processes=1, progress=False)
    assert str(e.value) == f"{store}: {message}"
    assert time.perf_counter() - t0 < 5


@pytest.mark.parametrize("kwargs, message", [
    ({"processes": 0}, "processes must be a positive integer, got 0"),
    ({"processes": 1.5}, "processes must be a positive integer, got 1.5"),
    ({"retries": -1}, "retries must be a non-negative integer, got -1"),
    ({"processes": 1, "executor": object()}, "give processes (the default pool) or executor"),
])
def test_bad_study_arguments(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=None) as e:
        run_study(SPECS[:1], tmp_path, progress=False, **kwargs)
    assert message in str(e.value)


def test_a_worker_killed_once_is_retried(reference, tmp_path, faults):
    _, ref = reference
    faults.setenv("HOLOCRACK_TEST_KILL_SEED", "1")
    faults.setenv("HOLOCRACK_TEST_KILL_ONCE", str(tmp_path / "killed"))
    runs = run_study(SPECS, tmp_path / "store", processes=2, progress=False)
    assert (tmp_path / "killed").is_file()
    assert [_record(r) for r in runs] == [_record(r) for r in ref]


def test_a_run_that_kills_its_worker_twice_is_reported_the_others_complete(reference, tmp_path,
                                                                          faults):
    _, ref = reference
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # as gmsh.initialize() leaves it
    faults.setenv("HOLOCRACK_TEST_KILL_SEED", "1")
    store = tmp_path / "store"
    with pytest.raises(StudyError) as e:
        run_study(SPECS, store, processes=1, progress=False)
    msg = str(e.value)
    assert f"1 run(s) of the study in {store} failed; 2 of 3 are done and saved" in msg
    assert "RunSpec(strategy='ga-xfem', seed=1" in msg
    assert "its worker process died 2 times (killed, out of memory or crashed)" in msg
    assert [f.spec for f in e.value.failures] == [SPECS[1]]
    done = [r for r in e.value.runs if r is not None]
    assert [_record(r) for r in done] == [_record(ref[0]), _record(ref[2])]
    assert sorted(p.stem for p in store.glob("*.json")) == sorted(run_key(s) for s in SPECS[::2])


def test_workers_that_cannot_start_end_the_study(tmp_path, faults, capfd):
    """The HNN's workers load torch at their start: a broken torch stops them there."""
    faults.setenv("HOLOCRACK_TEST_NO_TORCH", "1")
    hnn = [RunSpec("ga-hnn", seed, ga={"max_generations": 1}, model={"epochs": 5})
           for seed in range(2)]
    t0 = time.perf_counter()
    with pytest.raises(StudyError) as e:
        run_study(hnn, tmp_path / "store", processes=2, progress=False)
    assert time.perf_counter() - t0 < 60
    assert "the worker processes die before they start a run" in str(e.value)
    assert len(e.value.failures) == 2
    assert "cannot start: ModuleNotFoundError: import of torch halted" in capfd.readouterr().err


def test_dask_local_cluster_equals_processes_record_for_record(reference, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    _, ref = reference
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        runs = run_study(SPECS, tmp_path / "a", executor=client.get_executor(), progress=False)
        assert [_record(r) for r in runs] == [_record(r) for r in ref]
        # the scheduler address in the environment (make figures SCHEDULER=...)
        monkeypatch.setenv(study.SCHEDULER_ENV, cluster.scheduler_address)
        again = run_study(SPECS[:1], tmp_path / "b", progress=False)
        assert _record(again[0]) == _record(ref[0])
    stored = sorted(p.read_text() for p in (tmp_path / "a").glob("*.json"))
    assert len(stored) == 3


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 1)
    monkeypatch.setenv(study.SCHEDULER_ENV, "tcp://127.0.0.1:9")
    with pytest.raises(ValueError) as e:
        run_study(SPECS[:1], tmp_path, progress=False)
    assert str(e.value).startswith(f"{study.SCHEDULER_ENV}=tcp://127.0.0.1:9: cannot reach the Dask "
                                   f"scheduler")
    assert not list(Path(tmp_path).glob("*.json"))


MISALIGNED = '''
import dataclasses
import json

import numpy as np

from holocrack import executors, experiment
from holocrack.study import RunSpec


def misaligned(a):
    """``a`` copied 2 bytes past an aligned address, as a Dask message may hold it."""
    out = np.zeros(a.nbytes + 2, dtype=np.uint8)[2:].view(a.dtype).reshape(a.shape)
    out[...] = a
    return out


e = experiment(1)
sensors = dataclasses.replace(e.problem.sensors)
for name in ("z", "strains"):
    object.__setattr__(sensors, name, misaligned(getattr(e.problem.sensors, name)))
problem = dataclasses.replace(e.problem)
object.__setattr__(problem, "sensors", sensors)
assert problem.sensors.z.ctypes.data % 16 == 2
spec = RunSpec("ga-hnn", 0, ga={"max_generations": 1, "n_initial": 12, "epochs": 5, "epochs_short": 5})
print(json.loads(executors.compute(executors.Job(spec, "k", problem, e.crack)))["outcome"]["key"])
'''


def test_a_job_with_misaligned_arrays_runs(tmp_path):
    """A job whose sensor arrays lie off alignment (unpickled from a Dask message) runs: torch's
    complex kernels ended the worker with a segmentation fault on them (SIGSEGV, status -11)."""
    script = tmp_path / "misaligned.py"
    script.write_text(MISALIGNED)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "k"
