"""The HNN forward model: closed forms, invariants, batching, reproducibility, accuracy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import holocrack as hc
from holocrack import hnn, hnn_c, hnn_network, hnn_torch, potentials
from holocrack.companion.validation import ABAQUS_EXP1 as ABAQUS
from holocrack.problem import Crack, Plate, Problem, Sensors

torch.set_num_threads(1)


def _t(x) -> torch.Tensor:
    return torch.as_tensor(np.asarray(x, dtype=complex))


def _local_stress(crack: Crack, sxx, syy, sxy):
    """Rotate global stresses into the crack frame."""
    c, s = math.cos(crack.alpha), math.sin(crack.alpha)
    lxx = c * c * sxx + 2 * c * s * sxy + s * s * syy
    lyy = s * s * sxx - 2 * c * s * sxy + c * c * syy
    lxy = (syy - sxx) * c * s + sxy * (c * c - s * s)
    return lxx, lyy, lxy


def _griffith(crack: Crack, z: np.ndarray, sigma: float):
    """Stresses of the Rice map with chi = sigma/2, gamma = -sigma z/4 (uniaxial remote
    sigma_yy = sigma in the crack frame), global, and the Westergaard reference."""
    zh = _t(crack.to_local(z))[None]
    a = torch.tensor([[crack.a + 0j]], dtype=torch.complex128)
    one, zero = torch.ones_like(zh), torch.zeros_like(zh)
    c = -sigma / 4.0
    chi = [sigma / 2 * one, zero, zero]
    gam = [c * zh, c * one, zero]
    phi, dphi, ddphi, omega, domega = potentials.rice_potentials(
        *potentials.rice(zh, a, torch), chi, gam, chi, gam
    )
    rot = torch.tensor(
        [[complex(math.cos(crack.alpha), -math.sin(crack.alpha))]], dtype=torch.complex128
    )
    zc = torch.tensor([[crack.z_c]], dtype=torch.complex128)
    zg = _t(z)[None]
    sxx, syy, sxy = potentials.stresses_from_potentials(zg, zh, rot, zc, dphi, ddphi, domega)
    # Westergaard (biaxial sigma) in the crack frame, minus sigma in xx (uniaxial)
    w = crack.to_local(z)
    R = np.sqrt(w - crack.a) * np.sqrt(w + crack.a)
    Z = sigma * w / R
    dZ = -sigma * crack.a**2 / R**3
    y = w.imag
    ref = (Z.real - y * dZ.imag - sigma, Z.real + y * dZ.imag, -y * dZ.real)
    got = _local_stress(crack, sxx[0].numpy(), syy[0].numpy(), sxy[0].numpy())
    return got, ref, (phi, dphi, omega, zg, zh, rot, zc)


@pytest.mark.parametrize(
    "crack",
    [Crack(0.3 + 0j, -0.3 + 0j), Crack.from_center(0.2 - 0.2j, 0.3, math.radians(30.0))],
)
def test_rice_map_reproduces_westergaard_griffith_crack(crack):
    rng = np.random.default_rng(0)
    z = rng.uniform(-1, 1, 200) + 1j * rng.uniform(-1, 1, 200)
    z = z[crack.distance(z) > 1e-3]
    got, ref, _ = _griffith(crack, z, sigma=1.7)
    for g, r in zip(got, ref):
        np.testing.assert_allclose(g, r, rtol=1e-10, atol=1e-10)


def test_rice_map_crack_opening_displacement():
    """Face jump of u_y_hat = (kappa + 1) sigma sqrt(a^2 - x^2) / (2 mu) (Griffith)."""
    crack = Crack.from_center(0.1 + 0.05j, 0.3, 0.7)
    plate = Plate(plane="strain")
    x = np.linspace(-0.29, 0.29, 13)
    eps = 1e-12
    zs = crack.z_c + np.exp(1j * crack.alpha) * np.concatenate([x + 1j * eps, x - 1j * eps])
    _, _, (phi, dphi, omega, zg, zh, rot, zc) = _griffith(crack, zs, sigma=1.0)
    u = potentials.displacements_from_potentials(plate, zg, zh, rot, zc, phi, dphi, omega)[0].numpy()
    jump = (u[:13] - u[13:]) * np.exp(-1j * crack.alpha)
    expect = (plate.kappa + 1) * np.sqrt(crack.a**2 - x**2) / (2 * plate.mu)
    np.testing.assert_allclose(jump.imag, expect, rtol=1e-8)
    np.testing.assert_allclose(jump.real, 0.0, atol=1e-8)


def test_sif_of_griffith_crack_is_sigma_sqrt_pi_a():
    """A network pair with chi = sigma/2 exactly (zero output weights) gives K_I = sigma sqrt(pi a)."""
    exp = hc.experiment(3, load_data=False)
    model = hnn.HNNModel(exp.problem)
    units = model.units
    W = [torch.zeros(2, i, o, dtype=torch.complex128) for i, o in zip(units[:-1], units[1:])]
    B = [torch.zeros(2, 1, o, dtype=torch.complex128) for o in units[1:]]
    B[-1][0] = 0.85  # chi = 0.85 = sigma / 2
    K = model.sif([exp.crack], [hnn.HNNState(W, B)])
    np.testing.assert_allclose(K[0, :, 0], 1.7 * math.sqrt(math.pi * 0.3), rtol=1e-14)
    np.testing.assert_allclose(K[0, :, 1], 0.0, atol=1e-14)


def test_mlp_derivatives_match_complex_finite_differences():
    g = torch.Generator().manual_seed(3)
    W = [
        torch.randn(1, 2, i, o, generator=g, dtype=torch.complex128) * 0.5
        for i, o in [(1, 10), (10, 10), (10, 1)]
    ]
    B = [torch.randn(1, 2, 1, o, generator=g, dtype=torch.complex128) * 0.1 for o in (10, 10, 1)]
    z = torch.tensor([0.3 + 0.2j, -0.5 + 0.7j, 0.9 - 0.1j], dtype=torch.complex128)
    f, df, ddf = hnn.mlp_with_derivatives(z.reshape(1, 1, -1, 1), W, B)
    h = 1e-5
    fp = hnn.mlp_with_derivatives((z + h).reshape(1, 1, -1, 1), W, B, order=1)
    fm = hnn.mlp_with_derivatives((z - h).reshape(1, 1, -1, 1), W, B, order=1)
    np.testing.assert_allclose(df, (fp[0] - fm[0]) / (2 * h), rtol=1e-8)
    np.testing.assert_allclose(ddf, (fp[1] - fm[1]) / (2 * h), rtol=1e-8)
    # holomorphic: the derivative along i h is the same
    fi = hnn.mlp_with_derivatives((z + 1j * h).reshape(1, 1, -1, 1), W, B, order=0)[0]
    np.testing.assert_allclose(df, (fi - f) / (1j * h), rtol=1e-4)


def test_adam_step_matches_torch_optim_adam():
    g = torch.Generator().manual_seed(0)
    p0 = torch.randn(4, 3, generator=g, dtype=torch.complex128)
    target = torch.randn(4, 3, generator=g, dtype=torch.complex128)

    def loss(p):
        return ((p - target).abs() ** 4).sum()

    p = p0.clone().requires_grad_()
    opt = torch.optim.Adam([p], lr=1e-2)
    for _ in range(5):
        opt.zero_grad()
        loss(p).backward()
        opt.step()
    params = [p0.real.clone(), p0.imag.clone()]
    m = [torch.zeros_like(q) for q in params]
    v = [torch.zeros_like(q) for q in params]
    for t in range(1, 6):
        pr = [q.clone().requires_grad_() for q in params]
        grads = torch.autograd.grad(loss(torch.complex(*pr)), pr)
        b1, b2 = hnn_torch.BETAS
        m = [b1 * mi + (1 - b1) * gi for mi, gi in zip(m, grads)]
        v = [b2 * vi + (1 - b2) * gi * gi for vi, gi in zip(v, grads)]
        c1, c2 = 1 - b1**t, math.sqrt(1 - b2**t)
        params = [
            q - (1e-2 / c1) * mi / (vi.sqrt() / c2 + hnn_torch.ADAM_EPS)
            for q, mi, vi in zip(params, m, v)
        ]
    np.testing.assert_allclose(torch.complex(*params).detach(), p.detach(), rtol=1e-13)


@pytest.mark.parametrize("kernel", ["torch", "c"])
def test_training_gradient_equals_autograd_of_the_complex_loss(kernel):
    """Each training kernel's gradient against torch autograd through the independent
    complex formulation (nested ``potentials``, eq. (9)), read from the first Adam moment
    after one epoch from zero moments (``m = (1 - beta1) g``). The torch kernel
    differentiates its real-arithmetic loss by autograd; the C kernel's reverse pass is
    written by hand. Both agree to 2e-14 per entry; a dropped term or factor (tried: the
    2 of ``2 chi' R'``, one of the C reverse pass's factors 2, the ``s'`` adjoint of the
    first layer) is off by 3e-2 of the largest entry or more."""
    exp = hc.experiment(3, load_data=False)
    model = hnn.HNNModel(exp.problem, kernel=kernel, compile=False)
    cracks = [exp.crack, Crack(0.5 + 0.1j, -0.2 - 0.3j)]
    W, B, consts, _ = model._setup(cracks, [1, 2], [None, None])
    g = torch.Generator().manual_seed(5)
    B = [b + 0.05 * torch.randn(b.shape, generator=g, dtype=b.dtype) for b in B]  # non-zero biases
    W = [w.clone().requires_grad_() for w in W]
    B = [b.clone().requires_grad_() for b in B]
    ref = hnn_network.traction_loss(W, B, *consts)
    want = torch.autograd.grad(ref.sum(), W + B)
    params = hnn_torch.to_real([w.detach() for w in W], [b.detach() for b in B])
    rc = hnn_torch.real_consts(*consts)
    train = model._train_c if kernel == "c" else model._train_torch
    m0, v0 = ([torch.zeros_like(p) for p in params] for _ in range(2))
    _, m, _ = train(params, m0, v0, torch.zeros(len(cracks), dtype=torch.float64), rc, 1)
    got_W, got_B = hnn_torch.to_complex([t / (1.0 - hnn_torch.BETAS[0]) for t in m])
    for got, w in zip(got_W + got_B, want):
        np.testing.assert_allclose(got, w, rtol=1e-12, atol=1e-14 * float(w.abs().max()))
    np.testing.assert_allclose(hnn_torch.training_loss(params, rc), ref.detach(), rtol=1e-12)


@pytest.fixture(scope="module")
def trained():
    """Experiment III's slanted crack, trained 100 epochs (eager)."""
    exp = hc.experiment(3, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=100)
    r = model.evaluate([exp.crack], seed=4)
    return model, exp.crack, r


