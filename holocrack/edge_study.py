"""What the single internal crack model says about an edge crack's strains (issues 22, 23).

The paper's detection assumes one internal crack. Data from a plate with an edge crack are
the first case its model cannot explain, and the adequacy check (:mod:`holocrack.adequacy`)
must say so rather than report the internal crack it fits. One run (:class:`EdgeRun`):

* Data: the strains of a random edge crack (:func:`random_edge_cracks`) at a layout's sensors
  (:mod:`holocrack.calibration`'s layouts) from the reference FE of the edge crack
  (:func:`holocrack.edge_fem.solve_edge`, the reference mesh; one solve per crack for every
  layout), with the noise of eq. (19) at level ``noise`` drawn from a hash of the run
  (:func:`run_seed`); ``noise=0`` is clean data.
* Detection as a user's data get it (``holocrack detect --data``): GA-Trefftz with its
  refinement, target-free, the level given where there is noise and unknown where there is
  none (the adequacy check then assumes :data:`holocrack.adequacy.ASSUMED_NOISE`); then
  :func:`holocrack.assessment.assess`.
* The verdict: ``explained`` (the adequacy check passed: the model would be believed),
  the misfit ``F`` (eq. (13)) of the reported crack, its p-value and the outliers named;
  beside it ``F_edge_truth``, the misfit of the true edge crack under the edge-crack Trefftz
  model (:mod:`holocrack.trefftz_edge`): what the right model explains of the same data.

Stored as the calibration study's records are (:func:`holocrack.calibration_store.stored_or_computed`:
one JSON record per computation, keyed by the SHA-256 of its parameters, saved as it
completes, resumed after a kill).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .assessment import assess
from .calibration import layout_problem, layout_sensors
from .calibration_store import Task, _sha256, study_records
from .checks import check_seed
from .detection import detect
from .edge import EdgeCrack, boundary_point
from .edge_fem import solve_edge, tada_sen
from .objective import add_noise, fitness
from .problem import Plate, Problem, Sensors
from .provenance import provenance
from .stops import StopRules
from .trefftz import TrefftzModel
from .trefftz_edge import EdgeTrefftzModel

__all__ = ["DEPTHS", "MODULES", "SIF_MESH", "SPREAD", "STRATEGY", "EdgeRun", "EdgeStudyError",
           "edge_data", "edge_hnn", "edge_runs", "edge_sif", "random_edge_cracks", "run_seed"]  # fmt: skip

#: The detection a user's data get (``holocrack detect --data``), with its refinement.
STRATEGY = "ga-trefftz"
#: Depth range of the random edge cracks (times L).
DEPTHS = (0.15, 0.6)
#: Largest angle (rad) between a random crack and its edge's inward normal.
SPREAD = math.radians(60.0)
#: Least distance (times L) of a random crack's mouth to a corner, of its tip to the
#: boundary, and of the crack to any sensor.
_CLEAR = 0.1, 0.1, 0.02
#: The mesh of the K_I table (:func:`edge_sif`): ``(h_boundary, h_tip)`` times L, coarser
#: than the reference mesh (a tall strip has several times the square's area); within
#: :data:`holocrack.edge_fem.TADA_ACCURACY` of Tada's formula in ``tests/test_edge.py``.
SIF_MESH = (0.05, 2e-4)
#: The modules a record's computation imports (its provenance).
MODULES = ("holocrack.edge_study", "holocrack.edge_fem", "holocrack.detection",
           "holocrack.assessment", "holocrack.trefftz", "holocrack.trefftz_edge",
           "holocrack.hnn_edge")  # fmt: skip


class EdgeStudyError(RuntimeError):
    """Some runs of the edge-crack study failed; every other one is saved."""


def random_edge_cracks(n: int, seed: int, layouts: Sequence[str] = ("I", "II", "grid"),
                       plate: Plate | None = None) -> list[EdgeCrack]:  # fmt: skip
    """``n`` random edge cracks drawn from ``seed``: the mouth uniform on the boundary (at
    least 0.1 L from a corner), the direction within :data:`SPREAD` of the inward normal,
    the depth uniform in :data:`DEPTHS`; redrawn where the tip comes within 0.1 L of the
    boundary or the crack within 0.02 L of a sensor of any of ``layouts``. At most
    ``1000 n`` draws (``RuntimeError`` beyond)."""
    check_seed(seed, "seed")
    plate = plate or Plate()
    L = plate.L
    corner, inside, clear = (c * L for c in _CLEAR)
    sensors = np.concatenate([layout_sensors(lay, L) for lay in layouts])
    rng = np.random.default_rng(seed)
    out: list[EdgeCrack] = []
    if n == 0:
        return out
    for _ in range(1000 * n):
        side, t = rng.integers(4), rng.uniform(corner, 2.0 * L - corner)
        mouth, normal = boundary_point(2.0 * L * side + t, L)
        angle = rng.uniform(-SPREAD, SPREAD)
        tip = mouth + rng.uniform(*DEPTHS) * L * normal * complex(math.cos(angle), math.sin(angle))
        crack = EdgeCrack(mouth, tip)
        if (min(L - abs(tip.real), L - abs(tip.imag)) >= inside
                and np.min(crack.distance(sensors)) >= clear):  # fmt: skip
            out.append(crack)
            if len(out) == n:
                return out
    raise RuntimeError(f"random_edge_cracks drew {1000 * n} cracks and kept {len(out)} of {n}")


@dataclass(frozen=True)
class EdgeRun:
    """One run (module notes): ``layout``, the edge ``crack`` ``[x_m, y_m, x_t, y_t]``, the
    noise level ``noise`` (0: clean data, level unknown), the detection's ``seed`` and its
    ``max_generations`` (``None``: GA-Trefftz's; a small number is a cheap test setting)."""

    layout: str
    crack: tuple[float, float, float, float]
    noise: float
    seed: int = 0
    max_generations: int | None = None

    def __post_init__(self) -> None:
        layout_sensors(self.layout)
        EdgeCrack.from_array(self.crack)
        if not (isinstance(self.noise, float) and 0.0 <= self.noise <= 1.0):
            raise ValueError(f"EdgeRun.noise must be a level in [0, 1], got {self.noise!r}")
        check_seed(self.seed, "EdgeRun.seed")
        g = self.max_generations
        if g is not None and (isinstance(g, bool) or not isinstance(g, int) or g < 1):
            raise ValueError(f"EdgeRun.max_generations must be a positive integer, got {g!r}")


def run_seed(run: EdgeRun) -> int:
    """The run's noise seed: 63 bits of the SHA-256 of its layout, crack and level."""
    text = json.dumps([run.layout, list(run.crack), run.noise])
    return int(hashlib.sha256(text.encode()).hexdigest()[:16], 16) >> 1


def _mesh(fe_mesh: Sequence[float] | None, L: float) -> dict:
    """``solve_edge``'s mesh options of ``fe_mesh`` (``(h_boundary, h_tip)`` times L; ``None``:
    the reference mesh)."""
    return {} if fe_mesh is None else {"h_boundary": fe_mesh[0] * L, "h_tip": fe_mesh[1] * L}


def _data_record(key: str, crack: list[float], layouts: list[str], plate: dict,
                 fe_mesh: list[float] | None) -> dict:  # fmt: skip
    """The reference FE strains of an edge crack at every layout's sensors (in a worker)."""
    c0 = time.process_time()
    p = Plate(**plate)
    sol = solve_edge(p, EdgeCrack.from_array(crack), **_mesh(fe_mesh, p.L))
    strains = {lay: sol.at(layout_sensors(lay, p.L))[0].tolist() for lay in layouts}
    return {"key": key, "kind": "edge data", "crack": crack, "fe_mesh": fe_mesh, "strains": strains,
            "sif": sol.sif[0].tolist(), "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("fem", MODULES, None)}  # fmt: skip


def _run_record(key: str, run: EdgeRun, clean: list, plate: dict) -> dict:
    """One detection on an edge crack's data and its assessment (in a worker)."""
    c0 = time.process_time()
    problem = layout_problem(run.layout, Plate(**plate))
    clean = np.asarray(clean, dtype=float)
    level = run.noise or None
    measured = add_noise(clean, run.noise, np.random.default_rng(run_seed(run))) if level else clean
    cap = {} if run.max_generations is None else {"max_generations": run.max_generations}
    found = detect(measured, problem, STRATEGY, run.seed, stops=StopRules(noise=level), **cap)
    report = assess(found, problem, measured, level, noise_source="given" if level else "unknown")
    model = TrefftzModel(problem).evaluate([report.crack], outputs=("strains",)).strains[0]
    truth = EdgeTrefftzModel(problem).evaluate([EdgeCrack.from_array(run.crack)],
                                               outputs=("strains",)).strains[0]  # fmt: skip
    fit = report.adequacy
    return {"key": key, "kind": "edge run", "run": asdict(run),
            "crack": report.crack.as_array().tolist(), "F": fitness(model, measured),
            "F_edge_truth": fitness(truth, measured),
            "explained": fit.adequate, "p_value": fit.p_value, "noise_used": fit.noise,
            "outliers": [o["sensor"] for o in fit.outliers], "stop": found.outcome.get("stop"),
            "converged": bool(found.outcome["converged"]), "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("trefftz", MODULES, None)}  # fmt: skip


def _stored(tasks: Sequence[Task], store: Path, processes: int | None) -> list[dict]:
    return study_records(tasks, store, processes, EdgeStudyError, "the edge-crack study")


def _sif_record(key: str, depth: float, half_height: float, plate: dict) -> dict:
    """K_I of a straight edge crack normal to the left side at mid-height (in a worker)."""
    c0 = time.process_time()
    p = Plate(**plate)
    L = p.L
    sol = solve_edge(p, EdgeCrack(-L, -L + depth * L), half_height=half_height * L,
                     h_boundary=SIF_MESH[0] * L, h_tip=SIF_MESH[1] * L)  # fmt: skip
    return {"key": key, "kind": "edge sif", "depth": depth, "half_height": half_height,
            "sif": sol.sif[0].tolist(), "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("fem", MODULES, None)}  # fmt: skip


def edge_sif(depths: Sequence[float], half_heights: Sequence[float], store,
             processes: int | None = None, plate: Plate | None = None) -> pd.DataFrame:  # fmt: skip
    """K_I of a straight edge crack of each depth ``a`` (times L) from the middle of the left
    side of plates ``[-L, L] x [-h L, h L]`` of each half height ``h`` (1: the paper's
    square), on :data:`SIF_MESH`: one row per plate and depth with ``F = K_I / (T sqrt(pi
    a))`` beside Tada's strip formula (:func:`holocrack.edge_fem.tada_sen`, ``a/b = a /
    2L``), ``K_II`` and the CPU seconds."""
    pl = (plate or Plate()).to_dict()
    tasks, rows = [], []
    for h in half_heights:
        for a in depths:
            params = {"kind": "edge sif", "depth": float(a), "half_height": float(h), "plate": pl,
                      "mesh": list(SIF_MESH)}  # fmt: skip
            key = _sha256(params)
            tasks.append(Task(key, {"kind": "edge sif", "depth": float(a), "half_height": float(h)},
                              _sif_record, (key, float(a), float(h), pl)))  # fmt: skip
            rows.append((float(h), float(a)))
    records = _stored(tasks, Path(store), processes)
    T, L = pl["traction"], pl["L"]
    return pd.DataFrame([{
        "half_height": h, "depth": a, "F": r["sif"][0] / (T * math.sqrt(math.pi * a * L)),
        "F_tada": tada_sen(a / 2.0), "K_II": r["sif"][1], "cpu_seconds": r["cpu_seconds"]}
        for (h, a), r in zip(rows, records, strict=True)])  # fmt: skip


def _hnn_record(key: str, crack: list[float], layouts: list[str], plate: dict, epochs: int,
                seed: int) -> dict:  # fmt: skip
    """The edge-crack HNN trained once on an edge crack, its strains at every layout's
    sensors (in a worker)."""
    import torch  # the HNN's records only load torch (its module imports it); one thread

    from .hnn_edge import EdgeHNN

    torch.set_num_threads(1)
    c0 = time.process_time()
    p = Plate(**plate)
    z = {lay: layout_sensors(lay, p.L) for lay in layouts}
    points = np.concatenate(list(z.values()))
    r = EdgeHNN(Problem(p, Sensors(points)), epochs=epochs).evaluate(
        [EdgeCrack.from_array(crack)], seed=seed)
    bounds = np.cumsum([0] + [v.size for v in z.values()])
    strains = {lay: r.strains[0, bounds[i]: bounds[i + 1]].tolist() for i, lay in enumerate(z)}
    return {"key": key, "kind": "edge hnn", "crack": crack, "epochs": epochs, "seed": seed,
            "strains": strains, "sif": r.sif[0, 0].tolist(), "loss": float(r.loss[0]),
            "cpu_seconds": time.process_time() - c0,
            "provenance": provenance("hnn", MODULES, "torch")}  # fmt: skip


def edge_hnn(cracks: Sequence[EdgeCrack], layouts: Sequence[str], store, epochs: int = 200,
             seed: int = 0, processes: int | None = None,
             plate: Plate | None = None) -> list[dict]:  # fmt: skip
    """The stored (or computed) edge-crack HNN records of ``cracks``
    (:class:`holocrack.hnn_edge.EdgeHNN`, ``epochs`` of Adam from ``seed``): ``strains`` per
    layout (n_s, 3), ``sif`` ``(K_I, K_II)``, the final boundary ``loss``."""
    pl = (plate or Plate()).to_dict()
    tasks = []
    for c in cracks:
        crack = [float(v) for v in c.as_array()]
        params = {"kind": "edge hnn", "crack": crack, "layouts": list(layouts), "plate": pl,
                  "epochs": int(epochs), "seed": int(seed)}  # fmt: skip
        key = _sha256(params)
        tasks.append(Task(key, {"kind": "edge hnn", "crack": crack, "epochs": int(epochs)},
                          _hnn_record, (key, crack, list(layouts), pl, int(epochs), int(seed))))  # fmt: skip
    return _stored(tasks, Path(store), processes)


def edge_data(cracks: Sequence[EdgeCrack], layouts: Sequence[str], store,
              processes: int | None = None, plate: Plate | None = None,
              fe_mesh: Sequence[float] | None = None) -> list[dict]:  # fmt: skip
    """The stored (or computed) FE data records of ``cracks`` on ``fe_mesh`` (``(h_boundary,
    h_tip)`` times L; ``None``: the reference mesh): ``strains`` per layout (n_s, 3) and
    ``sif`` ``(K_I, K_II)`` at the tip."""
    pl = (plate or Plate()).to_dict()
    mesh = None if fe_mesh is None else [float(h) for h in fe_mesh]
    tasks = []
    for c in cracks:
        crack = [float(v) for v in c.as_array()]
        params = {"kind": "edge data", "crack": crack, "layouts": list(layouts), "plate": pl,
                  "fe_mesh": mesh,
                  "sensors": {lay: [[z.real, z.imag] for z in layout_sensors(lay, pl["L"])]
                              for lay in layouts}}  # fmt: skip
        key = _sha256(params)
        tasks.append(Task(key, {"kind": "edge data", "crack": crack, "fe_mesh": mesh},
                          _data_record, (key, crack, list(layouts), pl, mesh)))  # fmt: skip
    return _stored(tasks, Path(store), processes)


def _run_task(run: EdgeRun, clean: list, plate: dict) -> Task:
    """The store's task of ``run`` on the clean strains ``clean`` (n_s lists of 3). What a
    valid record holds is compared as JSON reads it back (the run's crack a list, not a
    tuple), or no stored run would ever be valid."""
    key = _sha256({"kind": "edge run", "run": asdict(run), "plate": plate, "strains": clean,
                   "strategy": STRATEGY,
                   "search": layout_problem(run.layout, Plate(**plate)).search.to_dict(),
                   "sensors": [[z.real, z.imag] for z in layout_sensors(run.layout, plate["L"])]})
    expected = json.loads(json.dumps({"kind": "edge run", "run": asdict(run)}))
    return Task(key, expected, _run_record, (key, run, clean, plate))


def edge_runs(cracks: Sequence[EdgeCrack], data: Sequence[dict], layouts: Sequence[str],
              levels: Sequence[float], store, processes: int | None = None,
              plate: Plate | None = None, max_generations: int | None = None) -> pd.DataFrame:  # fmt: skip
    """Every crack, layout and level (module notes) on the FE data records ``data`` of
    ``cracks`` (:func:`edge_data`, in the same order), the detections capped at
    ``max_generations`` (``None``: none but GA-Trefftz's): one row per run with the true
    crack, the reported one, ``F``, ``explained``, ``p_value``, the outliers and the CPU
    seconds."""
    store = Path(store)
    pl = (plate or Plate()).to_dict()
    runs, tasks = [], []
    for c, d in zip(cracks, data, strict=True):
        for lay in layouts:
            for m in levels:
                run = EdgeRun(lay, tuple(float(v) for v in c.as_array()), float(m),
                              max_generations=max_generations)
                runs.append(run)
                tasks.append(_run_task(run, d["strains"][lay], pl))
    records = _stored(tasks, store, processes)
    return pd.DataFrame([{
        "layout": r.layout, "noise": r.noise, **dict(zip(("x_m", "y_m", "x_t", "y_t"), r.crack)),
        "depth": EdgeCrack.from_array(r.crack).a,
        **dict(zip(("found_x+", "found_y+", "found_x-", "found_y-"), rec["crack"])),
        "F": rec["F"], "F_edge_truth": rec["F_edge_truth"], "explained": rec["explained"],
        "p_value": rec["p_value"], "outliers": len(rec["outliers"]), "converged": rec["converged"],
        "stop": rec["stop"],
        "cpu_seconds": rec["cpu_seconds"]} for r, rec in zip(runs, records, strict=True)])  # fmt: skip
