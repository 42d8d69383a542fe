"""Reference finite elements: closed forms, invariants, shipped data, Abaqus validation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from holocrack.companion.validation import ABAQUS_EXP1  # the authors' published strains
from holocrack.experiments import data_path, experiment, sensor_positions, true_crack
from holocrack.fem import FEModel, solve
from holocrack.fem_reference import field_grid
from holocrack.io import read_sensors
from holocrack.objective import fitness
from holocrack.problem import Crack, Plate, Problem, Sensors, strain_from_stress

COARSE = {"h_boundary": 0.04, "h_tip": 2e-4}


@pytest.fixture(scope="module")
def exp1_default():
    """Experiment I at the default (shipped) refinement."""
    return solve(Plate(), true_crack(1))


@pytest.fixture(scope="module")
def exp1_coarse():
    return solve(Plate(), true_crack(1), **COARSE)


def test_regenerate_experiment1_matches_shipped(exp1_default):
    shipped = read_sensors(data_path(1))
    strains, disp = exp1_default.at(shipped.z)
    # same gmsh and solver: identical up to round-off; a different build would still be
    # far below the discretisation error (1e-4 relative)
    assert fitness(strains, shipped.strains) < 1e-12
    assert fitness(disp, shipped.displacements) < 1e-12
    record = json.loads(data_path(1, "json").read_text())
    assert record["mesh"]["n_dofs"] == exp1_default.n_dofs
    for t, name in enumerate(("tip_plus", "tip_minus")):
        assert record["sif"][name]["K_I"] == pytest.approx(exp1_default.sif[t, 0], rel=1e-9)


def test_shipped_data_load_and_are_symmetric():
    for n in (1, 2, 3):
        s = experiment(n).problem.sensors
        assert s.strains is not None and s.displacements is not None
        assert s.strains.shape == (sensor_positions(n).size, 3)
        grid = np.load(data_path(n).parent / f"experiment{n}_field.npz")
        assert grid["strains"].shape == (3, grid["y"].size, grid["x"].size)
    # experiment I is symmetric about both axes (eps(x, y) = eps(-x, y), gamma odd), up to
    # the discretisation error of the unsymmetric mesh (1e-4 relative)
    e = experiment(1).problem.sensors.strains
    top, bottom = e[:5], e[5:]
    np.testing.assert_allclose(top[:, :2], top[::-1, :2], atol=4e-5)
    np.testing.assert_allclose(top[:, 2], -top[::-1, 2], atol=4e-5)
    np.testing.assert_allclose(top[:, :2], bottom[:, :2], atol=4e-5)


def test_experiment1_against_abaqus(exp1_default):
    ab = np.loadtxt(ABAQUS_EXP1, skiprows=1)
    strains, _ = exp1_default.at(ab[:, 1] + 1j * ab[:, 2])
    assert fitness(strains, ab[:, 3:6]) <= 1e-4
    # pointwise within the Abaqus data's own error: its mirror-symmetric sensor pairs differ
    # by up to 4e-4 (gamma_xy of sensors 2 and 4)
    assert np.max(np.abs(strains - ab[:, 3:6])) < 1e-3


def test_mesh_convergence(exp1_default, exp1_coarse):
    """Sensor strains and K_I at three levels; the default is converged to < 1e-4."""
    z = sensor_positions(1)
    fine, _ = exp1_default.at(z)
    coarse, _ = exp1_coarse.at(z)
    mid_sol = solve(Plate(), true_crack(1), h_boundary=0.02, h_tip=1e-4)
    mid, _ = mid_sol.at(z)
    e_coarse = np.linalg.norm(coarse - fine) / np.linalg.norm(fine)
    e_mid = np.linalg.norm(mid - fine) / np.linalg.norm(fine)
    assert e_mid < e_coarse
    assert e_mid < 1e-4  # the 2x coarser level is already within 1e-4 of the default
    k = [s.sif[0, 0] for s in (exp1_coarse, mid_sol, exp1_default)]
    assert abs(k[1] - k[2]) < abs(k[0] - k[2]) + 1e-7
    assert abs(k[1] - k[2]) / k[2] < 1e-4


def test_strip_sif_matches_tada():
    """Central crack a/b = 0.5 in a strip (total height / width = 3): F = 1.1862 (Tada)."""
    lam = 0.5
    f_tada = (1 - 0.025 * lam**2 + 0.06 * lam**4) * math.sqrt(1 / math.cos(math.pi * lam / 2))
    sol = solve(Plate(H=3.0), Crack(0.5, -0.5), h_boundary=0.05, h_tip=2e-4)
    F = sol.sif[:, 0] / math.sqrt(math.pi * 0.5)
    np.testing.assert_allclose(F, f_tada, rtol=5e-3)
    assert np.all(np.abs(sol.sif[:, 1]) < 1e-3)


def test_crack_parallel_to_load_gives_uniform_field():
    """A crack along the load has traction-free faces under the uniform field: exact."""
    for plane in ("stress", "strain"):
        plate = Plate(plane=plane)
        sol = solve(plate, Crack(0.2 + 0.3j, 0.2 - 0.3j), h_boundary=0.1, h_tip=0.01)
        rng = np.random.default_rng(1)
        z = rng.uniform(-1, 1, 40) + 1j * rng.uniform(-1, 1, 40)
        strains, _ = sol.at(z)
        expected = np.array(strain_from_stress(plate, 0.0, plate.traction, 0.0))
        np.testing.assert_allclose(strains, np.broadcast_to(expected, strains.shape), atol=1e-10)
        # zero up to the quadrature of the auxiliary fields on this coarse mesh
        np.testing.assert_allclose(sol.sif, 0.0, atol=1e-4)


def test_crack_faces_traction_free_and_open(exp1_coarse):
    sol = exp1_coarse
    x = np.linspace(-0.25, 0.25, 11)
    plate = sol.plate
    for side in (1, -1):
        e, _ = sol.at(x + side * 1e-7j)
        # sigma_yy and sigma_xy from the strains (eq. linearelasticity)
        c = plate.lam_tilde * (e[:, 0] + e[:, 1])
        syy = 2 * plate.mu * e[:, 1] + c
        sxy = plate.mu * e[:, 2]
        assert np.max(np.abs(syy)) < 0.02 * plate.traction
        assert np.max(np.abs(sxy)) < 0.02 * plate.traction
    # the faces open, and the opening near a tip gives K_I (displacement correlation)
    _, up = sol.at(x + 1e-7j)
    _, lo = sol.at(x - 1e-7j)
    assert np.all(up[:, 1] - lo[:, 1] > 0)
    r = 0.01
    _, up = sol.at(np.array([0.3 - r + 1e-7j]))
    _, lo = sol.at(np.array([0.3 - r - 1e-7j]))
    k_dc = (up[0, 1] - lo[0, 1]) * plate.E_prime / 8 * math.sqrt(2 * math.pi / r)
    assert k_dc == pytest.approx(sol.sif[0, 0], rel=0.02)


def test_rigid_motion_removed_without_reactions(exp1_coarse):
    sol = exp1_coarse
    assert sol.reaction < 1e-10
    b = sol.basis
    X = np.asarray(b.global_coordinates())
    u = np.asarray(b.interpolate(sol.u))
    assert abs(np.sum(u[0] * b.dx)) < 1e-12
    assert abs(np.sum(u[1] * b.dx)) < 1e-12
    assert abs(np.sum((X[0] * u[1] - X[1] * u[0]) * b.dx)) < 1e-12


def test_point_values_are_in_element_p2(exp1_coarse):
    """Values agree with scikit-fem's probes, strains with finite differences of them."""
    sol = exp1_coarse
    rng = np.random.default_rng(0)
    z = rng.uniform(-0.99, 0.99, 30) + 1j * rng.uniform(-0.99, 0.99, 30)
    strains, disp = sol.at(z)
    probes = sol.basis.probes(np.array([z.real, z.imag])) @ sol.u
    np.testing.assert_allclose(probes.reshape(2, -1).T, disp, atol=1e-13)
    h = 1e-6
    gx = (sol.at(z + h)[1] - sol.at(z - h)[1]) / (2 * h)
    gy = (sol.at(z + 1j * h)[1] - sol.at(z - 1j * h)[1]) / (2 * h)
    fd = np.stack([gx[:, 0], gy[:, 1], gx[:, 1] + gy[:, 0]], axis=1)
    np.testing.assert_allclose(fd, strains, atol=1e-8)


