"""Two cracks of which one or both are edge cracks (issue 23): the mixed hypotheses' fits
on the shipped reference FE data, their refusals and their tip form."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.box import from_tip_form, tip_form, unknowns
from holocrack.count_study import crack_errors
from holocrack.edge import EdgeCrack
from holocrack.multi_cases import load, problem
from holocrack.several_edge import fit_mixed


def test_the_mixed_fit_finds_both_cracks_beside_the_edge_fit():
    """An edge crack and an internal one (the reference FE's strains on the grid, counted at
    an assumed 1 % noise): from the edge crack the one-edge hypothesis would give (the
    truth's mouth moved 0.02 L, its tip 0.03 L), the internal crack is searched beside it,
    each crack searched again beside the other (the edge crack's scan and evolution), the
    edge crack pivoted, both refined: each within 0.01 L of its truth (measured 1.2e-4 and
    6e-5 L), the chi-square below the data's 108 values (measured 0.018). About two CPU-minutes: the
    rounds and the pivots of :func:`holocrack.several_edge.fit_mixed` run whatever the fit.
    Two edge cracks take the same paths (and about 30 % longer): their tip form is tested
    below, their fits on the count page's random configurations."""
    name, kinds = "edge_internal", ("edge", "internal")
    truth, strains, _ = load(name)
    p = problem("grid", strains["grid"])
    start = EdgeCrack(truth[0].mouth + 0.02j, truth[0].tip + 0.03)
    found, chi2 = fit_mixed(p, strains["grid"], 0.01, kinds, {("edge",): (start,)})
    assert tuple(type(c) for c in found) == tuple(type(c) for c in truth)
    assert max(crack_errors(truth, found)) <= 0.01  # matched by kind, in either order
    assert chi2 < strains["grid"].size


def test_a_mixed_fit_refuses_what_it_does_not_fit():
    p = problem("grid")
    with pytest.raises(ValueError, match="kinds must be one of"):
        fit_mixed(p, np.zeros((36, 3)), 0.01, ("internal", "internal"), {})


def test_a_short_edge_crack_is_refined_by_its_mouth_and_tip():
    """The count study's two edge cracks of configuration 2 on the grid (the reference FE's
    clean strains at an assumed 1 %): from the fit whose least squares had stalled in
    ``(s, depth, angle)`` (the short crack's mouth 0.014 L off, chi-square 12.9; the true
    cracks' 0.78), the refinement in the tip form moves the mouth along the boundary to the
    truth: within 2e-3 L (measured 7e-4 L, chi-square 0.011). The tip form reads back to the
    cracks' unknowns."""
    from holocrack.edge_fem import solve_edge
    from holocrack.several_edge import _refined
    from holocrack.trefftz_cracks import CracksTrefftz

    truth = (EdgeCrack(0.3469306937848551 - 1j, 0.4574569028667509 - 0.888446254696053j),
             EdgeCrack(1.0 + 0.304176981470083j, 0.8247873645152387 + 0.3175960014000489j))  # fmt: skip
    stalled = (EdgeCrack(0.34690278487995685 - 1j, 0.4573835905800429 - 0.8884266302108891j),
               EdgeCrack(1.0 + 0.31863592094251025j, 0.8247700880606426 + 0.31684450948118564j))  # fmt: skip
    p = problem("grid")
    q = tip_form(stalled, p.plate.L)
    assert np.allclose(from_tip_form(p, ("edge", "edge"), q), unknowns(stalled, p.plate.L), atol=1e-12)
    fe = solve_edge(p.plate, truth[0], others=truth[1:]).at(p.sensors.z)[0]
    found, chi2 = _refined(p, fe, 0.01, stalled, CracksTrefftz(p))
    assert max(crack_errors(truth, found)) <= 2e-3
    assert chi2 < 1.0


def test_a_short_edge_crack_near_a_corner_is_found_beside_the_long_one():
    """The count study's two edge cracks of configuration 4 on the grid (the reference FE's
    clean strains at an assumed 1 %): the short crack (0.17 L deep, its mouth 0.11 L from a
    corner, its tip 0.1 L from a sensor). Beside the true long crack, the edge crack's search
    keeps the scan's cell next to it (mouth 0.015 L and tip 0.025 L off), which the
    evolution had left for a crack along the sensor; from that cell the coarse refinement
    in the tip form finds the short crack's basin (measured chi-square 5.0; in the search's
    unknowns it ran to the sensor, 36), and the full model's refinement the truth: within
    0.01 L (measured 9e-4 L)."""
    from holocrack.edge_fem import solve_edge
    from holocrack.several_edge import _coarse, _refined, _second_edges
    from holocrack.trefftz_cracks import CracksTrefftz

    long_ = EdgeCrack(0.2789900153180831 + 1j, 0.21023904053003828 + 0.681724595754513j)
    short = EdgeCrack(-0.8904616727348609 + 1j, -0.8931630580242499 + 0.8307532343743615j)
    p = problem("grid")
    fe = solve_edge(p.plate, long_, others=(short,)).at(p.sensors.z)[0]
    cell = min(_second_edges(p, fe, 0.01, (long_,), 0), key=lambda c: crack_errors((short,), (c,))[0])
    assert crack_errors((short,), (cell,))[0] < 0.05
    coarse = _refined(p, fe, 0.01, (long_, cell), _coarse(p), from_start=True)
    assert coarse[1] < 6.0  # the coarse model's chi-square at the truth: 6.7
    found, chi2 = _refined(p, fe, 0.01, coarse[0], CracksTrefftz(p))
    assert max(crack_errors((long_, short), found)) <= 0.01
    assert chi2 < 1.0


def test_one_edge_crack_standing_for_a_fork_seeds_both_cracks():
    """The count study's two edge cracks of configuration 10 on the grid: mouths 0.034 L
    apart on one side, one crack 0.33 L long, the other 0.16 L. The one edge crack the count
    fitted to its data (its tip on the long crack's, its mouth 0.32 L below both) stands for
    the fork: its best fork (:func:`holocrack.several_edge._forks`, ranked unrefined on the
    coarse model) lies within 0.1 L of each true crack (measured 0.04 and 0.07 L), and from it
    the refinements find both: within 0.01 L (measured 3.5e-3 and 2.9e-3 L on the reference FE's
    strains). The data are the several-crack Trefftz model's at the truth (within 1e-6 of the
    FE's, the issue's forward bar; the FE solve of two mouths this close takes a minute)."""
    from holocrack.several_edge import SCAN_KEPT, _coarse, _forks, _refined
    from holocrack.trefftz_cracks import CracksTrefftz

    long_ = EdgeCrack(1 + 0.5143558974402396j, 0.7508951264151966 + 0.7236422863863177j)
    short = EdgeCrack(1 + 0.48011726585337033j, 0.8397702176024229 + 0.4662253920124082j)
    one = EdgeCrack(1 + 0.1912054620480701j, 0.7360196828405488 + 0.7172112750838738j)
    p = problem("grid")
    data = CracksTrefftz(p).fit((long_, short), p.sensors.z)[1]
    forks = _forks(p, data, 0.01, one)
    assert len(forks) == SCAN_KEPT and all(f[0].tip == one.tip for f in forks)
    assert max(crack_errors((long_, short), forks[0])) < 0.1
    coarse = _refined(p, data, 0.01, forks[0], _coarse(p), from_start=True)
    found, chi2 = _refined(p, data, 0.01, coarse[0], CracksTrefftz(p))
    assert max(crack_errors((long_, short), found)) <= 0.01
    assert chi2 < 0.1


def test_the_full_model_refines_only_the_coarse_fits_near_the_best():
    """At most FINAL coarse fits go on to the full model, each after the best only where its
    chi-square is at most NEAR_BEST times the best's plus the number of data."""
    from holocrack.several_edge import FINAL, NEAR_BEST, _finalists

    assert FINAL == 2 and NEAR_BEST == 2.0
    fits = [(("c",), 15780.0), (("a",), 771.0), (("b",), 1650.0)]
    assert _finalists(fits, 108) == [(("a",), 771.0), (("b",), 1650.0)]  # 1650 <= 2 * 771 + 108
    assert _finalists(fits[:1] + fits[1:2], 108) == [(("a",), 771.0)]
    assert _finalists([(("a",), 771.0), (("b",), 1651.0)], 108) == [(("a",), 771.0)]
    assert _finalists([(("a",), 0.5), (("b",), 100.0)], 108) == [(("a",), 0.5), (("b",), 100.0)]


def test_a_mixed_search_goes_on_only_where_no_fit_of_other_kinds_explains_the_data():
    """``explained`` is the least chi-square of the other hypotheses, of fewer unknowns or of
    more, whose chi-square test passes (30 data: chi2.sf(x, 26) >= 0.01 for x <= 45.642 at 4
    unknowns, chi2.sf(x, 22) >= 0.01 for x <= 40.289 at 8); the search
    beyond the starts goes on only where a coarse fit comes within NEAR_BEST times it plus
    the number of data."""
    from holocrack.several import _explained
    from holocrack.several_edge import _needed

    chi2 = {(): 9e4, ("internal",): 45.6, ("edge",): 8e4, ("internal", "internal"): 40.2}
    assert _explained(chi2, ("edge", "edge"), 30) == 40.2  # the pair of 8 unknowns counts too
    assert _explained({**chi2, ("internal", "internal"): 40.3}, ("edge", "edge"), 30) == 45.6
    assert _explained({**chi2, ("internal",): 45.7, ("internal", "internal"): 40.3}, ("edge", "edge"), 30) \
        == np.inf  # both tests fail
    assert _explained({**chi2, ("edge", "edge"): 0.0}, ("edge", "edge"), 30) == 40.2  # not its own
    assert _explained({**chi2, ("edge",): 1.0}, ("edge", "internal"), 30) == 1.0
    assert _explained({(): 9e4, ("internal",): 46.0}, ("edge",), 30) == np.inf  # chi2.sf(46.0, 26) < 0.01
    assert _needed([(("a",), 69575.0), (("b",), 121.2)], 45.6, 30)  # 121.2 <= 2 * 45.6 + 30
    assert not _needed([(("a",), 69575.0), (("b",), 121.3)], 45.6, 30)
    assert _needed([(("a",), 69575.0)], np.inf, 30)
