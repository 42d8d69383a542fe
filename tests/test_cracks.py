"""Several cracks (issue 23): the configuration's rules, the reference FE with several
cracks and its shipped data, and the Trefftz model of several cracks against them."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from holocrack import Crack, experiment
from holocrack.cracks import check_cracks, segment_distance
from holocrack.edge import EdgeCrack
from holocrack.edge_fem import solve_edge, tada_sen
from holocrack.fem import solve
from holocrack.multi_cases import CONFIGURATIONS, load, make_multi_data, problem
from holocrack.objective import fitness
from holocrack.trefftz import TrefftzModel
from holocrack.trefftz_cracks import CracksTrefftz
from holocrack.trefftz_edge import EdgeTrefftzModel

PAIR = (Crack(-0.5 + 0.3j, -0.2 + 0.35j), Crack(0.2 - 0.4j, 0.55 - 0.3j))


@pytest.mark.parametrize(("p", "q", "expected"), [
    (Crack(-0.3 + 0.06j, 0.1 + 0.06j), Crack(-0.1 - 0.06j, 0.3 - 0.06j), 0.12),  # parallel
    (Crack(-0.62 + 0j, -0.1 + 0j), Crack(0.1 + 0j, 0.62 + 0j), 0.2),  # collinear
    (Crack(-0.5 + 0j, 0.5 + 0j), Crack(0 - 0.5j, 0 + 0.5j), 0.0),  # crossing
    (Crack(-0.5 + 0j, 0.5 + 0j), Crack(0.2 + 0.1j, 0.2 + 0.5j), 0.1),  # a tip above a crack
    (Crack(0j, 0.3 + 0.4j), Crack(0.6 + 0.8j, 0.6 + 1.8j), 0.5),  # tip to tip
    (EdgeCrack(-1 + 0j, -0.5 + 0j), Crack(-0.3 - 0.2j, -0.3 + 0.2j), 0.2),  # edge tip to a crack
    (EdgeCrack(-1 + 0j, -0.5 + 0j), Crack(-0.7 + 0.1j, -0.2 + 0.1j), 0.1),  # parallel to an edge crack
    (EdgeCrack(-1 + 0j, -0.5 + 0j), Crack(-0.7 - 0.1j, -0.7 + 0.1j), 0.0),  # crossing it
    (EdgeCrack(-1 + 0j, -0.5 + 0j), EdgeCrack(0.5 - 1j, 0.5 - 0.3j), math.hypot(1.0, 0.3)),
])  # fmt: skip
def test_segment_distance_closed_forms(p, q, expected):
    assert segment_distance(p, q) == pytest.approx(expected, abs=1e-15)
    assert segment_distance(q, p) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(("cracks", "message"), [
    ((), "cracks: a configuration needs at least one crack"),
    ((PAIR[0], "crack"), "cracks[1] must be a Crack or an EdgeCrack, got str"),
    ((PAIR[0], EdgeCrack(-1 + 0j, -0.5 + 0.99j)), "cracks[1]: EdgeCrack.tip (-0.5+0.99j) must lie inside"),
    ((PAIR[0], EdgeCrack(-0.9 + 0j, -0.5 + 0j)), "cracks[1]: EdgeCrack.mouth (-0.9+0j) must lie on one edge"),
    ((EdgeCrack(-1 + 0j, -0.5 + 0j), Crack(-0.7 - 0.1j, -0.7 + 0.1j)), "cracks[0] and cracks[1] cross"),
    ((PAIR[0], Crack(0.5 + 0j, 0.995 + 0j)), "cracks[1] tip (0.995+0j) is 0.005 from the plate's boundary"),
    ((Crack(-0.5 + 0j, 0.5 + 0j), Crack(0 - 0.5j, 0 + 0.5j)), "cracks[0] and cracks[1] cross"),
    ((Crack(-0.5 + 0j, 0.5 + 0j), Crack(-0.5 + 0.01j, 0.5 + 0.01j)),
     "cracks[0] and cracks[1] are 0.01 apart"),
])  # fmt: skip
def test_inadmissible_configurations_are_refused_by_name(cracks, message):
    with pytest.raises(ValueError) as e:
        check_cracks(experiment(1, load_data=False).problem, cracks)
    assert str(e.value).startswith(message)


def test_the_fe_of_one_crack_in_a_list_is_the_fe_of_that_crack():
    e = experiment(1, load_data=False)
    mesh = {"h_boundary": 0.05, "h_tip": 2e-3}
    one, listed = solve(e.problem.plate, e.crack, **mesh), solve(e.problem.plate, [e.crack], **mesh)
    assert listed.sif.shape == (1, 2, 2) and np.array_equal(listed.sif[0], one.sif)
    assert np.array_equal(listed.at(e.problem.sensors.z)[0], one.at(e.problem.sensors.z)[0])


def test_the_fe_refuses_cracks_it_cannot_part():
    plate = experiment(1, load_data=False).problem.plate
    with pytest.raises(ValueError, match=r"cracks 0 and 1 are 0\.0001 apart, less than 2 h_tip"):
        solve(plate, [Crack(-0.5 + 0j, 0.5 + 0j), Crack(-0.5 + 1e-4j, 0.5 + 1e-4j)], h_tip=1e-3)
    sol = solve(plate, PAIR, h_boundary=0.05, h_tip=2e-3)
    with pytest.raises(ValueError, match="lies on a crack"):
        sol.at(np.array([PAIR[1].z_c]))


def test_the_shipped_data_are_what_make_reference_writes(tmp_path):
    make_multi_data(tmp_path, names=("stacked",))
    shipped = load("stacked")
    again = load("stacked", tmp_path)
    assert again[0] == shipped[0]
    for lay in shipped[1]:
        assert np.allclose(again[1][lay], shipped[1][lay], rtol=0, atol=1e-12)
    assert np.allclose(again[2], shipped[2], rtol=0, atol=1e-12)
    assert json.loads((tmp_path / "stacked.json").read_text())["name"] == "stacked"


@pytest.mark.parametrize("name", list(CONFIGURATIONS))
@pytest.mark.parametrize("layout", ["I", "grid"])
def test_the_trefftz_model_of_several_cracks_matches_the_fe(name, layout):
    """Issue 23's bar: F at most 1e-6 against the reference FE (measured 2e-10 to 2.6e-7,
    edge cracks among them included); the SIFs within 2e-4 of the FE's (measured 6e-6 to
    1.3e-4, the FE's own error), NaN at every edge crack's mouth in both."""
    cracks, strains, sif = load(name)
    r = CracksTrefftz(problem(layout)).evaluate([cracks])
    assert fitness(r.strains[0], strains[layout]) <= 1e-6
    assert r.converged[0]
    assert np.array_equal(np.isnan(r.sif[0]), np.isnan(sif))
    assert np.isnan(sif).sum() == 2 * sum(isinstance(c, EdgeCrack) for c in cracks)
    assert np.nanmax(np.abs(r.sif[0] - sif)) <= 2e-4 * np.nanmax(np.abs(sif))


def _face_tractions(fit, crack, n: int = 41) -> np.ndarray:
    """The traction (tx, ty) (2, 2n) on both faces of ``crack`` (1e-9 L off each face),
    at ``n`` points inside its 5-95 % stretch."""
    if isinstance(crack, EdgeCrack):
        a, b = crack.mouth, crack.tip
    else:
        a, b = crack.tip_minus, crack.tip_plus
    t = np.linspace(0.05, 0.95, n)
    normal = 1j * (b - a) / abs(b - a)
    z = a + (b - a) * t
    sxx, syy, sxy = fit.stresses(np.concatenate([z + 1e-9 * normal, z - 1e-9 * normal]))
    nx, ny = normal.real, normal.imag
    return np.array([sxx * nx + sxy * ny, sxy * nx + syy * ny])


@pytest.mark.parametrize("name", ["three", "edges_internal", "near_tip", "edge_near_face"])
def test_every_crack_face_is_traction_free(name):
    """Issue 23: the faces of every crack free, each crack's own term by construction and
    the others' loads cancelled by least squares: the traction on every face at most 1e-3 T
    (measured 3e-6 to 7e-5 T) against the load T on the plate's edges; beside a near tip
    (:mod:`holocrack.trefftz_near`) at most 2e-3 T (measured 5e-4 T and 1.0e-3 T, on the
    near tip's own face 0.03 L from the other crack; without the poles 0.32 T and 0.25 T)."""
    cracks, _, _ = load(name)
    p = problem("grid")
    fit = CracksTrefftz(p).evaluate([cracks]).states[0]
    bar = 2e-3 if name.startswith(("near_tip", "edge_near")) else 1e-3
    for c in cracks:
        assert np.max(np.abs(_face_tractions(fit, c))) <= bar * p.plate.traction


def test_one_crack_is_the_single_crack_model():
    e = experiment(1)
    r = CracksTrefftz(e.problem).evaluate([[e.crack]])
    s = TrefftzModel(e.problem, degree=28).evaluate([e.crack])
    assert fitness(r.strains[0], s.strains[0]) <= 1e-9
    assert np.allclose(r.sif[0, 0], s.sif[0], rtol=0, atol=1e-6)
    assert fitness(r.strains[0], e.problem.sensors.strains) <= 1e-8


@pytest.mark.parametrize("name", ["edge_internal", "two_edges"])  # two_edges: a tip near a side
def test_the_kept_frames_and_blocks_give_the_fits_of_a_cold_start(name, monkeypatch):
    """A least squares' finite differences (each crack moved in turn by its tip), fitted with
    the frames and column blocks kept from the fits before and each again from an empty
    store: the same strains (at degrees ``K - 4`` and ``K``, :meth:`CracksTrefftz.fit`) and
    SIFs, bit for bit; with a small bound the store keeps to it."""
    import holocrack.trefftz_cracks as tc

    truth, strains, _ = load(name)
    p = problem("grid", strains["grid"])
    model = CracksTrefftz(p)

    def moved(c, d):
        if isinstance(c, EdgeCrack):
            return EdgeCrack(c.mouth, c.tip + d)
        return Crack(c.tip_plus + d, c.tip_minus)

    steps = [truth, (moved(truth[0], 1e-4), truth[1]), (truth[0], moved(truth[1], 1e-4j)), truth]

    def outputs(cracks):
        fit, eps = model.fit(cracks, p.sensors.z)
        return eps, fit.sif(), fit.change

    warm = [outputs(c) for c in steps]
    for c, out in zip(steps, warm, strict=True):
        tc._KEPT.clear()
        cold = outputs(c)
        assert np.array_equal(cold[0], out[0]) and np.array_equal(cold[1], out[1], equal_nan=True)
        assert cold[2] == out[2]
    assert not np.array_equal(warm[0][0], warm[1][0]) and not np.array_equal(warm[0][0], warm[2][0])
    assert np.array_equal(warm[0][0], warm[3][0])
    monkeypatch.setattr(tc._KEPT, "limit", 4 * 2**20)
    for d in np.linspace(1e-4, 1e-3, 20):
        model.fit_at((truth[0], moved(truth[1], d)), 12)
        assert 0 < tc._KEPT.size <= tc._KEPT.limit


def test_mirror_symmetric_cracks_have_mirrored_sifs():
    """The stacked pair is its own mirror image in y = 0: K_I equal, K_II opposite (the
    mirror turns each tip's frame over)."""
    cracks, _, _ = load("stacked")
    k = CracksTrefftz(problem("grid")).evaluate([cracks]).sif[0]
    assert np.allclose(k[0, :, 0], k[1, :, 0], rtol=1e-6)
    assert np.allclose(k[0, :, 1], -k[1, :, 1], atol=1e-6)
    # and left-right: both tips of each crack alike
    assert np.allclose(k[:, 0, 0], k[:, 1, 0], rtol=1e-6)


def test_far_apart_small_cracks_do_not_interact():
    """Two short cracks far apart: each has the SIF of its own crack alone, within the
    interaction's order (a / d)^2 = 1e-2 of it (measured: K_I within 5e-4 of it, K_II
    within 4e-4 K_I)."""
    p = problem("I")
    pair = (Crack(-0.55 + 0.4j, -0.45 + 0.4j), Crack(0.45 - 0.4j, 0.55 - 0.4j))
    both = CracksTrefftz(p).evaluate([pair]).sif[0]
    alone = TrefftzModel(p, degree=28).evaluate(list(pair)).sif
    assert np.allclose(both[..., 0], alone[..., 0], rtol=1e-2)
    assert np.allclose(both[..., 1], alone[..., 1], rtol=0, atol=1e-2 * alone[0, 0, 0])
    assert both[0, 0, 0] == pytest.approx(math.sqrt(math.pi * 0.05), rel=0.05)  # T sqrt(pi a)


def test_an_edge_crack_far_from_an_internal_one_is_as_alone():
    """A short edge crack and a short internal crack far apart: each crack's SIF is its
    own alone's, within the interaction's order (a / d)^2 = 1e-2 (measured: K_I within 3e-3,
    K_II within 5e-3 K_I); the edge crack's K_I within 2 % of Tada's strip of the plate's width (a / b =
    0.05; measured 1.2 % above it: the square's finite height), the FE's SIFs of the pair
    within 2e-4 of the model's (measured 5e-5)."""
    p = problem("I")
    edge, crack = EdgeCrack(-1.0 + 0.3j, -0.9 + 0.3j), Crack(0.45 - 0.4j, 0.55 - 0.4j)
    both = CracksTrefftz(p).evaluate([(edge, crack)]).sif[0]
    for k, alone in ((both[0, :1], EdgeTrefftzModel(p).evaluate([edge]).sif[0]),
                     (both[1], TrefftzModel(p, degree=28).evaluate([crack]).sif[0])):  # fmt: skip
        assert np.allclose(k[:, 0], alone[:, 0], rtol=1e-2)
        assert np.allclose(k[:, 1], alone[:, 1], rtol=0, atol=1e-2 * alone[0, 0])
    assert both[0, 0, 0] == pytest.approx(tada_sen(0.05) * math.sqrt(math.pi * 0.1), rel=0.02)
    fe = solve_edge(p.plate, edge, others=(crack,)).sif
    assert np.nanmax(np.abs(fe - both)) <= 2e-4 * np.nanmax(np.abs(fe))


@pytest.mark.parametrize(("call", "message"), [
    (lambda m: m.evaluate([PAIR], outputs=("strains", "displacements")),
     "gives strains and SIFs, not displacements"),
    (lambda m: m.evaluate([PAIR, PAIR[:1]]), "all of the same number of cracks"),
    (lambda m: m.evaluate([PAIR], points=np.array([PAIR[0].z_c])), "lies on the cracks[0]"),
    (lambda m: CracksTrefftz(m.problem, degree=4), "degree must be an integer in [6, 64]"),
])  # fmt: skip
def test_bad_requests_are_refused_by_name(call, message):
    with pytest.raises(ValueError) as e:
        call(CracksTrefftz(problem("I")))
    assert message in str(e.value)


def test_image_cracks_are_the_reflections_across_the_near_sides():
    """A tip within ``IMAGE_GAP L`` of a side gives its crack's mirror image across that
    side, ends in the crack's order (an edge crack's own side too); a crack far from every
    side has none."""
    from holocrack.trefftz_cracks import IMAGE_GAP, images

    assert images([Crack(-0.3 + 0.1j, 0.3 - 0.1j)], 1.0) == []
    near_right = Crack(0.2 + 0.1j, 0.8 + 0.2j)  # 0.2 from the right side
    assert images([near_right], 1.0) == [Crack(1.8 + 0.1j, 1.2 + 0.2j)]
    assert images([near_right], 2.0) == []  # the same crack is far from a larger plate's sides
    corner = EdgeCrack(0.5 - 1j, 0.85 - 0.8j)  # 0.15 from the right side, 0.2 from its own
    assert images([corner], 1.0) == [Crack(1.5 - 1j, 1.15 - 0.8j), Crack(0.5 - 1j, 0.85 - 1.2j)]
    assert images([corner], 1.0, gap=0.18) == [Crack(1.5 - 1j, 1.15 - 0.8j)]
    assert IMAGE_GAP > 0.2


@pytest.fixture(scope="module")
def near_side():
    """The count study's edge crack whose fit had stalled (configuration 9 of the grid's
    random set): its tip 0.2 L from the right side, the crack at 43 degrees to the loaded
    bottom edge; the reference FE's strains at the 6 x 6 grid."""
    crack = EdgeCrack(0.42510307959591986 - 1j, 0.8007320562233744 - 0.5976525401242123j)
    p = problem("grid")
    return crack, p, solve_edge(p.plate, crack).at(p.sensors.z)[0]


def test_image_cracks_fit_a_tip_near_a_side(near_side):
    """Issue 23's bar F <= 1e-6 against the FE: met with the image (measured 7e-7), missed
    by far without it (2e-2: the paired terms cannot hold the image's singularity) and by
    the one-tip model (4e-3)."""
    crack, p, fe = near_side
    with_image = CracksTrefftz(p).evaluate([[crack]])
    without = CracksTrefftz(p, image_gap=0.0).evaluate([[crack]])
    assert fitness(with_image.strains[0], fe) <= 1e-6 and with_image.converged[0]
    assert fitness(without.strains[0], fe) >= 1e-3
    assert fitness(EdgeTrefftzModel(p).evaluate([crack]).strains[0], fe) >= 1e-3


def test_the_edge_search_finds_a_crack_near_a_side(near_side):
    """The count's edge hypothesis on those clean FE strains: within 1e-3 L of the true
    crack (measured 1.7e-4 L; 0.029 L before the image cracks) and explained (chi-square
    0.13 at the 1 % level, 12031 before)."""
    from holocrack.count_study import crack_errors
    from holocrack.edge_search import fit_edge_crack

    crack, p, fe = near_side
    found, chi2 = fit_edge_crack(p, fe, 0.01)
    assert max(crack_errors((crack,), (found,))) <= 1e-3
    assert chi2 <= fe.size
