"""The posterior's calibration: how often the true crack lies in the reported 95 % region,
the adequacy check's false alarms and the faulty sensor it names."""

from __future__ import annotations

from ..figure import Figure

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
