"""The paper's outlook: the edge crack in the reference FE, the Trefftz model and the HNN,
and what the internal crack model says of an edge crack's data."""

from __future__ import annotations

from ..figure import Figure

FIGURE = Figure(
    "outlook",
    paper={
        "edge_cracks": 10,
        "crack_seed": 0,
        "layouts": ["I", "II", "grid"],
        "levels": [0.0, 0.05],
        "sif_depths": [0.2, 0.4, 0.6, 0.8],
        "sif_heights": [1.0, 4.0],
        "fe_mesh": None,
        "max_generations": None,
        "hnn_epochs": 200,
    },
    # one edge crack on a coarse mesh, one layout and level, a short search
    quick={"edge_cracks": 1, "layouts": ["grid"], "levels": [0.05], "sif_depths": [0.4],
           "fe_mesh": [0.05, 2e-4], "max_generations": 6, "hnn_epochs": 20},
    # 60 detections of about 40 CPU-s, 10 FE solves and 10 trainings, one process
    fresh_s=2700,
    files=("edge_sif", "edge_accuracy", "edge_verdict"),
    numbers="outlook",
    book_figures=("edge_sif", "edge_accuracy", "edge_verdict"),
)
