"""The count's edge-crack hypothesis where the one-tip models misrank the cracks (issue 23):
a file of its own, so that the test runner's workers take it beside the heavier ones."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from holocrack.calibration import layout_problem
from holocrack.count_study import CountRun, _measured, configurations, crack_errors
from holocrack.edge_fem import solve_edge
from holocrack.edge_search import fit_edge_crack
from holocrack.several import _unexplained


def test_the_edge_search_goes_deeper_only_where_no_one_crack_fit_explains_the_data():
    """``_unexplained``: infinite where the one internal crack's fit explains the data (the
    chi-square test at ALPHA 0.01 with n - 4 degrees of freedom), else the chi-square at which
    a fit of k unknowns stops explaining them: ``chi2.isf(0.01, 30 - 3)`` for 30 data."""
    bar = stats.chi2.isf(0.01, 26)
    assert _unexplained(bar - 1e-6, 30, 3) == math.inf
    assert _unexplained(bar + 1e-6, 30, 3) == stats.chi2.isf(0.01, 27) == _unexplained(1e9, 30, 3)


def test_an_edge_crack_near_a_side_is_found_on_the_several_crack_model():
    """The count study's one edge crack of configuration 9 on experiment I's layout at 5 %
    noise (the reference FE's strains, the run's own noise draw): its tip 0.2 L from the
    right side, two sensors beside its faces. Given the chi-square at which the fit stops
    explaining the data, the search refines its candidates near a side on the several-crack
    model too and finds the crack (measured: chi-square 26.0 against the truth's 31.1, E
    0.027 L; the one-tip models alone gave 903, the mouth on the wrong side)."""
    truth = configurations("edge", 9)[8]
    p = layout_problem("I")
    run = CountRun("edge", 8, tuple(tuple(float(v) for v in c.as_array()) for c in truth), "I", 0.05)
    clean = solve_edge(p.plate, truth[0]).at(p.sensors.z)[0]
    measured, level, _ = _measured(run, clean)
    crack, chi2 = fit_edge_crack(p, measured, level, (), stats.chi2.isf(0.01, measured.size - 3))
    assert chi2 <= 31.0
    assert max(crack_errors(truth, (crack,))) <= 0.05
    assert np.isclose(level, 0.05)
