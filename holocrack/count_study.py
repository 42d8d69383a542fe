"""How often the count decides the number and kind of cracks right (issue 23's chapter).

One run (:class:`CountRun`) is a configuration of one :data:`KINDS` (no crack, one internal
crack, one edge crack, two internal cracks, an edge crack and an internal one, two edge
cracks), drawn at random (:func:`configurations`), a
layout of sensors (:data:`holocrack.calibration.LAYOUTS`) and a noise level:

* Data: the reference FE strains of the configuration at the layout's sensors (one solve per
  configuration for every layout: :func:`holocrack.fem.solve` of its internal cracks,
  :func:`holocrack.edge_fem.solve_edge` where there is an edge crack; the uncracked plate's uniform
  strain, exact, where there is none), with the noise of eq. (19) at the run's level drawn
  from a hash of the run (:func:`run_seed`).
* The count (:func:`holocrack.several.count_cracks`, seed 0) as ``holocrack detect --count``
  gives it: the level where there is noise; on clean data (level 0) the level
  :data:`CLEAN_LEVEL`, a good strain gauge's (the data's own error, the FE's, is far below);
  hypotheses of at most ``max_cracks`` cracks (the count's default, or fewer: a cheaper
  study, keyed apart).
* The record: the count's JSON (:func:`holocrack.cli_count.count_outcome`) and its CPU
  seconds.
* The decision: each run's hypotheses' Laplace log evidences at their stored fits
  (:func:`holocrack.evidence.log_evidence`), a record of their own (``count evidence``)
  beside the run's, so that a change of the decision recomputes these seconds, not the
  searches' minutes. :func:`count_table` decides by them, compares the decision with the
  truth, gives ``E`` per crack where the number and kinds are right, and what Schwarz's
  criterion alone would decide.

Stored as the calibration study's records are (:func:`holocrack.calibration_store.stored_or_computed`:
one JSON record per computation, keyed by the SHA-256 of its parameters, saved as it
completes, resumed after a kill).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .adequacy import ALPHA
from .calibration import LAYOUTS, layout_problem, layout_sensors, random_admissible_cracks
from .calibration_store import Task, _sha256, study_records
from .cli_count import count_outcome
from .cracks import check_cracks
from .edge import EdgeCrack
from .edge_fem import solve_edge
from .edge_study import random_edge_cracks
from .evidence import log_evidence
from .fem import solve
from .hypotheses import Hypothesis, bic_log_evidence, decide
from .objective import add_noise, detection_error
from .problem import Crack, Plate
from .provenance import provenance
from .several import MAX_CRACKS, check_max_cracks, count_cracks, fit_p_value, uncracked_strains

__all__ = ["CLEAN_LEVEL", "KINDS", "MODULES", "SEEDS", "CountRun", "CountStudyError",
           "configurations", "count_study", "count_table", "crack_errors", "run_seed"]

#: The configurations' kinds, and the kinds of cracks each holds (the count's hypotheses).
KINDS = {"none": (), "internal": ("internal",), "edge": ("edge",), "two": ("internal", "internal"),
         "edge_internal": ("edge", "internal"), "two_edges": ("edge", "edge")}
#: The seed of each kind's random configurations.
SEEDS = {"none": 0, "internal": 2301, "edge": 2302, "two": 2303, "edge_internal": 2304, "two_edges": 2305}
#: The noise level the count is given on clean data.
CLEAN_LEVEL = 0.01
#: Draws of crack pairs per wanted pair before :func:`configurations` gives up.
MAX_DRAWS = 200
#: The modules a record's computation imports (its provenance).
MODULES = ("holocrack.count_study", "holocrack.several", "holocrack.fem", "holocrack.edge_fem")


class CountStudyError(RuntimeError):
    """Some computations of the count study failed; every other one is saved."""


def configurations(kind: str, n: int, layouts: Sequence[str] = LAYOUTS) -> list[tuple]:
    """``n`` random configurations of ``kind`` (:data:`KINDS`), each a tuple of cracks clear
    of every sensor of ``layouts``: internal cracks of :func:`random_admissible_cracks`, edge
    cracks of :func:`random_edge_cracks`, pairs of them (in :data:`KINDS`' order, drawn in
    turn from one stream of each kind) that :func:`holocrack.cracks.check_cracks` admits
    (neither crossing nor touching); ``none``: ``n`` empty tuples (the noise draws differ)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {list(KINDS)}, got {kind!r}")
    kinds = KINDS[kind]
    if len(kinds) < 2:
        return [()] * n if not kinds else [(c,) for c in _draws(kinds[0], n, SEEDS[kind], layouts)]
    m = MAX_DRAWS * max(n, 1)
    pools = {k: iter(_draws(k, m * kinds.count(k), SEEDS[kind], layouts)) for k in set(kinds)}
    problem, out = layout_problem(layouts[0]), []
    for _ in range(m):
        pair = tuple(next(pools[k]) for k in kinds)
        try:
            check_cracks(problem, pair)
        except ValueError:
            continue
        out.append(pair)
        if len(out) == n:
            return out
    raise RuntimeError(f"configurations: {m} random pairs of {kind} gave {len(out)} of {n}")


