"""Command line: ``python -m holocrack {forward,detect,reference,bench} ...``."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace

import numpy as np

from .experiments import experiment
from .models import MODELS, make_model
from .problem import Crack
from .run import Run
from .search import STRATEGIES

__all__ = ["FORWARD_OPTIONS", "main"]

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


def _forward(args: argparse.Namespace) -> int:
    import torch

    from .hnn_c import KernelUnavailable

    error = _forward_error(args)
    if error is not None:
        print(f"error: {error}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    exp = experiment(args.experiment)
    crack = args.crack or exp.crack
    options: dict = {}
    if args.model == "hnn" and args.epochs is not None:
        options["epochs"] = args.epochs
    if args.model == "hnn":
        options.update(kernel=args.kernel or "auto", compile=args.compile)
    if args.model == "xfem" and args.mesh_size is not None:
        options["mesh_size"] = args.mesh_size
    if args.model == "trefftz" and args.degree is not None:
        options["degree"] = args.degree
    try:
        exp.problem.check_crack(crack, "--crack")
        exp.problem.check_off_crack(crack, name="--crack")
        model = make_model(args.model, exp.problem, **options)
    except (ValueError, KernelUnavailable) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t0, c0 = time.perf_counter(), time.process_time()
    r = model.evaluate([crack], seed=args.seed)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    z = exp.problem.sensors.z
    out = {
        "experiment": args.experiment,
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
            }
            for zi, e in zip(z, r.strains[0])
        ],
        "K_I": [float(r.sif[0, 0, 0]), float(r.sif[0, 1, 0])],
        "K_II": [float(r.sif[0, 0, 1]), float(r.sif[0, 1, 1])],
        "loss": None if np.isnan(r.loss[0]) else float(r.loss[0]),
        "converged": bool(r.converged[0]),
        "wall_seconds": wall,
        "cpu_seconds": cpu,
    }
    if exp.problem.sensors.strains is not None:
        from .objective import fitness

        out["fitness_vs_reference"] = float(fitness(r.strains[0], exp.problem.sensors.strains))
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"experiment {args.experiment}, model {args.model}, crack {crack.tip_plus} .. {crack.tip_minus}"
    )
    print(f"{'x':>8} {'y':>8} {'eps_xx':>12} {'eps_yy':>12} {'gamma_xy':>12}")
    for s in out["sensors"]:
        print(
            f"{s['x']:8.3f} {s['y']:8.3f} {s['eps_xx']:12.6f} {s['eps_yy']:12.6f} {s['gamma_xy']:12.6f}"
        )
    print(f"K_I  (tip+, tip-): {out['K_I'][0]:.5f} {out['K_I'][1]:.5f}")
    print(f"K_II (tip+, tip-): {out['K_II'][0]:.5f} {out['K_II'][1]:.5f}")
    if out["loss"] is not None:
        print(f"loss (boundary traction misfit, eq. (9)): {out['loss']:.3e}")
    if not out["converged"]:
        print("warning: the model's accuracy check failed for this crack (not converged)")
    if "fitness_vs_reference" in out:
        print(f"F vs shipped reference (eq. (13)): {out['fitness_vs_reference']:.3e}")
    print(f"wall {wall:.2f} s, CPU {cpu:.2f} s")
    return 0


def _reference(args: argparse.Namespace) -> int:
    from .cases import make_case_data
    from .fem import make_reference

    make_reference(args.out)
    make_case_data(None if args.out is None else f"{args.out}/cases")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    return run_bench(args)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m holocrack", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("forward", help="model response at an experiment's sensors")
    p.add_argument("--experiment", type=int, choices=(1, 2, 3), required=True)
    p.add_argument(
        "--crack", type=_crack, help="X1,Y1,X2,Y2: tips z+ and z- (default: the true crack)"
    )
    p.add_argument("--model", choices=MODELS, default="hnn")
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

    p = sub.add_parser(
        "reference", help="regenerate the shipped reference FE data (experiments and cases)"
    )
    p.add_argument("--out", help="output folder (default: the package's data folder)")
    p.set_defaults(func=_reference)

    p = sub.add_parser("bench", help="print the timing tables")
    p.add_argument("--quick", action="store_true", help="fewer repetitions, no full detections")
    p.set_defaults(func=_bench)

    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except OSError as e:  # an output that cannot be written (reference --out, ...)
        where = f"{e.filename}: " if e.filename else ""
        print(f"holocrack {args.command}: error: {where}cannot write ({e.strerror or e})",
              file=sys.stderr)
        return 1


def add_detect_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``python -m holocrack detect``."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--experiment", type=int, choices=(1, 2, 3),
                     help="the paper's experiment I, II or III")
    src.add_argument("--data", metavar="FILE.csv",
                     help="sensor CSV: x, y, eps_xx, eps_yy, gamma_xy")
    parser.add_argument("--problem", metavar="FILE.json", help="problem JSON (with --data)")
    parser.add_argument("--strategy", choices=STRATEGIES, default="ga-hnn")
    parser.add_argument("--noise", type=float, default=0.0, metavar="M",
                        help="add noise of level m (eq. (19), 0.05 is 5%%) to the data; the "
                             "noise the data already has goes in the problem JSON")
    parser.add_argument("--seed", type=int, default=0, metavar="S")
    parser.add_argument("--max-generations", type=int, default=None, metavar="N")
    parser.add_argument("--refine", action=argparse.BooleanOptionalAction, default=None,
                        help="refine the crack by least squares and give its uncertainty "
                             "(default: on for ga-trefftz, off for the paper's strategies)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    parser.add_argument("--plot", metavar="FILE.png", help="draw the detected crack")
    parser.add_argument("--records", metavar="FILE.json", help="save the whole run (records)")


def _progress(max_generations: int):
    from tqdm import tqdm

    bar = tqdm(total=max_generations, file=sys.stderr, unit="gen", dynamic_ncols=True)

    def update(row: dict) -> None:
        if row["generation"] > 0:
            bar.update(1)
        bar.set_postfix(phase=row["phase"], F=f"{row['best_fitness']:.3e}",
                        evals=row["total_evaluations"])

    return bar, update


def run_detect(args: argparse.Namespace) -> int:
    """Run ``detect`` as the command line asks; result on stdout, progress on stderr."""
    import torch

    from .companion.plotting import plot_detection, plot_types
    from .io import check_output
    from .problem_io import load_case, read_noise_level
    from .search import GAParameters, StopRules, check_noise, check_seed, detect

    def fail(msg: str) -> int:
        print(f"holocrack detect: error: {msg}", file=sys.stderr)
        return 2

    try:
        check_seed(args.seed, "--seed")
        check_noise(args.noise, "--noise")
        if args.max_generations is not None and args.max_generations < 0:
            return fail(f"--max-generations must be at least 0, got {args.max_generations}")
        if args.plot is not None:
            check_output(args.plot, "--plot", plot_types())
        if args.records is not None:
            check_output(args.records, "--records")
        if args.experiment is not None:
            if args.problem is not None:
                return fail("--problem goes with --data, not with --experiment")
            exp = experiment(args.experiment)
            problem, target, level = exp.problem, exp.crack, None
            if problem.sensors.strains is None:
                return fail(f"experiment {args.experiment} has no measured data yet "
                            f"(run `make reference`)")
        else:
            if args.problem is None:
                return fail("--data needs --problem FILE.json")
            problem, target = load_case(args.data, args.problem)
            level = read_noise_level(args.problem)
        par = GAParameters.defaults(args.strategy)
        if args.max_generations is not None:
            par = replace(par, max_generations=args.max_generations)
    except ValueError as e:
        return fail(str(e))
    torch.set_num_threads(1)
    bar, update = _progress(par.max_generations)
    try:
        stops = None if target is not None else StopRules(noise=level or args.noise or None)
        run = detect(None, problem, args.strategy, args.seed, target=target, noise=args.noise,
                     parameters=par, stops=stops, refine=args.refine, callback=update)
    except (ValueError, RuntimeError) as e:
        bar.close()
        return fail(str(e))
    bar.close()
    _print_outcome(run, args.json)
    rc = 0
    for option, path, write in (
        ("--records", args.records, lambda: run.save(args.records)),
        ("--plot", args.plot, lambda: plot_detection(args.plot, run, problem, target)),
    ):
        if path is None:
            continue
        try:
            write()
        except (OSError, ValueError) as e:
            rc = 1
            print(f"holocrack detect: error: {option} {path}: cannot write "
                  f"({getattr(e, 'strerror', None) or e}); the result above is complete",
                  file=sys.stderr)
    return rc


def _json_ready(value):
    """``value`` with every non-finite float as ``None`` (valid JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    return value


def _pm(value: float, std: float, ok: bool) -> str:
    return f"{value:.4f} +- {std:.2g}" if ok else f"{value:.4f}"


def _print_refined(ref: dict) -> None:
    """The refined crack with its standard deviations (or why there are none)."""
    u = ref["uncertainty"]
    ok, sd, dv = u["identifiable"], u["std"], u["derived_std"]
    genes = [ref[g] for g in ("x_plus", "y_plus", "x_minus", "y_minus")]
    c = Crack.from_array(genes)
    print(f"refined       z+ = ({_pm(genes[0], sd[0], ok)}, {_pm(genes[1], sd[1], ok)})")
    print(f"              z- = ({_pm(genes[2], sd[2], ok)}, {_pm(genes[3], sd[3], ok)})")
    print(f"              length {_pm(2 * c.a, dv.get('length', 0.0), ok)}, "
          f"angle {_pm(math.degrees(c.alpha), math.degrees(dv.get('angle', 0.0)), ok)} deg, "
          f"centre ({_pm(c.z_c.real, dv.get('x_c', 0.0), ok)}, "
          f"{_pm(c.z_c.imag, dv.get('y_c', 0.0), ok)})")
    if ok:
        for name, (major, minor, angle) in zip(("z+", "z-"), u["ellipses_95"]):
            print(f"              95 % region of {name}: ellipse {major:.2g} x {minor:.2g} "
                  f"(semi-axes), major axis at {math.degrees(angle):.1f} deg")
        how = "estimated from the residual" if u["sigma_estimated"] else "given"
        print(f"              (+- one standard deviation; noise level m = {u['sigma']:.3g}, "
              f"{how})")
    else:
        print(f"              no uncertainty: {u['reason']}")
    print(f"misfit F      {ref['fitness']:.4e} after refinement ({ref['status']})")


def _print_outcome(run: Run, as_json: bool) -> None:
    """The outcome of a detection on stdout: JSON, or the table of ``detect``."""
    o = run.outcome
    if as_json:
        print(json.dumps(_json_ready({k: v for k, v in o.items() if k != "parameters"}),
                         indent=2))
        return
    b = run.best
    print(f"strategy      {o['strategy']} (seed {o['seed']}, noise {o['noise']})")
    print(f"stop          {o['stop']} (converged: {o['converged']}) after {o['generations']} "
          f"generations (short range from {o['switch_generation']}), {o['evaluations']} "
          f"evaluations")
    print(f"crack         z+ = ({b.tip_plus.real:.4f}, {b.tip_plus.imag:.4f}), "
          f"z- = ({b.tip_minus.real:.4f}, {b.tip_minus.imag:.4f}) (genetic search)")
    print(f"              a = {b.a:.4f}, centre = ({b.z_c.real:.4f}, {b.z_c.imag:.4f}), "
          f"angle = {math.degrees(b.alpha):.2f} deg")
    print(f"fitness       {o['best_fitness']:.4e}")
    ref = o.get("refined")
    if ref is not None:
        _print_refined(ref)
    cpu = f"{o['cpu_seconds']:.1f}"
    if ref is not None:
        cpu += f" (search) + {ref['cpu_seconds']:.1f} (refinement)"
    print(f"CPU seconds   {cpu}")
    if o["detection_error"] is not None:
        refined = "" if ref is None else f", refined {ref['detection_error']:.2e}"
        print(f"error E       {o['detection_error']:.4f}{refined}")
