"""Configurations of several cracks with shipped reference FE data (issue 23).

Ten configurations on the paper's plate (:data:`CONFIGURATIONS`): two internal cracks
far apart, two overlapping parallel cracks close together, two stacked cracks, two
collinear cracks whose facing tips interact, three cracks; an edge crack beside an
internal one, two edge cracks, and two edge cracks with an internal one; a tip near
another crack's face (:mod:`holocrack.trefftz_near`): the count study's two internal cracks
of configuration 10 (0.027 L), and an internal crack's tip 0.03 L below an edge crack's face. Each is solved
once by the reference FE (:func:`holocrack.fem.solve` with several internal cracks,
:func:`holocrack.edge_fem.solve_edge` with ``others`` where there is an edge crack: edge
cracks first; its reference mesh) and shipped in ``holocrack/data/multi/<name>.json``: the
cracks and their kinds (an edge crack's mouth first), the SIFs per crack and tip (an edge
crack's at its tip, then NaN, written ``null``), and the
strains at the sensors of experiment I (10) and of the 6 x 6 grid
(:func:`holocrack.calibration.layout_sensors`), every crack at least
:data:`~holocrack.cases.SENSOR_CLEARANCE` ``L`` from every sensor. ``make reference``
regenerates them (:func:`make_multi_data`).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from .calibration import layout_sensors
from .cases import SENSOR_CLEARANCE
from .cracks import check_cracks
from .edge import EdgeCrack
from .edge_fem import solve_edge
from .experiments import experiment
from .fem import GRADING, H_BOUNDARY, H_TIP, solve
from .io import atomic_write_text
from .problem import Crack, Problem, Sensors
from .version import __version__

__all__ = ["CONFIGURATIONS", "KINDS", "LAYOUTS", "load", "make_multi_data", "problem"]

#: The sensor layouts of the shipped data.
LAYOUTS = ("I", "grid")

#: name -> the cracks (tips, an edge crack's mouth and tip, in units of L; edge cracks first).
CONFIGURATIONS = {
    "far_pair": (Crack(-0.62 + 0.30j, -0.30 + 0.36j), Crack(0.22 - 0.30j, 0.60 - 0.36j)),
    "near_pair": (Crack(-0.30 + 0.06j, 0.10 + 0.06j), Crack(-0.10 - 0.06j, 0.30 - 0.06j)),
    "stacked": (Crack(-0.30 + 0.30j, 0.30 + 0.30j), Crack(-0.30 - 0.30j, 0.30 - 0.30j)),
    "collinear": (Crack(-0.62 + 0.0j, -0.10 + 0.0j), Crack(0.10 + 0.0j, 0.62 + 0.0j)),
    "three": (Crack(-0.60 + 0.30j, -0.25 + 0.40j), Crack(0.10 + 0.30j, 0.45 + 0.0j),
              Crack(-0.30 - 0.60j, 0.30 - 0.62j)),
    "edge_internal": (EdgeCrack(-1.0 + 0.25j, -0.62 + 0.18j), Crack(0.22 - 0.40j, 0.58 - 0.25j)),
    "two_edges": (EdgeCrack(-1.0 + 0.25j, -0.62 + 0.18j), EdgeCrack(0.30 - 1.0j, 0.35 - 0.75j)),
    "edges_internal": (EdgeCrack(-1.0 + 0.25j, -0.62 + 0.18j), EdgeCrack(1.0 - 0.10j, 0.70 - 0.05j),
                       Crack(0.22 - 0.40j, 0.58 - 0.25j)),
    "near_tip": (Crack(-0.2755124426319524 - 0.6373196641567311j, -0.3699647161423606 + 0.2878327803984546j),
                 Crack(0.11796328569386405 - 0.7519849018120754j, -0.5780529650488448 - 0.5988610152017992j)),
    "edge_near_face": (EdgeCrack(-1.0 + 0.3j, -0.5 + 0.3j), Crack(-0.7 - 0.4j, -0.7 + 0.27j)),
}  # fmt: skip
#: The kinds of crack, as the JSON names them.
KINDS = {Crack: "internal", EdgeCrack: "edge"}


def problem(layout: str, strains: np.ndarray | None = None) -> Problem:
    """The paper's plate (experiment I's) with the sensors of ``layout`` (and their
    measured ``strains``, (n_s, 3))."""
    base = experiment(1, load_data=False).problem
    return Problem(base.plate, Sensors(layout_sensors(layout, base.plate.L), strains), base.search)


def _check(name: str, cracks: tuple[Crack | EdgeCrack, ...]) -> None:
    """Raise ``ValueError`` unless ``cracks`` is admissible and clear of every layout's sensors."""
    for layout in LAYOUTS:
        p = problem(layout)
        check_cracks(p, cracks, name)
        d = min(float(np.min(c.distance(p.sensors.z))) for c in cracks)
        if d < SENSOR_CLEARANCE * p.plate.L:
            raise ValueError(f"{name}: a crack is {d:.3g} from a sensor of layout {layout}, less "
                             f"than {SENSOR_CLEARANCE:g} L")


