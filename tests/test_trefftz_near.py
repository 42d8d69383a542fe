"""Near-tip poles of the several-crack Trefftz model (issue 23): a tip near another crack's
face, against the shipped reference FE data; where the poles go; which configurations get them."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.multi_cases import CONFIGURATIONS, load, problem
from holocrack.objective import fitness
from holocrack.problem import Crack
from holocrack.trefftz_cracks import CracksTrefftz
from holocrack.trefftz_near import NEAR_GAP, NEAR_POLES, joukowski, near_poles


@pytest.mark.parametrize("name", ["near_tip", "edge_near_face"])
def test_without_the_poles_a_near_tip_misses_the_fe_and_says_so(name):
    """The shipped near-tip configurations (their fits with the poles: the bar of every
    shipped configuration, ``test_cracks``): without the poles (their gap at 0) F against the
    FE is 1.9e-3 and 5.8e-3 on the grid (measured), the SIFs 8.5 % and 11 % off (of the
    largest), and the degree check says the fit has not converged."""
    cracks, strains, sif = load(name)
    r = CracksTrefftz(problem("grid"), near_gap=0.0).evaluate([cracks])
    assert fitness(r.strains[0], strains["grid"]) > 1e-3
    assert np.nanmax(np.abs(r.sif[0] - sif)) > 0.05 * np.nanmax(np.abs(sif))
    assert not r.converged[0]


def test_the_poles_share_of_chi_gives_the_sifs(monkeypatch):
    """Without the poles' share of ``chi`` at the tips the SIFs of ``near_tip`` would be
    hundreds of times the largest off (measured 280); with it, 6e-5."""
    cracks, _, sif = load("near_tip")
    monkeypatch.setattr("holocrack.trefftz_cracks.chi_at_tips", lambda c, p, a, edge: 0.0)
    r = CracksTrefftz(problem("grid")).evaluate([cracks])
    assert np.nanmax(np.abs(r.sif[0] - sif)) > 10 * np.nanmax(np.abs(sif))


def test_the_poles_lie_on_the_second_sheet_toward_the_tip():
    """Two poles a point, inside the unit disk of the near crack's ``w``-plane, toward the
    preimages there of the tip and of its conjugate (``1 / w_T``, ``1 / conj(w_T)``); none
    for the crack whose tip it is."""
    near = CONFIGURATIONS["near_tip"]
    poles = near_poles(near, 1.0)
    assert list(poles) == [1] and poles[1].size == 2 * NEAR_POLES
    c, tip = near[1], near[0].tip_plus
    w = joukowski(np.array([np.exp(-1j * c.alpha) * (tip - c.z_c)]), c.a)[0][0]
    first, second = poles[1][:NEAR_POLES], poles[1][NEAR_POLES:]
    assert np.all(np.abs(poles[1]) < 1.0)
    assert np.allclose(second, np.conj(first), rtol=0, atol=1e-15)
    # the nearest at the image of the tip's point 0.009 L along its crack, the others deeper in
    assert abs(np.angle(first[0]) + np.angle(w)) < 0.05
    assert np.all(np.diff(np.abs(first)) < 0) and 0.9 < np.abs(first[0]) * abs(w) < 1.0


def test_an_edge_cracks_poles_lie_in_the_left_half_plane():
    """An edge crack's second sheet in ``w = sqrt(z_hat)``: ``Re w < 0``, in conjugate pairs."""
    poles = near_poles(CONFIGURATIONS["edge_near_face"], 1.0)
    assert list(poles) == [0] and poles[0].size == 2 * NEAR_POLES
    assert np.all(poles[0].real < 0)
    assert np.allclose(poles[0][NEAR_POLES:], np.conj(poles[0][:NEAR_POLES]), rtol=0, atol=1e-15)


def test_which_shipped_configurations_have_near_tips():
    """``near_pair``'s tips are 0.12 L from the other crack (each crack gets poles for the
    other's nearer tip); the next nearest, 0.2 L (``collinear``), get none. Tips on the
    crack's line give each of their points one pole (its conjugate's is the same)."""
    near = {"near_pair": [0, 1], "near_tip": [1], "edge_near_face": [0]}
    for name, cracks in CONFIGURATIONS.items():
        poles = near_poles(cracks, 1.0)
        assert sorted(poles) == near.get(name, []), name
        assert all(v.size == 2 * NEAR_POLES for v in poles.values())
    assert 0.12 < NEAR_GAP < 0.2
    line = (Crack(-0.6 + 0j, -0.1 + 0j), Crack(-0.05 + 0j, 0.5 + 0j))
    assert [v.size for v in near_poles(line, 1.0).values()] == [NEAR_POLES, NEAR_POLES]
