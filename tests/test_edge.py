"""Edge cracks (issue 23): geometry, the reference FE against Tada's single-edge-notch formula,
the one-tip Trefftz model against the FE and its traction-free faces, the random cracks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from holocrack.calibration import layout_problem, layout_sensors
from holocrack.edge import EdgeCrack
from holocrack.edge_fem import TADA_ACCURACY, solve_edge, tada_sen
from holocrack.edge_study import DEPTHS, SIF_MESH, EdgeRun, random_edge_cracks
from holocrack.mesh import mesh_plate
from holocrack.objective import fitness
from holocrack.problem import Crack, Plate, Problem, Sensors
from holocrack.trefftz_edge import EdgeTrefftzModel, _prefix_solves, edge_nodes, mouth_poles, root


def test_edge_crack_geometry():
    c = EdgeCrack(-1 + 0.2j, -0.6 + 0.5j)
    assert c.a == pytest.approx(0.5) and c.alpha == pytest.approx(math.atan2(0.3, 0.4))
    np.testing.assert_allclose(c.to_local(np.array([c.tip, c.mouth])), [0, -0.5], atol=1e-15)
    assert EdgeCrack.from_array(c.as_array()) == c and c.edge(1.0, 1.0) == "left"
    normal = 1j * (c.tip - c.mouth) / c.a
    mid = (c.tip + c.mouth) / 2
    ahead = c.tip + 0.2 * (c.tip - c.mouth) / c.a
    np.testing.assert_allclose(c.distance(np.array([mid + 0.1 * normal, ahead, c.mouth])),
                               [0.1, 0.2, 0.0], atol=1e-15)  # fmt: skip
    assert EdgeCrack(0.3 - 1j, 0.3 - 0.5j).edge(1.0, 1.0) == "bottom"


@pytest.mark.parametrize("mouth, tip, match", [
    (-0.5 + 0j, -0.2 + 0j, "must lie on one edge"),
    (-1 - 1j, -0.5 - 0.5j, "is a corner of the plate"),
    (-1 + 0j, -1.2 + 0j, "must lie inside the plate"),
])  # fmt: skip
def test_edge_crack_refused_off_the_plate(mouth, tip, match):
    with pytest.raises(ValueError, match=match):
        EdgeCrack(mouth, tip).check_in(1.0, 1.0)


def test_edge_crack_refused_when_degenerate():
    with pytest.raises(ValueError, match="zero depth"):
        EdgeCrack(-1, -1)
    with pytest.raises(ValueError, match="tip must be finite"):
        EdgeCrack(-1, complex(math.nan, 0))


def test_tada_formula_limits():
    """An edge crack in a half plane (a/b -> 0): Koiter's 1.1215; the formula's own value at
    a/b = 1/2 from its closed form."""
    assert tada_sen(1e-6) == pytest.approx(1.1215, rel=1e-3)
    h = math.pi / 4
    expected = math.sqrt(1 / h) * (0.752 + 1.01 + 0.37 * (1 - math.sin(h)) ** 3) / math.cos(h)
    assert tada_sen(0.5) == pytest.approx(expected, rel=1e-15)
    with pytest.raises(ValueError, match="a/b must be in"):
        tada_sen(1.0)


def test_strip_edge_crack_sif_matches_tada():
    """A tall strip (half-height twice the width), a/b = 0.3: K_I within Tada's formula's
    stated accuracy, K_II nil; the mouth opens (its node is duplicated)."""
    a = 0.6
    sol = solve_edge(Plate(), EdgeCrack(-1.0, -1.0 + a), half_height=4.0,
                     h_boundary=SIF_MESH[0], h_tip=SIF_MESH[1])  # fmt: skip
    F = sol.sif[0, 0] / math.sqrt(math.pi * a)
    assert F == pytest.approx(tada_sen(a / 2.0), rel=TADA_ACCURACY)
    assert abs(sol.sif[0, 1]) < 1e-3
    at_mouth = np.isclose(sol.mesh.p[:, 0], -1.0) & np.isclose(sol.mesh.p[:, 1], 0.0)
    assert at_mouth.sum() == 2
    # gmsh's plugin options outlive its session: an internal crack is meshed after it
    assert mesh_plate(Crack(0.2, -0.2), h_boundary=0.1, h_tip=1e-2).t.shape[0] > 0


#: An inclined crack from a free side, and one from the loaded top edge.
CRACKS = {"side": EdgeCrack(-1 + 0.1j, -0.55 + 0.3j), "top": EdgeCrack(0.3 + 1j, 0.1 + 0.62j)}


@pytest.fixture(scope="module", params=sorted(CRACKS))
def solved(request):
    """An edge crack, its FE solution on a fine mesh and the 6 x 6 grid's problem."""
    crack = CRACKS[request.param]
    return crack, solve_edge(Plate(), crack, h_boundary=0.02, h_tip=1e-4), layout_problem("grid")


