"""The count on two cracks' reference FE data (issue 23, part 3): a file of its own, so that
the test runner's workers take it beside the count of one crack's data (test_several)."""

from __future__ import annotations

from holocrack.multi_cases import load, problem
from holocrack.objective import detection_error
from holocrack.several import count_cracks


def test_two_far_apart_cracks_are_counted_and_found():
    """The far pair's reference data on the 6 x 6 grid: two cracks decided, each within
    0.01 L of a true one (measured: 1.8e-4 and 3.6e-4 L)."""
    cracks, strains, _ = load("far_pair")
    p = problem("grid", strains["grid"])
    r = count_cracks(p, strains["grid"], 0.01)
    assert r.decision.decided and r.decision.best.kinds == ("internal", "internal") and r.adequate
    for c in r.cracks:
        assert min(detection_error(c, t) for t in cracks) <= 0.01
