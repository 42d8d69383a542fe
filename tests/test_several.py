"""How many cracks (issue 23, part 3): the parts of the count, and the count on one crack's
reference FE data (two cracks': test_several_pair)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from holocrack import Crack, experiment
from holocrack.multi_cases import problem
from holocrack.objective import detection_error
from holocrack.several import _distinct, _forms, _split, count_cracks, uncracked_strains


def test_the_uncracked_strains_are_the_uniaxial_closed_form():
    p = experiment(1).problem
    plate = p.plate
    eps = uncracked_strains(p)
    assert eps.shape == (10, 3)
    assert np.allclose(eps, [-plate.nu * plate.traction / plate.E, plate.traction / plate.E, 0.0],
                       rtol=1e-14, atol=0)  # plane stress  # fmt: skip


def test_a_pair_has_eight_forms_and_equal_forms_count_once():
    a, b = np.array([0.1, 0.2, 0.3, 0.4]), np.array([-0.5, -0.6, -0.7, -0.8])
    p = np.r_[a, b]
    forms = _forms(p)
    assert len({f.tobytes() for f in forms}) == 8
    assert any(np.array_equal(f, np.r_[b[2:], b[:2], a]) for f in forms)
    population = np.stack([p, np.r_[b, a[2:], a[:2]], p + 0.2])
    chosen = _distinct(population, np.array([1.0, 0.5, 2.0]), 3, 1.0)
    assert len(chosen) == 2 and np.array_equal(chosen[0], population[1])


def test_the_split_seeds_of_one_crack():
    c = Crack(-0.3 + 0j, 0.3 + 0j)
    seeds = _split(c, 1.0)
    level = seeds[0]  # the first offset, level: copies 0.06 L above and below, as long
    assert np.allclose(level, [-0.3, -0.06, 0.3, -0.06, -0.3, 0.06, 0.3, 0.06], atol=1e-15)
    halves = seeds[-1]
    assert np.allclose(halves, [-0.3, 0.0, -0.03, 0.0, 0.03, 0.0, 0.3, 0.0], atol=1e-15)


@pytest.mark.parametrize("noise", [0.0, -0.01, 1.5])
def test_a_noise_level_is_needed(noise):
    p = experiment(1).problem
    with pytest.raises(ValueError, match="noise"):
        count_cracks(p, p.sensors.strains, noise)


def test_one_crack_is_not_reported_as_two():
    """Experiment I's reference data (noise free), counted at an assumed 1 % noise."""
    e = experiment(1)
    r = count_cracks(e.problem, e.problem.sensors.strains, 0.01)
    assert r.decision.decided and r.decision.best.kinds == ("internal",) and r.adequate
    assert detection_error(r.cracks[0], e.crack) <= 1e-3


def test_the_count_on_the_command_line_refuses_what_it_does_not_take(capsys):
    from holocrack import cli

    assert cli.main(["detect", "--experiment", "1", "--count", "--posterior", "--plot", "c.png"]) == 2
    assert "--count does not go with --posterior, --plot" in capsys.readouterr().err
    for given in (["--strategy", "ga-xfem"], ["--max-generations", "5"], ["--no-refine"]):
        assert cli.main(["detect", "--experiment", "1", "--count", *given]) == 2
        assert f"--count does not go with {given[0].replace('no-', '')}" in capsys.readouterr().err


def _count(pair, chi2s):
    """A count on 108 values decided from constructed chi-squares of no crack, one internal,
    one edge (mouth on the left edge), two internal cracks, that edge crack and the pair's
    second crack, and two edge cracks (the second's mouth on the bottom)."""
    from holocrack.edge import EdgeCrack
    from holocrack.hypotheses import Hypothesis, bic_log_evidence, decide
    from holocrack.several import CrackCount

    edge, other = EdgeCrack(-1.0 + 0.2j, -0.6 + 0.25j), EdgeCrack(0.3 - 1.0j, 0.35 - 0.7j)
    kinds = [(), ("internal",), ("edge",), ("internal", "internal"), ("edge", "internal"), ("edge", "edge")]
    fits = dict(zip(kinds, [(), pair[:1], (edge,), pair, (edge, pair[1]), (edge, other)]))
    chi2 = dict(zip(kinds, chi2s))
    hyps = [Hypothesis(k, bic_log_evidence(chi2[k], 108, Hypothesis(k, 0.0).parameters),
                       method="bic") for k in kinds]  # fmt: skip
    return CrackCount(decide(hyps), fits, chi2, dict(zip(kinds, [0.0, 2.0, 20.0, 50.0, 40.0, 20.0])), 108)