def test_edge_trefftz_matches_the_fe(solved):
    """F at most 1e-6 against the FE at the grid's sensors; K_I and K_II within 1e-4 of
    the larger; the frozen model (its degree fixed) gives the same strains, converged."""
    crack, sol, problem = solved
    model = EdgeTrefftzModel(problem)
    r = model.evaluate([crack])
    assert r.converged[0]
    assert fitness(r.strains[0], sol.at(problem.sensors.z)[0]) <= 1e-6
    np.testing.assert_allclose(r.sif[0, 0], sol.sif[0], atol=1e-4 * np.max(np.abs(sol.sif)))
    frozen = model.frozen(crack)
    assert frozen.stages[0][-1] == r.states[0].degree and len(frozen.stages[0]) == 2
    rf = frozen.evaluate([crack])
    assert rf.converged[0] and frozen.frozen(crack) is frozen
    # the same degree and quadrature; the least squares with poles is ill-conditioned, so the
    # solutions agree to about 1e-8 relative, far inside the model's accuracy
    assert fitness(rf.strains[0], r.strains[0]) <= 1e-12


def test_edge_trefftz_faces_are_traction_free(solved):
    """The one-tip form frees both faces whatever the fit: the traction on them (in the
    crack's frame) is round-off against the far-field load."""
    crack, _, _ = solved
    x = -crack.a * np.linspace(0.05, 0.95, 19)
    n = np.exp(1j * (crack.alpha + np.pi / 2))  # a face normal, global
    plate = Plate()
    for side in (1e-8, -1e-8):  # the models refuse points within 1e-9 L of a crack
        z = crack.tip + (x + 1j * side) * np.exp(1j * crack.alpha)
        model = EdgeTrefftzModel(Problem(plate, Sensors(z)))
        eps = model.evaluate([crack]).strains[0]
        tr = plate.lam_tilde * (eps[:, 0] + eps[:, 1])
        sxx, syy, sxy = 2 * plate.mu * eps[:, 0] + tr, 2 * plate.mu * eps[:, 1] + tr, plate.mu * eps[:, 2]
        t = (sxx * n.real + sxy * n.imag) + 1j * (sxy * n.real + syy * n.imag)
        assert np.max(np.abs(t)) < 1e-6 * plate.traction


def test_edge_trefftz_pieces():
    """``R = sqrt(z)`` and its derivatives; the poles on the crack's extension beyond the
    mouth (so that their conjugates are too)."""
    z = np.array([0.3 + 0.4j, -0.2 + 0.1j, -0.5 - 0.3j])
    R, dR, ddR = root(z)
    np.testing.assert_allclose(R * R, z, rtol=1e-15)
    h = 1e-6
    np.testing.assert_allclose(dR, (root(z + h)[0] - root(z - h)[0]) / (2 * h), rtol=1e-8)
    np.testing.assert_allclose(ddR, (root(z + h)[1] - root(z - h)[1]) / (2 * h), rtol=1e-6)
    crack = EdgeCrack(-1 + 0.1j, -0.55 + 0.3j)
    p = mouth_poles(crack, 24)
    assert p.size == 24 and np.all(p.imag == 0) and np.all(p.real < -crack.a)
    assert np.all(np.diff(p.real) < 0) and p.real[0] > -crack.a * (1 + 1e-4)  # toward -a


def test_edge_nodes_and_prefix_solves():
    """The boundary quadrature integrates the perimeter and the load (top +T, bottom -T,
    net zero) with the mouth's edge split and graded; the prefix solves are least squares
    on the leading columns less the null ones."""
    crack = CRACKS["top"]
    z, nx, ny, w, tx, ty = edge_nodes(1.0, crack, 40, 2.0, grades=24)
    assert np.sum(w) == pytest.approx(8.0, rel=1e-13)
    top = np.isclose(z.imag, 1.0) & np.isclose(ny, 1.0)
    assert np.sum(w[top]) == pytest.approx(2.0, rel=1e-13) and np.all(ty[top] == 2.0)
    assert np.sum(w * ty) == pytest.approx(0.0, abs=1e-12) and not np.any(tx)
    assert np.min(np.abs(z - crack.mouth)) < 1e-6  # graded toward the mouth
    rng = np.random.default_rng(0)
    A, b = rng.standard_normal((40, 12)), rng.standard_normal(40)
    res, sols = _prefix_solves(A, b, [6, 12], [1])
    for size, r, x in zip((6, 12), res, sols):
        cols = [j for j in range(size) if j != 1]
        ref = np.linalg.lstsq(A[:, cols], b, rcond=None)[0]
        np.testing.assert_allclose(x[cols], ref, rtol=1e-10)
        assert x[1] == 0 and not np.any(x[size:])
        assert r == pytest.approx(np.linalg.norm(A[:, cols] @ ref - b), rel=1e-10)


