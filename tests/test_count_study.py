"""The count study (:mod:`holocrack.count_study`): its random configurations, the errors of
the cracks it finds and the table of its runs."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.calibration import layout_problem
from holocrack.count_study import (
    KINDS,
    CountRun,
    configurations,
    count_table,
    crack_errors,
    run_seed,
)
from holocrack.cracks import check_cracks
from holocrack.edge import EdgeCrack
from holocrack.problem import Crack


@pytest.mark.parametrize("kind", list(KINDS))
def test_configurations_are_admissible_reproducible_and_of_their_kind(kind):
    a, b = configurations(kind, 4), configurations(kind, 4)
    assert a == b and len(a) == 4
    for cracks in a:
        assert tuple("edge" if isinstance(c, EdgeCrack) else "internal" for c in cracks) == KINDS[kind]
        for lay in ("I", "II", "grid"):
            if cracks:
                check_cracks(layout_problem(lay), cracks)
                assert not any(np.any(layout_problem(lay).on_crack(c)) for c in cracks)
    with pytest.raises(ValueError, match="kind must be one of"):
        configurations("three", 1)


def test_crack_errors_match_the_cracks_by_least_total_error():
    """Eq. (20) per crack: two internal cracks found in the other order and shifted by
    0.01 and 0.02 in x give E = 0.02 and 0.04; an edge crack sums its mouth's and tip's
    distances."""
    a, b = Crack(-0.5 + 0.2j, -0.1 + 0.2j), Crack(0.2 - 0.4j, 0.6 - 0.3j)
    found = (Crack(b.tip_minus + 0.02, b.tip_plus + 0.02), Crack(a.tip_plus + 0.01, a.tip_minus + 0.01))
    assert np.allclose(crack_errors((a, b), found), [0.02, 0.04])
    e = EdgeCrack(-1 + 0.3j, -0.6 + 0.3j)
    assert crack_errors((e,), (EdgeCrack(-1 + 0.33j, -0.6 + 0.34j),)) == pytest.approx([0.07])
    assert crack_errors((), ()) == []
    # an edge crack and an internal one, found in the other order: each matched to its kind,
    # though the internal crack lies nearer the true edge crack
    near = Crack(-0.95 + 0.3j, -0.6 + 0.3j)
    assert crack_errors((e, a), (a, EdgeCrack(-1 + 0.3j, -0.6 + 0.32j))) == pytest.approx([0.02, 0.0])
    assert crack_errors((e, near), (near, e)) == pytest.approx([0.0, 0.0])


ONE = [[[0.5, 0.2], [0.1, 0.25]]]
EDGE_FIT = [[[1.0, 0.2], [0.5, 0.2]]]


def _hypothesis(kinds: list[str], name: str, chi2: float, fit: list) -> dict:
    return {"kinds": kinds, "name": name, "chi2": chi2, "fit": fit}


def _records(chi2_edge: float, logz: list[float]) -> tuple[dict, dict]:
    """A count record as the study stores it (the fields :func:`count_table` reads: no
    crack, one internal crack, one internal and one edge crack) and its evidence record."""
    hyps = [_hypothesis([], "none", 5000.0, []), _hypothesis(["internal"], "one", 100.0, ONE),
            _hypothesis(["edge", "internal"], "mixed", chi2_edge, EDGE_FIT + ONE)]
    return ({"key": "k", "outcome": {"hypotheses": hyps}, "cpu_seconds": 12.5},
            {"log_evidence": logz, "n_data": 108, "cpu_seconds": 0.5})


def test_the_table_decides_by_the_evidences_and_says_what_schwarz_would():
    """The same stored fits: the evidences decide (one crack, then the pair); Schwarz's
    criterion from the chi-squares alone (a drop of 20 against 3/2 ln 108 = 7.0 charged for
    the edge crack) takes the pair both times. ``E`` where the decided kinds are right."""
    crack = (0.1, 0.2, 0.5, 0.2)
    runs = [CountRun("internal", 0, (crack,), "grid", 0.0), CountRun("internal", 1, (crack,), "grid", 0.05)]
    (r0, e0), (r1, e1) = _records(80.0, [-2500.0, -60.0, -65.0]), _records(80.0, [-2500.0, -65.0, -60.0])
    t = count_table(runs, [r0, r1], [e0, e1])
    assert list(t.decided_kinds) == ["internal", "edge+internal"] and list(t.right) == [True, False]
    assert list(t.bic_decided_kinds) == ["edge+internal"] * 2 and not t.bic_right.any()
    assert t.E_max[0] == pytest.approx(0.05) and np.isnan(t.E_max[1])
    assert list(t.decided) == [True, True] and list(t.log_evidence_one) == [-60.0, -65.0]
    assert list(t.cpu_seconds) == [13.0, 13.0]
    assert list(t.explained) == [True, True]  # chi2 100 and 80 on 104 and 101 degrees of freedom


def test_a_runs_noise_seed_depends_on_its_level_layout_and_index():
    r = CountRun("none", 0, (), "grid", 0.05)
    seeds = {run_seed(r), run_seed(CountRun("none", 1, (), "grid", 0.05)),
             run_seed(CountRun("none", 0, (), "I", 0.05)), run_seed(CountRun("none", 0, (), "grid", 0.1))}
    assert len(seeds) == 4 and run_seed(r) == run_seed(CountRun("none", 0, (), "grid", 0.05))


@pytest.mark.parametrize("bad", [3, -1, 1.0, True, "2"])
def test_the_study_refuses_a_most_cracks_it_cannot_key(bad, tmp_path):
    """Before any solve: 1.0 would key the runs of 1 apart, a bool is not a number."""
    from holocrack.count_study import count_study

    with pytest.raises(ValueError, match=f"max_cracks must be 0, 1 or 2 .*got {bad!r}"):
        count_study(["internal"], 1, ["grid"], [0.05], tmp_path, max_cracks=bad)
    assert not any(tmp_path.iterdir())
