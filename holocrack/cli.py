"""Command line: ``python -m holocrack {forward,detect,design,import,reference,bench} ...``.

Ctrl-C (``KeyboardInterrupt``) ends any command with one line on stderr,
``holocrack <command>: interrupted``, and exit status 130 (128 + SIGINT), not a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from .cli_design import add_design_arguments, run_design
from .cli_detect import add_detect_arguments, run_detect
from .cli_import import add_import_arguments, run_import
from .experiments import experiment
from .hnn_c import KernelUnavailable
from .models import MODELS, make_model
from .objective import fitness
from .problem import Crack, Problem
from .problem_io import Units, load_case, read_units
from .responses import Responses

__all__ = ["FORWARD_OPTIONS", "INTERRUPTED", "main"]

#: The model options of ``forward`` and the models they apply to (given for another, an error).
FORWARD_OPTIONS = {
    "epochs": ("hnn",),
    "kernel": ("hnn",),
    "compile": ("hnn",),
    "mesh_size": ("xfem",),
    "degree": ("trefftz",),
}
#: ``--seed`` of ``forward`` is a torch seed: ``[0, 2^64)``.
SEED_LIMIT = 2**64
#: The exit status after Ctrl-C: 128 + SIGINT, as a shell reports it.
INTERRUPTED = 130


def _crack(text: str) -> Crack:
    try:
        x1, y1, x2, y2 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--crack expects X1,Y1,X2,Y2 (four numbers, the tips z+ and z-), got {text!r}"
        ) from None
    try:
        return Crack(complex(x1, y1), complex(x2, y2))
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"--crack: {e}") from None


def _forward_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the options of ``forward`` (``None``: nothing)."""
    for name, models in FORWARD_OPTIONS.items():
        if getattr(args, name, None) not in (None, False) and args.model not in models:
            return (f"--{name.replace('_', '-')} applies to --model {' or '.join(models)}, "
                    f"not to --model {args.model}")
    if args.threads < 1:
        return f"--threads must be at least 1, got {args.threads}"
    if not 0 <= args.seed < SEED_LIMIT:
        return f"--seed must be an integer in [0, 2^64), got {args.seed}"
    if args.epochs is not None and args.epochs < 1:
        return f"--epochs must be at least 1, got {args.epochs}"
    return None


def _forward_options(args: argparse.Namespace) -> dict:
    """The model options ``forward`` was given: those of its model (:data:`FORWARD_OPTIONS`)."""
    options = {name: getattr(args, name) for name in ("epochs", "mesh_size", "degree")
               if args.model in FORWARD_OPTIONS[name] and getattr(args, name) is not None}
    if args.model == "hnn":
        options.update(kernel=args.kernel or "auto", compile=args.compile)
    return options


def _torch_threads(n: int) -> None:
    """torch on ``n`` threads where a model loaded it (the HNN); the others need no torch."""
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)


def _forward(args: argparse.Namespace) -> int:
    error = _forward_error(args)
    if error is not None:
        print(f"error: {error}", file=sys.stderr)
        return 2
    options = _forward_options(args)
    try:
        problem, crack = _forward_case(args)
        problem.check_crack(crack, "--crack")
        problem.check_off_crack(crack, name="--crack")
        model = make_model(args.model, problem, **options)
    except (ValueError, KernelUnavailable) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    _torch_threads(args.threads)
    t0, c0 = time.perf_counter(), time.process_time()
    r = model.evaluate([crack], seed=args.seed)
    out = _forward_record(args, problem, crack, r)
    out["wall_seconds"], out["cpu_seconds"] = time.perf_counter() - t0, time.process_time() - c0
    if args.json:
        print(json.dumps(out))
    else:
        _print_forward(out, crack)
    return 0


