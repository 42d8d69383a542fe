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


def _record(kinds_found: list[str], endpoints: list) -> dict:
    """A count record as the study stores it (the fields :func:`count_table` reads)."""
    hyps = [{"name": n, "log_evidence": v} for n, v in (("none", -9.0), ("one", -1.0))]
    return {"outcome": {"cracks": [{"kind": k, "endpoints": e} for k, e in zip(kinds_found, endpoints)],
                        "decision": {"decided": True}, "adequacy": {"adequate": True},
                        "hypotheses": hyps}, "cpu_seconds": 12.5}


def test_the_table_is_right_only_where_number_and_kinds_agree():
    crack = (0.1, 0.2, 0.5, 0.2)
    runs = [CountRun("internal", 0, (crack,), "grid", 0.0), CountRun("internal", 1, (crack,), "grid", 0.05)]
    records = [_record(["internal"], [[[0.5, 0.2], [0.1, 0.25]]]),
               _record(["edge"], [[[1, 0.2], [0.5, 0.2]]])]
    t = count_table(runs, records)
    assert list(t.right) == [True, False]
    assert t.E_max[0] == pytest.approx(0.05) and np.isnan(t.E_max[1])
    assert list(t.decided_kinds) == ["internal", "edge"] and list(t.log_evidence_one) == [-1.0, -1.0]


def test_a_runs_noise_seed_depends_on_its_level_layout_and_index():
    r = CountRun("none", 0, (), "grid", 0.05)
    seeds = {run_seed(r), run_seed(CountRun("none", 1, (), "grid", 0.05)),
             run_seed(CountRun("none", 0, (), "I", 0.05)), run_seed(CountRun("none", 0, (), "grid", 0.1))}
    assert len(seeds) == 4 and run_seed(r) == run_seed(CountRun("none", 0, (), "grid", 0.05))
