"""The posterior of the crack tips (holocrack.posterior) and its generic machinery
(holocrack.nested): closed-form toys, the fold of the tip orders, bad input, and one real
posterior on experiment I."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from scipy import integrate, special, stats

import holocrack as hc
from holocrack.nested import Mode, Samples, box, find_modes, fold, importance_sample, nested_sample
from holocrack.noise import noise_scale
from holocrack.posterior import (
    TIP_SWAP,
    admissible_fraction,
    crack_loglike,
    gaussian_loglike,
    ordered_transform,
    posterior,
)

BOX = (box(-np.ones(4), np.ones(4)), 4)  # the prior [-1, 1]^4, of volume 16


def _linear_toy():
    """y = A p + noise, sigma 0.02: posterior N((A^T A)^-1 A^T y, sigma^2 (A^T A)^-1)."""
    rng = np.random.default_rng(7)
    A = rng.standard_normal((12, 4))
    sigma, p_true = 0.02, np.array([0.3, -0.2, 0.1, 0.4])
    y = A @ p_true + sigma * rng.standard_normal(12)
    cov = sigma**2 * np.linalg.inv(A.T @ A)
    mean = cov @ A.T @ y / sigma**2

    def loglike(p):
        return -0.5 * np.sum((p @ A.T - y) ** 2, axis=1) / sigma**2

    resid = y - A @ mean
    logz = (-0.5 * resid @ resid / sigma**2 + 0.5 * np.linalg.slogdet(2 * np.pi * cov)[1]
            - 4 * math.log(2.0))  # the box [-1, 1]^4 has volume 16
    return loglike, mean, cov, logz


def _moments(s: Samples):
    w = s.weights
    mean = w @ s.points
    d = s.points - mean
    return mean, (w[:, None] * d).T @ d


def test_linear_gaussian_toy_posterior_is_its_closed_form():
    loglike, mean, cov, logz = _linear_toy()
    s = nested_sample(loglike, *BOX, seed=1)
    assert s.converged
    got_mean, got_cov = _moments(s)
    sd = np.sqrt(np.diag(cov))
    assert s.ess > 200
    # sampling error of a mean is sd / sqrt(ess); of a variance about var sqrt(2 / ess)
    assert np.all(np.abs(got_mean - mean) < 4 * sd / math.sqrt(s.ess))
    assert np.all(np.abs(np.sqrt(np.diag(got_cov)) / sd - 1) < 4 / math.sqrt(2 * s.ess))
    corr = got_cov / np.outer(np.sqrt(np.diag(got_cov)), np.sqrt(np.diag(got_cov)))
    np.testing.assert_allclose(corr, cov / np.outer(sd, sd), atol=0.15)
    assert abs(s.log_evidence - logz) < 3 * s.log_evidence_error + 0.1


def test_nested_sampling_is_reproducible_from_its_seed_and_counts_its_evaluations():
    loglike, *_ = _linear_toy()
    calls = []

    def counted(p):
        calls.append(len(p))
        return loglike(p)

    a = nested_sample(counted, *BOX, seed=3, nlive=40)
    b = nested_sample(loglike, *BOX, seed=3, nlive=40)
    np.testing.assert_array_equal(a.points, b.points)
    assert a.evaluations == sum(calls) == b.evaluations
    assert max(calls) > 1  # proposals go to the likelihood as populations


def test_two_separated_modes_are_both_found_with_their_probabilities():
    centres, s2 = np.array([[0.5, 0.5, -0.3, 0.0], [-0.5, -0.4, 0.4, 0.2]]), 0.03**2

    def loglike(p):
        d2 = np.stack([np.sum((p - c) ** 2, axis=1) for c in centres])
        return special_logsumexp(np.log([[0.7], [0.3]]) - 0.5 * d2 / s2)

    s = nested_sample(loglike, *BOX, seed=2)
    modes = find_modes(s.points[s.equal(np.random.default_rng(0))], scale=0.1)
    assert len(modes) == 2
    assert modes[0].probability == pytest.approx(0.7, abs=0.08)
    assert modes[1].probability == pytest.approx(0.3, abs=0.08)
    for m, c in zip(modes, centres):
        np.testing.assert_allclose(m.mean, c, atol=0.01)
        np.testing.assert_allclose(np.sqrt(np.diag(m.cov)), 0.03, rtol=0.25)


def special_logsumexp(a):
    mx = np.max(a, axis=0)
    return mx + np.log(np.sum(np.exp(a - mx), axis=0))


def test_importance_sampling_about_a_biased_mode_gives_the_closed_form():
    loglike, mean, cov, logz = _linear_toy()
    sd = np.sqrt(np.diag(cov))
    # the mode of a cheaper likelihood: half a standard deviation off, 30 % too narrow
    biased = Mode(1.0, mean + 0.5 * sd, 0.5 * cov, np.zeros((0, 4)), np.zeros(0))
    s = importance_sample(loglike, [biased], 4000, np.random.default_rng(6), log_volume=math.log(16))
    got_mean, got_cov = _moments(s)
    assert s.ess > 800
    assert np.all(np.abs(got_mean - mean) < 4 * sd / math.sqrt(s.ess))
    assert np.all(np.abs(np.sqrt(np.diag(got_cov)) / sd - 1) < 4 / math.sqrt(2 * s.ess))
    assert abs(s.log_evidence - logz) < 4 * s.log_evidence_error
    assert s.log_evidence_error < 0.05


def _crack_cloud(p: np.ndarray, sd: float, n: int, seed: int) -> np.ndarray:
    """n samples about the tips p, half of them in the swapped order."""
    rng = np.random.default_rng(seed)
    pts = p + sd * rng.standard_normal((n, 4))
    pts[::2] = pts[::2][:, list(TIP_SWAP)]
    return pts


@pytest.mark.parametrize("p", [[0.3, 0.0, -0.3, 0.0], [0.1, 0.3, 0.1, -0.3]],
                         ids=["horizontal", "vertical"])
def test_a_sample_set_symmetric_in_the_tip_order_folds_to_one_mode(p):
    p = np.array(p)
    pts = _crack_cloud(p, 0.01, 2000, seed=5)
    modes = find_modes(pts, scale=0.05, swap=TIP_SWAP)
    assert len(modes) == 1 and modes[0].probability == 1.0
    mode = modes[0]
    # the vertical crack's tips straddle x+ = x-: a fold by "x+ >= x-" would tear it apart
    near = fold(p[None, :], TIP_SWAP, mode.mean)[0]
    np.testing.assert_allclose(mode.mean, near, atol=2e-3)
    np.testing.assert_allclose(np.sqrt(np.diag(mode.cov)), 0.01, rtol=0.1)
    assert mode.mean[0] >= mode.mean[2]  # canonical order
    without = find_modes(pts, scale=0.05)  # no symmetry: the two orders are two modes
    assert [round(m.probability, 2) for m in without] == [0.5, 0.5]


def test_known_and_marginal_noise_likelihoods_are_their_closed_forms():
    n_s, m = 10, 0.05
    rng = np.random.default_rng(0)
    rms = np.array([1.0, 0.5, 0.2])
    r = m * rms * rng.standard_normal((n_s, 3))
    sq = np.sum(r**2, axis=0)[None, :]
    ref = np.sum(stats.norm.logpdf(r, 0, m * rms))
    np.testing.assert_allclose(gaussian_loglike(sq, rms, 0.0, n_s, m), ref)
    # the model error adds e^2 ms to every variance, ms the mean of rms^2
    e, sig = 0.01, np.sqrt((m * rms) ** 2 + 0.01**2 * np.mean(rms**2))
    np.testing.assert_allclose(gaussian_loglike(sq, rms, e, n_s, m),
                               np.sum(stats.norm.logpdf(r, 0, sig)))
    # unknown level: the log-uniform marginal of the closed form (incomplete gamma)
    a, lo, hi = 1.5 * n_s, 1e-4, 1.0
    for scale in (0.01, 0.3, 1.0, 5.0):  # the conditional of m inside the prior
        q = sq * scale**2
        S = float(np.sum(q / rms**2))
        closed = (-n_s * np.sum(np.log(rms)) - a * math.log(2 * math.pi) + math.log(0.5)
                  + a * math.log(2 / S) + special.gammaln(a)
                  + math.log(special.gammainc(a, S / (2 * lo**2)) - special.gammainc(a, S / (2 * hi**2)))
                  - math.log(math.log(hi / lo)))  # fmt: skip
        assert gaussian_loglike(q, rms, 0.0, n_s, None)[0] == pytest.approx(closed, abs=1e-6)
    # with a model error, against brute-force quadrature in log m
    lm = np.linspace(math.log(lo), math.log(hi), 200_001)
    s2 = (np.exp(lm)[:, None] * rms) ** 2 + e**2 * np.mean(rms**2)
    g = np.sum(-0.5 * sq / s2 - 0.5 * n_s * np.log(2 * math.pi * s2), axis=1)
    brute = g.max() + math.log(integrate.simpson(np.exp(g - g.max()), x=lm) / math.log(hi / lo))
    assert gaussian_loglike(sq, rms, e, n_s, None)[0] == pytest.approx(brute, abs=1e-6)


def test_the_model_error_is_the_trefftz_change_with_a_floor():
    from holocrack.noise import MODEL_ERROR, estimated_error
    from holocrack.trefftz import TrefftzModel

    problem = hc.experiment(1, load_data=False).problem
    crack = hc.experiment(1, load_data=False).crack
    r = TrefftzModel(problem, degree=12).evaluate([crack], outputs=("strains",))
    e = estimated_error(r.states, 1)
    assert e[0] == pytest.approx(math.sqrt(r.states[0].change)) and e[0] > MODEL_ERROR
    assert estimated_error([None], 1).tolist() == [MODEL_ERROR]  # no estimate: the floor
    assert estimated_error([], 2).tolist() == [MODEL_ERROR] * 2  # a model without states
    with pytest.raises(ValueError, match="floor must be a relative model error"):
        estimated_error(r.states, 1, -1.0)


def test_admissible_fraction_matches_monte_carlo():
    problem = hc.experiment(1, load_data=False).problem
    u = np.random.default_rng(1).uniform(-0.8, 0.8, (400_000, 4))
    mc = np.mean(np.hypot(u[:, 0] - u[:, 2], u[:, 1] - u[:, 3]) >= 0.1)
    assert admissible_fraction(problem) == pytest.approx(mc, abs=4 * math.sqrt(0.012 / 4e5))


def test_the_explored_prior_is_uniform_on_the_ordered_half_of_the_box():
    lo, hi = np.array([-0.8, -0.6, -0.8, -0.6]), np.array([0.8, 0.4, 0.8, 0.4])
    v = ordered_transform(lo, hi)(np.random.default_rng(8).random((200_000, 4)))
    assert np.all(v[:, 0] >= v[:, 2]) and np.all((v >= lo) & (v <= hi))
    # uniform on the triangle x- <= x+: the larger and smaller of two uniforms
    np.testing.assert_allclose(v.mean(axis=0), [0.8 / 3, -0.1, -0.8 / 3, -0.1], atol=5e-3)
    np.testing.assert_allclose(np.var(v[:, 0] - v[:, 2]), 1.6**2 / 18, rtol=0.02)
    h, _, _ = np.histogram2d(v[:, 0], v[:, 2], bins=4, range=[[-0.8, 0.8]] * 2)
    full = h[np.tril_indices(4, -1)]  # the cells wholly below the diagonal: equal counts
    assert np.ptp(full) < 6 * math.sqrt(full.mean())


def test_the_likelihood_is_minus_infinity_for_inadmissible_cracks():
    ex = hc.experiment(1)
    like = crack_loglike(ex.problem, ex.problem.sensors.strains, noise=0.05)
    pts = np.array([ex.crack.as_array(),  # admissible
                    [0.3, 0.0, 0.27, 0.0],  # shorter than min_length 0.1
                    [0.9, 0.0, -0.3, 0.0],  # outside the box
                    [0.4, 0.8, 0.4, 0.3]])  # a tip on the sensor at (0.4, 0.8)
    out = like(pts)
    assert np.isfinite(out[0]) and np.all(np.isneginf(out[1:]))
    assert like.evaluations == 1


@pytest.mark.parametrize("noise", [0.0, -0.05, 1.5, float("nan"), True])
def test_bad_noise_is_refused_by_name(noise):
    problem = hc.experiment(1).problem
    with pytest.raises(ValueError, match=r"noise must be a level m in \(0, 1\]"):
        posterior(problem, noise=noise)


@pytest.mark.parametrize("budget", [0, -10, 2.5])
def test_a_bad_budget_is_refused_by_name(budget):
    with pytest.raises(ValueError, match="max_evaluations must be a positive integer"):
        posterior(hc.experiment(1).problem, noise=0.05, max_evaluations=budget)


def test_experiment_one_at_five_percent_noise_is_identifiable_and_covers_the_truth():
    ex = hc.experiment(1)
    measured = hc.add_noise(ex.problem.sensors.strains, 0.05, np.random.default_rng(1))
    c0 = time.process_time()
    post = posterior(ex.problem, measured, seed=0, candidates=[ex.crack])
    cpu = time.process_time() - c0
    assert post.identifiable and post.converged and not post.warnings
    assert post.contains(ex.crack) and post.contains(ex.crack, region="posterior")
    swapped = hc.Crack(ex.crack.tip_minus, ex.crack.tip_plus)  # the same crack
    assert post.contains(swapped)
    moved = hc.Crack(ex.crack.tip_plus + 0.05, ex.crack.tip_minus + 0.05)
    assert not post.contains(moved) and not post.contains(moved, region="posterior")
    mode = post.modes[0]
    assert hc.detection_error(mode.crack, ex.crack) < 0.05
    assert mode.length == pytest.approx(0.6, abs=4 * mode.length_std + 0.005)
    # the noise level was not given: its posterior holds the 5 % it was made with
    assert post.noise["m_16"] < 0.05 < 1.3 * post.noise["m_84"]
    d = json.loads(json.dumps(post.to_dict()))  # JSON-ready
    assert set(d["modes"][0]) >= {"probability", "x_plus", "y_plus", "x_minus", "y_minus", "cov",
                                  "length", "length_std", "angle", "angle_std", "centre",
                                  "centre_std"}
    assert d["evaluations"] == post.evaluations > d["evaluations_accurate"] > 0
    assert 0 < d["cpu_seconds"] <= cpu
    # the likelihood weighs the residuals as eq. (19) at the measured RMS
    np.testing.assert_allclose(noise_scale(measured), np.sqrt(np.mean(measured**2, axis=0)))


def test_the_exploration_escalates_to_closer_models():
    """At low noise the cheap degree's posterior lies elsewhere: higher degrees, then the
    accurate model, are tried in turn (measured: 1 % noise on random cracks, degree 16 kept
    1-7 effective samples, degree 28 about 500)."""
    from holocrack.posterior import ESCALATE, _degrees

    assert ESCALATE == (28,)
    assert _degrees(16) == [16, 28, None] and _degrees(32) == [32, None]
    assert _degrees(None) == [None]
