"""Fig. 4: the three numerical experiments, their plates, cracks and sensors."""

from __future__ import annotations

from ..figure import Figure, Row

FIGURE = Figure(
    "experiments",
    paper={"experiments": [1, 2, 3]},
    fresh_s=40,
    files=("num_exp",),
    numbers="num_exp",
    comparisons=(
        Row("sensors, experiment I", "sensors_exp1", "", ".0f"),
        Row("sensors, experiment II", "sensors_exp2", "", ".0f"),
        Row("sensors, experiment III", "sensors_exp3", "", ".0f"),
        Row("crack half length a / L", "a_over_L", "", ".2f"),
        Row("crack angle, experiment III", "angle_exp3", "deg", ".0f"),
        Row("crack centre offset d / L, experiment III", "offset_exp3", "", ".2f"),
    ),
)
