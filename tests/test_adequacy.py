"""Model adequacy after a detection (holocrack.adequacy): the chi-square test's size,
outlier sensors, the shared weighting, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

import holocrack as hc
from holocrack.adequacy import ALPHA, CAUSES, adequacy
from holocrack.noise import noise_scale
from holocrack.posterior import gaussian_loglike


def _reference():
    ex = hc.experiment(1)
    return ex.problem, ex.problem.sensors.strains


def test_the_chi_square_test_has_its_size_on_simulated_fits():
    """2000 data sets of a model linear in four parameters, each fitted by weighted least
    squares: a correct model is flagged at the rate alpha (dof = 3 n_s - 4)."""
    problem, E0 = _reference()
    rng = np.random.default_rng(11)
    m, n_sims = 0.01, 2000
    B = 0.1 * rng.standard_normal((4, *E0.shape)) * noise_scale(E0)  # d strains / d p_k
    p_true = np.array([0.2, -0.1, 0.3, 0.05])
    truth = E0 + np.tensordot(p_true, B, axes=1)
    pvals = []
    for _ in range(n_sims):
        measured = hc.add_noise(truth, m, rng)
        rms = noise_scale(measured)
        A = (B / rms).reshape(4, -1).T
        b = ((measured - E0) / rms).ravel()
        p_hat = np.linalg.lstsq(A, b, rcond=None)[0]
        pvals.append(adequacy(problem, E0 + np.tensordot(p_hat, B, axes=1), measured, m,
                              model_error=0.0).p_value)  # data without a model error
    pvals = np.array(pvals)
    flagged = np.mean(pvals < ALPHA)
    bound = 3 * math.sqrt(ALPHA * (1 - ALPHA) / n_sims)  # 3 binomial standard deviations
    assert abs(flagged - ALPHA) < bound
    # the whole distribution: p-values of the right dof are uniform (dof 30 would fail)
    assert stats.kstest(pvals, "uniform").pvalue > 1e-3


def test_an_offset_sensor_is_named_as_an_outlier():
    problem, E0 = _reference()
    measured = hc.add_noise(E0, 0.01, np.random.default_rng(2))
    measured[3] *= 1.3  # sensor 3, at (0.4, 0.8), reads 30 % high
    a = adequacy(problem, E0, measured, noise=0.01)
    assert not a.adequate and a.p_value < 1e-10 and a.dof == 26
    assert [o["sensor"] for o in a.outliers] == [3]
    o = a.outliers[0]
    assert (o["x"], o["y"]) == (0.4, 0.8)
    assert o["residual"] == pytest.approx(a.sensor_residuals[3]) and o["residual"] > 20
    assert a.message.startswith("The model does not explain the data")
    assert all(c in a.message for c in CAUSES)
    assert "sensor 3 at (0.4, 0.8)" in a.message
    d = json.loads(json.dumps(a.to_dict()))  # JSON-ready
    assert set(d) >= {"adequate", "p_value", "chi2", "dof", "outliers", "message"}
    assert set(d["outliers"][0]) >= {"x", "y", "residual"}


def test_a_clean_fit_is_adequate_and_names_no_sensor():
    problem, E0 = _reference()
    measured = hc.add_noise(E0, 0.02, np.random.default_rng(3))
    a = adequacy(problem, E0, measured, noise=0.02)
    assert a.adequate and a.outliers == []
    assert a.message.startswith("The model explains the data")
    # unknown noise: the assumed 10 %, said so; far below it, the message says so too
    b = adequacy(problem, E0, measured)
    assert b.noise == 0.10 and not b.noise_given and "(assumed)" in b.message
    assert "the noise is likely lower" in b.message
    assert adequacy(problem, E0, measured, assumed=0.02).chi2 == pytest.approx(a.chi2)


def test_the_statistic_is_the_likelihood_s_weighted_sum_of_squares():
    problem, E0 = _reference()
    measured = hc.add_noise(E0, 0.05, np.random.default_rng(4))
    model = E0 * 1.01
    rms = np.sqrt(np.mean(measured**2, axis=0))
    a = adequacy(problem, model, measured, noise=0.05, model_error=0.0)
    r = (model - measured) / (0.05 * rms)
    assert a.chi2 == pytest.approx(np.sum(r**2), rel=1e-12)
    # the model error e adds e^2 times the mean square of the data to every variance
    b = adequacy(problem, model, measured, noise=0.05, model_error=0.02)
    r = (model - measured) / np.sqrt((0.05 * rms) ** 2 + 0.02**2 * np.mean(measured**2))
    assert b.chi2 == pytest.approx(np.sum(r**2), rel=1e-12) and b.chi2 < a.chi2
    sq = np.sum((model - measured) ** 2, axis=0)
    n_s = measured.shape[0]
    # log L(S) - log L(0) = -chi2 / 2 for the known-noise likelihood of the posterior
    drop = gaussian_loglike(sq, rms, 0.02, n_s, 0.05) - gaussian_loglike(0 * sq, rms, 0.02, n_s, 0.05)
    assert -2 * drop[0] == pytest.approx(b.chi2, rel=1e-12)


@pytest.mark.parametrize("noise", [0.0, -0.01, 1.01, float("nan")])
def test_bad_noise_is_refused_by_name(noise):
    problem, E0 = _reference()
    with pytest.raises(ValueError, match=r"noise must be a level m in \(0, 1\]"):
        adequacy(problem, E0, E0, noise=noise)
    with pytest.raises(ValueError, match=r"assumed must be a level m in \(0, 1\]"):
        adequacy(problem, E0, E0, assumed=noise)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1])
def test_bad_alpha_is_refused_by_name(alpha):
    problem, E0 = _reference()
    with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\)"):
        adequacy(problem, E0, E0, alpha=alpha)


def test_a_component_zero_at_every_sensor_takes_the_largest_scale():
    """The uncracked plate's shear is zero at every sensor: eq. (19) draws no noise there,
    and residuals there are weighted by the largest component's scale; all components zero
    are refused by name."""
    import numpy as np

    from holocrack.noise import noise_scale
    from holocrack.objective import add_noise

    eps = np.tile([0.3, 0.4, 0.0], (4, 1))
    assert np.allclose(noise_scale(eps), [0.3, 0.4, 0.4])
    noisy = add_noise(eps, 0.05, np.random.default_rng(0))
    assert np.all(noisy[:, 2] == 0.0) and np.all(noisy[:, :2] != eps[:, :2])  # eq. (19) literally
    with pytest.raises(ValueError, match="zero at every sensor"):
        noise_scale(np.zeros((4, 3)))
