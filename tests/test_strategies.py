"""Strategies are objects: one registry; adding a strategy touches it and nothing else."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from holocrack import cli, detect, experiment, strategies
from holocrack.companion.studies import model_options
from holocrack.ga import GAParameters
from holocrack.plot import COLORS, LABELS
from holocrack.strategies import STRATEGIES, Strategy, register, strategy
from holocrack.study import RunSpec, run_study

EXP1 = experiment(1)
NAME = "ga-trefftz-one-stage"


@pytest.fixture
def one_stage():
    """A strategy of the tests' own: the Trefftz model, one stage, no refinement."""
    s = register(Strategy(NAME, "trefftz", two_stage=False, transfer=False,
                          label="GA-Trefftz, one stage (test)", colour="#123456",
                          ga={"max_generations": 12}))
    yield s
    strategies._REGISTRY.pop(NAME)


def test_the_registry_holds_the_paper_strategies_and_ours():
    assert list(STRATEGIES) == ["ga-hnn", "ga-xfem", "ga-xfem-modified", "ga-trefftz"]
    hnn, xfem, modified, trefftz = STRATEGIES.values()
    assert (hnn.model, hnn.two_stage, hnn.transfer, hnn.refine) == ("hnn", True, True, False)
    assert (xfem.model, xfem.two_stage, xfem.transfer) == ("xfem", False, False)
    assert (modified.model, modified.two_stage, modified.transfer) == ("xfem", True, False)
    assert (trefftz.model, trefftz.refine) == ("trefftz", True)
    assert hnn.defaults == GAParameters() == xfem.defaults
    assert (trefftz.defaults.restart, trefftz.defaults.polish) == (10, True)
    assert strategy(trefftz) is trefftz and strategy("ga-xfem") is xfem
    assert xfem.deltas(GAParameters()) == {"delta": 0.1}
    assert modified.deltas(GAParameters(delta_short=0.05)) == {"delta": 0.1, "delta_short": 0.05}


def test_bad_strategies_are_refused_by_name():
    with pytest.raises(ValueError, match=r"strategy must be one of \('ga-hnn', .*got 'ga-fem'"):
        strategy("ga-fem")
    with pytest.raises(ValueError, match="strategy 'ga-hnn' is already registered"):
        register(Strategy("ga-hnn", "hnn", True, True, "x", "#000000"))
    with pytest.raises(ValueError, match="GAParameters.restart must be a positive integer"):
        register(Strategy("bad", "trefftz", True, False, "x", "#000000", ga={"restart": 0}))
    assert "bad" not in STRATEGIES
    with pytest.raises(ValueError, match=r"unknown GA parameter .*known: n_initial"):
        STRATEGIES["ga-xfem"].parameters(generations=3)


def test_a_new_strategy_runs_everywhere_from_its_registration(one_stage, tmp_path, capsys):
    run = detect(None, EXP1.problem, NAME, 0, target=EXP1.crack)
    o = run.outcome
    assert o["strategy"] == NAME and o["parameters"]["max_generations"] == 12
    assert set(run.generations.phase) == {"long"} and o["switch_generation"] is None
    assert "refined" not in o and "restarts" not in o
    # a study, its key and record (an in-process executor sees the test's registry)
    spec = RunSpec(NAME, seed=0, ga={"max_generations": 2})
    with ThreadPoolExecutor(1) as pool:
        (stored,) = run_study([spec], tmp_path, progress=False, executor=pool)
    assert stored.outcome["strategy"] == NAME and stored.outcome["generations"] <= 2
    assert "holocrack.trefftz" in stored.outcome["provenance"]["modules"]
    # the command line's choices, the plots' colours and labels, the companion's options
    assert cli.main(["detect", "--experiment", "1", "--strategy", NAME, "--max-generations",
                     "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["strategy"] == NAME
    assert COLORS[NAME] == "#123456" and LABELS[NAME].endswith("(test)")
    assert model_options(NAME, {"trefftz": {"degree": 28}, "xfem": {"mesh_size": 0.1}}) == {
        "degree": 28}


def test_ga_trefftz_takes_the_poles_under_tractions_and_none_in_grips():
    """GA-Trefftz's model options (``poles="auto"``), which a caller's override; the paper's
    strategies have none (their runs and keys unchanged)."""
    import numpy as np

    from holocrack.loads import Grip, Loads
    from holocrack.models import make_model
    from holocrack.problem import Plate, Problem, Sensors

    s = strategy("ga-trefftz")
    assert s.options() == {"poles": "auto"} and s.options({"poles": False}) == {"poles": False}
    assert all(strategy(n).options() == {} for n in ("ga-hnn", "ga-xfem", "ga-xfem-modified"))
    assert make_model(s.model, EXP1.problem, **s.options()).poles
    grips = Plate(L=0.5, H=2.0, lam=1.0, mu=1.0,
                  loads=Loads(top=Grip("clamped", force=1.0), bottom=Grip("fixed")))  # fmt: skip
    assert not make_model(s.model, Problem(grips, Sensors(np.array([0.1j]))), **s.options()).poles
    from holocrack.detection import _model

    assert _model(s, s.defaults, EXP1.problem, None, None).poles  # what detect searches with
    assert not _model(s, s.defaults, EXP1.problem, None, {"poles": False}).poles