def _forward_case(args: argparse.Namespace) -> tuple[Problem, Crack]:
    """The problem and crack ``forward`` evaluates: an experiment's (its true crack unless
    ``--crack``), or a user's sensor CSV and problem JSON (``--crack``, else the JSON's
    target), its measured strains beside the model's."""
    if args.experiment is not None:
        if args.data is not None or args.problem is not None:
            raise ValueError("--data and --problem go together, without --experiment")
        exp = experiment(args.experiment)
        return exp.problem, args.crack or exp.crack
    if args.data is None and args.problem is None:
        raise ValueError("forward needs --experiment N, or --data FILE.csv with --problem FILE.json")
    if args.data is None or args.problem is None:
        raise ValueError("--data FILE.csv and --problem FILE.json go together")
    problem, target = load_case(args.data, args.problem)
    crack = args.crack or target
    if crack is None:
        raise ValueError(f"--crack X1,Y1,X2,Y2 is needed: {args.problem} gives no target crack")
    return problem, crack


def _forward_record(args: argparse.Namespace, problem: Problem, crack: Crack, r: Responses) -> dict:
    """What ``forward`` reports: the strains at the sensors, SIFs, loss, accuracy flag and,
    with shipped data, F against them."""
    z = problem.sensors.z
    measured = problem.sensors.strains
    out = {
        "experiment": args.experiment,
        "data": args.data,
        "model": args.model,
        "crack": {
            "tip_plus": [crack.tip_plus.real, crack.tip_plus.imag],
            "tip_minus": [crack.tip_minus.real, crack.tip_minus.imag],
        },
        "sensors": [
            {
                "x": float(zi.real),
                "y": float(zi.imag),
                "eps_xx": float(e[0]),
                "eps_yy": float(e[1]),
                "gamma_xy": float(e[2]),
                **({} if measured is None else {f"measured_{c}": float(v) for c, v in
                                                zip(("eps_xx", "eps_yy", "gamma_xy"), measured[k])}),
            }
            for k, (zi, e) in enumerate(zip(z, r.strains[0]))
        ],
        "K_I": [float(r.sif[0, 0, 0]), float(r.sif[0, 1, 0])],
        "K_II": [float(r.sif[0, 0, 1]), float(r.sif[0, 1, 1])],
        "loss": None if np.isnan(r.loss[0]) else float(r.loss[0]),
        "converged": bool(r.converged[0]),
    }
    if problem.sensors.strains is not None:
        out["fitness_vs_reference"] = float(fitness(r.strains[0], problem.sensors.strains))
    units = read_units(args.problem) if args.problem else Units()
    out["units"] = {"length": units.length, "stress": units.stress, "K": units.sif}
    jaws = getattr(r.states[0], "jaws", ())
    if jaws:  # the Trefftz model's jaws of given force, in the problem's order
        gripped = [e for e, g in problem.plate.edge_loads.grips.items() if g.force is not None]
        out["jaw_displacements"] = dict(zip(gripped, jaws))
    return out


def _print_forward(out: dict, crack: Crack) -> None:
    """The table of ``forward``: the model's strains, beside the measured ones of ``--data``."""
    source = f"data {out['data']}" if out["data"] else f"experiment {out['experiment']}"
    print(f"{source}, model {out['model']}, crack {crack.tip_plus} .. {crack.tip_minus}")
    measured = "measured_eps_xx" in out["sensors"][0]
    head = f"{'x':>8} {'y':>8} {'eps_xx':>12} {'eps_yy':>12} {'gamma_xy':>12}"
    print(head + (f" {'measured':>12} {'eps_yy':>12} {'gamma_xy':>12}" if measured else ""))
    for s in out["sensors"]:
        row = f"{s['x']:8.3f} {s['y']:8.3f} {s['eps_xx']:12.6f} {s['eps_yy']:12.6f} {s['gamma_xy']:12.6f}"
        if measured:
            row += "".join(f" {s[f'measured_{c}']:12.6f}" for c in ("eps_xx", "eps_yy", "gamma_xy"))
        print(row)
    k = out["units"]["K"]
    print(f"K_I  (tip+, tip-): {out['K_I'][0]:.6g} {out['K_I'][1]:.6g} ({k})")
    print(f"K_II (tip+, tip-): {out['K_II'][0]:.6g} {out['K_II'][1]:.6g} ({k})")
    for edge, v in out.get("jaw_displacements", {}).items():
        print(f"jaw {edge}: normal displacement {v:.6g} ({out['units']['length'] or 'length'})")
    if out["loss"] is not None:
        print(f"loss (boundary traction misfit, eq. (9)): {out['loss']:.3e}")
    if not out["converged"]:
        print("warning: the model's accuracy check failed for this crack (not converged)")
    if "fitness_vs_reference" in out:
        against = "the measured strains" if out["data"] else "the shipped reference"
        print(f"F vs {against} (eq. (13)): {out['fitness_vs_reference']:.3e}")
    print(f"wall {out['wall_seconds']:.2f} s, CPU {out['cpu_seconds']:.2f} s")


