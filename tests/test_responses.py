"""The outputs of ``Model.evaluate``: every model computes what it is asked for, the same
numbers as a full evaluation, and refuses an unknown output by name."""

from __future__ import annotations

import numpy as np
import pytest

import holocrack as hc
from holocrack.models import make_model
from holocrack.problem import Crack
from holocrack.responses import OUTPUTS, check_outputs

EXP1 = hc.experiment(1)
CRACKS = [EXP1.crack, Crack(0.2 + 0.1j, -0.3 - 0.2j)]
MODELS = {
    "trefftz": {},
    "xfem": {"mesh_size": 0.1},
    "hnn": {"epochs": 5, "n_boundary": 100},
    "fem": {"h_boundary": 0.1, "h_tip": 0.005},
}


@pytest.mark.parametrize("name", list(MODELS))
def test_each_output_alone_equals_the_full_evaluation(name):
    model = make_model(name, EXP1.problem, **MODELS[name])
    full = model.evaluate(CRACKS, seed=[3, 4])
    for out in OUTPUTS:
        part = model.evaluate(CRACKS, seed=[3, 4], outputs=(out,))
        np.testing.assert_array_equal(getattr(part, out), getattr(full, out))
        assert all(getattr(part, other) is None for other in OUTPUTS if other != out)
        assert len(part) == 2 and part.converged.shape == (2,)
    np.testing.assert_array_equal(model.evaluate(CRACKS, seed=[3, 4], outputs="sif").sif,
                                  full.sif)


def test_unknown_or_empty_outputs_are_refused_by_name():
    assert check_outputs(None) == frozenset(OUTPUTS)
    for bad in (("stress",), (), ["strains", "K"]):
        with pytest.raises(ValueError, match="outputs must be a non-empty subset"):
            check_outputs(bad)
    with pytest.raises(ValueError, match="outputs"):
        make_model("trefftz", EXP1.problem).evaluate(CRACKS, outputs=("strain",))
