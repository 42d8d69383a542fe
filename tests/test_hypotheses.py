"""The decision between crack hypotheses on constructed evidences (issue 23)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from holocrack.hypotheses import DECISIVE, Hypothesis, bic_log_evidence, decide

NONE, ONE, EDGE = (), ("internal",), ("edge",)
TWO = ("internal", "edge")


def test_probabilities_are_the_normalised_evidences():
    """p_H = Z_H / sum Z, in closed form, and a prior multiplies in."""
    hyps = [Hypothesis(NONE, -10.0), Hypothesis(ONE, -2.0), Hypothesis(EDGE, -3.0)]
    d = decide(hyps)
    z = np.exp([-10.0, -2.0, -3.0])
    np.testing.assert_allclose(d.probabilities, z / z.sum(), rtol=1e-14)
    assert d.best.kinds == ONE and d.probabilities[1] == pytest.approx(1 / (1 + math.e**-1 + math.e**-8))
    d2 = decide(hyps, prior={"no crack": 0.5, "one internal crack": 0.25, "one edge crack": 0.25})
    w = z * np.array([2.0, 1.0, 1.0])
    np.testing.assert_allclose(d2.probabilities, w / w.sum(), rtol=1e-14)


def test_a_clear_winner_is_decided_and_a_close_one_is_not():
    clear = decide([Hypothesis(ONE, -2.0, 0.1), Hypothesis(TWO, -8.0, 0.1)])
    assert clear.decided and clear.best.kinds == ONE and clear.message.startswith("The data decide")
    # ln B = 3 is p = 0.953 without errors, but an error of 0.5 nats each can reverse 1 nat
    close = decide([Hypothesis(ONE, -2.0, 0.5), Hypothesis(TWO, -5.0, 0.5)])
    assert close.probabilities[0] == pytest.approx(1 / (1 + math.exp(-3)))
    assert close.probabilities[0] > DECISIVE and not close.decided
    assert close.worst_case == pytest.approx(1 / (1 + math.exp(-2)))
    assert close.message.startswith("The data do not decide") and "one internal crack" in close.message


def test_bic_charges_every_parameter_log_n_over_two():
    """Two cracks (7 parameters) beat one (4) only when chi2 falls by more than 3 ln N."""
    n = 108  # a 6 x 6 grid, three components
    one = bic_log_evidence(120.0, n, 4)
    assert one == pytest.approx(-60.0 - 2.0 * math.log(n))
    for drop, wins in ((3 * math.log(n) - 1, False), (3 * math.log(n) + 1, True)):
        two = bic_log_evidence(120.0 - drop, n, Hypothesis(TWO, 0.0).parameters)
        d = decide([Hypothesis(ONE, one, method="bic"), Hypothesis(TWO, two, method="bic")])
        assert (d.best.kinds == TWO) is wins


def test_names_and_parameters():
    assert Hypothesis(NONE, 0.0).name == "no crack" and Hypothesis(NONE, 0.0).parameters == 0
    assert Hypothesis(EDGE, 0.0).name == "one edge crack" and Hypothesis(EDGE, 0.0).parameters == 3
    assert Hypothesis(TWO, 0.0).name == "two cracks (edge, internal)"
    assert Hypothesis(TWO, 0.0).parameters == 7


@pytest.mark.parametrize("make, match", [
    (lambda: Hypothesis(("corner",), 0.0), "kinds must be among"),
    (lambda: Hypothesis(ONE, math.nan), "log_evidence must be finite"),
    (lambda: Hypothesis(ONE, 0.0, -1.0), "error must be"),
    (lambda: Hypothesis(ONE, 0.0, method="aic"), "method must be one of"),
    (lambda: decide([]), "at least one hypothesis"),
    (lambda: decide([Hypothesis(ONE, 0.0), Hypothesis(ONE, 1.0)]), "hypothesis twice"),
    (lambda: decide([Hypothesis(ONE, 0.0), Hypothesis(EDGE, 0.0, method="bic")]),
     "different methods"),
    (lambda: decide([Hypothesis(ONE, 0.0)], prior={"one edge crack": 1.0}), "prior must give"),
    (lambda: bic_log_evidence(-1.0, 10, 4), "chi2 must be"),
    (lambda: bic_log_evidence(1.0, 0, 4), "n_data must be"),
])  # fmt: skip
def test_bad_input_is_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_laplace_is_the_exact_evidence_of_a_linear_gaussian_fit_in_a_box():
    """Residuals ``A p - b`` in two unknowns, uniform in a box far wider than the posterior:
    the evidence ``int exp(-|A p - b|^2 / 2) dp / V`` by quadrature equals Laplace's form to
    quadrature accuracy; two equal modes add ``log 2``."""
    from holocrack.hypotheses import laplace_log_evidence

    A = np.array([[30.0, 5.0], [2.0, 20.0], [10.0, -8.0]])
    b = np.array([1.0, -2.0, 0.5])
    p0, *_ = np.linalg.lstsq(A, b, rcond=None)
    chi2 = float(np.sum((A @ p0 - b) ** 2))
    x = np.linspace(-1.0, 1.0, 2001)
    X, Y = np.meshgrid(x, x)
    r = A[:, 0, None, None] * X + A[:, 1, None, None] * Y - b[:, None, None]
    h = x[1] - x[0]
    z = np.sum(np.exp(-0.5 * np.sum(r**2, axis=0))) * h * h / 4.0  # the box [-1, 1]^2: V = 4
    got = laplace_log_evidence(chi2, A.T @ A, [2.0, 2.0], 1, 3)
    assert got == pytest.approx(math.log(z), abs=1e-6)
    assert laplace_log_evidence(chi2, A.T @ A, [2.0, 2.0], 2, 3) == pytest.approx(got + math.log(2))
    # Occam's factor here exceeds Schwarz's k/2 log N = log 3
    assert got < bic_log_evidence(chi2, 3, 2)


def test_laplace_is_floored_at_schwarz_where_the_data_hardly_fix_the_fit():
    """A near-singular or singular Fisher matrix (a crack the data do not see) would reward
    the fit; the penalty is Schwarz's then, exactly."""
    from holocrack.hypotheses import laplace_log_evidence

    for F in (np.diag([1e-12, 1e-12]), np.zeros((2, 2))):
        assert laplace_log_evidence(7.0, F, [1.6, 1.6], 2, 108) == bic_log_evidence(7.0, 108, 2)
    with pytest.raises(ValueError, match=r"fisher must be a finite \(2, 2\) matrix"):
        laplace_log_evidence(7.0, np.eye(3), [1.0, 1.0], 1, 108)
    with pytest.raises(ValueError, match="widths must be positive"):
        laplace_log_evidence(7.0, np.eye(2), [1.0, 0.0], 1, 108)
    with pytest.raises(ValueError, match="modes must be a positive integer"):
        laplace_log_evidence(7.0, np.eye(2), [1.0, 1.0], 0, 108)