def test_the_count_outcome_is_the_decision_first_and_strict_json(capsys):
    import json

    from holocrack.cli_count import _print_text, count_outcome
    pair = (Crack(-0.5 + 0.3j, -0.2 + 0.35j), Crack(0.2 - 0.4j, 0.55 - 0.3j))
    r = _count(pair, [5000.0, 800.0, 900.0, 30.0, 600.0, 700.0])
    out = json.loads(json.dumps(count_outcome(r, 0.01, "given"), allow_nan=False))
    assert out["adequacy"]["adequate"] and out["adequacy"]["p_value"] > 0.99  # chi2 30, 100 dof
    assert out["decision"]["decided"] and out["decision"]["best"] == "two cracks (internal, internal)"
    assert [h["cracks"] for h in out["hypotheses"]] == [0, 1, 1, 2, 2, 2]
    assert out["hypotheses"][2]["fit"] == [[[-1.0, 0.2], [-0.6, 0.25]]]  # an edge crack: mouth first
    assert out["cracks"][1] == {"kind": "internal", "endpoints": [[0.2, -0.4], [0.55, -0.3]]}
    _print_text(out)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("decision      The data decide: two cracks")
    assert lines[1] == "noise         0.01 (given by the problem JSON)"
    assert lines[-1] == "crack 2       internal: z+ = (0.2000, -0.4000), z- = (0.5500, -0.3000)"
    # an edge crack beside an internal one decided (its chi-square 20 below the internal
    # pair's, with 7 unknowns against 8): the edge crack first, its mouth first
    mixed = count_outcome(_count(pair, [5000.0, 800.0, 900.0, 50.0, 30.0, 700.0]), 0.01, "given")
    assert mixed["decision"]["best"] == "two cracks (edge, internal)"
    assert mixed["cracks"][0] == {"kind": "edge", "endpoints": [[-1.0, 0.2], [-0.6, 0.25]]}
    assert mixed["cracks"][1]["kind"] == "internal"


def test_a_decided_fit_that_does_not_explain_the_data_is_said_first(capsys):
    """As the near pair at 5 % noise came out (two cracks decided, at chi-square 848 for
    108 values: the search missed the pair): the count says first not to trust the cracks."""
    from holocrack.cli_count import _print_text, count_outcome
    pair = (Crack(-0.5 + 0.3j, -0.2 + 0.35j), Crack(0.2 - 0.4j, 0.55 - 0.3j))
    r = _count(pair, [16849.0, 5128.0, 6000.0, 848.0, 5000.0, 5000.0])
    assert r.decision.decided and not r.adequate and r.p_value < 1e-100
    _print_text(count_outcome(r, 0.05, "given"))
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("WARNING: The decided cracks do not explain the data (chi-square test, p = ")


@pytest.mark.parametrize("index", [0, 1])
def test_an_edge_crack_is_fitted_by_its_mouth_depth_and_angle(index):
    """The count's edge hypothesis (:func:`holocrack.edge_search.fit_edge_crack`) on the
    one-tip Trefftz model's own data of a random edge crack, noise free, on the 6 x 6 grid:
    the crack back to 1e-3 L (the refinement's degree is frozen at its start, so the fit
    stops short of round-off: measured 1e-4 L). The second is short (depth 0.16 L): its
    scan point ranks 31st by chi-square, first by the robust cost (the fit was 1.65 L off
    when the scan ranked by chi-square alone)."""
    from holocrack.edge_search import fit_edge_crack
    from holocrack.edge_study import random_edge_cracks
    from holocrack.trefftz_edge import EdgeTrefftzModel

    p = problem("grid")
    truth = random_edge_cracks(2, 0)[index]
    data = EdgeTrefftzModel(p).evaluate([truth], outputs=("strains",)).strains[0]
    crack, chi2 = fit_edge_crack(p, data, 0.01)
    assert np.max(np.abs(crack.as_array() - truth.as_array())) <= 1e-3
    assert chi2 <= 10.0


def test_an_edge_crack_reads_back_from_its_arc_length_depth_and_angle():
    """``edge_parameters`` inverts ``edge_crack`` on every side; an internal crack near the
    top edge stands for the edge cracks from either tip to the top (its nearest side)."""
    from holocrack.edge import EdgeCrack
    from holocrack.edge_search import edge_crack, edge_parameters, starts_from

    for p in ([0.7, 0.3, 0.4], [2.9, 0.5, -0.6], [4.6, 0.2, 0.0], [7.1, 0.9, 1.0]):
        assert np.allclose(edge_parameters(edge_crack(np.array(p), 1.0), 1.0), p, atol=1e-12)
    starts = starts_from(Crack(0.1 + 0.9j, 0.3 + 0.5j), 1.0)
    assert starts == [EdgeCrack(0.3 + 1j, 0.1 + 0.9j), EdgeCrack(0.1 + 1j, 0.3 + 0.5j)]


