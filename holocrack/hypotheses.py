"""Which hypothesis the data favour: no crack, one internal crack, one edge crack, two cracks
(issue 23, the decision of part 3).

Each hypothesis ``H`` carries the log evidence ``log Z_H = log p(data | H)`` of the data under
it, up to a constant that all hypotheses of the same data share, from one of
:data:`METHODS`:

* ``"evidence"``: nested sampling (:mod:`holocrack.posterior`, its ``log_evidence`` and error);
* ``"laplace"`` (:func:`laplace_log_evidence`): Laplace's approximation at the best fit
  under a uniform prior over the searched box of volume ``V`` (``m`` equal modes in it: an
  internal crack's two tip orders, two cracks of one kind in either order)::

      log Z ~ -chi2/2 - max(k/2 log N, log V - log m - k/2 log 2 pi + 1/2 log det F)

  with ``F = J^T J`` the Fisher information of the weighted residuals at the fit (``k``
  unknowns, ``N`` data). The second term is Occam's factor of a narrow Gaussian posterior in
  the box: the searched volume over the fit's, which charges a crack placed anywhere in the
  plate for the search (the look-elsewhere effect). Where the data hardly fix a fit (a
  crack the data do not see, ``F`` near singular), the posterior is no narrow Gaussian in
  the box and that term would reward the fit: it is floored at Schwarz's ``k/2 log N``.
  So is each crack's share of it (:func:`laplace_log_evidence`'s ``blocks``): by the chain
  rule ``log det F`` is the sum over the cracks of ``log det`` of each one's Schur
  complement given the cracks before it; each crack's Occam term, from its widths and that
  complement, is floored at its own ``k_j/2 log N``, in the order of the cracks that
  charges the most. Without it a second crack the data hardly see, beside one they fix
  sharply, earns a negative Occam term (its Gaussian wider than the box), and the pair
  outweighs the one crack that explains the data as well (measured on experiment I's
  noise-free data at an assumed 1 % noise: a crack 0.15 L long, 0.045 L beside the true
  one, ``log det`` of its complement 2.3; the pair's log evidence -22.05 against the one
  crack's -24.08, a probability of 0.88 for two cracks);
* ``"bic"`` (:func:`bic_log_evidence`): Schwarz's approximation ``-chi2/2 - k/2 log N``
  alone, which charges each unknown the same wherever it was searched.

Evidences of different methods are refused together.

:func:`decide`: the posterior probability of each hypothesis, ``p_H = pi_H Z_H / sum pi Z``
(``pi`` uniform by default), and the decision. The most probable hypothesis is *decided*
when it holds at least :data:`DECISIVE` (95 %) of the probability even with every log
evidence moved by its error against it (the best down, the others up); otherwise the data do
not decide, and the message says between which. Fewer cracks need no tie-break: Occam's
factor is in the evidence itself.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DECISIVE", "KINDS", "MAX_BLOCKS", "METHODS", "Decision", "Hypothesis", "bic_log_evidence",
           "decide", "laplace_log_evidence"]

#: Probability at which the most probable hypothesis is decided.
DECISIVE = 0.95
#: Crack kinds and their parameters (an internal crack's two tips; an edge crack's mouth
#: along its edge and its tip).
KINDS = {"internal": 4, "edge": 3}
#: The most blocks (cracks) :func:`laplace_log_evidence` orders every way (their orders grow
#: as the factorial).
MAX_BLOCKS = 4
#: Where a log evidence comes from.
METHODS = ("evidence", "laplace", "bic")


@dataclass(frozen=True)
class Hypothesis:
    """A hypothesis on the data: the ``kinds`` of its cracks (empty: no crack), its
    ``log_evidence`` with its ``error`` (nats) and the ``method`` that gave it."""

    kinds: tuple[str, ...]
    log_evidence: float
    error: float = 0.0
    method: str = "evidence"

    def __post_init__(self) -> None:
        bad = [k for k in self.kinds if k not in KINDS]
        if bad:
            raise ValueError(f"Hypothesis.kinds must be among {tuple(KINDS)}, got {bad}")
        if not math.isfinite(self.log_evidence):
            raise ValueError(f"Hypothesis.log_evidence must be finite, got {self.log_evidence!r}")
        if not (math.isfinite(self.error) and self.error >= 0):
            raise ValueError(f"Hypothesis.error must be a finite non-negative number, got {self.error!r}")
        if self.method not in METHODS:
            raise ValueError(f"Hypothesis.method must be one of {METHODS}, got {self.method!r}")

    @property
    def name(self) -> str:
        """``"no crack"``, ``"one internal crack"``, ``"two cracks (edge, internal)"``..."""
        n = len(self.kinds)
        if n == 0:
            return "no crack"
        if n == 1:
            return f"one {self.kinds[0]} crack"
        words = {2: "two", 3: "three", 4: "four"}
        return f"{words.get(n, str(n))} cracks ({', '.join(sorted(self.kinds))})"

    @property
    def parameters(self) -> int:
        """Its unknowns: :data:`KINDS` summed over its cracks."""
        return sum(KINDS[k] for k in self.kinds)


def bic_log_evidence(chi2: float, n_data: int, n_parameters: int) -> float:
    """Schwarz's approximation of a log evidence (module notes): ``-chi2/2 - k/2 log N``."""
    if not (math.isfinite(chi2) and chi2 >= 0):
        raise ValueError(f"chi2 must be a finite non-negative number, got {chi2!r}")
    if isinstance(n_data, bool) or not isinstance(n_data, int) or n_data < 1:
        raise ValueError(f"n_data must be a positive integer, got {n_data!r}")
    if isinstance(n_parameters, bool) or not isinstance(n_parameters, int) or n_parameters < 0:
        raise ValueError(f"n_parameters must be a non-negative integer, got {n_parameters!r}")
    return -0.5 * chi2 - 0.5 * n_parameters * math.log(n_data)


