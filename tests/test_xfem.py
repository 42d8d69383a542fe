"""XFEM model: closed forms, invariants, degenerate cracks, convergence to the reference FE."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from holocrack.experiments import data_path, experiment
from holocrack.fracture import williams_aux
from holocrack.models import make_model
from holocrack.objective import fitness
from holocrack.problem import Crack, Plate, Problem, Sensors, strain_from_stress
from holocrack.xfem import XFEMModel

EXP1 = experiment(1, load_data=False)
HAVE_REFERENCE = data_path(1).is_file() and data_path(3).is_file()
# sensors plus a few interior points, away from the cracks below
POINTS = np.concatenate([EXP1.problem.sensors.z, [0.55 + 0.1j, -0.45 - 0.35j, 0.1 - 0.6j]])


@pytest.fixture(scope="module")
def coarse() -> XFEMModel:
    return XFEMModel(EXP1.problem, mesh_size=0.06)


def node(model: XFEMModel, i: int, j: int) -> complex:
    """Mesh node ``(i, j)`` as a complex point."""
    L = model.plate.L
    return complex(-L + i * model.h, -L + j * model.h)


def test_williams_aux_consistent():
    """Auxiliary fields: du/dx1 matches finite differences, and stress = C : grad_sym(u)."""
    plate = Plate()
    r0, th0, d = 0.37, 1.1, 1e-6
    for mode in (1, 2):

        def u(x1, x2, mode=mode):
            r, th = np.hypot(x1, x2), np.arctan2(x2, x1)
            return williams_aux(r, th, plate.mu, plate.kappa, mode)[2]

        x1, x2 = r0 * math.cos(th0), r0 * math.sin(th0)
        sig, du1, _ = williams_aux(np.array(r0), np.array(th0), plate.mu, plate.kappa, mode)
        g1 = (u(x1 + d, x2) - u(x1 - d, x2)) / (2 * d)
        g2 = (u(x1, x2 + d) - u(x1, x2 - d)) / (2 * d)
        np.testing.assert_allclose(du1, g1, rtol=1e-7)
        eps = strain_from_stress(plate, *sig)
        np.testing.assert_allclose(eps, [g1[0], g2[1], g1[1] + g2[0]], rtol=1e-6, atol=1e-9)


def test_patch_crack_parallel_to_load(coarse):
    """A crack along the load leaves the uniform field exact (up to quadrature), K = 0."""
    crack = Crack.from_center(0.013 + 0.021j, 0.3, math.pi / 2)
    res = coarse.evaluate([crack], points=POINTS)
    plate = coarse.plate
    exact = strain_from_stress(plate, 0.0, plate.traction, 0.0)
    np.testing.assert_allclose(res.strains[0], np.broadcast_to(exact, (POINTS.size, 3)),
                               atol=2e-5 * plate.traction)
    assert np.abs(res.sif).max() < 1e-4 * plate.traction


def test_griffith_small_crack_closed_form():
    """a = 0.1L, h = 0.02L: K = sigma sqrt(pi a) F with the width factor sqrt(sec(pi a / 2L)),
    mode I and an inclined crack (K_I = F cos^2, K_II = F sin cos)."""
    problem = Problem(Plate(), Sensors(np.array([0.5j])))
    model = XFEMModel(problem, mesh_size=0.02)
    a, alpha = 0.1, 0.3
    cracks = [Crack.from_center(0.0123 + 0.0071j, a, 0.0),
              Crack.from_center(0.0123 + 0.0071j, a, alpha)]
    sif = model.evaluate(cracks).sif / (math.sqrt(math.pi * a) * problem.plate.traction)
    F = math.sqrt(1.0 / math.cos(math.pi * a / 2.0))
    np.testing.assert_allclose(sif[0, :, 0], F, rtol=1e-2)
    assert np.abs(sif[0, :, 1]).max() < 2e-3
    c, s = math.cos(alpha), math.sin(alpha)
    np.testing.assert_allclose(sif[1, :, 0], F * c * c, rtol=2e-2)
    np.testing.assert_allclose(sif[1, :, 1], F * s * c, rtol=2e-2)


def test_symmetry_linearity_and_material_independence(coarse):
    """Experiment I is mirror symmetric; responses scale with the load; K does not depend on
    the elastic constants (traction problem) nor on plane stress / plane strain."""
    res = coarse.evaluate([EXP1.crack])
    e = res.strains[0]
    np.testing.assert_allclose(e[:5], e[4::-1] * [1, 1, -1], atol=1e-12)  # x -> -x
    np.testing.assert_allclose(e[:5], e[5:] * [1, 1, -1], atol=1e-12)  # y -> -y
    np.testing.assert_allclose(res.sif[0, 0], res.sif[0, 1], atol=1e-10)
    doubled = XFEMModel(Problem(Plate(traction=2.0), EXP1.problem.sensors), mesh_size=0.06)
    r2 = doubled.evaluate([EXP1.crack])
    np.testing.assert_allclose(r2.strains, 2 * res.strains, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(r2.sif, 2 * res.sif, rtol=1e-10, atol=1e-12)
    for plate in (Plate(plane="strain"), Plate(lam=3.0, mu=0.5, traction=1.0)):
        other = XFEMModel(Problem(plate, EXP1.problem.sensors), mesh_size=0.06)
        np.testing.assert_allclose(other.evaluate([EXP1.crack]).sif[0, :, 0],
                                   res.sif[0, :, 0], rtol=5e-3)


def test_evaluate_interface():
    """The Model protocol: shapes, NaN loss, no states, factory, points, bad input."""
    model = make_model("xfem", EXP1.problem, mesh_size=0.1)
    assert isinstance(model, XFEMModel) and model.supports_transfer is False
    cracks = [EXP1.crack, Crack(0.2 + 0.1j, -0.3 - 0.2j)]
    res = model.evaluate(cracks, warm_start=[None, None], epochs=5, seed=[1, 2])
    assert res.strains.shape == (2, 10, 3) and res.displacements.shape == (2, 10, 2)
    assert res.sif.shape == (2, 2, 2) and np.isnan(res.loss).all() and res.states == [None] * 2
    assert res.wall_seconds > 0 and np.isfinite(res.strains).all()
    one = model.evaluate([cracks[1]], points=POINTS[:3])
    np.testing.assert_allclose(one.strains[0], res.strains[1, :3])
    with pytest.raises(ValueError, match="mesh_size"):
        XFEMModel(EXP1.problem, mesh_size=0.0)
    with pytest.raises(ValueError, match="strictly inside"):
        model.evaluate([Crack(0.5, 1.5)])


def test_capabilities(coarse):
    """No warm starts, no least-squares refinement (it needs the Trefftz model), nothing to
    freeze: ``frozen`` is the model itself."""
    assert coarse.supports_transfer is False and coarse.supports_least_squares is False
    assert coarse.frozen(EXP1.crack) is coarse


def _degenerate_cases(m: XFEMModel) -> dict[str, Crack]:
    h = m.h
    far = node(m, 12, 14) + 0.3 * h * (1 + 0.7j)
    c = node(m, 16, 16)
    d = np.exp(0.4j)
    return {
        "tip on a node": Crack(node(m, 20, 17), far),
        "tip on an edge": Crack(node(m, 20, 17) + 0.37 * h, far),
        "crack along a mesh line": Crack(node(m, 21, 16) + 0.31 * h, node(m, 11, 16) + 0.62 * h),
        "crack through a node": Crack(c + 0.25 * d, c - 0.2 * d),
        "diagonal through nodes, tips on nodes": Crack(node(m, 20, 20), node(m, 14, 14)),
        "on a mesh line, tips on nodes": Crack(node(m, 25, 24), node(m, 15, 24)),
        "one element long": Crack.from_center(c + 0.3 * h + 0.4j * h, 0.5 * h, 0.3),
        "two elements long": Crack.from_center(c + 0.3 * h + 0.4j * h, 1.0 * h, 0.3),
        "half an element, both tips in one": Crack.from_center(c + 0.4 * h + 0.4j * h,
                                                              0.25 * h, 0.3),
    }


@pytest.mark.parametrize("shift", [1e-7, -1e-3])
def test_degenerate_cracks_match_shifted(coarse, shift):
    """Each degenerate placement agrees with the same crack shifted by ``shift h``.

    A shift can change the topological tip enrichment (a tip on a node enriches 9 nodes, off
    it 4), a discretisation difference of order 1e-5 in F at these sensors; a wrong crack
    model (a crack on a mesh line left unenriched) gives 5e-2.
    """
    cases = _degenerate_cases(coarse)
    delta = shift * coarse.h * (1 + 1j) / math.sqrt(2)
    cracks = list(cases.values())
    moved = [Crack(c.tip_plus + delta, c.tip_minus + delta) for c in cracks]
    res = coarse.evaluate(cracks + moved, points=POINTS)
    n = len(cracks)
    for k, name in enumerate(cases):
        F = fitness(res.strains[k], res.strains[n + k])
        assert F < 3e-5, (name, F)
        scale = np.abs(res.sif[n + k]).max()
        assert np.abs(res.sif[k] - res.sif[n + k]).max() < 5e-3 * scale, name


def test_degenerate_crack_along_mesh_line_is_a_crack(coarse):
    """A crack on a mesh line opens: it matches the same crack a tenth of an element off."""
    m = coarse
    on = Crack(node(m, 21, 16) + 0.31 * m.h, node(m, 11, 16) + 0.62 * m.h)
    off = Crack(on.tip_plus + 0.1j * m.h, on.tip_minus + 0.1j * m.h)
    res = m.evaluate([on, off], points=POINTS)
    assert fitness(res.strains[0], res.strains[1]) < 1e-3
    np.testing.assert_allclose(res.sif[0, :, 0], res.sif[1, :, 0], rtol=2e-2)


@pytest.mark.skipif(not HAVE_REFERENCE, reason="reference FE data not shipped")
@pytest.mark.parametrize("number", [1, 3])
def test_converges_to_reference_fe(number):
    """Sensor-strain misfit F (eq. obj_function) against the reference FE falls with h, and
    K is within 2% of the reference at h = 0.03L (issue: experiment I)."""
    exp = experiment(number)
    ref = json.loads(data_path(number, "json").read_text())["sif"]
    k_ref = np.array([[ref[t]["K_I"], ref[t]["K_II"]] for t in ("tip_plus", "tip_minus")])
    misfit = {}
    for h in (0.06, 0.03, 0.015):
        res = XFEMModel(exp.problem, mesh_size=h).evaluate([exp.crack])
        misfit[h] = float(fitness(res.strains[0], exp.problem.sensors.strains))
        if h == 0.03:
            np.testing.assert_allclose(res.sif[0], k_ref, atol=0.02 * np.abs(k_ref).max())
    assert misfit[0.06] < 2e-4
    assert misfit[0.06] > 3 * misfit[0.03] > 9 * misfit[0.015], misfit
