"""What a detection's answer is worth (beyond the paper, issue 22): does the model explain the
data, and where is the crack given the data?

After a genetic search (:func:`holocrack.detection.detect`) the reported crack (the refined
one where the search refined it, else its best) is assessed with the Trefftz model, the
most accurate forward model:

* the adequacy of its fit (:func:`holocrack.adequacy.fit_adequacy`): the chi-square of the
  weighted residuals against their degrees of freedom, the outlier sensors and, when there
  are any, the fit without them (the worst left out and the crack refined again by least
  squares on the other sensors, one sensor at a time while the fit is not explained);
* on request, the posterior of the crack (:func:`holocrack.posterior.posterior`), seeded
  with the distinct cracks the search's starts ended at as its candidates.

``converged`` in a run keeps its one meaning, that the stop rule was met; whether the answer
can be trusted is this module's. :meth:`Assessment.warnings` says first what a user must
know before reading a crack: that the model does not explain the data, or that the data do
not determine the crack.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .adequacy import ASSUMED_NOISE, Adequacy, fit_adequacy
from .models import make_model
from .noise import MODEL_ERROR
from .posterior import MAX_EVALUATIONS, Posterior, posterior
from .problem import Crack, Problem, Sensors
from .refine import refine
from .run import GENES, Run

__all__ = ["MAX_LEFT_OUT", "NOISE_SOURCES", "Assessment", "assess", "reported_crack"]

#: Where the noise level of an assessment comes from.
NOISE_SOURCES = ("given", "added", "unknown")


@dataclass
class Assessment:
    """The assessment of one detection (module notes).

    ``crack`` the crack assessed; ``noise`` the level ``m`` of eq. (19) used (``None``:
    unknown) and ``noise_source`` (:data:`NOISE_SOURCES`: given with the data, added by the
    caller, unknown); ``adequacy`` of its fit; ``without_outliers``: where sensors stand out,
    the crack refined on the other sensors, its misfit and adequacy; ``posterior`` when asked.
    """

    crack: Crack
    noise: float | None
    noise_source: str
    adequacy: Adequacy
    without_outliers: dict | None = None
    posterior: Posterior | None = None

    def warnings(self) -> list[str]:
        """What must be said before the crack: the model does not explain the data, the
        data do not determine the crack (empty when neither)."""
        out = [] if self.adequacy.adequate else [self.adequacy.message]
        if self.posterior is not None and not self.posterior.identifiable:
            p = self.posterior
            probs = ", ".join(f"{m.mode.probability:.2f}" for m in p.modes)
            out.append(f"The data do not determine the crack: the posterior has {len(p.modes)} "
                       f"mode(s) with probabilities {probs}" + (" and did not converge"
                                                                if not p.converged else ""))
        return out

    def to_dict(self) -> dict:
        """JSON-ready values: ``noise``, ``adequacy``, ``without_outliers``, ``posterior``."""
        return {
            "noise": {"level": self.noise, "source": self.noise_source},
            "crack": dict(zip(GENES, self.crack.as_array().tolist(), strict=True)),
            "adequacy": self.adequacy.to_dict(),
            "without_outliers": self.without_outliers,
            "posterior": None if self.posterior is None else self.posterior.to_dict(),
        }


def reported_crack(run: Run) -> Crack:
    """The crack a detection reports: the refined one where it was refined, else its best."""
    ref = run.outcome.get("refined")
    return run.best if ref is None else Crack.from_array([ref[g] for g in GENES])


def _candidates(run: Run) -> list[Crack]:
    """The distinct cracks of the search's starts (target-free runs), else its best."""
    rows = run.outcome.get("candidates") or [run.outcome]
    return [Crack.from_array([r[g] for g in GENES]) for r in rows]


#: The most sensors the fit without outliers leaves out, one at a time.
MAX_LEFT_OUT = 3


def _refit(problem: Problem, measured: np.ndarray, crack: Crack, keep: np.ndarray,
           noise: float | None, assumed: float, model_error: float) -> tuple[Crack, float, Adequacy]:
    """The crack refined on the sensors ``keep`` (least squares from ``crack``), its misfit
    and adequacy there."""
    sub = replace(problem, sensors=Sensors(problem.sensors.z[keep], measured[keep]))
    model = make_model("trefftz", sub)
    ref = refine(sub, measured[keep], crack, model, noise=noise)
    return ref.crack, ref.fitness, fit_adequacy(sub, model, ref.crack, measured[keep], noise,
                                                assumed=assumed, model_error=model_error)  # fmt: skip


def _without(problem: Problem, measured: np.ndarray, crack: Crack, fit: Adequacy,
             noise: float | None, assumed: float, model_error: float) -> dict:
    """The fit without the outlier sensors: the worst left out and the crack refined on the
    others, again while the fit is not explained and a sensor stands out (a faulty sensor
    pulls the fit, so that sound ones stand out beside it), at most :data:`MAX_LEFT_OUT`."""
    keep = np.ones(problem.sensors.n, dtype=bool)
    left: list[int] = []
    index = np.arange(problem.sensors.n)
    for _ in range(MAX_LEFT_OUT):
        if not fit.outliers or keep.sum() <= 5:
            break
        worst = int(index[keep][fit.outliers[0]["sensor"]])
        keep[worst] = False
        left.append(worst)
        crack, misfit, fit = _refit(problem, measured, crack, keep, noise, assumed, model_error)
        if fit.adequate:
            break
    return {"sensors_left_out": left, **dict(zip(GENES, crack.as_array().tolist(), strict=True)),
            "fitness": misfit, "adequacy": fit.to_dict()}


def assess(run: Run, problem: Problem, measured: np.ndarray, noise: float | None = None, *,
           noise_source: str = "given", assumed: float = ASSUMED_NOISE,
           sample: bool = False, budget: int = MAX_EVALUATIONS, seed: int = 0,
           model_error: float = MODEL_ERROR) -> Assessment:
    """Assess the detection ``run`` on the ``measured`` strains (n_s, 3) it searched.

    ``noise``: the level ``m`` of eq. (19) of the data when known, from ``noise_source``;
    ``assumed``: the plausible sensor noise the adequacy test uses when it is not (10 %);
    ``sample``: also sample the posterior, with at most ``budget`` evaluations of the
    nested sampler and ``seed``; ``model_error``: the least relative error of the Trefftz
    model that the adequacy test and the likelihood add to the noise (:mod:`holocrack.noise`).
    """
    if noise_source not in NOISE_SOURCES:
        raise ValueError(f"noise_source must be one of {NOISE_SOURCES}, got {noise_source!r}")
    measured = np.asarray(measured, dtype=float)
    noise = None if not noise else float(noise)
    crack = reported_crack(run)
    fit = fit_adequacy(problem, make_model("trefftz", problem), crack, measured, noise, assumed=assumed,
                       model_error=model_error)
    out = Assessment(crack, noise, noise_source if noise else "unknown", fit)
    if fit.outliers:
        out.without_outliers = _without(problem, measured, crack, fit, noise, assumed, model_error)
    if sample:
        out.posterior = posterior(problem, measured, noise=noise, seed=seed,
                                  max_evaluations=budget, candidates=_candidates(run),
                                  model_error=model_error)
    return out
