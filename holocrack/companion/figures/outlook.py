"""The paper's outlook: the edge crack in the reference FE, the Trefftz model and the HNN,
what the internal crack model says of an edge crack's data, and the several-crack Trefftz
model against the reference FE.

:func:`compute` reads (or computes) the edge study's records (:mod:`holocrack.edge_study`)
and the page's numbers; :mod:`holocrack.companion.outlook` draws them.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from ... import edge_study as es
from ... import multi_cases as mc
from ..figure import Figure
from ..outlook import accuracy_rows, hnn_rows, internal_hnn, page_numbers, several_numbers, several_rows
from ..page_store import stored

__all__ = ["FIGURE", "compute", "edge_accuracy"]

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


def compute(p: SimpleNamespace, store: Path, processes: int | None = None) -> SimpleNamespace:
    """Everything the page shows for its settings ``p`` (:func:`holocrack.companion.settings`
    of ``"outlook"``), the edge study's records read from (or computed into)
    ``<store>/edge``: ``sif``, ``cracks``, ``data``, ``runs``, ``acc``, ``hnn``, ``internal``,
    ``several`` (:mod:`holocrack.companion.outlook`), ``numbers`` and ``texts``."""
    where = Path(store) / "edge"
    cracks = es.random_edge_cracks(p.edge_cracks, p.crack_seed)
    data = es.edge_data(cracks, p.layouts, where, processes, fe_mesh=p.fe_mesh)
    settings = {k: getattr(p, k) for k in ("edge_cracks", "crack_seed", "layouts", "fe_mesh")}
    r = SimpleNamespace(sif=es.edge_sif(p.sif_depths, p.sif_heights, where, processes), cracks=cracks,
                        data=data, acc=stored(edge_accuracy, store, settings, records=str(where)),
                        runs=es.edge_runs(cracks, data, p.layouts, p.levels, where, processes,
                                          max_generations=p.max_generations),
                        internal=stored(internal_hnn, store, {"epochs": p.hnn_epochs}))  # fmt: skip
    r.hnn = hnn_rows(cracks, es.edge_hnn(cracks, p.layouts, where, p.hnn_epochs, processes=processes),
                     data, p.layouts)
    r.numbers, r.texts = page_numbers(r.sif, r.acc, r.runs, r.hnn, r.internal)
    r.several = stored(several_rows, store, {"configurations": list(mc.CONFIGURATIONS)})
    r.numbers |= several_numbers(r.several)
    return r


def edge_accuracy(edge_cracks: int, crack_seed: int, layouts: list[str], fe_mesh: list | None,
                  records: str):
    """:func:`~holocrack.companion.outlook.accuracy_rows` of the page's random edge cracks
    (``edge_cracks`` from ``crack_seed``) against their FE data read from the edge study's
    ``records`` directory: a page record (:func:`~holocrack.companion.page_store.stored`),
    computed once (the one-tip Trefftz model with and without poles, per crack and layout)."""
    cracks = es.random_edge_cracks(edge_cracks, crack_seed)
    return accuracy_rows(cracks, es.edge_data(cracks, layouts, records, fe_mesh=fe_mesh), layouts)