def _folder(out_dir: str | Path | None) -> Path:
    if out_dir is not None:
        return Path(out_dir)
    return Path(str(resources.files("holocrack"))) / "data" / "multi"


def make_multi_data(out_dir: str | Path | None = None,
                    names: tuple[str, ...] = tuple(CONFIGURATIONS)) -> None:  # fmt: skip
    """Solve each configuration of ``names`` by the reference FE and write its JSON (module
    notes) into ``out_dir`` (default the package's ``data/multi``), atomically."""
    out = _folder(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        cracks = CONFIGURATIONS[name]
        _check(name, cracks)
        plate = problem(LAYOUTS[0]).plate
        edge = isinstance(cracks[0], EdgeCrack)
        sol = solve_edge(plate, cracks[0], others=cracks[1:]) if edge else solve(plate, cracks)
        record = {
            "name": name, "holocrack_version": __version__,
            "model": f"reference FE (holocrack.{'edge_fem.solve_edge' if edge else 'fem.solve'} "
                     f"with several cracks): gmsh, P2 triangles",
            "mesh": {"h_boundary": H_BOUNDARY, "h_tip": H_TIP, "grading": GRADING, "n_dofs": sol.n_dofs},
            "cracks": [[float(v) for v in c.as_array()] for c in cracks],
            "kinds": [KINDS[type(c)] for c in cracks],
            "sif": np.where(np.isnan(sol.sif), None, sol.sif).tolist(),
            "sif_convention": "sif[crack][tip] = (K_I, K_II), tip 0 tip_plus, 1 tip_minus, each "
                              "in its tip's frame; an edge crack's tip 0 its tip, 1 null",
            "strains": {lay: sol.at(problem(lay).sensors.z)[0].tolist() for lay in LAYOUTS},
            "seconds": sol.seconds,
        }  # fmt: skip
        atomic_write_text(out / f"{name}.json", json.dumps(record, indent=1) + "\n")


def load(name: str, folder: str | Path | None = None
         ) -> tuple[tuple[Crack | EdgeCrack, ...], dict[str, np.ndarray], np.ndarray]:  # fmt: skip
    """The shipped configuration ``name``: its cracks, the FE strains per layout (n_s, 3)
    and the SIFs (n, 2, 2; NaN at an edge crack's mouth)."""
    if name not in CONFIGURATIONS:
        raise ValueError(f"unknown configuration {name!r}; known: {', '.join(CONFIGURATIONS)}")
    path = _folder(folder) / f"{name}.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read the configuration's data ({e}); `make reference` "
                         f"writes it") from None
    kind = {v: k for k, v in KINDS.items()}
    cracks = tuple(kind[k].from_array(c) for c, k in zip(record["cracks"], record["kinds"], strict=True))
    strains = {lay: np.asarray(v, dtype=float) for lay, v in record["strains"].items()}
    return cracks, strains, np.array(record["sif"], dtype=float)