def _draws(kind: str, n: int, seed: int, layouts: Sequence[str]) -> list:
    """``n`` random cracks of ``kind`` (``internal`` or ``edge``) clear of the sensors."""
    if kind == "edge":
        return random_edge_cracks(n, seed, layouts)
    return random_admissible_cracks(n, seed, layouts)


@dataclass(frozen=True)
class CountRun:
    """One run (module notes): the configuration's ``kind`` and ``index``, its ``cracks``
    (``[x, y, x, y]`` each, an edge crack's mouth first), the ``layout`` and ``noise`` level."""

    kind: str
    index: int
    cracks: tuple[tuple[float, ...], ...]
    layout: str
    noise: float


def run_seed(run: CountRun) -> int:
    """The run's noise seed: 63 bits of the SHA-256 of its kind, index, layout and level."""
    text = json.dumps([run.kind, run.index, run.layout, run.noise])
    return int(hashlib.sha256(text.encode()).hexdigest()[:16], 16) >> 1


def _cracks(kind: str, arrays) -> tuple:
    return tuple((EdgeCrack if k == "edge" else Crack).from_array(a)
                 for k, a in zip(KINDS[kind], arrays, strict=True))  # fmt: skip


def _data_record(key: str, kind: str, cracks: list, layouts: list[str], plate: dict) -> dict:
    """The clean strains of a configuration at every layout's sensors (in a worker)."""
    c0 = time.process_time()
    p = Plate(**plate)
    found = _cracks(kind, cracks)
    edge = isinstance(found[0], EdgeCrack)
    sol = solve_edge(p, found[0], others=found[1:]) if edge else solve(p, list(found))
    strains = {lay: sol.at(layout_sensors(lay, p.L))[0].tolist() for lay in layouts}
    return {"key": key, "kind": "count data", "config": kind, "cracks": cracks, "strains": strains,
            "cpu_seconds": time.process_time() - c0, "provenance": provenance("fem", MODULES, None)}


def _measured(run: CountRun, clean: list) -> tuple[np.ndarray, float, str]:
    """The run's data (module notes), the noise level the count is given and its source."""
    clean = np.asarray(clean, dtype=float)
    if not run.noise:
        return clean, CLEAN_LEVEL, "assumed"
    return add_noise(clean, run.noise, np.random.default_rng(run_seed(run))), run.noise, "given"