def test_edge_trefftz_refusals():
    problem = layout_problem("grid")
    model = EdgeTrefftzModel(problem)
    with pytest.raises(ValueError, match="not trained"):
        model.evaluate([EdgeCrack(-1, -0.6)], epochs=10)
    with pytest.raises(ValueError, match="not displacements"):
        model.evaluate([EdgeCrack(-1, -0.6)], outputs=("displacements",))
    with pytest.raises(ValueError, match="must lie on one edge"):
        model.evaluate([EdgeCrack(-0.9, -0.6)])
    with pytest.raises(ValueError, match="stages must hold"):
        EdgeTrefftzModel(problem, stages=((16, 12),))
    with pytest.raises(ValueError, match="at least one crack"):
        model.evaluate([])


def test_random_edge_cracks():
    """Reproducible under the seed; every mouth on an edge, depths in range, the tips inside
    and every crack clear of every layout's sensors."""
    cracks = random_edge_cracks(12, 3)
    assert cracks == random_edge_cracks(12, 3) and cracks != random_edge_cracks(12, 4)
    assert random_edge_cracks(0, 3) == []
    sensors = np.concatenate([layout_sensors(lay) for lay in ("I", "II", "grid")])
    for c in cracks:
        c.check_in(1.0, 1.0, margin=0.1 - 1e-12)
        m = c.mouth
        assert min(1 - abs(m.real), 1 - abs(m.imag)) < 1e-12  # on an edge
        assert max(1 - abs(m.real), 1 - abs(m.imag)) >= 0.1 - 1e-12  # clear of the corners
        assert DEPTHS[0] <= c.a <= DEPTHS[1]
        assert np.min(c.distance(sensors)) >= 0.02
    with pytest.raises(ValueError, match="noise must be a level"):
        EdgeRun("I", tuple(cracks[0].as_array()), 1.5)


def test_a_stored_edge_run_is_read_back_not_recomputed(tmp_path):
    """The store compares a record with its run as JSON reads it back: the run's crack, a
    tuple, comes back a list (the bug: every stored edge run was set aside and recomputed)."""
    from holocrack import edge_study
    from holocrack.calibration_store import Task, stored_or_computed

    run = EdgeRun("I", tuple(random_edge_cracks(1, 0)[0].as_array()), 0.05)
    task = edge_study._run_task(run, [[1e-3, 0.0, 0.0]] * 10, Plate().to_dict())
    calls = []

    def record(key: str) -> dict:  # a stand-in for the detection: the record's fields
        calls.append(key)
        return {"key": key, **task.expected}

    cheap = Task(task.key, task.expected, record, (task.key,))
    first = stored_or_computed([cheap], tmp_path, processes=1)
    assert stored_or_computed([cheap], tmp_path, processes=1) == first
    assert calls == [task.key] and first[0]["run"]["crack"] == list(run.crack)


def test_edge_hnn_faces_free_and_training_lowers_the_misfit():
    """The HNN in the one-tip form: whatever its weights (a few epochs), the faces are
    traction free; training lowers the boundary misfit; bad settings refused by name."""
    from holocrack.hnn_edge import EdgeHNN

    crack = CRACKS["side"]
    plate = Plate()
    x = -crack.a * np.linspace(0.05, 0.95, 9)
    n = np.exp(1j * (crack.alpha + np.pi / 2))
    for side in (1e-8, -1e-8):
        z = crack.tip + (x + 1j * side) * np.exp(1j * crack.alpha)
        eps = EdgeHNN(Problem(plate, Sensors(z)), epochs=3).evaluate([crack]).strains[0]
        tr = plate.lam_tilde * (eps[:, 0] + eps[:, 1])
        sxx, syy, sxy = 2 * plate.mu * eps[:, 0] + tr, 2 * plate.mu * eps[:, 1] + tr, plate.mu * eps[:, 2]
        t = (sxx * n.real + sxy * n.imag) + 1j * (sxy * n.real + syy * n.imag)
        assert np.max(np.abs(t)) < 1e-6 * plate.traction
    problem = layout_problem("I")
    short, longer = (EdgeHNN(problem, epochs=e).evaluate([crack]).loss[0] for e in (2, 20))
    assert longer < 0.5 * short
    with pytest.raises(ValueError, match="epochs must be a positive integer"):
        EdgeHNN(problem, epochs=0)
    with pytest.raises(ValueError, match="not displacements"):
        EdgeHNN(problem).evaluate([crack], outputs=("displacements",))
    on_crack = Problem(plate, Sensors(np.array([(crack.tip + crack.mouth) / 2])))
    for model in (EdgeHNN(on_crack), EdgeTrefftzModel(on_crack)):
        with pytest.raises(ValueError, match="lies on the edge crack 0"):
            model.evaluate([crack])
