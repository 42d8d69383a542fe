"""A user's specimens with shipped reference FE data (issue 21): rectangles in mm, tractions
on every edge, grips.

The example problems of ``holocrack/data/examples/`` other than the paper's
(:data:`PLATES`: a 100 x 150 mm aluminium plate, 2 mm thick, under tractions with shear, in
a clamped jaw pulled by a force above a fixed one, in clamped jaws of given displacement,
and in a sliding jaw above a clamped one), each with the five cracks of :data:`CRACKS`,
solved once by the reference FE (:func:`holocrack.fem.solve`, its reference mesh, the
plate's corners refined in grips) and shipped in ``holocrack/data/specimens/<plate>.json``:
per crack its SIFs, the jaws' displacements and forces, and the strains at a 6 x 6 grid
reaching 0.9 of the plate's half sides (:func:`grid`). ``make reference`` regenerates them
(:func:`make_specimen_data`).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from .cases import SENSOR_CLEARANCE
from .fem import GRADING, H_BOUNDARY, H_CORNER, H_TIP, solve
from .io import atomic_write_text
from .problem import Crack, Plate, Problem, Sensors
from .problem_io import read_problem
from .version import __version__

__all__ = ["CRACKS", "PLATES", "example", "example_file", "grid", "load", "make_specimen_data"]

#: The example problems with shipped data (``holocrack/data/examples/<name>.json``).
PLATES = ("tractions", "grips_force", "grips_displacement", "grips_sliding")
#: The cracks, tips in units of the half width ``L`` (of any plate in :data:`PLATES`).
CRACKS = (
    Crack(0.30 + 0.20j, -0.25 - 0.10j),
    Crack(0.50 + 0.60j, 0.10 + 0.30j),
    Crack(-0.27 - 0.31j, -0.13 - 0.69j),
    Crack(0.60 - 0.20j, 0.20 - 0.22j),
    Crack(-0.02 + 0.28j, -0.58 + 0.52j),
)


def _data(*parts: str) -> Path:
    return Path(str(resources.files("holocrack"))).joinpath("data", *parts)


def example_file(name: str) -> Path:
    """The example problem JSON ``name``: ``holocrack/data/examples/<name>.json``."""
    return _data("examples", f"{name}.json")


def example(name: str) -> Plate:
    """The plate of the example problem ``name`` (:func:`example_file`)."""
    return read_problem(example_file(name))[0]


def grid(plate: Plate, n: int = 6, reach: float = 0.9) -> np.ndarray:
    """An ``n x n`` grid of points (complex, (n * n,)) reaching ``reach`` of the half sides."""
    x = np.linspace(-reach * plate.L, reach * plate.L, n)
    y = np.linspace(-reach * plate.H, reach * plate.H, n)
    return (x[:, None] + 1j * y[None, :]).ravel()


def _crack(plate: Plate, k: int) -> Crack:
    c = CRACKS[k]
    return Crack(c.tip_plus * plate.L, c.tip_minus * plate.L)


def make_specimen_data(out_dir: str | Path | None = None, names: tuple[str, ...] = PLATES) -> None:
    """Solve each plate of ``names`` with every crack of :data:`CRACKS` by the reference FE
    and write its JSON (module notes) into ``out_dir`` (default ``data/specimens``)."""
    out = _data("specimens") if out_dir is None else Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        plate = example(name)
        z = grid(plate)
        solved = []
        for k in range(len(CRACKS)):
            crack = _crack(plate, k)
            Problem(plate, Sensors(z)).check_crack(crack)
            if float(np.min(crack.distance(z))) < SENSOR_CLEARANCE * plate.L:
                raise ValueError(f"{name}: crack {k} lies within {SENSOR_CLEARANCE:g} L of a sensor")
            sol = solve(plate, crack)
            solved.append({
                "crack": [float(v) for v in crack.as_array()], "sif": sol.sif.tolist(),
                "jaws": {e: {"displacement": j.displacement, "force": j.force}
                         for e, j in sol.jaws.items()},
                "strains": sol.at(z)[0].tolist(), "n_dofs": sol.n_dofs, "seconds": sol.seconds,
            })  # fmt: skip
        record = {
            "plate": name, "holocrack_version": __version__,
            "model": "reference FE (holocrack.fem.solve): gmsh, P2 triangles",
            "mesh": {"h_boundary": H_BOUNDARY, "h_tip": H_TIP, "grading": GRADING,
                     "h_corner": H_CORNER if plate.edge_loads.grips else None},
            "sensors": [[float(p.real), float(p.imag)] for p in z],
            "sif_convention": "sif[tip] = (K_I, K_II), tip 0 tip_plus, 1 tip_minus, each in "
                              "its tip's frame, MPa sqrt(mm)",
            "cases": solved,
        }  # fmt: skip
        atomic_write_text(out / f"{name}.json", json.dumps(record, indent=1) + "\n")


def load(name: str, folder: str | Path | None = None) -> tuple[Plate, np.ndarray, list[dict]]:
    """The shipped plate ``name``: the plate, its sensors (complex) and per crack its
    ``crack``, ``strains`` (n_s, 3), ``sif`` (2, 2) and ``jaws``."""
    if name not in PLATES:
        raise ValueError(f"unknown specimen {name!r}; known: {', '.join(PLATES)}")
    path = (_data("specimens") if folder is None else Path(folder)) / f"{name}.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read the specimen's data ({e}); `make reference` "
                         f"writes it") from None
    z = np.array([complex(x, y) for x, y in record["sensors"]])
    cases = [{"crack": Crack.from_array(c["crack"]), "strains": np.asarray(c["strains"]),
              "sif": np.asarray(c["sif"]), "jaws": c["jaws"]} for c in record["cases"]]
    return example(name), z, cases
