"""The shipped reference data of experiments I-III: what ``make reference`` writes from the
reference finite elements (:func:`holocrack.fem.solve`).

Per experiment ``n``: the sensors' strains and displacements (``experiment{n}.csv``), the
record of what produced them (:func:`reference_record`, ``experiment{n}.json``) and the
fields on a fine grid over the plate (:func:`field_grid`, ``experiment{n}_field.npz``),
written atomically by :func:`make_reference`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .experiments import experiment
from .fem import GRADING, H_BOUNDARY, H_TIP, FESolution, solve
from .io import atomic_write_text, write_sensors
from .problem import ON_CRACK_TOL, Sensors
from .version import __version__

__all__ = ["GRID_POINTS", "field_grid", "make_reference", "reference_record"]

#: Fine field grid of the shipped reference data: points per side.
GRID_POINTS = 161


def _atomic_write_npz(path: Path, **arrays: np.ndarray) -> None:
    """``np.savez_compressed`` through a temporary file and a rename."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def field_grid(sol: FESolution, n: int = GRID_POINTS) -> dict[str, np.ndarray]:
    """Strains and displacements on an ``n x n`` grid over the plate (float32, NaN on the crack).

    Returns ``x, y`` (n,) and ``strains`` (3, n, n), ``displacements`` (2, n, n), indexed
    ``[component, iy, ix]``.
    """
    L = sol.plate.L
    x = np.linspace(-L, L, n)
    z = (x[None, :] + 1j * x[:, None]).ravel()
    keep = sol.distance(z) > ON_CRACK_TOL * L
    strains = np.full((z.size, 3), np.nan)
    disp = np.full((z.size, 2), np.nan)
    strains[keep], disp[keep] = sol.at(z[keep])
    return {
        "x": x,
        "y": x.copy(),
        "strains": strains.T.reshape(3, n, n).astype(np.float32),
        "displacements": disp.T.reshape(2, n, n).astype(np.float32),
    }


def reference_record(sol: FESolution, number: int) -> dict:
    """The JSON record of what produced experiment ``number``'s shipped data."""
    plate, crack = sol.plate, sol.crack
    L = plate.L
    tips = {"tip_plus": crack.tip_plus, "tip_minus": crack.tip_minus}
    return {
        "experiment": number,
        "holocrack_version": __version__,
        "model": "reference FE: gmsh crack-conforming mesh (Crack plugin), scikit-fem P2 "
        "triangles, SuperLU direct solve, interaction-integral SIFs",
        "plate": {"x": [-L, L], "y": [-L, L], "L": L},
        "material": {"lam": plate.lam, "mu": plate.mu, "E": plate.E, "nu": plate.nu,
                     "lam_tilde": plate.lam_tilde, "kappa": plate.kappa},
        "plane": plate.plane,
        "load": {"traction": plate.traction,
                 "edges": "(0, +T) on y = +L, (0, -T) on y = -L; sides and crack faces free"},
        "rigid_motion": "removed: zero mean displacement and zero mean rotation over the plate",
        "crack": {k: [z.real, z.imag] for k, z in tips.items()} | {"a": crack.a},
        "mesh": {
            "h_boundary": H_BOUNDARY * L, "h_tip": H_TIP * L, "grading": GRADING,
            "element": "P2 triangle (6 nodes), no quarter-point elements",
            "n_vertices": int(sol.basis.mesh.p.shape[1]), "n_nodes": sol.n_nodes,
            "n_elements": sol.n_elements, "n_dofs": sol.n_dofs,
        },
        "sif": {
            k: {"K_I": float(sol.sif[i, 0]), "K_II": float(sol.sif[i, 1]),
                "F_I": float(sol.sif[i, 0] / (plate.traction * math.sqrt(math.pi * crack.a)))}
            for i, k in enumerate(tips)
        },
        "sif_convention": "K = (K_I, K_II) in each tip's frame: x_1 ahead of the tip, x_2 a "
        "quarter turn anticlockwise; F_I = K_I / (T sqrt(pi a))",
        "support_reaction": sol.reaction,
    }


def make_reference(out_dir: str | os.PathLike | None = None) -> None:
    """Regenerate the shipped data of experiments I-III (section "Numerical experiments").

    Writes, per experiment ``n``, ``experiment{n}.csv`` (the sensors: id, x, y, eps_xx,
    eps_yy, gamma_xy, u_x, u_y), ``experiment{n}.json`` (:func:`reference_record`) and
    ``experiment{n}_field.npz`` (:func:`field_grid`) into ``out_dir`` (default: the package's
    data folder), atomically. Default plate (plane stress, ``lam = mu = 1``, traction 1).
    """
    out = Path(out_dir) if out_dir is not None else Path(__file__).parent / "data"
    out.mkdir(parents=True, exist_ok=True)
    for n in (1, 2, 3):
        exp = experiment(n, load_data=False)
        sol = solve(exp.problem.plate, exp.crack)
        z = exp.problem.sensors.z
        strains, disp = sol.at(z)
        write_sensors(out / f"experiment{n}.csv", Sensors(z, strains, disp))
        text = json.dumps(reference_record(sol, n), indent=2)
        atomic_write_text(out / f"experiment{n}.json", text + "\n")
        _atomic_write_npz(out / f"experiment{n}_field.npz", **field_grid(sol))

