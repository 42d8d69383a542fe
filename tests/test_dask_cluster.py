"""A real Dask cluster (issue 20): a ``dask scheduler`` and two ``dask worker`` processes
started as a user starts them; a study computed there, one worker killed mid-study (its
run retried), equals the process study record for record; a quick-profile notebook computes
its runs there through ``$HOLOCRACK_SCHEDULER``, as ``make figures SCHEDULER=...`` does."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from holocrack import study
from holocrack.companion import runner
from holocrack.study import run_study

pytest.importorskip("distributed")

DASK = Path(sys.executable).with_name("dask")
#: Every wait here is bounded (seconds).
START_TIMEOUT = 60


def _wait(what: str, ready, timeout: float = START_TIMEOUT):
    """``ready()`` polled until true; a start that takes longer fails the test by name."""
    t0 = time.monotonic()
    while not (value := ready()):
        if time.monotonic() - t0 > timeout:
            pytest.fail(f"{what} not ready after {timeout} s")
        time.sleep(0.2)
    return value


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` (one process, one thread each, under a nanny
    that restarts a killed one, its log in ``worker<i>.log``), the workers' ``sitecustomize``
    killing the run of seed 1 once (the KILLER of test_study_faults); yields the scheduler's
    address and the kill's marker file (beside the logs)."""
    from test_study_faults import KILLER

    d = tmp_path_factory.mktemp("cluster")
    (d / "site").mkdir()
    (d / "site" / "sitecustomize.py").write_text(KILLER)
    file = d / "scheduler.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    procs = [subprocess.Popen([str(DASK), "scheduler", "--scheduler-file", str(file), "--port", "0",
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        address = _wait("the scheduler", lambda: file.is_file() and json.loads(file.read_text() or "{}")
                        .get("address"))
        worker_env = {**env, "PYTHONPATH": os.pathsep.join([str(d / "site"), env.get("PYTHONPATH", "")]),
                      "HOLOCRACK_TEST_KILL_SEED": "1", "HOLOCRACK_TEST_KILL_ONCE": str(d / "killed")}
        for i in range(2):
            with open(d / f"worker{i}.log", "w") as log:
                procs.append(subprocess.Popen([str(DASK), "worker", "--scheduler-file", str(file),
                                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                              env=worker_env, stdout=subprocess.DEVNULL, stderr=log))
        import distributed

        with distributed.Client(address, timeout=START_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT)
        yield address, d / "killed"
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_study_on_a_real_cluster_equals_processes_record_for_record(cluster, tmp_path, monkeypatch):
    from test_study_faults import SPECS, _record

    address, killed = cluster
    reference = run_study(SPECS, tmp_path / "processes", processes=1, progress=False)
    monkeypatch.setenv(study.SCHEDULER_ENV, address)
    runs = run_study(SPECS, tmp_path / "cluster", processes=2, progress=False)  # the scheduler wins
    assert killed.is_file()  # the run of seed 1 killed its worker once, and was retried
    assert [_record(r) for r in runs] == [_record(r) for r in reference]
    assert len(list((tmp_path / "cluster").glob("*.json"))) == len(SPECS)


def test_a_quick_notebook_computes_its_runs_on_the_cluster(cluster, tmp_path, monkeypatch):
    address, killed = cluster
    monkeypatch.setenv(study.SCHEDULER_ENV, address)
    target = runner.execute("snapshots", tmp_path / "nb", {
        "profile": "quick", "store": str(tmp_path / "store"), "figures_dir": str(tmp_path / "fig"),
        "processes": 1}, log=False)
    assert target.is_file() and (tmp_path / "fig" / "pop_snapshots.png").is_file()
    assert len(list((tmp_path / "store").glob("*.json"))) == 1
    # no worker died but the one killed on purpose (signal 9): the nanny's restarts and the
    # study's retries would hide a crash (the HNN on a misaligned array: signal 11)
    deaths = [line for log in sorted(killed.parent.glob("worker*.log"))
              for line in log.read_text().splitlines() if "was killed by signal" in line
              or "exited with status" in line]  # fmt: skip
    assert len(deaths) <= 1 and all(d.endswith("was killed by signal 9") for d in deaths), deaths
