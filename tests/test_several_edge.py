"""Two cracks of which one or both are edge cracks (issue 23): the mixed hypotheses'
unknowns and rules, and their fits on the shipped reference FE data."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.count_study import crack_errors
from holocrack.edge import EdgeCrack
from holocrack.multi_cases import load, problem
from holocrack.problem import Crack
from holocrack.several_edge import configuration, fit_mixed, parameters

EDGE, CRACK = EdgeCrack(-1.0 + 0.25j, -0.62 + 0.18j), Crack(0.22 - 0.40j, 0.58 - 0.25j)


def test_the_unknowns_read_back_and_inadmissible_configurations_are_none():
    """An edge crack's ``(s, depth, angle)`` then an internal crack's tips read back to the
    cracks; a crossing pair, a crack through a sensor and an edge mouth at a corner give
    ``None``."""
    p = problem("grid")
    x = parameters((EDGE, CRACK), p.plate.L)
    assert x.shape == (7,)
    back = configuration(p, ("edge", "internal"), x)
    assert np.allclose(back[0].as_array(), EDGE.as_array(), atol=1e-12) and back[1] == CRACK
    crossing = Crack(-0.8 + 0.0j, -0.7 + 0.4j)
    assert configuration(p, ("edge", "internal"), np.r_[x[:3], crossing.as_array()]) is None
    through = Crack(0.4 + 0.16j, 0.56 + 0.16j)  # the grid's sensor (0.48, 0.16)
    assert configuration(p, ("edge", "internal"), np.r_[x[:3], through.as_array()]) is None
    assert configuration(p, ("edge", "edge"), np.r_[x[:3], [0.01, 0.3, 0.0]]) is None  # corner


@pytest.mark.parametrize(("name", "kinds"), [("edge_internal", ("edge", "internal")),
                                             ("two_edges", ("edge", "edge"))])  # fmt: skip
def test_the_mixed_fit_finds_both_cracks_beside_the_edge_fit(name, kinds):
    """The reference FE's strains on the grid, counted at an assumed 1 % noise: from the
    edge crack the one-edge hypothesis would give (the truth's mouth moved 0.02 L, its tip
    0.03 L), the other crack is searched beside it and both refined: each within 0.01 L of
    its truth (measured 6e-5 to 1.6e-4 L), the chi-square below the data's 108 values
    (measured 0.02 and 0.06). About 150 CPU-s each: the rounds and the pivots of
    :func:`holocrack.several_edge.fit_mixed` run whatever the fit."""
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
    from holocrack.several_edge import _from_tip_form, _refined, _tip_form
    from holocrack.trefftz_cracks import CracksTrefftz

    truth = (EdgeCrack(0.3469306937848551 - 1j, 0.4574569028667509 - 0.888446254696053j),
             EdgeCrack(1.0 + 0.304176981470083j, 0.8247873645152387 + 0.3175960014000489j))  # fmt: skip
    stalled = (EdgeCrack(0.34690278487995685 - 1j, 0.4573835905800429 - 0.8884266302108891j),
               EdgeCrack(1.0 + 0.31863592094251025j, 0.8247700880606426 + 0.31684450948118564j))  # fmt: skip
    p = problem("grid")
    q = _tip_form(stalled, p.plate.L)
    assert np.allclose(_from_tip_form(p, ("edge", "edge"), q), parameters(stalled, p.plate.L), atol=1e-12)
    fe = solve_edge(p.plate, truth[0], others=truth[1:]).at(p.sensors.z)[0]
    found, chi2 = _refined(p, fe, 0.01, stalled, CracksTrefftz(p))
    assert max(crack_errors(truth, found)) <= 2e-3
    assert chi2 < 1.0
