"""``python -m holocrack design``: sensor positions that best determine a crack anywhere in a
problem's search space (:mod:`holocrack.design`), with the expected tip spread of the
proposal beside experiment I's layout on the same plate, measured on other random cracks
than those the design averaged over.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import design
from .checks import check_noise
from .experiments import experiment
from .io import atomic_write_text, check_output
from .problem_io import read_problem

__all__ = ["add_design_arguments", "run_design"]


def add_design_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``design``."""
    p.add_argument("--problem", required=True, help="the problem JSON (plate, search space)")
    p.add_argument("--sensors", type=int, required=True, help="how many sensors to place")
    p.add_argument("--cracks", type=int, default=30,
                   help="random cracks of the search space the design averages over (default 30)")
    p.add_argument("--seed", type=int, default=0, help="their seed; seed + 1 draws the check's")
    p.add_argument("--noise", type=float, default=0.05,
                   help="noise level m of eq. (19) of the expected spread (default 0.05)")
    p.add_argument("--grid", type=int, default=25, help="candidate positions: an N x N grid")
    p.add_argument("--out", help="write the positions as a CSV of x, y (import --points reads it)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")


def _summary(spread: np.ndarray) -> dict:
    seen = spread[np.isfinite(spread)]
    return {"median": float(np.median(seen)) if len(seen) else None,
            "q3": float(np.quantile(seen, 0.75)) if len(seen) else None,
            "unseen": int(np.isnan(spread).sum()), "cracks": len(spread)}


def run_design(args: argparse.Namespace) -> int:
    """Propose, check against experiment I's layout, print; bad options named, exit 2."""
    try:
        if args.sensors < 1:
            raise ValueError(f"--sensors must be at least 1, got {args.sensors}")
        if args.cracks < 1 or args.grid < 2 or args.seed < 0:
            raise ValueError(f"--cracks must be at least 1, --grid at least 2, --seed not negative; "
                             f"got {args.cracks}, {args.grid}, {args.seed}")
        noise = check_noise(args.noise, "--noise")
        if noise == 0:
            raise ValueError("--noise must be a level m in (0, 1]: the spread at m = 0 is zero")
        if args.out:
            check_output(args.out, "--out", ("csv",))
        plate, search, _ = read_problem(args.problem)
        cracks = design.design_cracks(search, args.cracks, args.seed)
        sensors = design.propose(plate, search, args.sensors, cracks,
                                 design.candidate_grid(plate, args.grid))
    except ValueError as e:
        print(f"holocrack design: error: {e}", file=sys.stderr)
        return 2
    check = design.design_cracks(search, args.cracks, args.seed + 1)
    ours = design.tip_spread(plate, search, sensors, check, noise)
    z1 = experiment(1, load_data=False).problem.sensors.z  # its layout stretched to the plate
    exp1 = z1.real * plate.L + 1j * z1.imag * plate.H
    theirs = design.tip_spread(plate, search, exp1, check, noise)
    out = {"sensors": [{"x": float(z.real), "y": float(z.imag)} for z in sensors],
           "noise": noise, "spread": _summary(ours), "experiment_I_spread": _summary(theirs),
           "experiment_I_sensors": len(exp1)}
    if args.out:
        atomic_write_text(args.out, "x,y\n" + "".join(f"{float(z.real)!r},{float(z.imag)!r}\n"
                                                     for z in sensors))
    if args.json:
        print(json.dumps(out))
        return 0
    for k, s in enumerate(out["sensors"], 1):
        print(f"sensor {k:3d}  x = {s['x']:8.4f}  y = {s['y']:8.4f}")
    for name, s in (("this layout", out["spread"]), (f"experiment I's {len(exp1)} sensors",
                                                     out["experiment_I_spread"])):
        median = "none seen" if s["median"] is None else f"median {s['median']:.4f}, Q3 {s['q3']:.4f}"
        print(f"{name}: tip spread at m = {noise:g} over {s['cracks']} other random cracks: "
              f"{median}; {s['unseen']} not identifiable")
    if args.out:
        print(f"positions written to {args.out}")
    return 0
