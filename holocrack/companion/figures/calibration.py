"""The posterior's calibration: how often the true crack lies in the reported 95 % region,
the adequacy check's false alarms and the faulty sensor it names.

:func:`compute` reads (or computes) the study's records (:mod:`holocrack.calibration_store`),
its rows, summary and the page's numbers; :mod:`holocrack.companion.calibration` draws them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ... import calibration as cal
from ...calibration_store import clean_data, run_calibration
from ...noise import estimated_error, weighted_residuals
from ..calibration import page_numbers
from ..figure import Figure
from ..page_store import stored

__all__ = ["FIGURE", "compute", "discrepancy", "discrepancy_chi2"]

FIGURE = Figure(
    "calibration",
    paper={
        "cracks": 30,
        "crack_seed": 0,
        "layouts": ["I", "II", "grid"],
        "levels": [0.01, 0.05, 0.15],
        "draws": 1,
        "offsets": [1.1, 1.3, 2.0],
        "faulty_noise": 0.01,
        "source": "fe",
        "fe_mesh": None,
        "degree": None,
        "budget": 60000,
        "nlive": 100,
    },
    # two runs: a fixed low Trefftz degree throughout, its own data (an inverse crime, said
    # on the page), the faulty sensor at the one level run
    quick={"cracks": 1, "layouts": ["I"], "levels": [0.05], "faulty_noise": 0.05,
           "source": "trefftz", "degree": 16, "nlive": 30},
    # 270 posteriors, about 3.4 CPU-hours on two processes
    fresh_s=6100,
    files=("calibration",),
    numbers="calibration",
    book_figures=("calibration",),
)


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """The study for its settings ``p`` (:func:`holocrack.companion.settings` of
    ``"calibration"``), its records read from (or computed into) ``<store>/calibration``:
    ``runs`` (one row a run), ``summary`` (per layout and level: coverage, flags, false
    alarms, faulty sensors, with their intervals), ``numbers`` and ``texts``."""
    cases = _cases(p)
    results = run_calibration(cases, Path(store) / "calibration", processes)
    runs = cal.run_rows(cases, results)
    runs["discrepancy_chi2"] = stored(discrepancy_chi2, store, {"settings": vars(p)},
                                      records=str(Path(store) / "calibration"), processes=processes)
    summary = cal.summary(runs, cal.faulty_rows(cases, results))
    numbers, texts = page_numbers(runs, summary, p)
    missed = runs[runs.identifiable & ~runs.in_posterior]
    numbers |= {"missed": len(missed),
                "missed_discrepant": int((missed.discrepancy_chi2 > cal.CHI2_4D).sum()),
                "discrepant": int((runs.discrepancy_chi2 > cal.CHI2_4D).sum()),
                "model_error": cases[0].model_error}
    return SimpleNamespace(runs=runs, summary=summary, numbers=numbers, texts=texts)


def _cases(p: SimpleNamespace) -> list[cal.CalibrationCase]:
    """The study's runs for the page's settings ``p``."""
    true_cracks = cal.random_admissible_cracks(p.cracks, p.crack_seed)  # off every layout's sensors
    return cal.calibration_cases(true_cracks, p.layouts, p.levels, p.draws, p.offsets, p.faulty_noise,
                                 source=p.source, fe_mesh=p.fe_mesh, degree=p.degree,
                                 budget=p.budget, nlive=p.nlive)


def discrepancy_chi2(settings: dict, records: str, processes: int | None = None) -> list[float]:
    """:func:`discrepancy` of every run of the study of ``settings`` (the page's), its clean
    data read from the study's ``records`` directory: a page record
    (:func:`~holocrack.companion.page_store.stored`), computed once (about 90 Trefftz fits at
    the paper's settings)."""
    cases = _cases(SimpleNamespace(**settings))
    return discrepancy(cases, clean_data(cases, records, processes), settings["degree"])


def discrepancy(cases, clean, degree: int | None = None) -> list[float]:
    """Per run (``cases``, their clean strains ``clean``), the chi-square at the true crack of
    the clean data against the Trefftz model (the posterior's model), weighted as the
    likelihood weighs them: the noise of eq. (19) at the run's level and the model's own
    error at the crack (:func:`holocrack.noise.weighted_residuals`,
    :func:`holocrack.noise.estimated_error`): zero for a model that reproduces the data; above
    the 4-dof quantile (``CHI2_4D``), the discrepancy alone can move the estimate out of a
    95 % region."""
    models, fits, out = {}, {}, []
    for c, s in zip(cases, clean, strict=True):
        if c.layout not in models:
            models[c.layout] = cal.trefftz_model(cal.layout_problem(c.layout), degree)
        key = (c.layout, c.crack)
        if key not in fits:
            fits[key] = models[c.layout].evaluate([c.true_crack], outputs=("strains",))
        r = fits[key]
        error = float(estimated_error(r.states, 1, c.model_error)[0])
        out.append(float(np.sum(weighted_residuals(r.strains[0], s, c.noise, error) ** 2)))
    return out
