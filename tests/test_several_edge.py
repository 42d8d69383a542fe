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
