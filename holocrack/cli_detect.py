"""The command ``python -m holocrack detect``: a genetic search on an experiment's data or a
user's sensor CSV and problem JSON; result on stdout, progress on stderr."""

from __future__ import annotations

import argparse
import json
import math
import sys

from tqdm import tqdm

from .checks import check_noise, check_seed
from .detection import detect
from .experiments import experiment
from .ga import GAParameters
from .io import check_output
from .plot import plot_detection, plot_types
from .problem import Crack, Problem
from .problem_io import load_case, read_noise_level
from .run import Run
from .stops import StopRules
from .strategies import STRATEGIES
from .strategies import strategy as resolve

__all__ = ["add_detect_arguments", "run_detect"]


def add_detect_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``python -m holocrack detect``."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--experiment", type=int, choices=(1, 2, 3),
                     help="the paper's experiment I, II or III")
    src.add_argument("--data", metavar="FILE.csv",
                     help="sensor CSV: x, y, eps_xx, eps_yy, gamma_xy")
    parser.add_argument("--problem", metavar="FILE.json", help="problem JSON (with --data)")
    parser.add_argument("--strategy", choices=tuple(STRATEGIES), default="ga-hnn")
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

    bar = tqdm(total=max_generations, file=sys.stderr, unit="gen", dynamic_ncols=True)

    def update(row: dict) -> None:
        if row["generation"] > 0:
            bar.update(1)
        bar.set_postfix(phase=row["phase"], F=f"{row['best_fitness']:.3e}",
                        evals=row["total_evaluations"])

    return bar, update


class _Refused(ValueError):
    """A command line that ``detect`` refuses before it searches (exit status 2)."""


def _case(args: argparse.Namespace) -> tuple[Problem, Crack | None, float | None]:
    """Problem, target and the problem JSON's noise level of the case the options name."""
    if args.experiment is not None:
        if args.problem is not None:
            raise _Refused("--problem goes with --data, not with --experiment")
        exp = experiment(args.experiment)
        if exp.problem.sensors.strains is None:
            raise _Refused(f"experiment {args.experiment} has no measured data yet "
                           f"(run `make reference`)")
        return exp.problem, exp.crack, None
    if args.problem is None:
        raise _Refused("--data needs --problem FILE.json")
    problem, target = load_case(args.data, args.problem)
    return problem, target, read_noise_level(args.problem)


def _checked(args: argparse.Namespace) -> tuple[Problem, Crack | None, float | None, GAParameters]:
    """The options checked before the search: the case and the GA parameters."""
    check_seed(args.seed, "--seed")
    check_noise(args.noise, "--noise")
    if args.max_generations is not None and args.max_generations < 0:
        raise _Refused(f"--max-generations must be at least 0, got {args.max_generations}")
    if args.plot is not None:
        check_output(args.plot, "--plot", plot_types())
    if args.records is not None:
        check_output(args.records, "--records")
    problem, target, level = _case(args)
    overrides = {} if args.max_generations is None else {"max_generations": args.max_generations}
    return problem, target, level, resolve(args.strategy).parameters(**overrides)


def run_detect(args: argparse.Namespace) -> int:
    """Run ``detect`` as the command line asks; result on stdout, progress on stderr."""
    try:
        problem, target, level, par = _checked(args)
    except ValueError as e:
        return _fail(str(e))
    if resolve(args.strategy).model == "hnn":
        import torch  # the HNN's, on one thread (the paper's timings); no other model needs it

        torch.set_num_threads(1)
    bar, update = _progress(par.max_generations)
    try:
        stops = None if target is not None else StopRules(noise=level or args.noise or None)
        run = detect(None, problem, args.strategy, args.seed, target=target, noise=args.noise,
                     parameters=par, stops=stops, refine=args.refine, callback=update)
    except (ValueError, RuntimeError) as e:
        return _fail(str(e))
    finally:
        bar.close()
    _print_outcome(run, args.json)
    return _write_outputs(args, run, problem, target)


def _fail(msg: str) -> int:
    print(f"holocrack detect: error: {msg}", file=sys.stderr)
    return 2


def _write_outputs(args: argparse.Namespace, run: Run, problem: Problem, target: Crack | None) -> int:
    """``--records`` and ``--plot``, after the result is printed: a write that fails exits 1
    and says that the result above is complete."""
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