def test_field_grid_marks_crack():
    sol = solve(Plate(), true_crack(1), h_boundary=0.1, h_tip=0.01)
    g = field_grid(sol, n=21)
    assert g["strains"].dtype == np.float32
    on = np.isnan(g["strains"][0])
    assert on.sum() == 7  # x = -0.3 ... 0.3 on y = 0
    assert np.all(on[10, 7:14])


def test_model_protocol_and_symmetry():
    problem = Problem(Plate(), Sensors(sensor_positions(1)))
    model = FEModel(problem, **COARSE)
    c = Crack.from_center(0.1 - 0.1j, 0.25, math.radians(40))
    flipped = Crack(c.tip_minus, c.tip_plus)
    r = model.evaluate([c, flipped])
    assert r.strains.shape == (2, 10, 3) and r.displacements.shape == (2, 10, 2)
    assert r.sif.shape == (2, 2, 2) and np.all(np.isnan(r.loss)) and r.states == [None, None]
    assert not model.supports_transfer and r.wall_seconds > 0
    np.testing.assert_allclose(r.strains[0], r.strains[1], atol=1e-4)
    np.testing.assert_allclose(r.sif[0], r.sif[1][::-1], rtol=2e-3)
    assert np.all(r.sif[0, :, 0] > 0) and np.all(r.sif[0, :, 1] > 0)  # mixed mode, 40 deg


def test_capabilities():
    """No warm starts, no least-squares refinement (it needs the Trefftz model), nothing to
    freeze: ``frozen`` is the model itself."""
    model = FEModel(Problem(Plate(), Sensors(sensor_positions(1))), **COARSE)
    assert model.supports_transfer is False and model.supports_least_squares is False
    assert model.frozen(true_crack(1)) is model


def test_errors():
    problem = Problem(Plate(), Sensors(sensor_positions(1)))
    model = FEModel(problem, **COARSE)
    with pytest.raises(ValueError, match="sensor 1 at .* lies on the crack 0"):
        model.evaluate([Crack(0.5 + 0.8j, -0.5 + 0.8j)])
    with pytest.raises(ValueError, match="not strictly inside"):
        model.evaluate([Crack(1.0 + 0.1j, 0.5 + 0.1j)])
    with pytest.raises(ValueError, match="touches the plate boundary"):
        solve(Plate(), Crack(0.9999 + 0.1j, 0.5 + 0.1j), **COARSE)
    with pytest.raises(ValueError, match="unknown option"):
        FEModel(problem, mesh_size=0.1)
