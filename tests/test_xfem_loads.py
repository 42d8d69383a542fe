"""XFEM beyond the paper's load: rectangles, tractions on every edge, grips (issue 21).

The paper's plate is unchanged (its fitness against the shipped FE data is what it was); a
rectangle 2 x 3 (``L = 1``, ``H = 1.5``) under tractions with shear, clamped and sliding jaws of
given force or displacement matches the reference FE (:func:`holocrack.fem.solve`) at a 6 x 6
grid of points reaching 0.8 of the plate, and converges to it; the constraints' algebra is
exact (a jaw of given force and one given the displacement it found give the same field).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from holocrack.experiments import data_path, experiment
from holocrack.fem import solve
from holocrack.loads import Grip, Loads, Traction
from holocrack.objective import fitness
from holocrack.problem import Crack, Plate, Problem, Sensors
from holocrack.xfem import XFEMModel, tiling

L, H = 1.0, 1.5
#: 6 x 6 points reaching 0.8 of the rectangle, at least 0.17 from CRACK
POINTS = (np.linspace(-0.8 * L, 0.8 * L, 6)[None, :]
          + 1j * np.linspace(-0.8 * H, 0.8 * H, 6)[:, None]).ravel()
CRACK = Crack.from_center(0.03 + 0.02j, 0.3, 0.3)
#: tip 0.045 from the right edge: its tip enrichment reaches that loaded edge's nodes
EDGE_CRACK = Crack(0.955 + 0.45j, 0.6 + 0.5j)
SHEARED = Loads(top=Traction(1.0, 0.3), bottom=Traction(1.0, 0.3), left=Traction(0.2, 0.3),
                right=Traction(0.2, 0.3))  # a uniform stress (0.2, 1, 0.3): in equilibrium
#: case: loads, crack, the bar on the strain misfit F at mesh 0.06 (measured in brackets)
CASES = {
    "tractions with shear": (SHEARED, CRACK, 2.0e-4),  # (1.60e-4)
    "tractions, enriched loaded edge": (SHEARED, EDGE_CRACK, 1.3e-4),  # (1.04e-4)
    "clamped jaw of given force, fixed": (
        Loads(top=Grip("clamped", force=2.0), bottom=Grip("fixed")), CRACK, 3.0e-4),  # (2.67e-4)
    "clamped jaw of given displacement, fixed": (
        Loads(top=Grip("clamped", displacement=0.05), bottom=Grip("fixed")), CRACK,
        3.0e-4),  # (2.62e-4)
    "sliding jaw of given force, clamped at 0": (
        Loads(top=Grip("sliding", force=2.0), bottom=Grip("clamped", displacement=0.0)), CRACK,
        3.0e-4),  # (2.59e-4)
}
#: the pre-change fitness against the shipped FE data and K_I at tip_plus, mesh 0.06
PAPER = {1: (7.032495855993123e-05, 1.0800426168931239),
         3: (7.845801850442312e-05, 0.8123460198398751)}


def rectangle(loads: Loads) -> Problem:
    return Problem(Plate(L=L, H=H, loads=loads), Sensors(POINTS))


def misfit(model: np.ndarray, reference: np.ndarray) -> float:
    """``sum |x - x_ref|^2 / sum |x_ref|^2``."""
    return float(np.sum((model - reference) ** 2) / np.sum(reference**2))


@pytest.mark.skipif(not data_path(1).is_file() or not data_path(3).is_file(),
                    reason="reference FE data not shipped")
@pytest.mark.parametrize("number", [1, 3])
def test_paper_plate_unchanged(number):
    """The paper's plate under the generalised loads: the fitness against the shipped FE
    data and K_I are those of the square-only code (bitwise in fact, checked by hand)."""
    exp = experiment(number)
    res = XFEMModel(exp.problem).evaluate([exp.crack])
    F, k_i = PAPER[number]
    assert float(fitness(res.strains[0], exp.problem.sensors.strains)) == pytest.approx(F, rel=1e-9)
    assert res.sif[0, 0, 0] == pytest.approx(k_i, rel=1e-9)


def test_paper_load_spelled_out_is_the_paper():
    """``Loads.tension`` given on the square is the paper's plate, to the bit."""
    exp = experiment(3, load_data=False)
    paper = XFEMModel(exp.problem).evaluate([exp.crack])
    spelled = Problem(Plate(loads=Loads.tension(1.0)), exp.problem.sensors)
    res = XFEMModel(spelled).evaluate([exp.crack])
    for key in ("strains", "displacements", "sif"):
        assert np.array_equal(getattr(res, key), getattr(paper, key)), key


