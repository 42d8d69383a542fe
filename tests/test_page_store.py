"""The pages' own computations in the run store (holocrack.companion.page_store): what goes
in comes back to the bit, a stored record is read back, not recomputed, an edited one is
set aside, a failure is named."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy.stats import chi2

from holocrack.companion.beyond import scatter_interval
from holocrack.companion.page_store import PageStoreError, _jsonable, decode, encode, stored
from holocrack.problem import Crack


def test_encode_decode_restores_frames_arrays_tuples_to_the_bit():
    frame = pd.DataFrame({"n": [1, 2, 3], "F": [1e-300, np.nan, 1 / 3], "ok": [True, False, True],
                          "model": ["HNN", "XFEM", "FE"]})
    value = {"table": frame, "map": np.linspace(0, 1, 6).reshape(2, 3) ** 0.5,
             "pair": (0.1 + 0.2, float(np.float64(7) / 3)), "rows": [{"K_I": np.float64(1.25)}]}
    back = decode(json.loads(json.dumps(encode(value))))
    pd.testing.assert_frame_equal(back["table"], frame)
    assert back["map"].dtype == np.float64 and np.array_equal(back["map"], value["map"])
    assert back["pair"] == value["pair"] and isinstance(back["pair"], tuple)
    assert back["rows"] == [{"K_I": 1.25}]


def test_a_stored_computation_is_read_back_and_an_edited_one_recomputed(tmp_path):
    first = stored(scatter_interval, tmp_path, {"draws": 60, "level": 0.99})
    nu = 59  # the closed form: sqrt(chi2 quantiles / nu)
    assert first == pytest.approx(tuple(np.sqrt(chi2.ppf([0.005, 0.995], nu) / nu)), rel=1e-12)
    (path,) = (tmp_path / "pages").glob("*.json")
    record = json.loads(path.read_text())
    assert record["kind"] == "holocrack.companion.beyond.scatter_interval"
    assert record["params"] == {"draws": 60, "level": 0.99}
    assert "companion/beyond.py" in record["provenance"]["sources"]
    mtime = path.stat().st_mtime_ns
    assert stored(scatter_interval, tmp_path, {"draws": 60, "level": 0.99}) == first
    assert path.stat().st_mtime_ns == mtime  # read back, not written again
    record["params"]["draws"] = 61  # an edited record: set aside, recomputed
    path.write_text(json.dumps(record))
    assert stored(scatter_interval, tmp_path, {"draws": 60, "level": 0.99}) == first
    assert len(list((tmp_path / "pages").glob("*.corrupt"))) == 1
    assert stored(scatter_interval, tmp_path, {"draws": 30, "level": 0.99}) != first


def test_bad_computations_are_refused_by_name(tmp_path):
    with pytest.raises(PageStoreError, match="scatter_interval failed.*draws must be at least 2"):
        stored(scatter_interval, tmp_path, {"draws": 1})
    with pytest.raises(ValueError, match="module-level function"):
        stored(lambda draws: draws, tmp_path, {"draws": 1})
    with pytest.raises(TypeError, match="no JSON form"):
        stored(scatter_interval, tmp_path, {"draws": 60, "level": object()})
    crack = Crack(0.1 + 0.2j, -0.3 - 0.1j)
    assert _jsonable({"c": crack, "t": (1, 2)}) == {"c": [0.1, 0.2, -0.3, -0.1], "t": [1, 2]}