def test_trained_crack_faces_are_traction_free(trained):
    model, crack, r = trained
    x = np.linspace(-0.9, 0.9, 11) * crack.a
    pts = crack.z_c + np.exp(1j * crack.alpha) * np.concatenate([x + 1e-8j, x - 1e-8j])
    f = model.fields([crack], r.states, pts)
    _, lyy, lxy = _local_stress(crack, f["sxx"][0], f["syy"][0], f["sxy"][0])
    scale = np.max(np.abs(f["syy"]))
    assert scale > 0.1
    # exactly zero on the faces; 1e-8 off them (points closer than ON_CRACK_TOL are refused
    # as on the crack), a residual of order 1e-8 remains
    assert np.max(np.abs(lyy)) < 1e-6 * scale
    assert np.max(np.abs(lxy)) < 1e-6 * scale


def test_trained_field_is_in_equilibrium_and_compatible(trained):
    model, crack, r = trained
    z0 = np.array([0.5 + 0.5j, -0.6 + 0.1j, 0.1 + 0.7j, -0.3 - 0.7j])
    h = 1e-4
    pts = np.concatenate([z0 + h, z0 - h, z0 + 1j * h, z0 - 1j * h, z0])
    f = model.fields([crack], r.states, pts)
    n = z0.size

    def d(key, direction):
        v = f[key][0]
        i = 0 if direction == "x" else 2
        return (v[i * n : (i + 1) * n] - v[(i + 1) * n : (i + 2) * n]) / (2 * h)

    np.testing.assert_allclose(d("sxx", "x") + d("sxy", "y"), 0.0, atol=1e-6)
    np.testing.assert_allclose(d("sxy", "x") + d("syy", "y"), 0.0, atol=1e-6)
    # strains from the compliance equal the gradient of the displacement field
    c = slice(4 * n, 5 * n)
    np.testing.assert_allclose(d("u_x", "x"), f["eps_xx"][0][c], atol=1e-7)
    np.testing.assert_allclose(d("u_y", "y"), f["eps_yy"][0][c], atol=1e-7)
    np.testing.assert_allclose(d("u_x", "y") + d("u_y", "x"), f["gamma_xy"][0][c], atol=1e-7)