def test_tiling():
    """Squares keep ``n = round(2 / mesh_size)``; the 2 x 3 plate takes the nearest size
    whose 2H / h is whole; a height no square size near the mesh size tiles is refused."""
    for ms in (0.25, 0.1, 0.06, 0.045, 0.03, 0.015):
        assert tiling(Plate(), ms) == (round(2 / ms),) * 2
    assert tiling(Plate(L=L, H=H), 0.06) == (34, 51)  # 33 elements give 49.5 up
    m = XFEMModel(rectangle(SHEARED))
    assert (m.nx, m.ny, m.h) == (34, 51, 2 * L / 34)
    assert m.xy[-1] == pytest.approx(L + 1j * H, abs=1e-12)
    with pytest.raises(ValueError, match=r"no square element .* tiles the plate \[-1, 1\] x "
                                         r"\[-1.2345, 1.2345\]"):
        XFEMModel(Problem(Plate(H=1.2345), Sensors(np.array([0j]))), mesh_size=0.06)


@pytest.mark.parametrize("name", list(CASES))
def test_matches_reference_fe(name):
    """Strain misfit F against the reference FE below its bar at mesh 0.06, three times
    smaller at 0.03; displacements (no rigid motion removed in grips) and each jaw's
    displacement agree too. The FE (h_boundary 0.05 L) is within 1e-6 of a 5x finer one."""
    loads, crack, bar = CASES[name]
    fe = solve(Plate(L=L, H=H, loads=loads), crack, h_tip=1e-3, h_boundary=0.05)
    e_fe, u_fe = fe.at(POINTS)
    F = {}
    for ms in (0.06, 0.03):
        model = XFEMModel(rectangle(loads), mesh_size=ms)
        sol = model.solve(crack)
        u, e = sol.fields(POINTS)
        F[ms] = misfit(e, e_fe)
        assert misfit(u, u_fe) < 1e-4, (ms, misfit(u, u_fe))
        assert set(sol.jaws) == {g for g, j in loads.grips.items() if j.force is not None}
        for edge, v in sol.jaws.items():
            assert v == pytest.approx(fe.jaws[edge].displacement, rel=5e-3), edge
    assert F[0.06] < bar, F
    assert F[0.03] < F[0.06] / 3, F


@pytest.mark.parametrize("kind", ["clamped", "sliding"])
def test_jaw_of_force_is_the_jaw_of_its_displacement(kind):
    """A crack 1.5 elements below a jaw (its enriched dofs coupled to the jaw's dofs): the
    jaw of given force and the jaw given the displacement it found give the same solution,
    and the grips hold the edges (u along a clamped edge 0, u_n the jaw's displacement)."""
    h = 2 * L / 34
    crack = Crack(0.31 + (H - 1.5 * h) * 1j, -0.2 + 1.1j)
    bottom = Grip("clamped", displacement=-0.01)  # pushed in: u_y = +0.01
    by_force = XFEMModel(rectangle(Loads(top=Grip(kind, force=2.0), bottom=bottom))).solve(crack)
    V = by_force.jaws["top"]
    given = Loads(top=Grip(kind, displacement=V), bottom=bottom)
    by_disp = XFEMModel(rectangle(given)).solve(crack)
    (u_f, e_f), (u_d, e_d) = by_force.fields(POINTS), by_disp.fields(POINTS)
    np.testing.assert_allclose(e_d, e_f, atol=1e-12 * np.abs(e_f).max())
    np.testing.assert_allclose(u_d, u_f, atol=1e-12)
    np.testing.assert_allclose(by_disp.sif(), by_force.sif(), atol=1e-12)
    x = np.linspace(-L, L, 7)
    u_top, _ = by_force.fields(x + 1j * H)
    u_bottom, _ = by_force.fields(x - 1j * H)
    np.testing.assert_allclose(u_top[:, 1], V, atol=1e-12)
    np.testing.assert_allclose(u_bottom, np.broadcast_to([0.0, 0.01], (7, 2)), atol=1e-12)
    if kind == "clamped":
        np.testing.assert_allclose(u_top[:, 0], 0.0, atol=1e-12)
    else:  # a sliding jaw lets the edge contract
        assert np.abs(u_top[1:-1, 0]).min() > 1e-3


def test_refuses_crack_next_to_jaw():
    """A crack whose tip enrichment reaches a gripped edge's nodes is refused by name; the
    same crack under tractions is solved (its enriched dofs loaded)."""
    crack = Crack(0.2 + (H - 0.03) * 1j, -0.2 + 1.2j)
    gripped = rectangle(Loads(top=Grip("fixed"), bottom=Grip("clamped", force=-1.0)))
    with pytest.raises(ValueError, match="reaches the nodes of the fixed jaw on the top edge"):
        XFEMModel(gripped).evaluate([crack])
    res = XFEMModel(rectangle(SHEARED)).evaluate([crack])
    assert np.isfinite(res.strains).all() and math.isfinite(res.sif.sum())
