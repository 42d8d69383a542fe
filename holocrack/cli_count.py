"""``python -m holocrack detect --count``: how many cracks the data hold and of which kind
(none, one internal, one edge, two cracks each internal or edge, up to ``--max-cracks``;
:func:`holocrack.several.count_cracks`),
decided by Laplace's evidence (:mod:`holocrack.evidence`) at the noise level in use: the
problem JSON's (``given``),
else ``--noise`` (``added``), else ``--assumed-noise`` (``assumed``: the data's own level
unknown, the decision is only as good as that assumption, and the output says so).

The text prints first, where it is so, that the decided cracks do not explain the data (the
chi-square test of their fit, :attr:`holocrack.several.CrackCount.adequate`), then the
decision, the noise level and where it comes from, each hypothesis with its chi-square, log
evidence, probability and CPU seconds, and the cracks of the decided hypothesis.
``--json``: ``{"decision": {"message", "decided", "best"}, "adequacy": {"adequate",
"p_value", "message"}, "noise": {"level", "source"}, "hypotheses": [{"cracks", "kinds",
"chi2", "log_evidence", "probability", "fit", "cpu_seconds"}], "cracks": [{"kind",
"endpoints"}]}``, an internal crack's endpoints ``[[x+, y+], [x-, y-]]``, an edge crack's
``[[x_mouth, y_mouth], [x_tip, y_tip]]`` (the mouth first).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from .cracks import ends, kind
from .edge import EdgeCrack
from .problem import Crack, Problem
from .several import MAX_CRACKS, CrackCount, count_cracks

__all__ = ["count_outcome", "run_count"]

#: Options of ``detect`` that the count does not take, with their defaults: one given
#: (another value) is refused, never silently ignored.
NOT_WITH_COUNT = {"strategy": None, "max_generations": None, "refine": None, "posterior": False,
                  "plot": None, "records": None, "score_only": False}


def _endpoints(c: Crack | EdgeCrack) -> list[list[float]]:
    """An internal crack's tips, an edge crack's mouth and tip."""
    a, b = ends(c)
    return [[float(a.real), float(a.imag)], [float(b.real), float(b.imag)]]


def count_outcome(r: CrackCount, noise: float, source: str) -> dict:
    """The JSON-ready outcome of a count (module notes)."""
    d = r.decision
    hyps = [{"cracks": len(h.kinds), "kinds": list(h.kinds), "name": h.name,
             "chi2": r.chi2[h.kinds], "log_evidence": h.log_evidence, "probability": float(p),
             "fit": [_endpoints(c) for c in r.fits[h.kinds]],
             "cpu_seconds": r.cpu_seconds[h.kinds]}
            for h, p in zip(d.hypotheses, d.probabilities, strict=True)]  # fmt: skip
    return {"decision": {"message": d.message, "decided": d.decided, "best": d.best.name},
            "adequacy": {"adequate": r.adequate, "p_value": r.p_value,
                         "message": "" if r.adequate else _NOT_EXPLAINED.format(p=r.p_value)},
            "noise": {"level": noise, "source": source}, "hypotheses": hyps,
            "cracks": [{"kind": kind(c), "endpoints": _endpoints(c)} for c in r.cracks]}  # fmt: skip


#: What the count says first when its decided fit does not explain the data.
_NOT_EXPLAINED = ("WARNING: The decided cracks do not explain the data (chi-square test, p = {p:.2g}): "
                  "the search may have missed the best fit, the noise level may be wrong, or the "
                  "data hold what no hypothesis here models (more cracks, other loads, a faulty "
                  "sensor); do not trust these cracks")


def _print_text(out: dict) -> None:
    if not out["adequacy"]["adequate"]:
        print(out["adequacy"]["message"])
    print(f"decision      {out['decision']['message']}")
    n = out["noise"]
    why = {"given": "given by the problem JSON", "added": "added by --noise",
           "assumed": "assumed (--assumed-noise): the data's own level is not known, and the "
                      "decision holds only as far as the assumption does"}[n["source"]]  # fmt: skip
    print(f"noise         {n['level']:g} ({why})")
    for h in out["hypotheses"]:
        print(f"hypothesis    {h['name']:28s} chi2 {h['chi2']:.4g}  log evidence {h['log_evidence']:.4g}  "
              f"probability {h['probability']:.3f}  CPU {h['cpu_seconds']:.1f} s")
    for k, c in enumerate(out["cracks"], 1):
        (xp, yp), (xm, ym) = c["endpoints"]
        ends = ("z+", "z-") if c["kind"] == "internal" else ("mouth", "tip")
        print(f"crack {k}       {c['kind']}: {ends[0]} = ({xp:.4f}, {yp:.4f}), {ends[1]} = "
              f"({xm:.4f}, {ym:.4f})")


def run_count(args: argparse.Namespace, problem: Problem, measured: np.ndarray,
              noise: float | None, source: str) -> int:  # fmt: skip
    """The count on ``measured`` (n_s, 3) at ``problem.sensors`` with the noise level in use
    (``noise`` from ``source``, else ``--assumed-noise``); result on stdout."""
    if noise is None:
        noise, source = args.assumed_noise, "assumed"
    most = MAX_CRACKS if args.max_cracks is None else args.max_cracks
    r = count_cracks(problem, measured, noise, seed=args.seed, max_cracks=most)
    out = count_outcome(r, noise, source)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        _print_text(out)
    return 0
