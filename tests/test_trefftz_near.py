"""Near-tip poles of the several-crack Trefftz model (issue 23): a tip 0.027 L from another
crack's face, against the reference FE; where the poles go; which configurations get them."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.count_study import configurations
from holocrack.edge import EdgeCrack
from holocrack.edge_fem import solve_edge
from holocrack.fem import solve
from holocrack.multi_cases import CONFIGURATIONS, problem
from holocrack.problem import Crack
from holocrack.trefftz_cracks import CracksTrefftz
from holocrack.trefftz_near import NEAR_GAP, NEAR_POLES, joukowski, near_poles

#: The count study's two internal cracks of configuration 10: the first crack's
#: ``tip_plus`` 0.027 L from the second's face, 57 % along it.
NEAR = configurations("two", 10)[9]
#: An edge crack from the left side, 0.5 L deep, and an internal crack's tip 0.03 L below its face.
EDGE = (EdgeCrack(-1.0 + 0.2j, -0.5 + 0.2j), Crack(-0.7 - 0.4j, -0.7 + 0.17j))


@pytest.mark.parametrize("cracks", [NEAR, EDGE], ids=["internal", "edge"])
def test_a_tip_near_a_face_meets_the_fe_in_strains_and_sifs(cracks):
    """Without the poles (measured) F = 1.9e-3 and the SIFs 8.5 % off (of the largest) on
    ``NEAR``, 4.4e-3 and 9 % on ``EDGE``; with them F = 4.1e-7 and 1.6e-7, the SIFs 6e-5 and
    1e-4 off, at degrees 28 and 36. Without the poles' share of ``chi`` at the tips the
    SIFs of ``NEAR`` would be 280 times the largest off."""
    p = problem("grid")
    fe = solve_edge(p.plate, cracks[0], others=cracks[1:]) if isinstance(cracks[0], EdgeCrack) \
        else solve(p.plate, list(cracks))  # fmt: skip
    strains, sif = fe.at(p.sensors.z)[0], fe.sif
    for K in (28, 36):
        fit = CracksTrefftz(p, degree=K).fit_at(cracks, K)
        eps = fit.strains(p.sensors.z, p)
        assert np.sum((eps - strains) ** 2) / np.sum(strains**2) <= 1e-6
        assert np.nanmax(np.abs(fit.sif() - sif)) <= 1e-3 * np.nanmax(np.abs(sif))
        assert fit.face_residual < 5e-3  # without the poles 6e-2


def test_the_poles_lie_on_the_second_sheet_beside_both_faces():
    """Two poles a point, inside the unit disk of the near crack's ``w``-plane, toward the
    preimages there of the tip and of its conjugate (``1 / w_T``, ``1 / conj(w_T)``); none
    for the crack whose tip it is."""
    L = 1.0
    poles = near_poles(NEAR, L)
    assert list(poles) == [1] and poles[1].size == 2 * NEAR_POLES
    c, tip = NEAR[1], NEAR[0].tip_plus
    w = joukowski(np.array([np.exp(-1j * c.alpha) * (tip - c.z_c)]), c.a)[0][0]
    first, second = poles[1][:NEAR_POLES], poles[1][NEAR_POLES:]
    assert np.all(np.abs(poles[1]) < 1.0)
    assert np.allclose(second, np.conj(first), rtol=0, atol=1e-15)
    # the nearest at the image of the tip's point 0.021 L along its crack, the others deeper in
    assert abs(np.angle(first[0]) + np.angle(w)) < 0.05
    assert np.all(np.diff(np.abs(first)) < 0) and 0.9 < np.abs(first[0]) * abs(w) < 1.0


def test_only_the_near_pair_of_the_shipped_configurations_has_near_tips():
    """Its tips are 0.12 L from the other crack (each crack gets poles for the other's
    nearer tip); the next nearest, 0.2 L (``collinear``), get none. Tips on the crack's line
    give each of their points one pole (its conjugate's is the same)."""
    for name, cracks in CONFIGURATIONS.items():
        poles = near_poles(cracks, 1.0)
        assert sorted(poles) == ([0, 1] if name == "near_pair" else []), name
        assert all(v.size == 2 * NEAR_POLES for v in poles.values())
    assert 0.12 < NEAR_GAP < 0.2
    line = (Crack(-0.6 + 0j, -0.1 + 0j), Crack(-0.05 + 0j, 0.5 + 0j))
    assert [v.size for v in near_poles(line, 1.0).values()] == [NEAR_POLES, NEAR_POLES]


def test_an_edge_cracks_poles_lie_in_the_left_half_plane():
    """An edge crack's second sheet in ``w = sqrt(z_hat)``: ``Re w < 0``, in conjugate pairs."""
    poles = near_poles(EDGE, 1.0)
    assert list(poles) == [0] and poles[0].size == 2 * NEAR_POLES
    assert np.all(poles[0].real < 0)
    assert np.allclose(poles[0][NEAR_POLES:], np.conj(poles[0][:NEAR_POLES]), rtol=0, atol=1e-15)