def test_each_crack_is_charged_at_least_schwarz_where_the_data_hardly_see_it():
    """Two cracks, the first fixed sharply, the second hardly seen: the second's Occam term
    alone would be negative (its Gaussian wider than its box); each crack is charged its own
    Schwarz penalty at least, in closed form, whichever crack comes first. Where the data fix
    both, the blocks change nothing (the chain rule of ``log det``)."""
    from holocrack.hypotheses import laplace_log_evidence

    F, w, n = np.diag([1e6, 1e6, 1e-12, 1e-12]), [2.0] * 4, 108
    first = 2 * math.log(2.0) - math.log(2.0 * math.pi) + 0.5 * math.log(1e12)
    want = -3.5 - first - math.log(n)  # chi2 7: -7/2, then the first's term and the second's floor
    assert laplace_log_evidence(7.0, F, w, 1, n, [2, 2]) == pytest.approx(want, abs=1e-12)
    swapped = F[np.ix_([2, 3, 0, 1], [2, 3, 0, 1])]
    assert laplace_log_evidence(7.0, swapped, w, 1, n, [2, 2]) == pytest.approx(want, abs=1e-12)
    assert laplace_log_evidence(7.0, F, w, 1, n) == bic_log_evidence(7.0, n, 4)  # one block: floored whole
    rng = np.random.default_rng(3)
    A = rng.normal(size=(12, 5)) * [300.0, 200.0, 100.0, 400.0, 250.0]
    one = laplace_log_evidence(2.0, A.T @ A, [1.0] * 5, 2, n)
    assert laplace_log_evidence(2.0, A.T @ A, [1.0] * 5, 2, n, [3, 2]) == pytest.approx(one, abs=1e-9)
    with pytest.raises(ValueError, match="blocks must be at most 4 positive sizes summing to the 5"):
        laplace_log_evidence(2.0, A.T @ A, [1.0] * 5, 2, n, [3, 1])
