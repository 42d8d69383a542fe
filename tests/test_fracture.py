"""The fracture-mechanics module shared by the reference FE and the XFEM."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.fracture import interaction_density, sif_from_interaction, williams_aux
from holocrack.problem import Plate


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_e_prime_is_8mu_over_kappa_plus_1(plane):
    plate = Plate(lam=1.3, mu=0.7, plane=plane)
    assert sif_from_interaction(plate, 2.0) == pytest.approx(8 * plate.mu / (plate.kappa + 1))


@pytest.mark.parametrize("mode", [1, 2])
def test_the_aux_field_against_itself_gives_its_unit_sif(mode):
    # the interaction integral of the unit field with itself: I = 2 K K_aux / E' = 2 / E'
    # (the domain is path independent; 0.25 % quadrature error near the faces in mode 2)
    plate = Plate(lam=1.0, mu=1.0)
    n = 400
    r_in, r_out = 0.1, 0.4
    r = np.linspace(r_in, r_out, n)
    th = np.linspace(-np.pi, np.pi, 2 * n + 1)[1:]
    R, TH = np.meshgrid((r[1:] + r[:-1]) / 2, (th[1:] + th[:-1]) / 2, indexing="ij")
    x1, x2 = R * np.cos(TH), R * np.sin(TH)
    sig, du1, _ = williams_aux(R, TH, plate.mu, plate.kappa, mode)
    dqr = -1.0 / (r_out - r_in)  # q linear from 1 at r_in to 0 at r_out
    dq = np.stack([dqr * np.cos(TH), dqr * np.sin(TH)])
    area = R * (r[1] - r[0]) * (th[1] - th[0])
    integral = np.sum(interaction_density(plate, sig, du1, x1, x2, dq, mode) * area)
    assert sif_from_interaction(plate, integral) == pytest.approx(1.0, rel=5e-3)


def test_bad_mode():
    with pytest.raises(ValueError, match="mode must be 1 or 2, got 3"):
        williams_aux(np.ones(1), np.zeros(1), 1.0, 2.0, 3)
