"""The Trefftz model: closed forms, the crack faces, equilibrium, the reference FE, the
authors' Abaqus strains, the generalisation cases, its convergence flag and bad input."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import holocrack as hc
from holocrack import cases, trefftz, trefftz_basis
from holocrack.companion.validation import ABAQUS_EXP1 as ABAQUS
from holocrack.problem import Crack, Plate, Problem, Sensors
from holocrack.trefftz import TrefftzModel


def _stress(plate: Plate, eps: np.ndarray) -> np.ndarray:
    """Stresses (..., 3) from strains (engineering shear), eq. linearelasticity."""
    lt, mu = plate.lam_tilde, plate.mu
    tr = eps[..., 0] + eps[..., 1]
    return np.stack(
        [lt * tr + 2 * mu * eps[..., 0], lt * tr + 2 * mu * eps[..., 1], mu * eps[..., 2]], -1
    )


@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, -60.0])
def test_small_rotated_crack_has_the_griffith_intensity_factors(alpha_deg):
    """a = 0.02L, centred at (0.3, -0.2)L, remote sigma_yy = T: K_I = T sqrt(pi a) cos^2,
    K_II = T sqrt(pi a) sin cos (Griffith/Westergaard), to the plate's finite size (1e-3)."""
    alpha = math.radians(alpha_deg)
    crack = Crack.from_center(0.3 - 0.2j, 0.02, alpha)
    r = TrefftzModel(Problem(Plate(), Sensors(np.array([0.5 + 0.5j])))).evaluate([crack])
    K = r.sif[0] / math.sqrt(math.pi * 0.02)
    for tip in (0, 1):
        assert K[tip, 0] == pytest.approx(math.cos(alpha) ** 2, abs=1e-3)
        assert K[tip, 1] == pytest.approx(math.sin(alpha) * math.cos(alpha), abs=1e-3)
    assert r.converged.all()


def test_crack_faces_are_traction_free_and_the_field_is_in_equilibrium():
    exp = hc.experiment(3)
    crack, plate = exp.crack, exp.problem.plate
    model = TrefftzModel(exp.problem)
    x = np.linspace(-0.9, 0.9, 7) * crack.a
    e = complex(math.cos(crack.alpha), math.sin(crack.alpha))
    n = 1j * e  # crack normal
    for side in (1e-7, -1e-7):
        z = crack.z_c + e * (x + 1j * side * plate.L)
        s = _stress(plate, model.evaluate([crack], points=z).strains[0])
        tx = s[:, 0] * n.real + s[:, 2] * n.imag
        ty = s[:, 2] * n.real + s[:, 1] * n.imag
        assert np.max(np.hypot(tx, ty)) < 1e-5 * plate.traction
    h, z0 = 1e-4, np.array([0.5 + 0.5j, -0.6 + 0.1j, 0.0 - 0.7j])
    sig = {d: _stress(plate, model.evaluate([crack], points=z0 + d).strains[0])
           for d in (h, -h, 1j * h, -1j * h)}  # fmt: skip
    dx = (sig[h] - sig[-h]) / (2 * h)
    dy = (sig[1j * h] - sig[-1j * h]) / (2 * h)
    div = np.hypot(dx[:, 0] + dy[:, 2], dx[:, 2] + dy[:, 1])
    assert np.max(div) < 1e-6


@pytest.mark.parametrize("n", [1, 2, 3])
def test_experiments_agree_with_the_reference_fe(n):
    """The issue's bars: F <= 1e-6 against the shipped reference FE (strains), and the
    displacements (rigid motion removed as the FE removes it) as close."""
    exp = hc.experiment(n)
    r = TrefftzModel(exp.problem).evaluate([exp.crack])
    assert r.converged.all()
    assert hc.fitness(r.strains[0], exp.problem.sensors.strains) <= 1e-6
    assert hc.fitness(r.displacements[0], exp.problem.sensors.displacements) <= 1e-7


def test_experiment_1_sif_and_the_abaqus_strains():
    exp = hc.experiment(1)
    r = TrefftzModel(exp.problem).evaluate([exp.crack])
    F_I = r.sif[0, :, 0] / (exp.problem.plate.traction * math.sqrt(math.pi * exp.crack.a))
    np.testing.assert_allclose(F_I, 1.12318, atol=2e-4)
    assert np.max(np.abs(r.sif[0, :, 1])) < 1e-10  # symmetric: no mode II
    ab = np.loadtxt(ABAQUS, skiprows=1)
    np.testing.assert_allclose(exp.problem.sensors.z, ab[:, 1] + 1j * ab[:, 2])
    assert hc.fitness(r.strains[0], ab[:, 3:6]) <= 2e-6


