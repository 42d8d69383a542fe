"""The count's searched box (issue 23, part 3): a hypothesis's unknowns read back to its
cracks, and the configurations the searches do not admit."""

from __future__ import annotations

import numpy as np

from holocrack.box import admitted, configuration, unknowns
from holocrack.calibration import layout_problem
from holocrack.edge import EdgeCrack
from holocrack.multi_cases import problem
from holocrack.problem import Crack, Plate

EDGE, CRACK = EdgeCrack(-1.0 + 0.25j, -0.62 + 0.18j), Crack(0.22 - 0.40j, 0.58 - 0.25j)


def test_the_unknowns_read_back_and_inadmissible_configurations_are_none():
    """An edge crack's ``(s, depth, angle)`` then an internal crack's tips read back to the
    cracks; a crossing pair, a crack through a sensor and an edge mouth at a corner give
    ``None``."""
    p = problem("grid")
    x = unknowns((EDGE, CRACK), p.plate.L)
    assert x.shape == (7,)
    back = configuration(p, ("edge", "internal"), x)
    assert np.allclose(back[0].as_array(), EDGE.as_array(), atol=1e-12) and back[1] == CRACK
    crossing = Crack(-0.8 + 0.0j, -0.7 + 0.4j)
    assert configuration(p, ("edge", "internal"), np.r_[x[:3], crossing.as_array()]) is None
    through = Crack(0.4 + 0.16j, 0.56 + 0.16j)  # the grid's sensor (0.48, 0.16)
    assert configuration(p, ("edge", "internal"), np.r_[x[:3], through.as_array()]) is None
    assert configuration(p, ("edge", "edge"), np.r_[x[:3], [0.01, 0.3, 0.0]]) is None  # corner


def test_the_searches_take_admissible_pairs_only():
    """Genes of a pair as the evolutions step them: a zero-length crack (both tips clipped to
    one corner: this ended five of the count study's runs in a ValueError), one shorter than
    the search space's minimum, crossing cracks and a crack through a sensor give ``None``;
    an admissible pair gives its two cracks."""
    p = layout_problem("grid", Plate())
    a = [-0.6, -0.3, -0.2, -0.3]
    assert admitted(p, np.r_[a, [0.8, 0.8, 0.8, 0.8]]) is None
    assert admitted(p, np.r_[a, [0.3, 0.3, 0.3 + 0.5 * p.search.min_length, 0.3]]) is None
    assert admitted(p, np.r_[a, [-0.4, -0.5, -0.4, -0.1]]) is None  # crosses a
    assert admitted(p, np.r_[a, [0.4, 0.16, 0.56, 0.16]]) is None  # through the sensor (0.48, 0.16)
    pair = admitted(p, np.r_[a, [0.25, 0.6, 0.65, 0.62]])
    assert pair == (Crack.from_array(np.array(a)), Crack(0.25 + 0.6j, 0.65 + 0.62j))
