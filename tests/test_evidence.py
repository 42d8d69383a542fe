"""The Laplace evidence of a count hypothesis at its fit (issue 23): its box, its modes and
its Fisher information."""

from __future__ import annotations

import math

import numpy as np
import pytest

from holocrack.box import widths
from holocrack.edge import EdgeCrack
from holocrack.edge_search import SPREAD
from holocrack.evidence import fisher, log_evidence, modes
from holocrack.hypotheses import bic_log_evidence
from holocrack.multi_cases import problem
from holocrack.problem import Crack
from holocrack.trefftz_cracks import CracksTrefftz

CRACK = Crack(-0.3 + 0.1j, 0.2 - 0.15j)


def test_the_box_and_its_modes():
    p = problem("grid")
    assert widths(p, ["internal"]).tolist() == pytest.approx([1.6] * 4)
    assert widths(p, ["edge", "internal"]).tolist() == pytest.approx([8.0, 1.15, 2 * SPREAD] + [1.6] * 4)
    assert [modes(k) for k in ([], ["edge"], ["internal"], ["edge", "internal"], ["internal"] * 2,
                                ["edge"] * 2)] == [1, 1, 2, 2, 8, 2]  # fmt: skip


@pytest.fixture(scope="module")
def data():
    """Strains of the several-crack model itself at the grid (so the fit is exact)."""
    p = problem("grid")
    return p, CracksTrefftz(p).evaluate([[CRACK]]).strains[0]


def test_the_fisher_matrix_follows_the_tips_order_and_is_positive(data):
    """Either tip first: the same matrix with its tips' rows and columns swapped; positive
    definite; its Gauss-Newton form against a twice larger step within 1e-4."""
    p, eps = data
    F = fisher(p, eps, 0.01, [CRACK])
    swapped = fisher(p, eps, 0.01, [Crack(CRACK.tip_minus, CRACK.tip_plus)])
    order = [2, 3, 0, 1]
    np.testing.assert_allclose(swapped, F[np.ix_(order, order)], rtol=1e-6, atol=1e-6 * np.abs(F).max())
    assert np.all(np.linalg.eigvalsh(F) > 0)
    import holocrack.evidence as ev

    step, ev.STEP = ev.STEP, 2e-5
    try:
        F2 = fisher(p, eps, 0.01, [CRACK])
    finally:
        ev.STEP = step
    assert np.abs(F2 - F).max() <= 1e-4 * np.abs(F).max()


def test_the_evidence_charges_the_searched_box(data):
    """At the exact fit (chi-square 0), the log evidence is Occam's factor of the box alone,
    larger than Schwarz's here (a crack well fixed by 108 values); an unseen edge crack far
    from every sensor is charged Schwarz's penalty; no crack is ``-chi2/2``."""
    p, eps = data
    F = fisher(p, eps, 0.01, [CRACK])
    occam = 4 * math.log(1.6) - math.log(2) - 2 * math.log(2 * math.pi) + 0.5 * np.linalg.slogdet(F)[1]
    assert log_evidence(p, eps, 0.01, [CRACK], 0.0) == pytest.approx(-occam, rel=1e-12)
    assert -occam < bic_log_evidence(0.0, eps.size, 4)
    shallow = EdgeCrack(-1.0 - 0.6j, -0.95 - 0.6j)  # 0.05 L deep, at 50 % noise: hardly seen
    assert log_evidence(p, eps, 0.5, [shallow], 3.0) == bic_log_evidence(3.0, eps.size, 3)
    assert log_evidence(p, eps, 0.01, (), 42.0) == -21.0