def laplace_log_evidence(chi2: float, fisher: np.ndarray, widths: Sequence[float], modes: int,
                         n_data: int, blocks: Sequence[int] | None = None) -> float:  # fmt: skip
    """Laplace's approximation of a log evidence, floored at Schwarz's penalty (module notes):
    ``chi2`` at the fit, ``fisher`` (k, k) ``J^T J`` of its weighted residuals, ``widths``
    (k,) of the searched box in the same unknowns, ``modes`` its equal modes in the box,
    ``blocks`` the unknowns of each crack in turn (default: one block of all ``k``), each
    crack's share floored at its own Schwarz penalty."""
    F = np.asarray(fisher, dtype=float)
    w = np.asarray(widths, dtype=float)
    k = w.size
    if F.shape != (k, k) or not np.all(np.isfinite(F)):
        raise ValueError(f"fisher must be a finite ({k}, {k}) matrix (a row per width), got shape {F.shape}")
    if not np.all(np.isfinite(w) & (w > 0)):
        raise ValueError(f"widths must be positive and finite, got {w.tolist()}")
    if isinstance(modes, bool) or not isinstance(modes, int) or modes < 1:
        raise ValueError(f"modes must be a positive integer, got {modes!r}")
    sizes = [k] if blocks is None else [int(b) for b in blocks]
    if sum(sizes) != k or min(sizes) < 1 or len(sizes) > MAX_BLOCKS:
        raise ValueError(f"blocks must be at most {MAX_BLOCKS} positive sizes summing to the {k} unknowns, "
                         f"got {blocks!r}")
    ends = np.cumsum([0, *sizes])
    index = [list(range(a, b)) for a, b in zip(ends[:-1], ends[1:], strict=True)]
    occam = max(_occam(F, w, [index[i] for i in order], n_data)
                for order in itertools.permutations(range(len(index))))  # fmt: skip
    return bic_log_evidence(chi2, n_data, 0) - max(-bic_log_evidence(0.0, n_data, k), occam - math.log(modes))


def _logdet(F: np.ndarray, i: list[int]) -> float:
    """``log det`` of ``F``'s principal submatrix on ``i`` (``-inf`` where not positive)."""
    sign, logdet = np.linalg.slogdet(F[np.ix_(i, i)])
    return float(logdet) if sign > 0 else -math.inf


def _occam(F: np.ndarray, w: np.ndarray, blocks: list[list[int]], n_data: int) -> float:
    """The Occam terms of ``blocks`` of unknowns in turn (module notes), each from its widths
    and its Schur complement given the blocks before it, floored at its own Schwarz penalty,
    summed (the modes left out)."""
    total, before, given = 0.0, [], 0.0
    for b in blocks:
        both = _logdet(F, before + b)
        share = both - given if math.isfinite(given) and math.isfinite(both) else -math.inf
        term = float(np.sum(np.log(w[b]))) - 0.5 * len(b) * math.log(2.0 * math.pi) + 0.5 * share
        total += max(-bic_log_evidence(0.0, n_data, len(b)), term)
        before, given = before + b, both
    return total


@dataclass(frozen=True)
class Decision:
    """The hypotheses with their posterior ``probabilities`` (same order), the most probable
    (``best``), its probability in the least favourable case within the errors
    (``worst_case``), whether it is ``decided`` and the ``message`` for a user."""

    hypotheses: tuple[Hypothesis, ...]
    probabilities: tuple[float, ...]
    best: Hypothesis
    worst_case: float
    decided: bool
    message: str


def _softmax(x: np.ndarray) -> np.ndarray:
    e = np.exp(x - np.max(x))
    return e / np.sum(e)


def decide(hypotheses: Sequence[Hypothesis], prior: Mapping[str, float] | None = None,
           decisive: float = DECISIVE) -> Decision:  # fmt: skip
    """The posterior probability of each hypothesis and the decision (module notes).
    ``prior``: hypothesis name -> prior probability (normalised here; default uniform)."""
    hyps = tuple(hypotheses)
    if not hyps:
        raise ValueError("decide needs at least one hypothesis")
    names = [h.name for h in hyps]
    if len(set(names)) != len(names):
        raise ValueError(f"decide got a hypothesis twice: {names}")
    if len({h.method for h in hyps}) > 1:
        raise ValueError("decide cannot compare log evidences of different methods "
                         f"({sorted({h.method for h in hyps})}): give every hypothesis one")
    if not 0.5 < decisive < 1:
        raise ValueError(f"decisive must be in (0.5, 1), got {decisive!r}")
    pi = np.ones(len(hyps)) if prior is None else np.array([float(prior.get(n, math.nan))
                                                            for n in names])  # fmt: skip
    if not np.all(np.isfinite(pi) & (pi > 0)):
        raise ValueError(f"prior must give every hypothesis {names} a positive probability")
    logz = np.array([h.log_evidence for h in hyps]) + np.log(pi / pi.sum())
    p = _softmax(logz)
    i = int(np.argmax(p))
    err = np.array([h.error for h in hyps])
    shifted = logz + err
    shifted[i] = logz[i] - err[i]
    worst = float(_softmax(shifted)[i])
    ok = worst >= decisive
    order = np.argsort(-p)
    listed = ", ".join(f"{names[j]} {p[j]:.2f}" for j in order)
    message = (f"The data decide: {names[i]} (probability {p[i]:.3f}; {listed})" if ok else
               f"The data do not decide the number and kind of cracks: {listed}")
    return Decision(hyps, tuple(float(v) for v in p), hyps[i], worst, ok, message)
