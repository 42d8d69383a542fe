"""The Laplace evidence of a count hypothesis at its best fit (issue 23, part 3).

:func:`log_evidence` gives :func:`holocrack.hypotheses.laplace_log_evidence` its parts:

* the unknowns, as the searches take them, and the searched box's widths in them
  (:mod:`holocrack.box`), a block per crack (each crack's Occam term floored apart); the
  box's equal modes (:func:`modes`): 2 per internal crack
  (either tip first), 2 more for two cracks of one kind;
* the Fisher information ``J^T J`` (:func:`fisher`) of the residuals weighted by the noise of
  eq. (19) (:func:`holocrack.noise.weighted_residuals`) on the several-crack Trefftz model
  at its defaults (:class:`holocrack.trefftz_cracks.CracksTrefftz`), ``J`` by central
  differences of step :data:`STEP` (the model's strains are smooth in the cracks to about
  1e-10, :data:`holocrack.several.DIFF_STEP`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .box import cracks_of, unknowns, widths
from .cracks import kind
from .edge import EdgeCrack
from .hypotheses import KINDS, bic_log_evidence, laplace_log_evidence
from .noise import weighted_residuals
from .problem import Crack, Problem
from .trefftz_cracks import CracksTrefftz

__all__ = ["STEP", "fisher", "log_evidence", "modes"]

#: Step (length units and radians) of the central differences.
STEP = 1e-5


def modes(kinds: Sequence[str]) -> int:
    """The equal modes of a hypothesis of ``kinds`` in its box (module notes)."""
    return 2 ** list(kinds).count("internal") * (2 if len(kinds) == 2 and kinds[0] == kinds[1] else 1)


def fisher(problem: Problem, measured: np.ndarray, noise: float, cracks: Sequence[Crack | EdgeCrack],
           model: CracksTrefftz | None = None) -> np.ndarray:  # fmt: skip
    """``J^T J`` (k, k) of the weighted residuals at ``cracks`` (module notes)."""
    model, L = model or CracksTrefftz(problem), problem.plate.L
    kinds = [kind(c) for c in cracks]
    p = unknowns(cracks, L)

    def residuals(x: np.ndarray) -> np.ndarray:
        fit = model.fit_at(cracks_of(kinds, x, L), model.degree)
        return weighted_residuals(fit.strains(problem.sensors.z, problem), measured, noise).ravel()

    J = np.stack([(residuals(p + STEP * e) - residuals(p - STEP * e)) / (2.0 * STEP)
                  for e in np.eye(p.size)], axis=1)  # fmt: skip
    return J.T @ J


def log_evidence(problem: Problem, measured: np.ndarray, noise: float,
                 cracks: Sequence[Crack | EdgeCrack], chi2: float) -> float:  # fmt: skip
    """The Laplace log evidence (:func:`holocrack.hypotheses.laplace_log_evidence`) of the
    hypothesis whose best fit is ``cracks`` at chi-square ``chi2``; no crack: ``-chi2/2``."""
    n = int(np.asarray(measured).size)
    if not cracks:
        return bic_log_evidence(chi2, n, 0)
    kinds = [kind(c) for c in cracks]
    return laplace_log_evidence(chi2, fisher(problem, measured, noise, cracks), widths(problem, kinds),
                                modes(kinds), n, [KINDS[k] for k in kinds])  # fmt: skip
