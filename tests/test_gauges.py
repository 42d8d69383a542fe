"""Strain gauges of finite length and rosettes (issue 21, part 3): closed forms, the wrapped
Trefftz model against a quadrature of its own strains, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack import experiment
from holocrack.gauge_model import GaugeAveraged
from holocrack.objective import fitness
from holocrack.responses import Responses
from holocrack.rosettes import Rosettes, arm_ends, gauge_readings, rosette_matrix, to_tensor
from holocrack.trefftz import TrefftzModel


class Polynomial:
    """A displacement field in closed form (a test's reference, not a crack model):
    ``u_x = a x + c y / 2 + x^3``, ``u_y = c x / 2 + b y``."""

    def __init__(self, a: float, b: float, c: float, cubic: float = 0.0) -> None:
        self.a, self.b, self.c, self.cubic = a, b, c, cubic

    def evaluate(self, cracks, *, points, outputs):
        x, y = points.real, points.imag
        ux = self.a * x + 0.5 * self.c * y + self.cubic * x**3
        uy = 0.5 * self.c * x + self.b * y
        d = np.stack([ux, uy], axis=-1)[None].repeat(len(cracks), axis=0)
        return Responses(None, d, None, np.zeros(len(cracks)))


def test_the_rectangular_rosette_matrix():
    assert np.allclose(rosette_matrix([0, 45, 90]), [[1, 0, 0], [0.5, 0.5, 0.5], [0, 1, 0]], atol=1e-16)


@pytest.mark.parametrize("angles", [(0, 45, 90), (0, 60, 120), (10, 50, 100, 170)])
def test_a_rosette_gives_back_the_tensor(angles):
    eps = np.random.default_rng(0).normal(size=(5, 3))
    assert np.allclose(to_tensor(eps @ rosette_matrix(angles).T, angles), eps, rtol=0, atol=1e-14)


@pytest.mark.parametrize("angles", [(0, 90), (0, 180, 90)])
def test_angles_that_do_not_determine_the_tensor_are_refused(angles):
    with pytest.raises(ValueError, match="do not determine the strain tensor"):
        to_tensor(np.zeros(len(angles)), angles)


def test_a_uniform_strain_is_read_exactly_at_any_length():
    p = experiment(1).problem
    model = GaugeAveraged(Polynomial(1e-3, -3e-4, 2e-4), p, Rosettes((0, 45, 90), 0.15))
    eps = model.evaluate([experiment(1).crack]).strains
    assert eps.shape == (1, 10, 3)
    assert np.allclose(eps, [1e-3, -3e-4, 2e-4], rtol=1e-12, atol=0)


def test_a_gauge_reads_the_mean_of_its_strain():
    """``u_x = x^3``: a gauge along x of length l centred at x0 reads the mean of ``3 x^2``,
    ``3 x0^2 + l^2 / 4``; one along y reads 0."""
    z, ros = np.array([0.3 + 0.2j, -0.5 + 0.1j]), Rosettes((0, 90), 0.2)
    start, end = arm_ends(z, ros)
    field = Polynomial(0.0, 0.0, 0.0, cubic=1.0)
    u = lambda w: field.evaluate([None], points=w.ravel(), outputs=None).displacements[0]  # noqa: E731
    ua, ub = (u(w) @ [1, 1j] for w in (start, end))
    read = gauge_readings(ua.reshape(2, 2), ub.reshape(2, 2), ros)
    assert np.allclose(read[:, 0], 3 * z.real**2 + 0.2**2 / 4, rtol=1e-14, atol=0)
    assert np.allclose(read[:, 1], 0.0, atol=1e-16)


def test_the_wrapped_trefftz_model_is_the_mean_of_its_own_strains():
    """Against a 16-point Gauss quadrature of the Trefftz model's strains along each gauge
    (0.1 L, a rectangular rosette at experiment I's sensors): F at most 1e-8."""
    e = experiment(1)
    ros = Rosettes((0, 45, 90), 0.1)
    trefftz = TrefftzModel(e.problem, degree=28)
    gauges = GaugeAveraged(trefftz, e.problem, ros).evaluate([e.crack]).strains[0]
    s, w = np.polynomial.legendre.leggauss(16)
    t = np.exp(1j * np.radians(ros.angles))
    pts = e.problem.sensors.z[:, None, None] + 0.05 * s[None, None, :] * t[None, :, None]  # (n, k, q)
    eps = trefftz.evaluate([e.crack], points=pts.ravel(), outputs=("strains",)).strains[0]
    normal = (eps @ rosette_matrix(ros.angles).T).reshape(10, 3, 16, 3)  # every direction
    along = np.stack([normal[:, j, :, j] for j in range(3)], axis=1)  # (n, k, q)
    mean = along @ w / 2.0
    assert fitness(gauges, to_tensor(mean, ros.angles)) <= 1e-8
    assert fitness(gauges, e.problem.sensors.strains) > 1e-6  # a 0.1 L gauge is not a point


def test_gauges_that_reach_outside_the_plate_are_refused_by_sensor():
    p = experiment(1).problem
    with pytest.raises(ValueError, match=r"gauges of sensor 0 at \(-0\.8, 0\.8\), 0\.5 long, reach outside"):
        GaugeAveraged(TrefftzModel(p), p, Rosettes((0, 45, 90), 0.5))
    with pytest.raises(ValueError, match="Rosettes.length must be a non-negative length"):
        Rosettes((0, 45, 90), -1.0)
    with pytest.raises(ValueError, match="no displacements or SIFs"):
        GaugeAveraged(TrefftzModel(p), p, Rosettes((0, 45, 90), 0.1)).evaluate(
            [experiment(1).crack], outputs=("strains", "sif"))


def test_rosette_data_are_fitted_as_gauges_not_as_points():
    """Data of 0.2 L rosettes at experiment I's crack (the Trefftz model read by them), the
    crack refined from a start 0.03 L off: with the gauges E 1e-4 L (the model's degree
    floor), read as point strains 0.036 L (measured; 0.009 L at 0.1 L, 0.0023 L at 0.05 L)."""
    from holocrack.objective import detection_error
    from holocrack.problem import Crack
    from holocrack.refine import refine

    e = experiment(1)
    ros = Rosettes((0, 45, 90), 0.2)
    data = GaugeAveraged(TrefftzModel(e.problem), e.problem, ros).evaluate([e.crack]).strains[0]
    start = Crack(e.crack.tip_plus + 0.03 + 0.02j, e.crack.tip_minus - 0.02 + 0.01j)
    gauges = refine(e.problem, data, start, GaugeAveraged(TrefftzModel(e.problem), e.problem, ros))
    points = refine(e.problem, data, start, TrefftzModel(e.problem))
    assert detection_error(gauges.crack, e.crack) <= 1e-3
    assert detection_error(points.crack, e.crack) >= 0.02


def test_a_problem_json_with_gauges_makes_every_model_read_them(tmp_path):
    """``"gauges"`` in the problem JSON (issue 21): the case's sensors are rosettes, every
    model built for it reads them (the Trefftz model's fit to rosette data is exact at the
    true crack), and gauges that reach outside the plate are refused with the CSV's line."""
    import json

    from holocrack.io import write_sensors
    from holocrack.models import make_model
    from holocrack.problem import Sensors
    from holocrack.problem_io import load_case, write_problem

    e = experiment(1)
    ros = Rosettes((0, 45, 90), 0.2)
    data = GaugeAveraged(TrefftzModel(e.problem), e.problem, ros).evaluate([e.crack]).strains[0]
    csv, prob = tmp_path / "d.csv", tmp_path / "p.json"
    write_sensors(csv, Sensors(e.problem.sensors.z, data))
    write_problem(prob, e.problem.plate, e.problem.search, e.crack)
    doc = json.loads(prob.read_text())
    doc["gauges"] = {"angles": [0, 45, 90], "length": 0.2}
    prob.write_text(json.dumps(doc))
    case, target = load_case(csv, prob)
    assert case.rosettes == ros
    model = make_model("trefftz", case)
    assert isinstance(model, GaugeAveraged)
    assert fitness(model.evaluate([target]).strains[0], data) < 1e-20
    assert fitness(make_model("trefftz", e.problem).evaluate([target]).strains[0], data) > 1e-5
    doc["gauges"]["length"] = 0.5
    prob.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"d\.csv, line 2: this sensor's gauges, 0\.5 long"):
        load_case(csv, prob)
    doc["gauges"] = {"angles": [0, 90, 180], "length": 0.1}
    prob.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"p\.json, field gauges: rosette angles \[0.0, 90.0, 180.0\]"):
        load_case(csv, prob)