@pytest.mark.parametrize("name", cases.CASES)
def test_every_generalisation_case_agrees_with_the_reference_fe(name):
    """The random set and the edge cases (tips 0.05L from the box edge and corner, a 0.1L
    crack, a crack nearly the box diagonal): F <= 1e-5, and no catastrophic cancellation in
    the fitted chi at the sensors (the sum of |c_k q_k| over |sum c_k q_k| below 1e8)."""
    problem, crack = cases.case(name)
    r = TrefftzModel(problem).evaluate([crack])
    assert r.converged.all()
    assert hc.fitness(r.strains[0], problem.sensors.strains) <= 1e-5
    s = r.states[0]
    H, _, c, _ = trefftz_basis.stacked([s])
    q = trefftz_basis.values(crack.to_local(problem.sensors.z)[None], H, s.q0)[0]
    assert np.max(np.abs(c[0, :, None] * q).sum(0) / np.abs(c[0] @ q)) < 1e8


def test_rigid_motion_is_removed_over_the_plate():
    """After removal, the mean displacement and mean rotation over the plate vanish: checked
    by an independent area quadrature (a fine grid of cell midpoints, away from the crack's
    jump only through the cells it cuts, hence the 1e-3 bound)."""
    exp = hc.experiment(3)
    n = 400
    s = (np.arange(n) + 0.5) / n * 2 - 1
    X, Y = np.meshgrid(s, s)
    z = (X + 1j * Y).ravel()
    z = z[exp.crack.distance(z) > 1e-6]
    r = TrefftzModel(exp.problem).evaluate([exp.crack], points=z)
    u = r.displacements[0, :, 0] + 1j * r.displacements[0, :, 1]
    scale = np.max(np.abs(u))
    assert abs(np.mean(u)) < 1e-3 * scale
    assert abs(np.mean((z.conj() * u).imag)) < 1e-3 * scale
    assert abs(r.states[0].rigid[1]) > 0.1  # there was a rotation to remove


def test_population_equals_one_at_a_time():
    exp = hc.experiment(1)
    cracks = [exp.crack, Crack(0.4 + 0.3j, -0.3 - 0.1j), Crack(-0.7 - 0.7j, 0.1 - 0.6j)]
    model = TrefftzModel(exp.problem)
    together = model.evaluate(cracks)
    for k, c in enumerate(cracks):
        alone = model.evaluate([c])
        np.testing.assert_allclose(together.strains[k], alone.strains[0], rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(together.sif[k], alone.sif[0], rtol=1e-10, atol=1e-13)
        assert together.states[k].degree == alone.states[0].degree


def test_a_fit_that_misses_its_tolerance_says_so():
    exp = hc.experiment(3)
    low = TrefftzModel(exp.problem, degree=8).evaluate([exp.crack])
    assert not low.converged[0] and low.states[0].change > 1e-6
    strict = TrefftzModel(exp.problem, tol=1e-30).evaluate([exp.crack])
    assert not strict.converged[0]
    assert strict.states[0].degree == trefftz.STAGES[-1][-1]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"degree": 0}, "degree must be an integer in [2, 96] or 'auto', got 0"),
        ({"degree": 400}, "degree must be an integer in [2, 96] or 'auto', got 400"),
        ({"degree": "high"}, "degree must be an integer in [2, 96] or 'auto', got 'high'"),
        ({"degree": 2.5}, "degree must be an integer"),
        ({"tol": -1.0}, "tol must be a positive number, got -1.0"),
        ({"tol": float("nan")}, "tol must be a positive number, got nan"),
        ({"n_boundary": 6}, "n_boundary must be a multiple of 4 of at least 196"),
        ({"basis": "monomial"}, "basis must be 'arnoldi', got 'monomial'"),
    ],
)
def test_bad_options_are_refused_by_name(options, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        TrefftzModel(hc.experiment(1).problem, **options)


def test_bad_evaluations_are_refused_by_name():
    exp = hc.experiment(1)
    model = TrefftzModel(exp.problem)
    with pytest.raises(ValueError, match="epochs does not apply"):
        model.evaluate([exp.crack], epochs=10)
    with pytest.raises(ValueError, match=re.escape("point 0 at (0.1, 0) lies on the crack 0")):
        model.evaluate([exp.crack], points=np.array([0.1 + 0j]))
    with pytest.raises(ValueError, match="at least one crack"):
        model.evaluate([])


def test_capabilities_and_the_frozen_degree():
    """The least-squares refinement's model: ``frozen`` fixes the automatic degree at the one
    picked for the crack (one stage). Experiment I's crack picks 20, the end of the first
    stage: the frozen model fits on the same nodes, so its strains are the same, exactly;
    experiment III's picks 28, inside a stage (other nodes): the same to round-off of the
    fit. A fixed degree is frozen already."""
    for n, degree, rtol in ((1, 20, 0.0), (3, 28, 1e-9)):
        exp = hc.experiment(n)
        model = TrefftzModel(exp.problem)
        assert model.supports_least_squares and not model.supports_transfer
        auto = model.evaluate([exp.crack])
        frozen = model.frozen(exp.crack)
        assert auto.states[0].degree == degree and len(frozen.stages) == 1
        assert frozen.stages[0][-1] == degree and frozen.tol == model.tol
        np.testing.assert_allclose(frozen.evaluate([exp.crack]).strains, auto.strains, rtol=rtol, atol=0)
        fixed = TrefftzModel(exp.problem, degree=28)
        assert fixed.frozen(exp.crack) is fixed
