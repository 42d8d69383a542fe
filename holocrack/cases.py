"""Cracks beyond the paper's three: a seeded random set and the edge cases of the search space.

The generalisation study of the book asks whether a detection strategy finds cracks that the
paper did not tune it on. Every case has experiment I's plate, its 10 sensors and its search
space ``[-0.8L, 0.8L]^2`` with minimum length ``0.1L``; its measured strains are the reference
FE's (:mod:`holocrack.fem`), shipped in ``holocrack/data/cases/<name>.csv`` with the problem
JSON (target included) beside it, so that every case is also a user case of the command line
(``detect --data ... --problem ...``). ``make reference`` regenerates them.

* :func:`random_set`: ``N_RANDOM`` cracks with both tips uniform in the search box (seed
  :data:`RANDOM_SEED`), redrawn when shorter than the minimum length or closer than
  :data:`SENSOR_CLEARANCE` to a sensor (a sensor on a crack measures a jump);
* :func:`edge_cases`: tips 0.05L from the box edge and from its corner, a crack of the
  minimum length 0.1L near a corner, a crack nearly as long as the box diagonal, an inclined
  crack, a long crack near the bottom edge.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from .experiments import experiment
from .fem import solve
from .fem_reference import reference_record
from .io import atomic_write_text, write_sensors
from .problem import Crack, Problem, Sensors
from .problem_io import load_case, write_problem

__all__ = [
    "CASES",
    "N_RANDOM",
    "RANDOM_SEED",
    "SENSOR_CLEARANCE",
    "case",
    "case_paths",
    "edge_cases",
    "make_case_data",
    "random_set",
]

RANDOM_SEED = 2026
N_RANDOM = 12
#: Least distance of a case's crack to every sensor (times L).
SENSOR_CLEARANCE = 0.05
#: Bound on the draws of :func:`random_set`.
MAX_DRAWS = 10_000


def _base() -> Problem:
    return experiment(1, load_data=False).problem


def _clear(problem: Problem, crack: Crack) -> bool:
    L = problem.plate.L
    return bool(np.min(crack.distance(problem.sensors.z)) >= SENSOR_CLEARANCE * L)


def random_set(n: int = N_RANDOM, seed: int = RANDOM_SEED) -> dict[str, Crack]:
    """``n`` admissible random cracks ``r01 ... rNN`` of experiment I's problem."""
    problem = _base()
    s = problem.search
    rng = np.random.default_rng(seed)
    lo = np.array([s.x_min, s.y_min, s.x_min, s.y_min])
    hi = np.array([s.x_max, s.y_max, s.x_max, s.y_max])
    out: dict[str, Crack] = {}
    for _ in range(MAX_DRAWS):
        if len(out) == n:
            return out
        c = Crack.from_array(rng.uniform(lo, hi))
        if s.admits(c) and _clear(problem, c):
            out[f"r{len(out) + 1:02d}"] = c
    raise RuntimeError(f"random_set: {len(out)} of {n} admissible cracks in {MAX_DRAWS} draws")


def edge_cases() -> dict[str, Crack]:
    """The edge cases of the search space, by name (lengths in units of ``L = 1``)."""
    d30 = math.radians(30.0)
    return {
        "edge_tip": Crack(complex(0.75, 0.3), complex(0.25, -0.2)),
        "corner_tip": Crack(complex(0.75, -0.75), complex(0.35, -0.45)),
        "short_corner": Crack.from_center(complex(-0.7, 0.7), 0.0505, math.radians(20.0)),
        "diagonal": Crack(complex(0.75, 0.72), complex(-0.75, -0.7)),
        "inclined": Crack.from_center(complex(-0.15, 0.2), 0.25, math.radians(60.0)),
        "bottom_long": Crack.from_center(complex(0.05, -0.62), 0.5, d30 / 6),
    }


#: Every case name: the random set, then the edge cases.
CASES = tuple(random_set()) + tuple(edge_cases())


def _crack(name: str) -> Crack:
    cracks = random_set() | edge_cases()
    if name not in cracks:
        raise ValueError(f"case must be one of {CASES}, got {name!r}")
    return cracks[name]


def case_paths(name: str, folder: Path | None = None) -> tuple[Path, Path]:
    """The shipped sensor CSV and problem JSON of case ``name``."""
    _crack(name)
    base = Path(str(resources.files("holocrack") / "data" / "cases")) if folder is None else folder
    return base / f"{name}.csv", base / f"{name}.json"


def case(name: str) -> tuple[Problem, Crack]:
    """Problem (with the shipped measured strains) and target crack of case ``name``."""

    data, problem = case_paths(name)
    loaded, target = load_case(data, problem)
    if target is None or target != _crack(name):
        raise ValueError(f"{problem}: target differs from case {name!r}; run `make reference`")
    return loaded, target


def make_case_data(out_dir: str | Path | None = None, names: tuple[str, ...] = CASES) -> None:
    """Solve every case with the reference FE and write its CSV, problem JSON and record."""

    folder = Path(out_dir) if out_dir is not None else case_paths(CASES[0])[0].parent
    folder.mkdir(parents=True, exist_ok=True)
    problem = _base()
    for name in names:
        crack = _crack(name)
        if not (problem.search.admits(crack) and _clear(problem, crack)):
            raise ValueError(f"case {name} {crack} is not admissible for experiment I's sensors")
        sol = solve(problem.plate, crack)
        strains, disp = sol.at(problem.sensors.z)
        data, prob = case_paths(name, folder)
        write_sensors(data, Sensors(problem.sensors.z, strains, disp))
        write_problem(prob, problem.plate, problem.search, crack)
        record = reference_record(sol, 1)
        del record["experiment"]
        record = {"case": name} | record
        atomic_write_text(prob.with_suffix(".fe.json"), json.dumps(record, indent=2) + "\n")