def test_a_missed_single_crack_is_found_again_from_the_pairs_cracks():
    """Where the GA's one-crack fit missed, the single crack refined from a crack of the
    two-crack fit wins back the one-crack hypothesis (:func:`holocrack.several._best_single`):
    on the Trefftz model's own data of one crack, a far wrong fit is replaced by the crack
    refined from the pair's first crack (0.01 L off the truth) to 1e-4 L, its chi-square
    below 1 (the several-crack model's against the single crack's); a better fit is kept."""
    from holocrack.several import _best_single, _chi2
    from holocrack.trefftz import TrefftzModel

    p = problem("grid")
    truth = Crack(-0.3 + 0.21j, 0.25 + 0.33j)
    data = TrefftzModel(p).evaluate([truth], outputs=("strains",)).strains[0]
    wrong = (Crack(0.2 - 0.6j, 0.6 - 0.5j),)
    pair = (Crack(truth.tip_plus + 0.01, truth.tip_minus), Crack(0.5 - 0.7j, 0.7 - 0.6j))
    (crack,), x = _best_single(p, data, 0.01, (wrong, _chi2(p, data, 0.01, wrong)), pair)
    assert detection_error(crack, truth) < 1e-4 and x < 1.0  # 108 values: the two models' gap
    kept = _best_single(p, data, 0.01, ((truth,), 0.0), pair)
    assert kept == ((truth,), 0.0)


def test_the_most_cracks_bounds_the_hypotheses(capsys):
    """``--max-cracks 1`` on experiment I: no crack, one internal and one edge crack, the
    internal one decided; 0 tests the uncracked plate alone, which does not explain cracked
    data; a bad bound, or one without ``--count``, is refused by name."""
    import json

    from holocrack import cli

    assert cli.main(["detect", "--experiment", "1", "--count", "--max-cracks", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [h["kinds"] for h in out["hypotheses"]] == [[], ["internal"], ["edge"]]
    assert out["decision"]["decided"] and [c["kind"] for c in out["cracks"]] == ["internal"]
    e = experiment(1)
    alone = count_cracks(e.problem, e.problem.sensors.strains, 0.01, max_cracks=0)
    assert list(alone.fits) == [()] and alone.decision.decided and not alone.adequate
    for bad in (3, -1, True, 1.5):
        with pytest.raises(ValueError, match=f"max_cracks must be 0, 1 or 2 .*got {bad!r}"):
            count_cracks(e.problem, e.problem.sensors.strains, 0.01, max_cracks=bad)
    assert cli.main(["detect", "--experiment", "1", "--max-cracks", "1"]) == 2
    assert "--max-cracks goes with --count" in capsys.readouterr().err


def test_the_second_crack_is_found_where_the_cracks_interact():
    """The count study's two-crack configuration 5 (index 4): a crack along the load whose
    lower tip lies 0.06 L from the other crack's faces. Beside the other crack, the search
    puts the second within 0.1 L (measured 0.073 L; the joint least squares then takes the
    pair to 0.0052 L); the single-crack detection on the residual, taking the cracks' fields
    as superposed, put it 0.50 L away (the search before this one)."""
    from holocrack.calibration import layout_problem
    from holocrack.count_study import configurations
    from holocrack.fem import solve
    from holocrack.problem import Plate
    from holocrack.several import _second_crack

    weak, strong = configurations("two", 10)[4]
    p = layout_problem("grid", Plate())
    strains = solve(p.plate, [weak, strong]).at(p.sensors.z)[0]
    found = _second_crack(p, strains, 0.01, strong, 0)
    assert detection_error(found, weak) <= 0.1


def test_the_data_leave_no_room_for_a_crack_that_cannot_outweigh_a_closer_fit():
    """``room``: a perfect fit of more unknowns gains at most half the closer fit's chi-square
    and pays at least Schwarz's ``e/2 log N`` for its ``e`` extra unknowns; no room where that
    leaves it under ROOM (0.01) of the closer fit's probability. 30 data, one internal crack
    against an edge crack beside it (3 more unknowns): room from chi-square
    ``2 (3/2 log 30 + log 0.01) = 1.0929`` on."""
    from holocrack.several import ROOM, room

    assert ROOM == 0.01
    edge_internal, edge = ("edge", "internal"), ("edge",)
    bar = 3.0 * math.log(30.0) + 2.0 * math.log(0.01)
    assert room({(): 9e4, ("internal",): bar + 1e-9, edge: 8e4}, edge_internal, 30)
    assert not room({(): 9e4, ("internal",): bar - 1e-9, edge: 8e4}, edge_internal, 30)
    assert not room({(): 9e4, ("internal",): 50.0, edge: 0.5}, edge_internal, 30)  # 4 more than the edge's
    assert room({(): 9e4, ("internal",): 50.0, edge: 8e4, ("internal", "internal"): 0.0}, edge_internal, 30)
    assert not room({(): 0.0}, edge, 30)  # an uncracked fit of chi-square 0
