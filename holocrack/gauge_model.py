"""A forward model that reports what rosettes of finite length read (issue 21, part 3).

:class:`GaugeAveraged` wraps any model of the :class:`~holocrack.responses.Model` protocol
that gives displacements at any point (the Trefftz model, the HNN, the reference FE). Its
strains at a sensor are the strain tensor (``eps_xx, eps_yy, gamma_xy``) that the sensor's
rosette implies (:func:`holocrack.rosettes.to_tensor`) from its gauges' readings, each the
exact mean strain along the gauge from the wrapped model's displacements at the gauge's ends
(:func:`holocrack.rosettes.gauge_readings`). With gauges of length 0 it is the wrapped model.
A gauge that reaches outside the plate, or whose ends lie on a crack, is refused by name.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .problem import Crack, Problem
from .responses import Model, Responses, check_outputs
from .rosettes import Rosettes, arm_ends, check_tensor_rosette, gauge_readings, to_tensor

__all__ = ["GaugeAveraged"]


class GaugeAveraged:
    """``model`` (of ``problem``) as its sensors' rosettes ``rosettes`` read it: strains only
    (module notes); the wrapped model's other attributes pass through."""

    def __init__(self, model: Model, problem: Problem, rosettes: Rosettes) -> None:
        check_tensor_rosette(rosettes.angles)
        if problem.rosettes != rosettes:  # the problem checks that the gauges are on the plate
            problem = replace(problem, rosettes=rosettes)
        self.model, self.problem, self.rosettes = model, problem, rosettes
        start, end = arm_ends(problem.sensors.z, rosettes)
        self._ends = np.concatenate([start.ravel(), end.ravel()])

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)

    def frozen(self, crack: Crack) -> GaugeAveraged:
        """The wrapped model frozen at ``crack`` (its least-squares refinement), still read
        by the rosettes."""
        return GaugeAveraged(self.model.frozen(crack), self.problem, self.rosettes)

    def evaluate(self, cracks: Sequence[Crack], *, outputs: Collection[str] | None = None,
                 **options: Any) -> Responses:  # fmt: skip
        """The rosettes' strain tensors (N, n_s, 3) of ``cracks`` at the sensors; ``options``
        go to the wrapped model's ``evaluate``. Only strains are given."""
        asked = check_outputs(("strains",) if outputs is None else outputs)
        if asked != {"strains"}:
            raise ValueError("a gauge-averaged model gives the strains its rosettes read, no "
                             "displacements or SIFs: ask the wrapped model for those")
        if self.rosettes.length == 0:
            return self.model.evaluate(cracks, outputs=("strains",), **options)
        r = self.model.evaluate(cracks, points=self._ends, outputs=("displacements",), **options)
        u = r.displacements[..., 0] + 1j * r.displacements[..., 1]  # (N, 2 n_s k)
        n, k = self.problem.sensors.n, len(self.rosettes.angles)
        start, end = u[:, : n * k].reshape(-1, n, k), u[:, n * k :].reshape(-1, n, k)
        r.strains = to_tensor(gauge_readings(start, end, self.rosettes), self.rosettes.angles)
        r.displacements = None
        return r
