"""Calibration of the crack's uncertainty over random cracks (beyond the paper, issue 22).

Does a 95 % region contain the true crack in 95 % of the runs? One calibration run
(:class:`CalibrationCase`) is a sensor layout, a true crack, a noise level ``m`` and a
draw:

* Data. The clean strains of the true crack at the layout's sensors from a model
  independent of the Trefftz model the posterior uses (``source="fe"``: the reference
  finite elements, :func:`holocrack.fem.solve`, one solve per crack evaluated at every
  layout's sensors, :func:`crack_strains`), or from the Trefftz model itself at the run's
  degree (``source="trefftz"``: an inverse crime, which measures the sampler and not the
  model error). The measured strains add the noise of eq. (19)
  (:func:`holocrack.objective.add_noise`), drawn from a seed that is a hash of the run's
  layout, crack, level and draw (:func:`noise_seed`): runs of other cases share no draw,
  and a run draws the same noise in any study, whatever its sampler settings.
* The posterior (:func:`holocrack.posterior.posterior`, the noise level given): whether the
  truth lies in its 95 % region (``region="posterior"``: the highest-density region of its
  modes' Gaussian mixture) and in the 95 % region of its nearest mode (``region="mode"``);
  ``identifiable`` or not.
* The linearised ellipses (:func:`holocrack.refine.refine`, noise given), started once from
  the posterior's most probable mode (what a user has, who does not know the truth) and once
  from the truth (the linearisation alone): the truth is inside the 95 % region when its
  squared Mahalanobis distance ``d^2 = dp^T C^-1 dp`` (``C`` the covariance
  ``uncertainty.cov``, ``dp`` the smaller over both tip orders) is at most the chi-square
  quantile :data:`CHI2_4D` (4 degrees of freedom; 9.49 at 95 %).
* The adequacy check (:func:`holocrack.adequacy.adequacy`) of the fit refined from the best
  mode on the run's data, one crack read by sound sensors: an inadequate verdict is a false
  alarm (with FE data it includes the Trefftz model's error, as a user's data would).
* The faulty sensor (runs of a case with ``offsets``): one sensor, drawn by the run's seed,
  reads ``factor`` times its noisy value (:func:`inject_fault`); the crack is refined from
  the truth on those data and the adequacy check either names that sensor as an outlier or
  not.

:func:`clopper_pearson` gives the exact binomial interval of a fraction, :func:`summary`
the fractions per layout and level. The run store of the study is
:mod:`holocrack.calibration_store`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import stats

from .adequacy import fit_adequacy
from .checks import check_seed
from .experiments import sensor_positions
from .fem import solve
from .ga import random_cracks
from .nested import MAX_EVALUATIONS, NLIVE
from .noise import MODEL_ERROR, check_level, check_model_error
from .objective import add_noise
from .posterior import EXPLORE_DEGREE, TIP_SWAP, posterior
from .problem import Crack, Plate, Problem, SearchSpace, Sensors
from .refine import Refinement, refine
from .trefftz import TrefftzModel

__all__ = [
    "CHI2_4D", "FAULTY_NOISE", "GRID", "GRID_HALF", "LAYOUTS", "LAYOUT_LABELS", "LEVEL",
    "OFFSETS", "QUANTITIES", "SOURCES", "CalibrationCase", "calibrate",
    "calibration_cases", "clopper_pearson", "crack_strains", "faulty_rows", "faulty_sensor",
    "fraction", "inject_fault", "layout_problem", "layout_sensors", "linearised_d2", "noise_seed",
    "random_admissible_cracks", "run_rows", "summary", "trefftz_model",
]  # fmt: skip

#: The sensor layouts: experiment I's 10 sensors, experiment II's 16, a square grid.
LAYOUTS = ("I", "II", "grid")
#: Their names on a page.
LAYOUT_LABELS = {"I": "experiment I", "II": "experiment II", "grid": "6 x 6 grid"}
#: The grid: ``GRID`` x ``GRID`` sensors on ``[-GRID_HALF L, GRID_HALF L]^2`` (the extent of
#: the experiments' sensors, so its corners are theirs).
GRID, GRID_HALF = 6, 0.8
#: Where the data come from: the reference FE, or the Trefftz model (an inverse crime).
SOURCES = ("fe", "trefftz")
#: The level of every region.
LEVEL = 0.95
#: The squared Mahalanobis radius of the 95 % region of four tip coordinates.
CHI2_4D = float(stats.chi2.ppf(LEVEL, 4))
#: The faulty sensor's factors (off by 10 %, 30 %, 100 %) and the noise level of that test.
OFFSETS, FAULTY_NOISE = (1.1, 1.3, 2.0), 0.01


def layout_sensors(layout: str, L: float = 1.0) -> np.ndarray:
    """The complex sensor positions (n_s,) of ``layout`` (:data:`LAYOUTS`) on a plate of half
    side ``L``: experiment I's or II's (:func:`holocrack.experiments.sensor_positions`), or
    the grid (row by row from the bottom)."""
    if layout == "I":
        return sensor_positions(1, L)
    if layout == "II":
        return sensor_positions(2, L)
    if layout == "grid":
        g = np.linspace(-GRID_HALF * L, GRID_HALF * L, GRID)
        return (g[None, :] + 1j * g[:, None]).ravel()
    raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")


def layout_problem(layout: str, plate: Plate | None = None,
                   strains: np.ndarray | None = None) -> Problem:  # fmt: skip
    """The paper's plate and search space with the sensors of ``layout`` (and ``strains``
    (n_s, 3) as their measured values, when given)."""
    plate = plate or Plate()
    return Problem(plate, Sensors(layout_sensors(layout, plate.L), strains),
                   SearchSpace.default(plate.L))  # fmt: skip


def random_admissible_cracks(n: int, seed: int, layouts: Sequence[str] = LAYOUTS,
                             plate: Plate | None = None) -> list[Crack]:  # fmt: skip
    """``n`` random admissible cracks (:func:`holocrack.ga.random_cracks`: both tips uniform
    in the paper's search box, at least its minimum length), drawn from ``seed``, those
    through a sensor of any of ``layouts`` (:meth:`Problem.on_crack`) redrawn."""
    check_seed(seed, "seed")
    problems = [layout_problem(lay, plate) for lay in layouts]
    rng = np.random.default_rng(seed)
    out: list[Crack] = []
    while len(out) < n:
        crack = random_cracks(1, problems[0].search, rng)[0]
        if not any(np.any(p.on_crack(crack)) for p in problems):
            out.append(crack)
    return out


def trefftz_model(problem: Problem, degree: int | None = None) -> TrefftzModel:
    """The Trefftz model of ``problem`` at ``degree`` (``None``: its automatic degree)."""
    return TrefftzModel(problem) if degree is None else TrefftzModel(problem, degree=degree)


def crack_strains(crack: Crack, layouts: Sequence[str], source: str = "fe",
                  plate: Plate | None = None, fe_mesh: Sequence[float] | None = None,
                  degree: int | None = None) -> dict[str, np.ndarray]:  # fmt: skip
    """The clean strains (n_s, 3) of ``crack`` at each layout's sensors.

    ``source="fe"``: one reference FE solve (:func:`holocrack.fem.solve`, ``fe_mesh`` =
    ``(h_boundary, h_tip)`` times ``L``, default the reference mesh, about 25 s) evaluated
    at every layout's sensors; ``"trefftz"``: the Trefftz model (:func:`trefftz_model`, at
    ``degree``, default automatic).
    """
    plate = plate or Plate()
    if source == "fe":
        kw = {} if fe_mesh is None else {"h_boundary": fe_mesh[0] * plate.L,
                                         "h_tip": fe_mesh[1] * plate.L}  # fmt: skip
        sol = solve(plate, crack, **kw)
        return {lay: sol.at(layout_sensors(lay, plate.L))[0] for lay in layouts}
    if source == "trefftz":
        return {lay: trefftz_model(layout_problem(lay, plate), degree).evaluate(
            [crack], outputs=("strains",)).strains[0] for lay in layouts}  # fmt: skip
    raise ValueError(f"source must be one of {SOURCES}, got {source!r}")


@dataclass(frozen=True)
class CalibrationCase:
    """One calibration run (module notes): ``layout``, the true ``crack`` (x+, y+, x-, y-),
    the noise level ``noise`` (``m`` of eq. (19), in (0, 1]), the ``draw`` index, the data
    ``source`` and ``fe_mesh`` (``(h_boundary, h_tip)`` times L, ``None`` the reference
    mesh), the posterior's ``budget`` (evaluations of the nested sampler) and ``nlive``, the
    faulty sensor's ``offsets`` (factors; empty: no faulty-sensor test), the ``level`` of
    the regions, the ``degree`` of every Trefftz model of the run (the posterior's
    accurate one, the refinements', the adequacy fits' and, with ``source="trefftz"``, the
    data's; ``None``: automatic, the default; a low fixed degree is a cheap test setting)
    and the least relative ``model_error`` of the likelihood and the adequacy test
    (:mod:`holocrack.noise`)."""

    layout: str
    crack: tuple[float, float, float, float]
    noise: float
    draw: int = 0
    source: str = "fe"
    fe_mesh: tuple[float, float] | None = None
    budget: int = MAX_EVALUATIONS
    nlive: int = NLIVE
    offsets: tuple[float, ...] = ()
    level: float = LEVEL
    degree: int | None = None
    model_error: float = MODEL_ERROR

    def __post_init__(self) -> None:
        check_model_error(self.model_error, "CalibrationCase.model_error")
        layout_sensors(self.layout)
        Crack.from_array(self.crack)
        check_level(self.noise)
        if self.noise is None:
            raise ValueError("CalibrationCase.noise must be a level m in (0, 1], got None")
        check_seed(self.draw, "CalibrationCase.draw")
        if self.source not in SOURCES:
            raise ValueError(f"CalibrationCase.source must be one of {SOURCES}, got {self.source!r}")
        for name in ("budget", "nlive", "degree"):
            v = getattr(self, name)
            if name == "degree" and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"CalibrationCase.{name} must be a positive integer, got {v!r}")
        if any(not (math.isfinite(f) and f > 0) for f in self.offsets):
            raise ValueError(f"CalibrationCase.offsets must be positive factors, got {self.offsets}")
        if not 0.0 < self.level < 1.0:
            raise ValueError(f"CalibrationCase.level must be in (0, 1), got {self.level!r}")

    @property
    def true_crack(self) -> Crack:
        return Crack.from_array(self.crack)

    def record(self) -> dict:
        """The parameters as JSON values (tuples as lists): what a stored record holds."""
        return json.loads(json.dumps(asdict(self)))


def calibration_cases(cracks: Sequence[Crack], layouts: Sequence[str], levels: Sequence[float],
                      draws: int = 1, offsets: Sequence[float] = OFFSETS,
                      faulty_noise: float = FAULTY_NOISE, **options) -> list[CalibrationCase]:  # fmt: skip
    """Every layout, crack, level and draw (``draws`` per crack), in that order; the runs at
    ``faulty_noise`` carry the faulty sensor's ``offsets``. ``options``: the other fields of
    :class:`CalibrationCase` (``source``, ``fe_mesh``, ``budget``, ``nlive``, ``level``,
    ``degree``, ``model_error``)."""
    fe_mesh = options.pop("fe_mesh", None)
    fe_mesh = None if fe_mesh is None else tuple(float(h) for h in fe_mesh)
    return [CalibrationCase(lay, tuple(float(v) for v in c.as_array()), float(m), d,
                            fe_mesh=fe_mesh, offsets=tuple(float(f) for f in offsets)
                            if math.isclose(m, faulty_noise) else (), **options)
            for lay in layouts for c in cracks for m in levels for d in range(draws)]  # fmt: skip


def noise_seed(case: CalibrationCase) -> int:
    """The run's seed: the first 63 bits of the SHA-256 of its layout, crack, level and draw."""
    text = json.dumps([case.layout, list(case.crack), case.noise, case.draw])
    return int(hashlib.sha256(text.encode()).hexdigest()[:16], 16) >> 1


def inject_fault(measured: np.ndarray, sensor: int, factor: float) -> np.ndarray:
    """A copy of ``measured`` (n_s, 3) whose ``sensor`` reads ``factor`` times its value (all
    three components): a sensor off by ``factor - 1``."""
    out = np.array(measured, dtype=float, copy=True)
    out[sensor] *= factor
    return out


def linearised_d2(ref: Refinement, truth: Crack) -> float:
    """The squared Mahalanobis distance of ``truth`` to the refined crack under its
    linearised covariance (the smaller over both tip orders); NaN where not identifiable."""
    u = ref.uncertainty
    if not u.identifiable:
        return math.nan
    inv = np.linalg.inv(u.cov)
    p = ref.crack.as_array()
    t = truth.as_array()
    return float(min((q - p) @ inv @ (q - p) for q in (t, t[list(TIP_SWAP)])))


def _linearised(problem: Problem, measured: np.ndarray, start: Crack, truth: Crack,
                case: CalibrationCase) -> tuple[Refinement, dict]:  # fmt: skip
    """The refinement from ``start`` and its verdict on ``truth`` (inside the region)."""
    ref = refine(problem, measured, start, trefftz_model(problem, case.degree), noise=case.noise)
    d2 = linearised_d2(ref, truth)
    return ref, {"identifiable": bool(ref.uncertainty.identifiable), "d2": d2,
                 "inside": bool(d2 <= stats.chi2.ppf(case.level, 4)),
                 "crack": ref.crack.as_array().tolist(), "fitness": ref.fitness}  # fmt: skip


def _fit_adequacy(problem: Problem, crack: Crack, measured: np.ndarray, case: CalibrationCase):
    """The adequacy of ``crack``'s fit (the run's Trefftz model) to ``measured``."""
    return fit_adequacy(problem, trefftz_model(problem, case.degree), crack, measured, case.noise,
                        model_error=case.model_error)


def faulty_sensor(problem: Problem, measured: np.ndarray, truth: Crack, case: CalibrationCase,
                  sensor: int) -> list[dict]:  # fmt: skip
    """The faulty-sensor test at each of ``case.offsets``: ``sensor`` of the ``measured``
    strains (n_s, 3) reads ``factor`` times its value (:func:`inject_fault`), the crack is
    refined from ``truth`` on those data and the adequacy check run on that fit. One row per
    factor: ``sensor``, ``named`` (among the outliers), ``first`` (the worst outlier), the
    ``outliers``, ``adequate`` and ``p_value``."""
    rows = []
    for factor in case.offsets:
        data = inject_fault(measured, sensor, factor)
        ref = refine(problem, data, truth, trefftz_model(problem, case.degree), noise=case.noise)
        fit = _fit_adequacy(problem, ref.crack, data, case)
        named = [o["sensor"] for o in fit.outliers]
        rows.append({"factor": factor, "sensor": sensor, "named": sensor in named,
                     "first": bool(named) and named[0] == sensor, "outliers": named,
                     "adequate": fit.adequate, "p_value": fit.p_value})  # fmt: skip
    return rows


def calibrate(case: CalibrationCase, clean: np.ndarray, plate: Plate | None = None) -> dict:
    """One calibration run (module notes) on the ``clean`` strains (n_s, 3) of its crack at
    its layout's sensors. Returns JSON values: the posterior's summary and verdicts
    (``posterior``, ``in_posterior``, ``in_mode``, ``d2_mode``), the linearised verdicts
    from the best mode and from the truth (``linearised_mode``, ``linearised_truth``), the
    clean fit's adequacy (``false_alarm``, ``p_value``, ``clean_outliers``), the faulty
    sensor's rows (``faulty``) and the run's ``cpu_seconds``."""
    c0 = time.process_time()
    problem = layout_problem(case.layout, plate)
    truth = case.true_crack
    rng = np.random.default_rng(noise_seed(case))
    measured = add_noise(clean, case.noise, rng)
    sensor = int(rng.integers(problem.sensors.n))
    model = None if case.degree is None else trefftz_model(problem, case.degree)
    post = posterior(problem, measured, noise=case.noise, model=model,
                     explore=min(EXPLORE_DEGREE, case.degree or EXPLORE_DEGREE),
                     nlive=case.nlive, max_evaluations=case.budget,
                     seed=noise_seed(case) % 2**32, model_error=case.model_error)  # fmt: skip
    ref, lin_mode = _linearised(problem, measured, post.modes[0].crack, truth, case)
    lin_truth = _linearised(problem, measured, truth, truth, case)[1]
    fit = _fit_adequacy(problem, ref.crack, measured, case)
    return {
        "posterior": post.to_dict(), "identifiable": bool(post.identifiable),
        "in_posterior": post.contains(truth, case.level, region="posterior"),
        "in_mode": post.contains(truth, case.level, region="mode"),
        "d2_mode": float(np.min(post.mahalanobis2(truth))),
        "linearised_mode": lin_mode, "linearised_truth": lin_truth,
        "false_alarm": not fit.adequate, "p_value": fit.p_value,
        "clean_outliers": [o["sensor"] for o in fit.outliers],
        "faulty": faulty_sensor(problem, measured, truth, case, sensor),
        "cpu_seconds": time.process_time() - c0,
    }  # fmt: skip


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """The exact (Clopper-Pearson) ``level`` interval of a binomial fraction ``k / n``:
    ``(B(a/2; k, n - k + 1), B(1 - a/2; k + 1, n - k))`` with ``B`` the beta quantile
    (scipy.stats.beta) and ``a = 1 - level``; 0 below ``k = 0`` and 1 above ``k = n``;
    ``(nan, nan)`` for ``n = 0``."""
    if isinstance(k, bool) or isinstance(n, bool) or not 0 <= k <= n:
        raise ValueError(f"clopper_pearson needs 0 <= k <= n, got k={k!r}, n={n!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if n == 0:
        return math.nan, math.nan
    a = 1.0 - level
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def fraction(flags: Sequence[bool], level: float = LEVEL) -> dict[str, float]:
    """``k``, ``n``, the fraction ``k / n`` (NaN for none) and its Clopper-Pearson
    interval ``low``, ``high`` of boolean ``flags``."""
    flags = [bool(f) for f in flags]
    k, n = sum(flags), len(flags)
    lo, hi = clopper_pearson(k, n, level)
    return {"k": k, "n": n, "fraction": k / n if n else math.nan, "low": lo, "high": hi}


def run_rows(cases: Sequence[CalibrationCase], results: Sequence[dict]) -> pd.DataFrame:
    """One row per run: the case (layout, crack as x+ .. y-, noise, draw) and its verdicts."""
    rows = []
    for c, r in zip(cases, results, strict=True):
        lm, lt = r["linearised_mode"], r["linearised_truth"]
        rows.append({
            "layout": c.layout, **dict(zip(("x+", "y+", "x-", "y-"), c.crack)),
            "noise": c.noise, "draw": c.draw, "identifiable": r["identifiable"],
            "modes": len(r["posterior"]["modes"]), "in_posterior": r["in_posterior"],
            "in_mode": r["in_mode"], "d2_mode": r["d2_mode"],
            "lin_identifiable": lm["identifiable"], "lin_inside": lm["inside"], "lin_d2": lm["d2"],
            "lin_truth_identifiable": lt["identifiable"], "lin_truth_inside": lt["inside"],
            "false_alarm": r["false_alarm"], "p_value": r["p_value"],
            "evaluations": r["posterior"]["evaluations"],
            "posterior_cpu": r["posterior"]["cpu_seconds"], "cpu_seconds": r["cpu_seconds"],
        })  # fmt: skip
    return pd.DataFrame(rows)


def faulty_rows(cases: Sequence[CalibrationCase], results: Sequence[dict]) -> pd.DataFrame:
    """One row per faulty-sensor test: layout, noise, factor, sensor, named, first, adequate."""
    rows = [{"layout": c.layout, "noise": c.noise, "draw": c.draw, **{k: f[k] for k in (
        "factor", "sensor", "named", "first", "adequate")}}
            for c, r in zip(cases, results, strict=True) for f in r["faulty"]]  # fmt: skip
    return pd.DataFrame(rows, columns=["layout", "noise", "draw", "factor", "sensor", "named",
                                       "first", "adequate"])  # fmt: skip


#: The fractions of :func:`summary`: name -> (the runs it counts over, the flag counted).
QUANTITIES = {
    "posterior coverage": ("identifiable", "in_posterior"),
    "posterior coverage, all runs": (None, "in_posterior"),
    "truth in a listed mode": ("not identifiable", "in_mode"),
    "linearised coverage": ("lin_identifiable", "lin_inside"),
    "linearised coverage from the truth": ("lin_truth_identifiable", "lin_truth_inside"),
    "non-identifiable": (None, "not identifiable"),
    "false alarm": (None, "false_alarm"),
}


def _flags(g: pd.DataFrame, column: str | None) -> pd.Series:
    if column is None:
        return pd.Series(True, index=g.index)
    if column.startswith("not "):
        return ~g[column[4:]].astype(bool)
    return g[column].astype(bool)


def summary(runs: pd.DataFrame, faulty: pd.DataFrame | None = None,
            level: float = LEVEL) -> pd.DataFrame:  # fmt: skip
    """The fractions with their Clopper-Pearson intervals, one row per layout, noise level
    and quantity (:data:`QUANTITIES`; the faulty sensor's ``"faulty sensor named"`` per
    ``factor``): ``k`` of ``n`` runs, ``fraction``, ``low``, ``high``."""
    rows = []
    for (lay, m), g in runs.groupby(["layout", "noise"], sort=False):
        for name, (over, flag) in QUANTITIES.items():
            sel = _flags(g, over)
            rows.append({"layout": lay, "noise": m, "quantity": name, "factor": math.nan,
                         **fraction(_flags(g, flag)[sel], level)})  # fmt: skip
    if faulty is not None and len(faulty):
        for (lay, m, f), g in faulty.groupby(["layout", "noise", "factor"], sort=False):
            rows.append({"layout": lay, "noise": m, "quantity": "faulty sensor named",
                         "factor": f, **fraction(g["named"], level)})  # fmt: skip
    return pd.DataFrame(rows)

