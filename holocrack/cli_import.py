"""``python -m holocrack import``: a full-field node map (DIC, an FE code's export) to the
sensor CSV that ``detect --data`` reads (:mod:`holocrack.fullfield`).

It prints how it read the file (separator, header, columns, strain unit, shear, each
stated or detected), how many nodes and sensors, and where it wrote them.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .fullfield import read_node_map, select
from .io import check_output, read_sensors, write_sensors

__all__ = ["add_import_arguments", "run_import"]


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return x, y


def _columns(text: str) -> dict[str, str]:
    try:
        return dict(item.split("=", 1) for item in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--columns expects OURS=THEIRS,... (e.g. "
                                         f"x=X,eps_xx=E11), got {text!r}") from None


def add_import_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``import``."""
    p.add_argument("nodemap", help="the node map: a text table, one node a line")
    p.add_argument("--out", required=True, help="the sensor CSV to write")
    p.add_argument("--sep", default="auto", help="separator (default: detected; 'blank' for blanks)")
    p.add_argument("--comment", default="#", help="comment lines start with this (default #)")
    p.add_argument("--columns", type=_columns, default={},
                   help="our name = the file's, e.g. x=X,y=Y,eps_xx=E11,eps_yy=E22,shear=E12")
    p.add_argument("--strain-unit", choices=("absolute", "percent"),
                   help="default: from the header (%%), else absolute")
    p.add_argument("--shear", choices=("engineering", "tensor"),
                   help="engineering gamma_xy or tensor eps_xy (default: from the column's name)")
    p.add_argument("--origin", type=_pair, default=(0.0, 0.0),
                   help="X,Y: the plate's centre in the file's coordinates (default 0,0)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="the plate's half side L in the file's length unit (default 1)")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--grid", type=int, nargs=2, metavar=("NX", "NY"),
                     help="the nodes nearest to an NX x NY grid over the map")
    how.add_argument("--points", help="a CSV with x, y columns: the nodes nearest to them")
    how.add_argument("--every", type=int, help="every N-th node")
    p.add_argument("--min-distance", type=float, default=0.0,
                   help="no two sensors closer than this (in L, default 0)")


def run_import(args: argparse.Namespace) -> int:
    """Read, select, write; a bad file or option is one line naming it, exit status 2."""
    try:
        check_output(args.out, "--out", ("csv",))
        nodes = read_node_map(args.nodemap, None if args.sep == "blank" else args.sep,
                              args.comment, args.columns, args.strain_unit, args.shear,
                              args.origin, args.scale)  # fmt: skip
        points = None
        if args.points:
            table = np.genfromtxt(args.points, delimiter=",", names=True)
            if table.dtype.names is None or not {"x", "y"} <= set(table.dtype.names):
                raise ValueError(f"--points {args.points}: expected a CSV with columns x, y")
            points = np.atleast_1d(table["x"] + 1j * table["y"])
            bad = np.flatnonzero(~np.isfinite(points))
            if len(bad):
                raise ValueError(f"--points {args.points}, line {bad[0] + 2}: x, y are not two numbers")
        sensors = select(nodes, grid=tuple(args.grid) if args.grid else None, points=points,
                         every=args.every, min_distance=args.min_distance)
        write_sensors(args.out, sensors)
        read_sensors(args.out)  # what detect --data will read: refused here, not there
    except (ValueError, OSError) as e:
        print(f"holocrack import: error: {e}", file=sys.stderr)
        return 2
    for what, how in nodes.conventions.items():
        print(f"{what}: {how}")
    print(f"{nodes.n} nodes read, {sensors.n} sensors selected, written to {args.out}")
    return 0
