"""Past one machine and under signals (issue 20): the Dask route with a scheduler named in
the environment beside a process count, fresh Dask keys for retried runs, SIGTERM to a
study's parent, Ctrl-C in ``detect``, and the notebook runner's one-line failures."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
from test_study_faults import KILLER, _record

from holocrack import executors, study
from holocrack.study import RunSpec, run_key, run_study

SPECS = [RunSpec("ga-xfem", seed, ga={"max_generations": 3}) for seed in range(3)]
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("reference")
    return d, run_study(SPECS, d, processes=1, progress=False)


def test_the_scheduler_in_the_environment_wins_over_processes(reference, tmp_path, monkeypatch,
                                                              capsys):
    """``make figures SCHEDULER=...``: the runner gives every notebook ``processes``, and the
    cluster of ``$HOLOCRACK_SCHEDULER`` computes the runs all the same."""
    distributed = pytest.importorskip("distributed")
    _, ref = reference

    def no_pool(*args, **kwargs):
        raise AssertionError("the default pool ran beside a scheduler")

    monkeypatch.setattr(study, "run_pool", no_pool)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        monkeypatch.setenv(study.SCHEDULER_ENV, cluster.scheduler_address)
        runs = run_study(SPECS[:2], tmp_path, processes=2, progress=False)
    assert [_record(r) for r in runs] == [_record(r) for r in ref[:2]]
    err = capsys.readouterr().err
    assert (f"{study.SCHEDULER_ENV}={cluster.scheduler_address}: the Dask cluster computes the 2 "
            f"missing run(s); processes=2 (the default pool's) is ignored") in err


def test_a_dask_run_whose_worker_is_killed_is_retried_under_a_fresh_key(reference, tmp_path,
                                                                       monkeypatch):
    """With ``allowed-failures=0`` the cluster itself reruns nothing: the retry is ours, and a
    resubmission under the failed run's key would get its ``KilledWorker`` back at once."""
    distributed = pytest.importorskip("distributed")
    import dask

    _, ref = reference
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(KILLER)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    monkeypatch.setenv("HOLOCRACK_TEST_KILL_SEED", "1")
    monkeypatch.setenv("HOLOCRACK_TEST_KILL_ONCE", str(tmp_path / "killed"))
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        runs = run_study(SPECS, tmp_path / "store", executor=client.get_executor(),
                         progress=False)
    assert (tmp_path / "killed").is_file()
    assert [_record(r) for r in runs] == [_record(r) for r in ref]


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    """Those of ``procs`` still running (a zombie has ended)."""
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_a_signal_to_a_study_leaves_no_process_and_the_study_resumes(tmp_path, sig):
    """SIGTERM stops the pool and says so; after SIGKILL, which nothing can catch, the workers
    notice their parent is gone. Either way nothing of the study survives it."""
    specs = [RunSpec("ga-xfem", seed, ga={"max_generations": 4}) for seed in range(4)]
    code = ("import sys; from holocrack.study import RunSpec, run_study; "
            "run_study([RunSpec('ga-xfem', s, ga={'max_generations': 4}) for s in range(4)], "
            "sys.argv[1], processes=2, progress=False)")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    log = tmp_path.parent / f"{tmp_path.name}.stderr"  # a file: no child keeps a pipe open
    with log.open("w") as f:
        proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], env=env, stderr=f,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob("*.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, "the study ended before the signal"
            time.sleep(0.05)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= 3  # two workers and the resource tracker
        proc.send_signal(sig)
        proc.wait(timeout=20)
        gone = time.monotonic() + 20
        while _alive(children) and time.monotonic() < gone:
            time.sleep(0.1)
        assert not _alive(children), [p.cmdline() for p in _alive(children)]
    finally:  # its session: whatever is left of it
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    if sig == signal.SIGTERM:
        err = log.read_text()
        assert proc.returncode != 0 and "StudyInterrupted: run_study: terminated by SIGTERM" in err
        assert f"are saved in {tmp_path}, the same study resumes there" in err
        assert not list(tmp_path.glob(".*.tmp"))  # no write cut short
    done = {f: f.stat().st_mtime_ns for f in tmp_path.glob("*.json")}
    assert 1 <= len(done) < 4
    runs = run_study(specs, tmp_path, processes=1, progress=False)
    assert {f: f.stat().st_mtime_ns for f in done} == done  # kept, not recomputed
    assert [r.outcome["key"] for r in runs] == [run_key(s) for s in specs]


def test_sigterm_handler_is_restored_after_the_pool():
    before = signal.getsignal(signal.SIGTERM)
    with executors.spawn_pool(1) as pool:
        assert signal.getsignal(signal.SIGTERM) is not before
        assert pool.submit(abs, -2).result() == 2
    assert signal.getsignal(signal.SIGTERM) is before


def test_ctrl_c_in_detect_is_one_line_and_status_130():
    # as from a terminal: SIGINT not ignored. A test process may ignore it (a library that
    # set it so in this pytest worker), and a child inherits an ignored signal.
    proc = subprocess.Popen([sys.executable, "-m", "holocrack", "detect", "--experiment", "1",
                             "--strategy", "ga-xfem"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    chunks: list[bytes] = []
    reader = threading.Thread(target=lambda: chunks.extend(iter(lambda: proc.stderr.read1(4096),
                                                                b"")))
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while b"gen" not in b"".join(chunks) and time.monotonic() < deadline:
            assert proc.poll() is None, b"".join(chunks).decode()
            time.sleep(0.05)
        time.sleep(0.5)  # into the search
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join()
    err = b"".join(chunks).decode()
    assert rc == 130, err
    assert "Traceback" not in err and err.rstrip().endswith("\nholocrack detect: interrupted")
    assert proc.stdout.read() == b""


def test_a_failed_notebook_is_named_by_its_cells_error():
    """papermill's own message starts with a rule of dashes: the runner names the error."""
    from papermill.exceptions import PapermillExecutionError

    from holocrack.companion.runner import describe_failure

    e = PapermillExecutionError(3, 4, "run_study(...)", "ValueError",
                                "run_study: processes=1 and HOLOCRACK_SCHEDULER=tcp://h:8786\nmore",
                                ["Traceback ...", "ValueError: ..."])
    assert str(e).strip().startswith("-----")
    assert describe_failure(e) == ("ValueError: run_study: processes=1 and "
                                   "HOLOCRACK_SCHEDULER=tcp://h:8786 (cell In [4])")
    assert describe_failure(OSError("disk full\nmore")) == "OSError: disk full"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_to_make_figures_ends_every_process_it_started(tmp_path, sig):
    """The runner's notebook workers, their kernels (in sessions of their own) and the
    kernels' study workers all end; one line says where the runs are and that the same
    command resumes."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    log = tmp_path / "runner.log"
    with log.open("w") as f:
        proc = subprocess.Popen([sys.executable, "-m", "holocrack.companion", "--profile", "quick",
                                 "--only", "noise", "--out", str(tmp_path / "out"), "--jobs", "1",
                                 "--processes", "2", "--store", str(tmp_path / "store")],
                                env=env, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        children: list[psutil.Process] = []
        while len(children) < 5 and time.monotonic() < deadline:  # worker, kernel, study pool
            assert proc.poll() is None, log.read_text()
            children = psutil.Process(proc.pid).children(recursive=True)
            time.sleep(0.2)
        assert len(children) >= 5, log.read_text()
        proc.send_signal(sig)
        rc = proc.wait(timeout=60)
        gone = time.monotonic() + 20
        while _alive(children) and time.monotonic() < gone:
            time.sleep(0.1)
        assert not _alive(children), [p.cmdline() for p in _alive(children)]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    text = log.read_text()
    assert rc == 128 + sig, text
    assert text.rstrip().endswith(
        f"python -m holocrack.companion: interrupted by {signal.Signals(sig).name}; every run "
        f"completed so far is saved in {tmp_path / 'store'}, and the same command resumes there")
    assert "Traceback" not in text