def test_sif_agrees_with_near_tip_stress_extrapolation(trained):
    """K from chi at the tips equals lim sqrt(2 pi r) sigma ahead of each tip."""
    model, crack, r = trained
    r1 = 1e-6
    K = []
    for sign in (1.0, -1.0):
        w = sign * (crack.a + np.array([r1, 4 * r1]))
        f = model.fields([crack], r.states, crack.z_c + np.exp(1j * crack.alpha) * w)
        _, lyy, lxy = _local_stress(crack, f["sxx"][0], f["syy"][0], f["sxy"][0])
        kI, kII = (
            np.sqrt(2 * np.pi * np.array([r1, 4 * r1])) * lyy,
            np.sqrt(2 * np.pi * np.array([r1, 4 * r1])) * lxy,
        )
        K.append([2 * kI[0] - kI[1], 2 * kII[0] - kII[1]])  # Richardson in sqrt(r)
    np.testing.assert_allclose(r.sif[0], np.array(K), rtol=1e-3, atol=1e-3 * abs(r.sif[0, 0, 0]))
    assert r.sif[0, 0, 0] > 0.5 and abs(r.sif[0, 0, 1]) > 0.05  # slanted: mixed mode


def test_batched_equals_one_at_a_time_and_seed_reproduces():
    exp = hc.experiment(1, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=15)
    cracks = [exp.crack, Crack(0.5 + 0.2j, -0.1 - 0.4j), Crack(-0.6 + 0.6j, -0.2 + 0.1j)]
    seeds = [11, 12, 13]
    batch = model.evaluate(cracks, seed=seeds)
    for k, (c, s) in enumerate(zip(cracks, seeds)):
        alone = model.evaluate([c], seed=s)
        np.testing.assert_allclose(batch.strains[k], alone.strains[0], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(batch.sif[k], alone.sif[0], rtol=1e-10)
    again = model.evaluate(cracks, seed=seeds)
    np.testing.assert_array_equal(again.strains, batch.strains)
    other = model.evaluate(cracks, seed=[1, 2, 3])
    assert np.max(np.abs(other.strains - batch.strains)) > 1e-6


def test_transfer_learning_beats_fresh_training_of_a_nearby_crack():
    exp = hc.experiment(1, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=200, transfer_epochs=30)
    parent = model.evaluate([exp.crack], seed=0)
    child = Crack(exp.crack.tip_plus + 0.02 + 0.01j, exp.crack.tip_minus - 0.01j)
    warm = model.evaluate([child], warm_start=parent.states, seed=1)
    fresh = model.evaluate([child], seed=1, epochs=30)
    assert warm.loss[0] < 0.5 * fresh.loss[0]
    assert warm.loss[0] < 3 * parent.loss[0]


def test_warm_start_with_adam_state_continues_the_same_optimisation():
    """Same crack, same seed: 200 epochs then 50 transferred = 250 epochs in one go."""
    exp = hc.experiment(1, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=20, transfer_epochs=7)
    first = model.evaluate([exp.crack], seed=2)
    cont = model.evaluate([exp.crack], warm_start=first.states, seed=2)
    once = model.evaluate([exp.crack], seed=2, epochs=27)
    np.testing.assert_allclose(cont.strains, once.strains, rtol=1e-10)
    assert cont.states[0].adam[2] == 27


def test_complex64_option_runs_and_is_close():
    exp = hc.experiment(1, load_data=False)
    r64 = hnn.HNNModel(exp.problem, epochs=20).evaluate([exp.crack], seed=0)
    r32 = hnn.HNNModel(exp.problem, epochs=20, dtype=torch.complex64).evaluate([exp.crack], seed=0)
    np.testing.assert_allclose(r32.strains, r64.strains, rtol=1e-3, atol=1e-4)


def test_bad_input_is_refused_with_a_named_parameter():
    exp = hc.experiment(1, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=1)
    with pytest.raises(ValueError, match="cracks\\[0\\] tip"):
        model.evaluate([Crack(1.2 + 0j, 0j)])
    with pytest.raises(ValueError, match="seed has 1 entries for 2 cracks"):
        model.evaluate([exp.crack, exp.crack], seed=[1])
    with pytest.raises(ValueError, match="lies on the crack 0"):
        model.evaluate([exp.crack], points=np.array([0.1 + 0j]))
    with pytest.raises(ValueError, match="n_boundary"):
        hnn.HNNModel(exp.problem, n_boundary=301)
    with pytest.raises(ValueError, match="zero length"):
        Crack(0.1, 0.1)
    with pytest.raises(ValueError, match="finite"):
        Crack(float("nan"), 0.1)
    with pytest.raises(ValueError, match="sensor 0"):
        Problem(Plate(), Sensors(np.array([1.5 + 0j])))


@pytest.fixture(scope="module")
def exp1_seeds():
    """Experiment I's true crack trained 200 epochs under 24 seeds (one batch)."""
    exp = hc.experiment(1)
    return exp, hnn.HNNModel(exp.problem).evaluate([exp.crack] * 24, seed=list(range(24)))


def test_experiment_1_true_crack_matches_abaqus_within_paper_accuracy(exp1_seeds):
    """F (eq. obj_function) at the true crack after 200 epochs, against the authors' Abaqus
    strains: median <= 0.006 (authors' implementation: 0.004-0.006).

    Single seeds scatter (36 seeds: median 0.0057, quartiles 0.0052 and 0.0062, seeds 0-2
    alone give 0.0063), so the median is taken over 24 seeds, not 3.
    """
    exp, r = exp1_seeds
    ab = np.loadtxt(ABAQUS, skiprows=1)
    np.testing.assert_allclose(exp.problem.sensors.z, ab[:, 1] + 1j * ab[:, 2])
    F = hc.fitness(r.strains, ab[:, 3:6])
    assert np.median(F) <= 0.006, F
    np.testing.assert_allclose(np.median(F), 0.0057149, rtol=1e-3)  # reproducible number


def test_experiment_1_true_crack_against_the_shipped_reference(exp1_seeds):
    """The same against our own reference FE (always available); K_I about 5 % low at 200
    epochs (reference 1.0904), a known limit of the short training."""
    exp, r = exp1_seeds
    F = hc.fitness(r.strains, exp.problem.sensors.strains)
    assert np.median(F) <= 0.006, F
    assert 0.93 < np.median(r.sif[:, 0, 0]) / 1.0904 < 0.98
    np.testing.assert_allclose(r.sif[:, 0, 0], r.sif[:, 1, 0], rtol=0.05)  # symmetric crack


def test_compiled_epoch_matches_eager_and_pads_populations():
    """torch.compile fuses the torch kernel's epoch (one graph for all population sizes)."""
    exp = hc.experiment(3, load_data=False)
    cracks = [exp.crack, Crack(0.4 + 0.3j, -0.3 - 0.1j), Crack(-0.5 - 0.5j, 0.1 - 0.6j)]
    eager = hnn.HNNModel(exp.problem, epochs=10, kernel="torch", compile=False)
    eager = eager.evaluate(cracks, seed=[3, 4, 5])
    fused = hnn.HNNModel(exp.problem, epochs=10, kernel="torch", compile=True)
    for n in (2, 3):
        got = fused.evaluate(cracks[:n], seed=[3, 4, 5][:n])
        np.testing.assert_allclose(got.strains, eager.strains[:n], rtol=1e-9, atol=1e-12)


def test_c_kernel_equals_the_torch_kernel_to_round_off():
    """The C training loop (hnn_kernel.c, hand-written reverse pass) against the torch
    kernel (autograd), three cracks of experiment III, two network shapes: 5 fresh epochs then 3
    transferred with the Adam state agree to round-off; after 200 + 30 epochs Adam has
    amplified the round-off to about 1e-11 (a wrong term would show at 1e-3)."""
    exp = hc.experiment(3, load_data=False)
    cracks = [exp.crack, Crack(0.4 + 0.3j, -0.3 - 0.1j), Crack(-0.5 - 0.5j, 0.1 - 0.6j)]
    for (width, depth), (epochs, transfer), rtol in (
        ((10, 3), (5, 3), 1e-12),
        ((6, 2), (5, 3), 1e-12),
        ((10, 3), (200, 30), 1e-7),
    ):
        out = {}
        for kernel in ("c", "torch"):
            m = hnn.HNNModel(
                exp.problem, width=width, depth=depth, epochs=epochs, transfer_epochs=transfer,
                kernel=kernel,
            )  # fmt: skip
            assert m.kernel == kernel
            fresh = m.evaluate(cracks, seed=[7, 8, 9])
            out[kernel] = (fresh, m.evaluate(cracks[::-1], warm_start=fresh.states[::-1], seed=1))
        for r_c, r_t in zip(out["c"], out["torch"]):
            np.testing.assert_allclose(r_c.strains, r_t.strains, rtol=rtol, atol=1e-3 * rtol)
            np.testing.assert_allclose(r_c.loss, r_t.loss, rtol=rtol)
            for s_c, s_t in zip(r_c.states, r_t.states):
                assert s_c.adam[2] == s_t.adam[2]
                for a, b in zip(s_c.weights + s_c.adam[1], s_t.weights + s_t.adam[1]):
                    assert torch.allclose(a, b, rtol=rtol, atol=1e-3 * rtol * float(b.abs().max()))


def test_kernel_choice_and_missing_compiler(tmp_path, monkeypatch):
    """``kernel="c"`` without a compiler names it; ``"auto"`` warns and trains with torch."""
    exp = hc.experiment(1, load_data=False)
    with pytest.raises(ValueError, match="kernel must be"):
        hnn.HNNModel(exp.problem, kernel="fortran")
    with pytest.raises(ValueError, match="complex128"):
        hnn.HNNModel(exp.problem, kernel="c", dtype=torch.complex64)
    assert hnn.HNNModel(exp.problem, dtype=torch.complex64).kernel == "torch"
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("HOLOCRACK_CACHE", str(tmp_path / "cache"))
    hnn_c.load.cache_clear()
    try:
        with pytest.raises(hnn_c.KernelUnavailable, match="no-such-cc"):
            hnn.HNNModel(exp.problem, kernel="c")
        with pytest.warns(UserWarning, match="torch kernel"):
            model = hnn.HNNModel(exp.problem, epochs=2)
        assert model.kernel == "torch"
        assert np.all(np.isfinite(model.evaluate([exp.crack]).strains))
        assert not list((tmp_path / "cache").glob("*"))  # no half-written library left
    finally:
        hnn_c.load.cache_clear()


def test_least_squares_output_layer_rescues_the_short_training():
    """output="lstsq": after 50 Adam epochs the output layers solved by least squares over
    the trained hidden features: F at experiment I's true crack 100 times smaller (measured
    6.4e-5 against 9.7e-3, seeds 0-2), K_I within 0.2 % of the reference FE's 1.0904."""
    exp = hc.experiment(1)
    runs = {
        out: hnn.HNNModel(exp.problem, epochs=50, output=out).evaluate([exp.crack] * 3, seed=[0, 1, 2])
        for out in ("adam", "lstsq")
    }
    F = {k: np.median(hc.fitness(r.strains, exp.problem.sensors.strains)) for k, r in runs.items()}
    assert F["lstsq"] < 1e-4 < 5e-3 < F["adam"]
    np.testing.assert_allclose(runs["lstsq"].sif[:, :, 0], 1.0904, rtol=2e-3)
    assert np.all(runs["lstsq"].loss < runs["adam"].loss)
    with pytest.raises(ValueError, match="output must be 'adam' or 'lstsq', got 'svd'"):
        hnn.HNNModel(exp.problem, output="svd")


def test_rice_and_the_crack_frames_serve_numpy_and_torch_alike():
    """One formula each (eqs. (6), (8)) for both models: ``potentials.rice`` on torch tensors
    equals it on numpy arrays to round-off (the two complex square roots may differ in the
    last bit), and the HNN's frames are the numpy frames cast to its dtype."""
    rng = np.random.default_rng(1)
    cracks = [Crack(0.5 + 0.1j, -0.2 - 0.3j), Crack.from_center(0.1 - 0.2j, 0.3, 2.0)]
    rot, zc, a = potentials.crack_frames(cracks)
    zh = rot * (rng.uniform(-1, 1, (1, 50)) + 1j * rng.uniform(-1, 1, (1, 50)) - zc)
    ours = potentials.rice(torch.from_numpy(zh), torch.from_numpy(a).to(torch.complex128), torch)
    for t, n in zip(ours, potentials.rice(zh, a, np)):
        np.testing.assert_allclose(t.numpy(), n, rtol=1e-14)
    for dtype in (torch.complex128, torch.complex64):
        frames = hnn._crack_frames(cracks, torch.device("cpu"), dtype)
        for t, n in zip(frames, (rot, zc, a)):
            assert t.dtype == dtype and t.shape == (2, 1)
            np.testing.assert_array_equal(t.numpy(), n.astype(t.numpy().dtype))


def test_the_hnn_declares_no_least_squares_and_freezes_to_itself():
    exp = hc.experiment(1, load_data=False)
    model = hnn.HNNModel(exp.problem, epochs=1)
    assert model.supports_transfer and not model.supports_least_squares
    assert model.frozen(exp.crack) is model