def _reference(args: argparse.Namespace) -> int:
    from .cases import make_case_data  # gmsh and the FE: only this command needs them
    from .fem_reference import make_reference
    from .multi_cases import make_multi_data
    from .specimen_cases import make_specimen_data

    make_reference(args.out)
    make_case_data(None if args.out is None else f"{args.out}/cases")
    make_multi_data(None if args.out is None else f"{args.out}/multi")
    make_specimen_data(None if args.out is None else f"{args.out}/specimens")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_bench  # every model, torch included: only this command needs them

    return run_bench(args)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m holocrack", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("forward", help="model response at an experiment's or a user's sensors")
    p.add_argument("--experiment", type=int, choices=(1, 2, 3))
    p.add_argument("--data", help="a sensor CSV (x, y, eps_xx, eps_yy, gamma_xy): its measured "
                                  "strains beside the model's (with --problem)")
    p.add_argument("--problem", help="the problem JSON of --data (plate, material, load)")
    p.add_argument(
        "--crack", type=_crack,
        help="X1,Y1,X2,Y2: tips z+ and z- (default: the true crack, or the problem's target)"
    )
    p.add_argument("--model", choices=tuple(MODELS), default="hnn")
    p.add_argument("--epochs", type=int, help="HNN training epochs (default 200)")
    p.add_argument("--mesh-size", type=float, help="XFEM element size in units of L (default 0.06)")
    p.add_argument("--degree", type=int,
                   help="Trefftz polynomial degree (default: automatic, until converged)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--kernel", choices=("auto", "c", "torch"),
                   help="HNN training kernel (default auto: the C kernel where it builds)")
    p.add_argument("--compile", action="store_true",
                   help="with --kernel torch: fuse the epoch with torch.compile")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    p.set_defaults(func=_forward)

    p = sub.add_parser("detect", help="detect a crack from sensor strains (genetic search)")
    add_detect_arguments(p)
    p.set_defaults(func=run_detect)

    p = sub.add_parser("design", help="sensor positions that best determine a crack anywhere")
    add_design_arguments(p)
    p.set_defaults(func=run_design)

    p = sub.add_parser("import", help="a full-field node map (DIC, FE export) to a sensor CSV")
    add_import_arguments(p)
    p.set_defaults(func=run_import)

    p = sub.add_parser(
        "reference", help="regenerate the shipped reference FE data (experiments, cases, several cracks)"
    )
    p.add_argument("--out", help="output folder (default: the package's data folder)")
    p.set_defaults(func=_reference)

    p = sub.add_parser("bench", help="print the timing tables")
    p.add_argument("--quick", action="store_true", help="fewer repetitions, no full detections")
    p.set_defaults(func=_bench)

    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"holocrack {args.command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except OSError as e:  # an output that cannot be written (reference --out, ...)
        where = f"{e.filename}: " if e.filename else ""
        print(f"holocrack {args.command}: error: {where}cannot write ({e.strerror or e})",
              file=sys.stderr)
        return 1


