"""The output of ``python -m holocrack detect``: what must be said first (the model does not
explain the data; the data do not determine the crack), then the search, the refined crack,
the noise level in use and where it comes from, the adequacy of the fit and, when sampled,
the posterior's modes; or all of it as one JSON object (``--json``)."""

from __future__ import annotations

import json
import math

import numpy as np

from .assessment import Assessment
from .io import json_ready
from .nested import fold
from .objective import detection_error
from .posterior import TIP_SWAP, Posterior
from .problem import Crack
from .problem_io import Units
from .run import GENES, Run

__all__ = ["print_outcome"]

#: How the text names where the noise level comes from.
_SOURCES = {"given": "given with the data (problem JSON)", "added": "added by --noise",
            "unknown": "unknown"}


def _pm(value: float, std: float, ok: bool) -> str:
    return f"{value:.4f} +- {std:.2g}" if ok else f"{value:.4f}"


def _print_refined(ref: dict) -> None:
    """The refined crack with its standard deviations (or why there are none)."""
    u = ref["uncertainty"]
    ok, sd, dv = u["identifiable"], u["std"], u["derived_std"]
    genes = [ref[g] for g in GENES]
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


def _noise_line(report: Assessment) -> str:
    if report.noise is None:
        return (f"noise         level unknown; the adequacy check assumes m = "
                f"{report.adequacy.noise:.3g}")
    return f"noise         level m = {report.noise:.3g}, {_SOURCES[report.noise_source]}"


def _print_without(w: dict) -> None:
    c = Crack.from_array([w[g] for g in GENES])
    print(f"without       sensors {', '.join(map(str, w['sensors_left_out']))}: z+ = "
          f"({c.tip_plus.real:.4f}, {c.tip_plus.imag:.4f}), z- = ({c.tip_minus.real:.4f}, "
          f"{c.tip_minus.imag:.4f}), F = {w['fitness']:.3e}; "
          f"{'explains' if w['adequacy']['adequate'] else 'does not explain'} the other sensors "
          f"(p = {w['adequacy']['p_value']:.2g})")


def _in_order_of(d: dict, crack: Crack) -> dict:
    """A mode's record in the tip order of ``crack`` (the same crack either way)."""
    g = np.array([d[k] for k in GENES])
    folded = fold(g, TIP_SWAP, crack.as_array())[0]
    if np.array_equal(folded, g):
        return d
    sd = d["std"]
    angle = math.remainder(d["angle"] + math.pi, 2 * math.pi)
    return {**d, **dict(zip(GENES, folded.tolist(), strict=True)),
            "std": [sd[2], sd[3], sd[0], sd[1]], "angle": angle}


def _print_posterior(p: Posterior, crack: Crack) -> None:
    for k, m in enumerate(p.modes, start=1):
        d = _in_order_of(m.to_dict(), crack)
        sd = d["std"]
        print(f"posterior     mode {k}, probability {d['probability']:.3f}: "
              f"z+ = ({d['x_plus']:.4f} +- {sd[0]:.2g}, {d['y_plus']:.4f} +- {sd[1]:.2g}), "
              f"z- = ({d['x_minus']:.4f} +- {sd[2]:.2g}, {d['y_minus']:.4f} +- {sd[3]:.2g})")
        print(f"              length {d['length']:.4f} +- {d['length_std']:.2g}, angle "
              f"{math.degrees(d['angle']):.2f} +- {math.degrees(d['angle_std']):.2g} deg, "
              f"centre ({d['centre'][0]:.4f}, {d['centre'][1]:.4f}) "
              f"+- ({d['centre_std'][0]:.2g}, {d['centre_std'][1]:.2g})")
    print(f"              {'identifiable' if p.identifiable else 'NOT identifiable'}; log "
          f"evidence {p.log_evidence:.2f} +- {p.log_evidence_error:.2f}, {p.evaluations} "
          f"evaluations, {p.cpu_seconds:.1f} CPU s")
    for w in p.warnings:
        print(f"              note: {w}")