def _run_record(key: str, run: CountRun, clean: list, plate: dict, max_cracks: int) -> dict:
    """One count on a configuration's data (in a worker)."""
    c0 = time.process_time()
    problem = layout_problem(run.layout, Plate(**plate))
    measured, level, source = _measured(run, clean)
    outcome = count_outcome(count_cracks(problem, measured, level, max_cracks=max_cracks), level, source)
    return {"key": key, "kind": "count run", "run": json.loads(json.dumps(asdict(run))),
            "max_cracks": max_cracks, "outcome": outcome, "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("trefftz", MODULES, None)}  # fmt: skip


def _fit(h: dict) -> tuple:
    """The cracks of a stored hypothesis' fit (its JSON, :func:`holocrack.cli_count.count_outcome`)."""
    return tuple((EdgeCrack if k == "edge" else Crack).from_array(np.ravel(f))
                 for k, f in zip(h["kinds"], h["fit"], strict=True))  # fmt: skip


def _evidence_record(key: str, run: CountRun, clean: list, plate: dict, hypotheses: list[dict]) -> dict:
    """Each stored hypothesis' Laplace log evidence at its fit (in a worker)."""
    c0 = time.process_time()
    problem = layout_problem(run.layout, Plate(**plate))
    measured, level, _ = _measured(run, clean)
    logz = [log_evidence(problem, measured, level, _fit(h), h["chi2"]) for h in hypotheses]
    return {"key": key, "kind": "count evidence", "run": json.loads(json.dumps(asdict(run))),
            "log_evidence": logz, "n_data": int(measured.size), "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("trefftz", ("holocrack.evidence",), None)}  # fmt: skip


def _evidences(runs: Sequence[CountRun], records: Sequence[dict], clean: Sequence[list], store: Path,
               processes: int | None, plate: Plate) -> list[dict]:  # fmt: skip
    """The Laplace evidences of every run's stored hypotheses (module notes), stored apart from
    the runs: a change of the decision recomputes them, not the searches."""
    tasks = []
    for run, rec, data in zip(runs, records, clean, strict=True):
        hyps = rec["outcome"]["hypotheses"]
        key = _sha256({"kind": "count evidence", "run": rec["key"],
                       "fits": [[h["kinds"], h["fit"], h["chi2"]] for h in hyps]})  # fmt: skip
        expected = {"kind": "count evidence", "run": json.loads(json.dumps(asdict(run)))}
        tasks.append(Task(key, expected, _evidence_record, (key, run, data, plate.to_dict(), hyps)))
    return _stored(tasks, store, processes)


def _stored(tasks: Sequence[Task], store: Path, processes: int | None) -> list[dict]:
    return study_records(tasks, store, processes, CountStudyError, "the count study")


def _clean(configs: dict[str, list[tuple]], layouts: Sequence[str], store: Path,
           processes: int | None, plate: Plate) -> dict[tuple[str, int], dict[str, list]]:  # fmt: skip
    """The clean strains per configuration ``(kind, index)`` and layout (data records)."""
    pl, tasks, where, out = plate.to_dict(), [], [], {}
    for kind, cs in configs.items():
        for i, cracks in enumerate(cs):
            if kind == "none":
                out[kind, i] = {lay: uncracked_strains(layout_problem(lay, plate)).tolist()
                                for lay in layouts}
                continue
            arrays = [c.as_array().tolist() for c in cracks]
            params = {"kind": "count data", "config": kind, "cracks": arrays, "plate": pl,
                      "sensors": {lay: [[z.real, z.imag] for z in layout_sensors(lay, plate.L)]
                                  for lay in layouts}}  # fmt: skip
            key = _sha256(params)
            tasks.append(Task(key, {"kind": "count data", "config": kind, "cracks": arrays},
                              _data_record, (key, kind, arrays, list(layouts), pl)))
            where.append((kind, i))
    for k, record in zip(where, _stored(tasks, store, processes), strict=True):
        out[k] = record["strains"]
    return out


def count_study(kinds: Sequence[str], n: int, layouts: Sequence[str], levels: Sequence[float],
                store, processes: int | None = None, plate: Plate | None = None,
                max_cracks: int = MAX_CRACKS) -> pd.DataFrame:  # fmt: skip
    """Every configuration of ``kinds`` (``n`` each; drawn clear of, and solved at, every
    layout's sensors, whichever ``layouts`` run), layout and level (module notes), stored
    in (or read from) ``store``: one row per run (:func:`count_table`), each counted with
    hypotheses of at most ``max_cracks`` cracks (:func:`holocrack.several.count_cracks`). The
    runs go layout by layout and then configuration by configuration, every kind's ``i``-th
    at every level before any ``i + 1``-th: a study stopped early holds whole first
    configurations. A level 0 runs one configuration of ``none`` (its data do not differ)."""
    check_max_cracks(max_cracks)
    plate, store, max_cracks = plate or Plate(), Path(store), int(max_cracks)
    # the study's own default is left out of the key: the stored runs' keys stay valid
    most = {} if max_cracks == MAX_CRACKS else {"max_cracks": max_cracks}
    configs = {k: configurations(k, n) for k in kinds}
    clean = _clean(configs, LAYOUTS, store, processes, plate)
    runs, tasks, data = [], [], []
    for lay, i, m, kind in itertools.product(layouts, range(n), levels, kinds):
        if kind == "none" and not m and i:
            continue
        cracks = tuple(tuple(float(v) for v in c.as_array()) for c in configs[kind][i])
        run = CountRun(kind, i, cracks, lay, float(m))
        key = _sha256({"kind": "count run", "run": asdict(run), "plate": plate.to_dict(),
                       "strains": clean[kind, i][lay], "clean_level": CLEAN_LEVEL, **most})
        expected = {"kind": "count run", "run": json.loads(json.dumps(asdict(run)))}
        tasks.append(Task(key, expected, _run_record,
                          (key, run, clean[kind, i][lay], plate.to_dict(), max_cracks)))  # fmt: skip
        runs.append(run)
        data.append(clean[kind, i][lay])
    records = _stored(tasks, store, processes)
    return count_table(runs, records, _evidences(runs, records, data, store, processes, plate))


def crack_errors(truth: tuple, found: tuple) -> list[float]:
    """``E`` (eq. (20), length units) of each true crack against the found crack matched to
    it, the matching the one of least total error; an edge crack's ``E`` sums its mouth's and
    its tip's distances. ``truth`` and ``found`` hold the same kinds of cracks."""
    def error(t, f) -> float:
        if type(t) is not type(f):
            return math.inf
        if isinstance(t, EdgeCrack):
            return float(abs(t.mouth - f.mouth) + abs(t.tip - f.tip))
        return detection_error(f, t)

    best = min(itertools.permutations(found), key=lambda p: sum(map(error, truth, p)), default=())
    return [error(t, f) for t, f in zip(truth, best, strict=True)]


def _decision(hyps: Sequence[dict], logz: Sequence[float], method: str):
    """The decision between stored hypotheses ``hyps`` of log evidences ``logz``."""
    return decide([Hypothesis(tuple(h["kinds"]), z, method=method) for h, z in zip(hyps, logz, strict=True)])


def _row(run: CountRun, rec: dict, ev: dict) -> dict:
    """A run's row of :func:`count_table`."""
    hyps, n, truth = rec["outcome"]["hypotheses"], ev["n_data"], KINDS[run.kind]
    d = _decision(hyps, ev["log_evidence"], "laplace")
    b = _decision(hyps, [bic_log_evidence(h["chi2"], n, Hypothesis(tuple(h["kinds"]), 0.0).parameters)
                         for h in hyps], "bic")  # fmt: skip
    best = hyps[d.hypotheses.index(d.best)]
    right = sorted(d.best.kinds) == sorted(truth)
    errors = crack_errors(_cracks(run.kind, run.cracks), _fit(best)) if right else []
    logz = {f"log_evidence_{h['name']}": z for h, z in zip(hyps, ev["log_evidence"], strict=True)}
    return {"kind": run.kind, "index": run.index, "layout": run.layout, "noise": run.noise,
            "decided_kinds": "+".join(d.best.kinds) or "none", "right": right, "decided": d.decided,
            "explained": fit_p_value(best["chi2"], n, d.best.parameters) >= ALPHA,
            "E_max": max(errors) if errors else float("nan"), **logz,
            "cpu_seconds": rec["cpu_seconds"] + ev["cpu_seconds"],
            "bic_decided_kinds": "+".join(b.best.kinds) or "none",
            "bic_right": sorted(b.best.kinds) == sorted(truth), "bic_decided": b.decided}  # fmt: skip


def count_table(runs: Sequence[CountRun], records: Sequence[dict], evidences: Sequence[dict]) -> pd.DataFrame:
    """One row per run: kind, index, layout, noise, the decided kinds, ``right`` (the number
    and kinds of cracks the truth's), ``decided`` (the evidence decisive), ``explained`` (the
    decided fit passes the chi-square test), the largest ``E`` per crack where right (NaN
    else, and where there is no crack), every hypothesis's log evidence, the CPU seconds
    (the count's and its evidences'), and what Schwarz's criterion alone decides
    (``bic_decided_kinds``, ``bic_right``, ``bic_decided``). Decided by the runs' Laplace
    ``evidences`` (:func:`_evidences`)."""
    return pd.DataFrame([_row(*x) for x in zip(runs, records, evidences, strict=True)])
