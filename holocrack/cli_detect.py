"""The command ``python -m holocrack detect``: a genetic search on an experiment's data or a
user's sensor CSV and problem JSON, then the assessment of its answer (the adequacy of the
fit, on request the posterior: :mod:`holocrack.assessment`); result on stdout (warnings
first, :mod:`holocrack.cli_report`), progress on stderr.

Defaults: on a user's data (``--data``) GA-Trefftz, with the least-squares refinement and
the adequacy check; on the paper's experiments the paper's GA-HNN. ``--noise`` adds noise of
level m to the data (:func:`holocrack.detection.detect` draws it from the seed), and the
assessment sees the same noisy data.

The noise level in use: the problem JSON's ``noise.level`` (the noise the data carry) is
honoured with or without a target. Without one it sets the target-free stops' noise stop;
with one the paper's stops (the termination radius) get it beside the radius, so that the
search also stops at the noise floor and the refinement's uncertainty uses it instead of the
residual's estimate. Else ``--noise`` (the level added), else the level is unknown. The text
prints the level and where it comes from (``noise`` line; the refined crack's ``given`` or
``estimated from the residual``), ``--json`` carries ``noise``.

Refused before the search, beside the options: data that cannot determine a crack (no more
strain values than its 4 unknowns: a single sensor), and strains on the wrong scale for the
plate (:func:`holocrack.checks.check_scale`: their RMS more than
:data:`~holocrack.checks.SCALE_LIMIT` times larger or smaller than the uncracked plate's
under the problem's load and material; per cent, per mille or microstrain data), named by
their file (:func:`holocrack.detection.detect` refuses both too).

``--count``: how many cracks and of which kind, none, one internal, one edge or two (each
internal or edge)
(:mod:`holocrack.cli_count`), in place of the single crack's search; ``--max-cracks`` (with
``--count`` only) bounds the hypotheses' cracks.

``--records`` writes the whole run (:meth:`holocrack.run.Run.save`, strict JSON: a
non-finite number, the NaN of an uncertainty the sensors cannot determine or an infinite
condition number, as ``null``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .adequacy import ASSUMED_NOISE
from .assessment import Assessment, assess
from .checks import check_count, check_integer, check_noise, check_scale, check_seed
from .cli_count import NOT_WITH_COUNT, run_count
from .cli_report import print_outcome
from .detection import detect
from .experiments import experiment
from .fullfield import MAX_SENSORS, thin
from .ga import GAParameters
from .io import check_output
from .noise import MODEL_ERROR, check_level, check_model_error
from .objective import add_noise
from .plot import plot_detection, plot_posterior, plot_types
from .posterior import MAX_EVALUATIONS
from .problem import Crack, Problem
from .problem_io import load_case, read_noise_level, read_units
from .run import Run
from .several import MAX_CRACKS
from .stops import PAPER_STOPS, StopRules
from .strategies import STRATEGIES, Strategy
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
    parser.add_argument("--strategy", choices=tuple(STRATEGIES), default=None,
                        help="the search (default: ga-trefftz with --data, the paper's ga-hnn "
                             "with --experiment)")
    parser.add_argument("--noise", type=float, default=0.0, metavar="M",
                        help="add noise of level m (eq. (19), 0.05 is 5%%) to the data; the "
                             "noise the data already has goes in the problem JSON")
    parser.add_argument("--seed", type=int, default=0, metavar="S")
    parser.add_argument("--max-generations", type=int, default=None, metavar="N")
    parser.add_argument("--refine", action=argparse.BooleanOptionalAction, default=None,
                        help="refine the crack by least squares and give its uncertainty "
                             "(default: on for ga-trefftz, off for the paper's strategies)")
    parser.add_argument("--posterior", action="store_true",
                        help="also sample the posterior of the crack (nested sampling with the "
                             "Trefftz model): its modes, whether the data determine the crack")
    parser.add_argument("--posterior-budget", type=int, default=MAX_EVALUATIONS, metavar="N",
                        help=f"most evaluations of the nested sampler (default {MAX_EVALUATIONS})")
    parser.add_argument("--assumed-noise", type=float, default=ASSUMED_NOISE, metavar="M",
                        help="the sensor noise level the adequacy check assumes where the data's "
                             f"is unknown (default {ASSUMED_NOISE:g})")
    parser.add_argument("--model-error", type=float, default=MODEL_ERROR, metavar="E",
                        help="the least relative error of the Trefftz model, added to the noise "
                             "in the adequacy check and the posterior (default "
                             f"{MODEL_ERROR:g}; the model's own estimate where larger)")
    parser.add_argument("--max-sensors", type=int, default=MAX_SENSORS, metavar="N",
                        help="data with more sensors (a full-field map) are thinned to at most N, "
                             f"spread over the map (default {MAX_SENSORS}; "
                             "holocrack.fullfield.thin)")
    parser.add_argument("--score-only", action="store_true",
                        help="the problem JSON's target only scores the answer (its error E is "
                             "printed): the search stops as on data without a target")
    parser.add_argument("--count", action="store_true",
                        help="how many cracks and of which kind: none, one internal, one edge or "
                             "two (each internal or edge), decided by their evidence at the noise "
                             "level in use "
                             "(holocrack.cli_count)")
    parser.add_argument("--max-cracks", type=int, default=None, metavar="N",
                        help=f"with --count: the most cracks a hypothesis holds, 0, 1 or "
                             f"{MAX_CRACKS} (default {MAX_CRACKS})")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    parser.add_argument("--plot", metavar="FILE.png",
                        help="draw the detected crack (with --posterior also the samples, and a "
                             "corner plot in FILE_corner.png)")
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
    if problem.sensors.n > args.max_sensors:
        kept = thin(problem.sensors, args.max_sensors)
        print(f"holocrack detect: note: {args.data} has {problem.sensors.n} sensors; the detection "
              f"uses {kept.n} of them, spread over the map (--max-sensors {args.max_sensors})",
              file=sys.stderr)  # fmt: skip
        problem = replace(problem, sensors=kept)
    level = read_noise_level(args.problem)
    try:
        check_count(problem.sensors.strains, args.data)
        check_scale(problem, problem.sensors.strains, args.data)
    except ValueError as e:
        raise _Refused(str(e)) from None
    return problem, target, level


def _checked(args: argparse.Namespace) -> tuple[Problem, Crack | None, float | None, Strategy,
                                                GAParameters]:
    """The options checked before the search: the case, the strategy, the GA parameters."""
    check_seed(args.seed, "--seed")
    check_noise(args.noise, "--noise")
    check_level(args.assumed_noise, "--assumed-noise")
    check_model_error(args.model_error, "--model-error")
    check_integer("--posterior-budget", args.posterior_budget, 1)
    if args.max_sensors < 4:
        raise _Refused(f"--max-sensors must be at least 4 (a crack has 4 unknowns), got "
                       f"{args.max_sensors}")
    if args.max_generations is not None and args.max_generations < 0:
        raise _Refused(f"--max-generations must be at least 0, got {args.max_generations}")
    if args.plot is not None:
        check_output(args.plot, "--plot", plot_types())
    if args.records is not None:
        check_output(args.records, "--records")
    problem, target, level = _case(args)
    s = resolve(args.strategy or ("ga-hnn" if args.experiment is not None else "ga-trefftz"))
    overrides = {} if args.max_generations is None else {"max_generations": args.max_generations}
    return problem, target, level, s, s.parameters(**overrides)


def _searched(problem: Problem, level: float | None, args: argparse.Namespace
              ) -> tuple[np.ndarray, float | None, str]:
    """The data the search sees, their noise level and where it comes from: the problem
    JSON's level (``given``), else ``--noise`` (``added``), else unknown. detect adds
    ``--noise`` from the seed's measurement stream, the third of its three; the same draw here
    gives the assessment the search's data (a test holds the two equal)."""
    measured = problem.sensors.strains
    if args.noise:
        rng = np.random.default_rng(np.random.SeedSequence(args.seed).spawn(3)[2])
        measured = add_noise(measured, args.noise, rng)
    if level:
        return measured, level, "given"
    return measured, (args.noise or None), ("added" if args.noise else "unknown")


