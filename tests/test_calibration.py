"""The calibration study (issue 22, item 5): binomial intervals, the run store's round trip
and keys, the faulty-sensor test on a constructed case, and one tiny study end to end."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from holocrack import calibration as cal
from holocrack import calibration_store as store
from holocrack.objective import add_noise
from holocrack.problem import Crack

CRACK = Crack(complex(0.3, 0.1), complex(-0.25, -0.05))


def test_clopper_pearson_known_values():
    lo, hi = cal.clopper_pearson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025**0.1, abs=1e-12)  # 0.3085
    lo, hi = cal.clopper_pearson(5, 10)
    assert (lo, hi) == (pytest.approx(0.187086, abs=1e-6), pytest.approx(0.812914, abs=1e-6))
    lo, hi = cal.clopper_pearson(10, 10)
    assert lo == pytest.approx(0.025**0.1, abs=1e-12) and hi == 1.0
    lo, hi = cal.clopper_pearson(19, 20)  # the binomial tails at the bounds are 2.5 % each
    assert stats.binom.sf(18, 20, lo) == pytest.approx(0.025) == stats.binom.cdf(19, 20, hi)
    assert all(np.isnan(cal.clopper_pearson(0, 0)))
    for k, n in ((3, 2), (-1, 5), (True, 3)):
        with pytest.raises(ValueError, match="0 <= k <= n"):
            cal.clopper_pearson(k, n)
    f = cal.fraction([True, False, True, True])
    assert (f["k"], f["n"], f["fraction"]) == (3, 4, 0.75) and f["low"] < 0.75 < f["high"]


def test_layouts_and_random_cracks():
    assert [cal.layout_sensors(lay).size for lay in cal.LAYOUTS] == [10, 16, 36]
    grid = cal.layout_sensors("grid")
    assert np.isclose(np.abs(grid.real).max(), 0.8) and np.isclose(np.abs(grid.imag).max(), 0.8)
    with pytest.raises(ValueError, match="layout must be one of"):
        cal.layout_sensors("III")
    cracks = cal.random_admissible_cracks(5, 3)
    assert cracks == cal.random_admissible_cracks(5, 3) != cal.random_admissible_cracks(5, 4)
    for lay in cal.LAYOUTS:
        p = cal.layout_problem(lay)
        assert all(p.search.admits(c) and not p.on_crack(c).any() for c in cracks)


def test_case_is_checked_and_keyed():
    case = cal.calibration_cases([CRACK], ["I"], [0.01, 0.05], offsets=(1.3,))
    assert [c.offsets for c in case] == [(1.3,), ()]  # the faulty sensor at 1 % only
    for bad, match in (({"noise": 0.0}, "noise"), ({"source": "xfem"}, "source"),
                       ({"budget": 0}, "budget"), ({"degree": 1.5}, "degree"),
                       ({"offsets": (-1.0,)}, "offsets")):
        with pytest.raises(ValueError, match=match):
            cal.CalibrationCase("I", tuple(CRACK.as_array()), **{"noise": 0.05, **bad})
    c = case[1]
    clean = np.ones((10, 3))
    key = store.run_key(c, clean)
    assert key == store.run_key(cal.CalibrationCase(**c.__dict__), clean.copy())
    changed = [c.__class__(**{**c.__dict__, **kw}) for kw in
               ({"noise": 0.15}, {"draw": 1}, {"budget": 100}, {"nlive": 20}, {"degree": 16},
                {"offsets": (2.0,)}, {"crack": (0.3, 0.1, -0.25, -0.06)})]  # fmt: skip
    keys = {store.run_key(x, clean) for x in changed} | {store.run_key(c, clean * 1.0001)}
    assert key not in keys and len(keys) == len(changed) + 1
    assert cal.noise_seed(c) != cal.noise_seed(changed[1]) and cal.noise_seed(c) == \
        cal.noise_seed(changed[2])  # the draw depends on layout, crack, level, draw only
    d = store.data_key(CRACK, ["I"], "fe")
    assert d != store.data_key(CRACK, ["I"], "fe", fe_mesh=(0.04, 2e-4)) \
        and d != store.data_key(CRACK, ["I", "II"], "fe") \
        and store.data_key(CRACK, ["I"], "fe", degree=16) == d  # degree: Trefftz data only


def _count(path: str, value: float) -> dict:
    """A computation that leaves a trace of each call (in this process)."""
    with open(path, "a") as f:
        f.write("x")
    return {"key": f"k{value}", "value": value}


def _task(calls, value: float) -> store.Task:
    key = f"k{value}"
    return store.Task(key, {"value": value}, _count, (str(calls), value))


def test_store_round_trip(tmp_path, capsys):
    calls = tmp_path / "calls"
    tasks = [_task(calls, 1.0), _task(calls, 2.0), _task(calls, 1.0)]
    first = store.stored_or_computed(tasks, tmp_path / "s", processes=1)
    assert [r["value"] for r in first] == [1.0, 2.0, 1.0] and calls.read_text() == "xx"
    again = store.stored_or_computed(tasks, tmp_path / "s", processes=1)
    assert again == first and calls.read_text() == "xx"  # read back, not recomputed
    path = tmp_path / "s" / "k2.0.json"
    path.write_text(path.read_text()[:5])  # truncated: set aside, recomputed
    store.stored_or_computed(tasks, tmp_path / "s", processes=1)
    assert calls.read_text() == "xxx" and (tmp_path / "s" / "k2.0.json.corrupt").is_file()
    path.write_text(json.dumps({"key": "k2.0", "value": 3.0}))  # edited: set aside
    assert store.stored_or_computed(tasks, tmp_path / "s", processes=1)[1]["value"] == 2.0
    assert "an edited record" in capsys.readouterr().err and calls.read_text() == "xxxx"


def test_store_on_an_executor(tmp_path):
    with ThreadPoolExecutor(2) as pool:
        tasks = [_task(tmp_path / "calls", v) for v in (1.0, 2.0, 3.0)]
        out = store.stored_or_computed(tasks, tmp_path / "s", executor=pool)
    assert [r["value"] for r in out] == [1.0, 2.0, 3.0] and len(list((tmp_path / "s").glob("*"))) == 3


def _fails(x: float) -> dict:
    raise RuntimeError(f"no {x}")


def test_store_saves_the_others_when_one_fails(tmp_path):
    tasks = [store.Task("bad", {}, _fails, (1.0,)), _task(tmp_path / "calls", 2.0)]
    with pytest.raises(store.CalibrationError, match="RuntimeError: no 1.0") as e:
        store.stored_or_computed(tasks, tmp_path, processes=1)
    assert [k for k, _ in e.value.failures] == ["bad"] and (tmp_path / "k2.0.json").is_file()


def test_faulty_sensor_is_named():
    """A sensor of experiment I's layout reading 30 % or 100 % too much at 1 % noise: the
    adequacy check of the fit refined from the truth names it, first; a sound one is not."""
    problem = cal.layout_problem("I")
    clean = cal.crack_strains(CRACK, ["I"], "trefftz", degree=24)["I"]
    measured = add_noise(clean, 0.01, np.random.default_rng(7))
    case = cal.CalibrationCase("I", tuple(CRACK.as_array()), 0.01, offsets=(1.3, 2.0),
                               source="trefftz", degree=24)  # fmt: skip
    out = np.array(measured)
    assert np.array_equal(cal.inject_fault(measured, 3, 2.0)[[0, 1, 2, 4]], out[[0, 1, 2, 4]])
    assert np.allclose(cal.inject_fault(measured, 3, 2.0)[3], 2.0 * out[3])
    rows = cal.faulty_sensor(problem, measured, CRACK, case, sensor=3)
    assert [r["factor"] for r in rows] == [1.3, 2.0]
    assert all(r["named"] and r["first"] and not r["adequate"] for r in rows)
    clean_fit = cal.faulty_sensor(problem, measured, CRACK, cal.CalibrationCase(
        "I", tuple(CRACK.as_array()), 0.01, offsets=(1.0,), source="trefftz", degree=24), 3)
    assert not clean_fit[0]["named"] and clean_fit[0]["adequate"]


def test_linearised_region_folds_the_tip_order():
    truth = Crack(complex(0.3, 0.0), complex(-0.3, 0.0))
    ref = SimpleNamespace(crack=Crack(complex(0.31, 0.0), complex(-0.3, 0.02)),
                          uncertainty=SimpleNamespace(identifiable=True, cov=np.eye(4) * 1e-4))
    d2 = cal.linearised_d2(ref, truth)
    assert d2 == pytest.approx((0.01**2 + 0.02**2) / 1e-4)
    assert cal.linearised_d2(ref, Crack(truth.tip_minus, truth.tip_plus)) == pytest.approx(d2)
    ref.uncertainty.identifiable = False
    assert np.isnan(cal.linearised_d2(ref, truth))


def test_summary_counts_over_the_runs_it_applies_to():
    runs = pd.DataFrame({"layout": ["I"] * 4, "noise": [0.05] * 4,
                         "identifiable": [True, True, True, False],
                         "in_posterior": [True, False, True, False],
                         "in_mode": [True, False, True, True],
                         "lin_identifiable": [True] * 4, "lin_inside": [True, True, False, True],
                         "lin_truth_identifiable": [True] * 4, "lin_truth_inside": [True] * 4,
                         "false_alarm": [False, False, True, False]})  # fmt: skip
    s = cal.summary(runs).set_index("quantity")
    assert (s.loc["posterior coverage", "k"], s.loc["posterior coverage", "n"]) == (2, 3)
    assert (s.loc["truth in a listed mode", "k"], s.loc["truth in a listed mode", "n"]) == (1, 1)
    assert s.loc["non-identifiable", "fraction"] == 0.25 and s.loc["false alarm", "k"] == 1


def test_tiny_study_end_to_end(tmp_path):
    """One run (experiment I's layout, 5 % noise, the Trefftz model at a low degree for its
    own data and the posterior, a small sampler): stored as one data and one run record,
    read back on a second call; its verdicts and the page's numbers."""
    from holocrack.companion import calibration as page

    cases = cal.calibration_cases([CRACK], ["I"], [0.05], offsets=(2.0,), faulty_noise=0.05,
                                  source="trefftz", degree=12, budget=3000, nlive=25)  # fmt: skip
    results = store.run_calibration(cases, tmp_path, processes=1)
    files = sorted(tmp_path.glob("*.json"))
    records = {r["kind"]: r for r in (json.loads(p.read_text()) for p in files)}
    assert len(files) == 2 and set(records) == {"data", "run"}
    record = records["run"]
    assert record["provenance"]["modules"][0] == "holocrack"
    assert "calibration.py" in record["provenance"]["sources"]
    mtimes = [p.stat().st_mtime_ns for p in files]
    assert store.run_calibration(cases, tmp_path, processes=1) == results
    assert [p.stat().st_mtime_ns for p in files] == mtimes
    r = results[0]
    assert {"identifiable", "in_posterior", "in_mode", "linearised_mode", "linearised_truth",
            "false_alarm", "faulty"} <= set(r)
    assert r["linearised_truth"]["identifiable"] and r["faulty"][0]["factor"] == 2.0
    runs = cal.run_rows(cases, results)
    summary = cal.summary(runs, cal.faulty_rows(cases, results))
    assert set(cal.QUANTITIES) | {"faulty sensor named"} == set(summary.quantity)
    p = SimpleNamespace(cracks=1, layouts=["I"], levels=[0.05], offsets=[2.0], faulty_noise=0.05,
                        source="trefftz", fe_mesh=None, degree=12, budget=3000, nlive=25)
    numbers, texts = page.page_numbers(runs, summary, p)
    assert numbers["runs"] == 1 and "too few runs" in texts["post_verdict"]
    assert "inverse crime" in texts["data_source"]
