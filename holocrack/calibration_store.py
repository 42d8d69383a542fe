"""The run store of the calibration study (:mod:`holocrack.calibration`): resumable, in
parallel, one JSON record per computation.

As the detection store (:mod:`holocrack.records`, :mod:`holocrack.study`), every
computation is saved the moment it completes, atomically
(:func:`holocrack.io.atomic_write_text`), as ``<store>/<key>.json``, ``key`` the SHA-256 of the canonical JSON
(sorted keys, exact floats) of its *full* parameter set; a stored record is read back
instead of recomputed, so a killed study resumes where it stopped. Two kinds:

* ``"data"``: the clean strains of one true crack at the sensors of every layout of the
  study (one reference FE solve, about 25 s, or the Trefftz model), keyed by the crack, the
  layouts' sensor positions, the plate, the source, its mesh or degree;
* ``"run"``: one :func:`~holocrack.calibration.calibrate` run, keyed by its
  :class:`~holocrack.calibration.CalibrationCase`, the plate, the search space, the sensor
  positions and the clean strains themselves (so an edited data record is a new run).

Each record carries its provenance (:func:`holocrack.provenance.provenance` of the modules
the computation imports); stored records that other code computed are reported on stderr,
kept and not recomputed, as in the detection store. A record that cannot be read or is not
its key's is named on stderr, moved aside to ``<key>.json.corrupt`` and recomputed. The
missing computations run on a pool of fresh ``spawn`` processes
(:func:`holocrack.executors.spawn_pool`, one thread each), on any
:class:`concurrent.futures.Executor` (a Dask client's), or in this process for one worker;
a computation that fails is reported (:class:`CalibrationError`) after every other one is
saved.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .calibration import LAYOUTS, CalibrationCase, calibrate, crack_strains, layout_problem
from .executors import SCHEDULER_ENV, scheduler_executor, spawn_pool
from .io import atomic_write_text
from .problem import Crack, Plate
from .provenance import differences, provenance
from .records import check_writable, move_aside

__all__ = ["DATA_MODULES", "RUN_MODULES", "CalibrationError", "Task", "clean_data", "data_key",
           "run_calibration", "run_key", "stored_or_computed", "study_records"]  # fmt: skip

#: The modules a data record's and a run record's computation imports (their provenance).
DATA_MODULES = ("holocrack.calibration_store", "holocrack.calibration", "holocrack.fem",
                "holocrack.trefftz")  # fmt: skip
RUN_MODULES = ("holocrack.calibration_store", "holocrack.calibration", "holocrack.trefftz",
               "holocrack.posterior")  # fmt: skip


class CalibrationError(RuntimeError):
    """Some computations of a calibration study failed; every other one is saved.
    ``failures``: ``(key, reason)`` of each."""

    def __init__(self, store: Path, failures: list[tuple[str, str]], total: int):
        self.failures = failures
        lines = [f"  {k[:12]}: {why}" for k, why in failures]
        super().__init__(f"{len(failures)} of {total} computations of the calibration study in "
                         f"{store} failed (the others are saved; a rerun resumes):\n"
                         + "\n".join(lines))  # fmt: skip


def _sha256(canonical: dict) -> str:
    text = json.dumps(canonical, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _sensors(layout: str, plate: Plate) -> list[list[float]]:
    return [[z.real, z.imag] for z in layout_problem(layout, plate).sensors.z.tolist()]


def _data_params(crack: Crack, layouts: Sequence[str], source: str, fe_mesh, degree,
                 plate: Plate) -> dict:  # fmt: skip
    """The full parameters of a data record (what its key hashes)."""
    return {"kind": "data", "crack": crack.as_array().tolist(), "plate": plate.to_dict(),
            "sensors": {lay: _sensors(lay, plate) for lay in layouts}, "source": source,
            "fe_mesh": None if source != "fe" or fe_mesh is None else [float(h) for h in fe_mesh],
            "degree": degree if source == "trefftz" else None}  # fmt: skip


def data_key(crack: Crack, layouts: Sequence[str], source: str = "fe", fe_mesh=None,
             degree: int | None = None, plate: Plate | None = None) -> str:  # fmt: skip
    """The key of the clean strains of ``crack`` at ``layouts`` (module notes)."""
    return _sha256(_data_params(crack, layouts, source, fe_mesh, degree, plate or Plate()))


def _run_params(case: CalibrationCase, clean: np.ndarray, plate: Plate) -> dict:
    problem = layout_problem(case.layout, plate)
    return {"kind": "run", "case": case.record(), "plate": plate.to_dict(),
            "search": problem.search.to_dict(), "sensors": _sensors(case.layout, plate),
            "strains": np.asarray(clean, dtype=float).tolist()}  # fmt: skip


def run_key(case: CalibrationCase, clean: np.ndarray, plate: Plate | None = None) -> str:
    """The key of the run ``case`` on the ``clean`` strains (n_s, 3) (module notes)."""
    return _sha256(_run_params(case, clean, plate or Plate()))


def _compute_data(key: str, params: dict, layouts: list[str], plate: dict) -> dict:
    """A data record (in a worker)."""
    c0 = time.process_time()
    strains = crack_strains(Crack.from_array(params["crack"]), layouts, params["source"],
                            Plate(**plate), params["fe_mesh"], params["degree"])  # fmt: skip
    model = "fem" if params["source"] == "fe" else "trefftz"
    return {"key": key, **{k: params[k] for k in ("kind", "crack", "source", "fe_mesh", "degree")},
            "strains": {lay: s.tolist() for lay, s in strains.items()},
            "cpu_seconds": time.process_time() - c0,
            "provenance": provenance(model, DATA_MODULES, None)}  # fmt: skip


def _compute_run(key: str, case: CalibrationCase, clean: list, plate: dict) -> dict:
    """A run record (in a worker)."""
    result = calibrate(case, np.asarray(clean, dtype=float), Plate(**plate))
    return {"key": key, "kind": "run", "case": case.record(), "result": result,
            "provenance": provenance("trefftz", RUN_MODULES, None)}  # fmt: skip


@dataclass(frozen=True)
class Task:
    """One computation of the store: its ``key``, the fields a valid record of it holds
    (``expected``), and ``fn(*args)`` that computes its record (a JSON object with ``key``)."""

    key: str
    expected: dict
    fn: Callable[..., dict]
    args: tuple


def _set_aside(path: Path, why: str) -> None:
    """Move the invalid record at ``path`` aside (:func:`holocrack.records.move_aside`), say so."""
    aside = move_aside(path)
    print(f"{path}: {why}; moved aside to {aside.name}, recomputing it", file=sys.stderr)


def _read(path: Path, task: Task) -> dict | None:
    """The stored record of ``task`` at ``path``; ``None`` (set aside) when not valid."""
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        _set_aside(path, f"cannot be read or is not JSON ({type(e).__name__}: {e})")
        return None
    if not isinstance(record, dict) or record.get("key") != task.key:
        _set_aside(path, f"is not the record of its key {task.key[:12]} (copied or renamed?)")
        return None
    wrong = [k for k, v in task.expected.items() if record.get(k) != v]
    if wrong:
        _set_aside(path, f"its {', '.join(wrong)} differ from its key's (an edited record?)")
        return None
    return record


def _completed(tasks: Sequence[Task], processes: int | None,
               executor: Executor | None) -> Iterator[tuple[int, dict | None, str]]:  # fmt: skip
    """``(index, record, "")`` of each task as it completes, ``(index, None, why)`` where it
    failed: on ``executor``, a spawn pool of ``processes`` or, for one, in this process."""
    width = min(processes or os.cpu_count() or 1, len(tasks))
    if executor is None and width <= 1:
        for i, t in enumerate(tasks):
            try:
                yield i, t.fn(*t.args), ""
            except Exception as e:  # noqa: BLE001 - reported with its key, the others go on
                yield i, None, f"{type(e).__name__}: {e}"
        return
    if executor is None:
        with spawn_pool(width) as pool:
            yield from _completed(tasks, None, pool)
        return
    futures = {executor.submit(t.fn, *t.args): i for i, t in enumerate(tasks)}
    for fut in as_completed(futures):
        try:
            yield futures[fut], fut.result(), ""
        except Exception as e:  # noqa: BLE001 - a run's error or a dead worker
            yield futures[fut], None, f"{type(e).__name__}: {e}"


def _report(store: Path, stored: list[dict]) -> None:
    """Print (stderr) how many stored records other code computed."""
    counts: Counter[str] = Counter(d for r in stored for d in differences(r.get("provenance")))
    for d, n in sorted(counts.items()):
        print(f"run store {store}: {n} of {len(stored)} stored records, other code: {d}; kept, "
              f"not recomputed (a new store recomputes them)", file=sys.stderr)  # fmt: skip


def stored_or_computed(tasks: Sequence[Task], store, processes: int | None = None,
                       executor: Executor | None = None) -> list[dict]:  # fmt: skip
    """The records of ``tasks`` (in order): read back from ``store`` where saved and valid,
    else computed (in parallel, module notes) and saved the moment each completes; raises
    :class:`CalibrationError` after the others are saved where some failed."""
    store = Path(store)
    records: dict[str, dict] = {}
    todo: dict[str, Task] = {}
    for t in tasks:
        if t.key in records or t.key in todo:
            continue
        path = store / f"{t.key}.json"
        record = _read(path, t) if path.is_file() else None
        if record is None:
            todo[t.key] = t
        else:
            records[t.key] = record
    _report(store, list(records.values()))
    failures = []
    if todo:
        check_writable(store)
        missing = list(todo.values())
        for i, record, why in _completed(missing, processes, executor):
            key = missing[i].key
            if record is None:
                failures.append((key, why))
                continue
            atomic_write_text(store / f"{key}.json", json.dumps(record) + "\n")
            records[key] = record
    if failures:
        raise CalibrationError(store, failures, len(tasks))
    return [records[t.key] for t in tasks]


def study_records(tasks: Sequence[Task], store: Path, processes: int | None,
                  error: type[Exception], study: str) -> list[dict]:  # fmt: skip
    """:func:`stored_or_computed` for a study named ``study`` (e.g. "the count study"),
    failures raised as ``error`` with one line per failed computation."""
    try:
        return stored_or_computed(tasks, store, processes)
    except CalibrationError as e:
        lines = "\n".join(f"  {k[:12]}: {why}" for k, why in e.failures)
        raise error(f"{len(e.failures)} of {len(tasks)} computations of {study} in {store} failed "
                    f"(the others are saved; a rerun resumes):\n{lines}") from None


def _sources(cases: Sequence[CalibrationCase]) -> dict[tuple, list[Crack]]:
    """The distinct cracks of ``cases`` per data source ``(source, fe_mesh, degree)``."""
    out: dict[tuple, list[Crack]] = {}
    for c in cases:
        src = (c.source, c.fe_mesh if c.source == "fe" else None,
               c.degree if c.source == "trefftz" else None)  # fmt: skip
        cracks = out.setdefault(src, [])
        if c.true_crack not in cracks:
            cracks.append(c.true_crack)
    return out


def clean_data(cases: Sequence[CalibrationCase], store, processes: int | None = None,
               executor: Executor | None = None, plate: Plate | None = None) -> list[np.ndarray]:  # fmt: skip
    """The clean strains (n_s, 3) of each case's crack at its layout's sensors, from data
    records (one per crack and source, at every layout of ``cases``)."""
    plate = plate or Plate()
    layouts = [lay for lay in LAYOUTS if any(c.layout == lay for c in cases)]
    tasks, where = [], {}
    for (source, mesh, degree), cracks in _sources(cases).items():
        for crack in cracks:
            params = _data_params(crack, layouts, source, mesh, degree, plate)
            key = _sha256(params)
            where[(source, mesh, degree, crack)] = key
            expected = {k: params[k] for k in ("kind", "crack", "source", "fe_mesh", "degree")}
            tasks.append(Task(key, expected, _compute_data,
                              (key, params, layouts, plate.to_dict())))  # fmt: skip
    data = {r["key"]: r for r in stored_or_computed(tasks, store, processes, executor)}
    out = []
    for c in cases:
        src = (c.source, c.fe_mesh if c.source == "fe" else None,
               c.degree if c.source == "trefftz" else None)  # fmt: skip
        out.append(np.asarray(data[where[(*src, c.true_crack)]]["strains"][c.layout], dtype=float))
    return out


def run_calibration(cases: Sequence[CalibrationCase], store, processes: int | None = None,
                    executor: Executor | None = None, plate: Plate | None = None) -> list[dict]:  # fmt: skip
    """The results (:func:`~holocrack.calibration.calibrate`) of ``cases``, in order: the
    data and the runs read from ``store`` or computed and saved (module notes), on
    ``executor``, else the Dask cluster that ``$HOLOCRACK_SCHEDULER`` names, else a pool of
    ``processes``. How many were stored and how many computed goes to stderr."""
    address = os.environ.get(SCHEDULER_ENV)
    if executor is not None or not address:
        return _run_calibration(cases, Path(store), processes, executor, plate or Plate())
    executor, close = scheduler_executor(address)
    try:
        return _run_calibration(cases, Path(store), processes, executor, plate or Plate())
    finally:
        close()


def _run_calibration(cases: Sequence[CalibrationCase], store: Path, processes: int | None,
                     executor: Executor | None, plate: Plate) -> list[dict]:  # fmt: skip
    t0 = time.perf_counter()
    clean = clean_data(cases, store, processes, executor, plate)
    tasks = []
    for case, strains in zip(cases, clean, strict=True):
        key = run_key(case, strains, plate)
        tasks.append(Task(key, {"kind": "run", "case": case.record()}, _compute_run,
                          (key, case, strains.tolist(), plate.to_dict())))  # fmt: skip
    before = sum((store / f"{t.key}.json").is_file() for t in tasks)
    records = stored_or_computed(tasks, store, processes, executor)
    print(f"{len(tasks)} calibration runs: {before} from the store {store.name}/, "
          f"{len(tasks) - before} computed in {time.perf_counter() - t0:.0f} s",
          file=sys.stderr, flush=True)  # fmt: skip
    return [r["result"] for r in records]
