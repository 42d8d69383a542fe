"""The reported crack's uncertainty: the linearised covariance against the scatter of
repeated noisy detections, a user's detection, where the sensors cannot see a crack."""

from __future__ import annotations

from ...cases import random_set
from ..figure import Figure

FIGURE = Figure(
    "uncertainty",
    paper={
        "cases": list(random_set()),
        "levels": [0.0, 0.05, 0.10, 0.15],
        "seeds": 1,
        "validation_cases": ["exp1", "exp3", "r01", "r05", "r09"],
        "validation_levels": [0.01, 0.05],
        "draws": 60,
        "map_centres": 9,
        "map_angles": [0, 45, 90],
        "map_a": 0.2,
        "map_noise": 0.05,
    },
    quick={"cases": ["r01"], "levels": [0.0, 0.15], "seeds": 1,
           "validation_cases": ["exp1"], "validation_levels": [0.05], "draws": 5,
           "map_centres": 3, "map_angles": [0]},
    fresh_s=699,
    files=("uncertainty_validation", "user_detection", "visibility"),
    numbers="uncertainty",
    book_figures=("uncertainty_validation", "user_detection", "visibility"),
)
