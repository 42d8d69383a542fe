"""The Trefftz model with lightning poles at the tips' images (issue 23, ``poles=True``): the
shipped cases against the reference FE at low degree, the faces and equilibrium, the paired
elements, populations, the frozen model, the SIFs and displacements, and bad input."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import holocrack as hc
from holocrack import cases, trefftz_poles
from holocrack.ga import random_cracks
from holocrack.loads import Grip, Loads
from holocrack.potentials import rice
from holocrack.problem import Crack, Plate, Problem, Sensors
from holocrack.trefftz import POLE_STAGES, TrefftzModel


def _stress(plate: Plate, eps: np.ndarray) -> np.ndarray:
    """Stresses (..., 3) from strains (engineering shear)."""
    lt, mu = plate.lam_tilde, plate.mu
    tr = eps[..., 0] + eps[..., 1]
    return np.stack([lt * tr + 2 * mu * eps[..., 0], lt * tr + 2 * mu * eps[..., 1], mu * eps[..., 2]], -1)


@pytest.mark.parametrize("name", cases.CASES)
def test_every_case_meets_the_reference_fe_at_low_degree(name):
    """The bar of the 18 shipped cases, F <= 1e-6 against the reference FE, converged, at
    degree 8 or 14 (the polynomials alone: 20-48; measured with poles: F 3e-10 to 7.6e-7)."""
    problem, crack = cases.case(name)
    r = TrefftzModel(problem, poles=True).evaluate([crack], outputs=("strains",))
    assert r.converged.all()
    assert r.states[0].degree in (POLE_STAGES[0][-1], POLE_STAGES[1][-1])
    assert hc.fitness(r.strains[0], problem.sensors.strains) <= 1e-6


def test_random_cracks_converge_and_agree_with_a_finer_fit():
    """27 random admissible cracks: every one converged, most in the first stage, each within
    the tolerance (F 1e-6, measured at most 1.1e-6) of a fit at degree 28 on twice the nodes
    (the polynomials alone: degrees 16-48, one unconverged, up to 2e-6 off)."""
    problem = hc.experiment(1, load_data=False).problem
    cracks = [c for s in range(3) for c in random_cracks(9, problem.search, np.random.default_rng(s))]
    r = TrefftzModel(problem, poles=True).evaluate(cracks, outputs=("strains",))
    fine = TrefftzModel(problem, poles=True, degree=28, n_boundary=4 * 88)
    ref = fine.evaluate(cracks, outputs=("strains",)).strains
    assert r.converged.all()
    assert sum(s.degree == POLE_STAGES[0][-1] for s in r.states) >= 20
    assert max(hc.fitness(r.strains[k], ref[k]) for k in range(len(cracks))) <= 2e-6


def test_crack_faces_are_traction_free_and_the_field_is_in_equilibrium():
    """The paired elements keep eq. (6)'s free faces, at a crack near the corner (short_corner)
    and one 0.22 L from an edge (r06); and the field is in equilibrium."""
    for name in ("short_corner", "r06"):
        problem, crack = cases.case(name)
        plate, model = problem.plate, TrefftzModel(problem, poles=True)
        x = np.linspace(-0.6, 0.6, 5) * crack.a  # nearer a tip the offset 1e-7 L counts
        e = complex(math.cos(crack.alpha), math.sin(crack.alpha))
        n = 1j * e
        for side in (1e-7, -1e-7):
            s = _stress(plate, model.evaluate([crack], points=crack.z_c + e * (x + 1j * side)).strains[0])
            assert np.max(np.hypot(s[:, 0] * n.real + s[:, 2] * n.imag,
                                   s[:, 2] * n.real + s[:, 1] * n.imag)) < 1e-5 * plate.traction
        h, z0 = 1e-4, np.array([0.5 + 0.5j, -0.6 + 0.1j, 0.0 - 0.7j, -0.9 + 0.9j])
        sig = {d: _stress(plate, model.evaluate([crack], points=z0 + d).strains[0])
               for d in (h, -h, 1j * h, -1j * h)}  # fmt: skip
        dx, dy = (sig[h] - sig[-h]) / (2 * h), (sig[1j * h] - sig[-1j * h]) / (2 * h)
        assert np.max(np.hypot(dx[:, 0] + dy[:, 2], dx[:, 2] + dy[:, 1])) < 1e-6


def test_the_paired_elements_cancel_the_mirror_poles_and_h_has_no_cancellation():
    """Element A's ``omega_hat = conj(p) h_conj(s)``: finite at ``conj(s)`` inside the plate;
    ``h`` and two derivatives beside ``w`` agree with the divided difference in extended
    precision (where that is itself accurate) to 1e-10."""
    a = 0.3
    w = np.array([[0.4 + 0.5j, -0.7 + 0.2j, 0.1 - 0.6j]])
    rng = np.random.default_rng(1)
    z = (w[0, :, None] + 10.0 ** rng.uniform(-2.5, 0, (3, 30))
         * np.exp(2j * np.pi * rng.random((3, 30)))).ravel()[None]  # fmt: skip
    g, h = trefftz_poles.pole_functions(z, w.conj(), np.array([[a]]), 2)
    zl, wl = z.astype(np.clongdouble)[:, None, :], w.astype(np.clongdouble)[:, :, None]
    Rz, Rw = np.sqrt(zl - a) * np.sqrt(zl + a), np.sqrt(wl - a) * np.sqrt(wl + a)
    ref = [(Rz - Rw) / (zl - wl)]
    ref.append((zl / Rz - ref[0]) / (zl - wl))
    ref.append((-a * a / Rz**3 - 2 * ref[1]) / (zl - wl))
    for got, want in zip(h, ref):
        want = want.astype(complex)
        assert np.max(np.abs(got - want) / np.abs(want)) < 1e-10
    R = rice(w, a, np)  # at w itself: h = R'(w), h' = R''(w) / 2
    _, hw = trefftz_poles.pole_functions(w, w.conj(), np.array([[a]]), 1)
    np.testing.assert_allclose(np.diagonal(hw[0][0]), R[1][0], rtol=1e-12)
    np.testing.assert_allclose(np.diagonal(hw[1][0]), R[2][0] / 2, rtol=1e-10)
    assert np.all(np.isfinite(g[0]))


def test_population_equals_one_at_a_time_and_the_frozen_model_is_smooth():
    """A population fits as its cracks alone; the frozen model (degree and images fixed) gives
    the automatic strains at its crack, and strains continuous where a tip crosses a centre
    line (there the automatic choice of edges switches)."""
    exp = hc.experiment(1, load_data=False)
    cracks = [Crack(0.4 + 0.3j, -0.3 - 0.1j), Crack(-0.7 - 0.7j, 0.1 - 0.6j),
              cases.case("short_corner")[1]]  # fmt: skip
    model = TrefftzModel(exp.problem, poles=True)
    together = model.evaluate(cracks)
    for k, c in enumerate(cracks):
        alone = model.evaluate([c])
        np.testing.assert_allclose(together.strains[k], alone.strains[0], rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(together.sif[k], alone.sif[0], rtol=1e-10, atol=1e-13)
    crack = Crack(0.5 + 0.3j, -0.3 - 0.2j)
    frozen = model.frozen(crack)
    assert frozen.frozen(crack) is frozen and frozen.signs == ((1, 1), (-1, -1))
    np.testing.assert_array_equal(frozen.evaluate([crack], outputs=("strains",)).strains,
                                  model.evaluate([crack], outputs=("strains",)).strains)
    d = 1e-9
    left, right = (Crack(0.5 + 0.3j, complex(x, -0.2)) for x in (-d, d))
    eps = [frozen.evaluate([c], outputs=("strains",)).strains[0] for c in (left, right)]
    assert np.max(np.abs(eps[1] - eps[0])) < 1e-6 * np.max(np.abs(eps[0]))


def test_sif_and_displacements_of_the_experiments():
    """Experiment I's K_I (1.12318 T sqrt(pi a), the Abaqus value) and mode II at the fit's
    accuracy (the images are on one side of the symmetric crack); F of the displacements
    (rigid motion removed) at most 1e-7 against the reference FE in I-III."""
    for n in (1, 2, 3):
        exp = hc.experiment(n)
        r = TrefftzModel(exp.problem, poles=True).evaluate([exp.crack])
        assert r.converged.all() and hc.fitness(r.strains[0], exp.problem.sensors.strains) <= 1e-6
        assert hc.fitness(r.displacements[0], exp.problem.sensors.displacements) <= 1e-7
        if n == 1:
            F = r.sif[0] / (exp.problem.plate.traction * math.sqrt(math.pi * exp.crack.a))
            np.testing.assert_allclose(F[:, 0], 1.12318, atol=2e-4)
            assert np.max(np.abs(F[:, 1])) < 1e-5


def test_poles_are_refused_in_grips_and_must_be_a_bool():
    grips = Plate(L=0.5, H=2.0, lam=1.0, mu=1.0,
                  loads=Loads(top=Grip("clamped", force=1.0), bottom=Grip("fixed")))  # fmt: skip
    with pytest.raises(ValueError, match=re.escape("poles=True is for a plate under tractions")):
        TrefftzModel(Problem(grips, Sensors(np.array([0.1j]))), poles=True)
    with pytest.raises(ValueError, match=re.escape("poles must be True, False or 'auto', got 1")):
        TrefftzModel(hc.experiment(1, load_data=False).problem, poles=1)
    assert not TrefftzModel(Problem(grips, Sensors(np.array([0.1j]))), poles="auto").poles
    assert TrefftzModel(hc.experiment(1, load_data=False).problem, poles="auto").poles