def run_detect(args: argparse.Namespace) -> int:
    """Run ``detect`` as the command line asks and assess its answer; result on stdout,
    progress on stderr."""
    try:
        problem, target, level, s, par = _checked(args)
        measured, noise, source = _searched(problem, level, args)
        scoring = None  # a target for scoring only: the search runs as without one
        if args.score_only:
            if target is None or args.problem is None:
                raise ValueError("--score-only needs a problem JSON (--data, --problem) with a target")
            scoring, target = target, None
        if args.max_cracks is not None and not args.count:
            raise ValueError("--max-cracks goes with --count (the hypotheses' most cracks)")
        if args.count:
            bad = [f"--{o.replace('_', '-')}" for o, default in NOT_WITH_COUNT.items()
                   if getattr(args, o) != default]
            if bad:
                raise ValueError(f"--count does not go with {', '.join(bad)}")
            return run_count(args, problem, measured, noise, source)
    except ValueError as e:
        return _fail(str(e))
    if s.model == "hnn":
        import torch  # the HNN's, on one thread (the paper's timings); no other model needs it

        torch.set_num_threads(1)
    bar, update = _progress(par.max_generations)
    try:
        stops = _stops(target, level, noise)
        run = detect(None, problem, s, args.seed, target=target, noise=args.noise,
                     parameters=par, stops=stops, refine=args.refine, callback=update)
        report = assess(run, problem, measured, noise, noise_source=source,
                        assumed=args.assumed_noise, sample=args.posterior,
                        budget=args.posterior_budget, seed=args.seed,
                        model_error=args.model_error)
    except (ValueError, RuntimeError) as e:
        return _fail(str(e))
    finally:
        bar.close()
    print_outcome(run, report, args.json, scoring,
                  read_units(args.problem) if args.problem else None)
    return _write_outputs(args, run, report, problem, target or scoring)


def _stops(target: Crack | None, level: float | None, noise: float | None) -> StopRules | None:
    """The search's stops: target-free with the noise in use; with a target the paper's
    (``None``: detect's default), and the problem JSON's ``level`` beside the radius when given
    (the module notes)."""
    if target is None:
        return StopRules(noise=noise)
    return replace(PAPER_STOPS, noise=level) if level else None


def _fail(msg: str) -> int:
    print(f"holocrack detect: error: {msg}", file=sys.stderr)
    return 2


def _write_outputs(args: argparse.Namespace, run: Run, report: Assessment, problem: Problem,
                   target: Crack | None) -> int:
    """``--records`` and ``--plot``, after the result is printed: a write that fails exits 1
    and says that the result above is complete."""
    rc = 0
    for option, path, write in (
        ("--records", args.records, lambda: run.save(args.records)),
        ("--plot", args.plot, lambda: _plots(args.plot, run, report, problem, target)),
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


def _plots(path: str, run: Run, report: Assessment, problem: Problem, target: Crack | None) -> None:
    """The detection plot, and with a posterior its samples and corner plot."""
    if report.posterior is None:
        plot_detection(path, run, problem, target)
        return
    p = Path(path)
    plot_posterior(p, p.with_name(f"{p.stem}_corner{p.suffix}"), run, report.posterior, problem,
                   target)
