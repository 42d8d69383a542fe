"""A user's specimen (issue 21, part 1): rectangles, E and nu, units, tractions on every edge
and grips, in the problem JSON, the reference FE and the Trefftz model."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from holocrack.fem import solve
from holocrack.loads import Grip, Loads, Traction
from holocrack.objective import fitness
from holocrack.problem import Crack, Plate, Problem, Sensors
from holocrack.problem_io import read_problem, read_units, write_problem
from holocrack.specimen_cases import PLATES, example, grid, load
from holocrack.trefftz import TrefftzModel

COARSE = {"h_boundary": 0.05, "h_tip": 1e-3}


# --- the loads and the plate -------------------------------------------------------------

@pytest.mark.parametrize("loads, message", [
    (dict(top=Traction(1.0)), "not in equilibrium (resultant force (0, 2)"),
    (dict(top=Traction(0, 1.0), bottom=Traction(0, 1.0)), "not in equilibrium"),
    (dict(), "every edge is free"),
    (dict(top=Grip("fixed"), bottom=Grip("fixed")), "no strain"),
    (dict(top=Grip("clamped", force=1.0), bottom=Grip("clamped", force=1.0)), "free to move in y"),
    (dict(top=Grip("sliding", displacement=0.1), bottom=Grip("sliding", displacement=0.0)),
     "free to move in x"),
    (dict(top=Grip("clamped", force=1.0), left=Grip("fixed")),
     "the top jaw (clamped) moves its corner with the left edge"),
])  # fmt: skip
def test_loads_no_model_can_solve_are_refused_by_name(loads, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        Plate(loads=Loads(**loads))


@pytest.mark.parametrize("kwargs, message", [
    (dict(kind="glued"), "Grip.kind must be one of"),
    (dict(kind="fixed", force=1.0), "takes no force"),
    (dict(kind="clamped"), "exactly one of displacement and force"),
    (dict(kind="sliding", force=1.0, displacement=0.1), "exactly one"),
    (dict(kind="clamped", force=math.nan), "Grip.force must be a finite number"),
])  # fmt: skip
def test_a_bad_grip_is_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Grip(**kwargs)


def test_a_uniform_stress_is_in_equilibrium_and_its_tractions_are_sigma_n():
    """The same numbers on opposite edges are a uniform stress state: the tractions are
    ``sigma n`` with the outward normals, and they balance (pure shear included)."""
    t = Traction(2.0, 0.5)
    assert [t.vector(e) for e in ("top", "bottom", "left", "right")] == [
        (0.5, 2.0), (-0.5, -2.0), (-2.0, -0.5), (2.0, 0.5)]
    shear = Traction(0.0, 1.0)
    Plate(H=2.0, loads=Loads(top=shear, bottom=shear, left=shear, right=shear))


def test_the_papers_plate_keeps_its_keys_and_every_plate_round_trips():
    assert Plate().to_dict() == {"L": 1.0, "lam": 1.0, "mu": 1.0, "plane": "stress", "traction": 1.0}
    assert Plate().is_paper and not Plate(H=1.5).is_paper
    for name in PLATES:
        p = example(name)
        assert Plate.from_dict(json.loads(json.dumps(p.to_dict()))) == p
    with pytest.raises(ValueError, match="either traction .* or loads"):
        Plate(traction=1.0, loads=Loads.tension(1.0))


def test_models_of_the_papers_plate_only_refuse_a_specimen_by_name():
    from holocrack.hnn import HNNModel

    problem = Problem(example("grips_force"), Sensors(np.array([1.0 + 2.0j])))
    with pytest.raises(ValueError, match="the HNN models the paper's plate only"):
        HNNModel(problem)


# --- the problem JSON --------------------------------------------------------------------

def test_every_example_problem_reads_in_its_units(tmp_path):
    from importlib import resources

    folder = resources.files("holocrack") / "data" / "examples"
    names = sorted(p.name for p in folder.iterdir() if p.name.endswith(".json"))
    assert names == sorted(["paper.json", *(f"{n}.json" for n in PLATES)])
    plate, search, _ = read_problem(folder / "grips_force.json")
    assert (plate.L, plate.H) == (50.0, 75.0)
    assert plate.E == pytest.approx(70000.0, rel=1e-12) and plate.nu == pytest.approx(0.33)
    assert plate.loads.top == Grip("clamped", force=4000.0)  # 8000 N over 2 mm
    assert (search.x_max, search.y_max, search.min_length) == (40.0, 60.0, 5.0)
    assert read_units(folder / "grips_force.json").sif == "MPa sqrt(mm)"
    tractions = read_problem(folder / "tractions.json")[0].loads
    assert tractions.left == Traction(0.0, 10.0)  # 3000 N over 150 mm x 2 mm
    # written and read back
    write_problem(tmp_path / "p.json", plate, search)
    assert read_problem(tmp_path / "p.json")[:2] == (plate, search)


GOOD = {"plate": {"width": 100, "height": 150, "thickness": 2},
        "material": {"E": 70000, "nu": 0.33},
        "edges": {"top": {"grip": {"kind": "clamped", "force": 8000}},
                  "bottom": {"grip": {"kind": "fixed"}}}}


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["plate"].pop("height"), "plate.height: missing"),
    (lambda d: d["plate"].update(L=1.0), "plate.L: give either L"),
    (lambda d: d["plate"].update(width=-1), "plate.width: expected a positive number"),
    (lambda d: d["material"].pop("nu"), "material.nu: missing"),
    (lambda d: d["material"].update(lam=1.0), "material: give either lam and mu or E and nu"),
    (lambda d: d["material"].update(nu=0.5), r"material.nu: Poisson's ratio must lie in \(-1, 0.5\)"),
    (lambda d: d["plate"].pop("thickness"), "edges.top.grip: a force needs plate.thickness"),
    (lambda d: d["edges"].update(middle={}), "edges.middle: unknown field"),
    (lambda d: d["edges"]["top"]["grip"].update(speed=1), "edges.top.grip.speed: unknown field"),
    (lambda d: d["edges"]["top"]["grip"].update(kind="glued"), "edges.top.grip: Grip.kind"),
    (lambda d: d["edges"].update(left={"pressure": 1}), "edges.left: expected one of"),
    (lambda d: d.update(load={"traction": 1.0}), "field load: give either load"),
    (lambda d: d["edges"].update(bottom={"traction": {"normal": 1.0}}), "free to move in y"),
    (lambda d: d.update(units={"length": 3}), "units.length: expected a unit's name"),
])  # fmt: skip
def test_each_bad_field_of_a_specimen_is_named(tmp_path, edit, message):
    doc = json.loads(json.dumps(GOOD))
    edit(doc)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=message) as e:
        read_units(path)
    assert str(path) in str(e.value)


# --- the reference FE --------------------------------------------------------------------

def test_the_fe_in_clamped_grips_far_from_the_jaws_is_the_uniaxial_strain():
    """Saint-Venant: halfway up a strip four widths tall, held in a clamped jaw pulled by
    ``F`` above a fixed one, the strains are the uniaxial ``F / (2L E)`` (``-nu`` across);
    the fixed jaw's reaction balances the force."""
    plate = Plate(L=0.5, H=2.0, lam=1.0, mu=1.0, loads=Loads(top=Grip("clamped", force=1.0),
                                                             bottom=Grip("fixed")))
    sol = solve(plate, Crack(0.45 + 1.0j, 0.40 + 1.0j), **COARSE)
    eps, _ = sol.at(np.array([-0.3 + 0.0j, 0.0j, 0.3 + 0.0j]))
    s = 1.0 / (2 * plate.L)
    np.testing.assert_allclose(eps[:, 1], s / plate.E, rtol=2e-3)
    np.testing.assert_allclose(eps[:, 0], -plate.nu * s / plate.E, rtol=2e-2)
    assert sol.jaws["top"].force == 1.0 and sol.jaws["bottom"].force == pytest.approx(1.0, rel=1e-9)
    # the jaw's travel: the strip's stretch, a little less where the jaws stop the contraction
    assert 0.98 < sol.jaws["top"].displacement / (2 * plate.H * s / plate.E) < 1.0