def _print_candidates(run: Run) -> None:
    rows = run.outcome.get("candidates") or []
    if len(rows) > 1:
        print(f"candidates    the search's starts ended at {len(rows)} distinct cracks:")
        for r in rows:
            print(f"              z+ = ({r['x_plus']:.4f}, {r['y_plus']:.4f}), z- = "
                  f"({r['x_minus']:.4f}, {r['y_minus']:.4f}), F = {r['fitness']:.3e}")


def _as_json(run: Run, report: Assessment) -> dict:
    """The outcome without its parameters, with the assessment's fields at the top level."""
    return {**{k: v for k, v in run.outcome.items() if k != "parameters"},
            **{k: v for k, v in report.to_dict().items() if k != "crack"},
            "warnings": report.warnings()}


def score(run: Run, target: Crack) -> dict:
    """The error E (eq. (20)) of the search's crack and of the refined one against a target
    given for scoring only (it did not set the stop): ``"score"`` of the JSON."""
    ref = run.outcome.get("refined")
    return {"tip_plus": [target.tip_plus.real, target.tip_plus.imag],
            "tip_minus": [target.tip_minus.real, target.tip_minus.imag], "stop": False,
            "detection_error": detection_error(run.best, target),
            "refined_detection_error": None if ref is None else
            detection_error(Crack.from_array([ref[g] for g in GENES]), target)}


def print_outcome(run: Run, report: Assessment, as_json: bool, scoring: Crack | None = None,
                  units: Units | None = None) -> None:
    """The outcome of a detection and its assessment on stdout: JSON, or the text of
    ``detect`` with its warnings first; with ``scoring`` (a target for scoring only) its
    error E (:func:`score`); ``units``, the problem JSON's (named after the warnings)."""
    scored = None if scoring is None else score(run, scoring)
    if as_json:
        doc = _as_json(run, report) | ({} if scored is None else {"score": scored})
        if units is not None:
            doc["units"] = {"length": units.length, "stress": units.stress, "K": units.sif}
        print(json.dumps(json_ready(doc), indent=2, default=_plain))
        return
    for w in report.warnings():
        print(f"WARNING: {w}")
    if units is not None and units.length is not None:
        print(f"units         lengths in {units.length}"
              + ("" if units.stress is None else f", stresses in {units.stress}"))
    _print_search(run)
    ref = run.outcome.get("refined")
    if ref is not None:
        _print_refined(ref)
    _print_candidates(run)
    print(_noise_line(report))
    print(f"adequacy      {report.adequacy.message}")
    if report.without_outliers is not None:
        _print_without(report.without_outliers)
    if report.posterior is not None:
        _print_posterior(report.posterior, report.crack)
    _print_times(run)
    if scored is not None:
        refined = scored["refined_detection_error"]
        print(f"error E       {scored['detection_error']:.4f}"
              + ("" if refined is None else f", refined {refined:.2e}")
              + " against the target, given for scoring only (it did not set the stop)")


def _plain(value):
    """numpy scalars and arrays as JSON values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _print_search(run: Run) -> None:
    o, b = run.outcome, run.best
    print(f"strategy      {o['strategy']} (seed {o['seed']})")
    print(f"stop          {o['stop']} (converged: {o['converged']}, the stop rule was met) after "
          f"{o['generations']} generations (short range from {o['switch_generation']}), "
          f"{o['evaluations']} evaluations")
    print(f"crack         z+ = ({b.tip_plus.real:.4f}, {b.tip_plus.imag:.4f}), "
          f"z- = ({b.tip_minus.real:.4f}, {b.tip_minus.imag:.4f}) (genetic search)")
    print(f"              a = {b.a:.4f}, centre = ({b.z_c.real:.4f}, {b.z_c.imag:.4f}), "
          f"angle = {math.degrees(b.alpha):.2f} deg")
    print(f"fitness       {o['best_fitness']:.4e}")


def _print_times(run: Run) -> None:
    o, ref = run.outcome, run.outcome.get("refined")
    cpu = f"{o['cpu_seconds']:.1f}"
    if ref is not None:
        cpu += f" (search) + {ref['cpu_seconds']:.1f} (refinement)"
    print(f"CPU seconds   {cpu}")
    if o["detection_error"] is not None:
        refined = "" if ref is None else f", refined {ref['detection_error']:.2e}"
        print(f"error E       {o['detection_error']:.4f}{refined}")