def test_a_plate_in_mm_and_the_same_in_m_give_equal_strains_and_k_scaled_by_sqrt_1000():
    plate_mm = example("grips_force")
    scale = 1000.0
    loads_m = Loads(top=Grip("clamped", force=plate_mm.loads.top.force / scale),
                    bottom=Grip("fixed"))
    plate_m = Plate(L=plate_mm.L / scale, H=plate_mm.H / scale, lam=plate_mm.lam,
                    mu=plate_mm.mu, loads=loads_m)
    crack = Crack(15 + 10j, -12 - 5j)
    z = grid(plate_mm)
    out = []
    for plate, s in ((plate_mm, 1.0), (plate_m, scale)):
        crack_s = Crack(crack.tip_plus / s, crack.tip_minus / s)
        out.append(TrefftzModel(Problem(plate, Sensors(z / s))).evaluate([crack_s]))
    # equal to the model's accuracy in grips (a relative boundary residual of 4e-4 at
    # degree 64; the two least-squares solves round differently)
    eps = out[0].strains
    assert np.max(np.abs(out[1].strains - eps)) <= 1e-4 * np.max(np.abs(eps))
    np.testing.assert_allclose(out[1].sif * math.sqrt(scale), out[0].sif, rtol=1e-4)
    u = out[0].displacements
    assert np.max(np.abs(out[1].displacements * scale - u)) <= 1e-4 * np.max(np.abs(u))


# --- the Trefftz model against the shipped reference FE ----------------------------------

@pytest.mark.parametrize("name", PLATES)
def test_trefftz_meets_the_reference_fe_of_a_specimen_at_five_cracks(name):
    """F at most 1e-6 (issue 21's bar) at the 24 sensors of the 6 x 6 grid more than 0.2 of
    the half height from the jaws' edges (measured: 1.6e-8 to 8.2e-7); at all 36, the rows
    7.5 mm from the jaws included, at most 3e-6 (measured in grips: 5.8e-7 to 2.7e-6, where
    a jaw's corner is singular and the polynomials converge slowly); K within 1e-3 of the
    largest (measured: 1e-4 under tractions, up to 5e-4 in grips, where the two models'
    K differ by their slow convergence at the jaws) and the jaws' displacements within 1e-4
    relative."""
    plate, z, cases = load(name)
    inner = np.abs(z.imag) < 0.8 * plate.H
    cracks = [c["crack"] for c in cases]
    r = TrefftzModel(Problem(plate, Sensors(z))).evaluate(cracks)
    near = TrefftzModel(Problem(plate, Sensors(z[inner]))).evaluate(cracks, outputs=("strains",))
    for k, c in enumerate(cases):
        assert fitness(near.strains[k], c["strains"][inner]) <= 1e-6, (name, k)
        assert fitness(r.strains[k], c["strains"]) <= 3e-6, (name, k)
        assert np.max(np.abs(r.sif[k] - c["sif"])) <= 1e-3 * np.max(np.abs(c["sif"])), (name, k)
        forced = [e for e, g in plate.edge_loads.grips.items() if g.force is not None]
        for edge, v in zip(forced, r.states[k].jaws):
            assert v == pytest.approx(c["jaws"][edge]["displacement"], rel=1e-4)
