"""The models validated: the reference FE against the strip formula, the XFEM and the HNN
against the FE, the HNN's training (Sec. 3.2, Tab. 2).

:func:`compute` runs every check (:mod:`holocrack.companion.validation`) and the page's
numbers; :func:`hnn_figure` and :func:`tables` draw them.
"""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter, ScalarFormatter

from ...experiments import experiment
from ...models import make_model
from ...problem import Crack
from .. import validation as val
from ..figure import Figure
from ..page_store import stored
from ..plotting import COLORS
from ..profiles import settings, store_dir
from ..report import titled
from ..store import load_runs, table
from ..studies import efficiency_specs

__all__ = ["FIGURE", "compute", "hnn_figure", "stored_best_cracks", "tables"]

FIGURE = Figure(
    "validation",
    paper={
        "fe_levels": [[0.04, 2e-4], [0.02, 1e-4], [0.01, 0.002]],
        "strip_mesh": [0.05, 2e-4],
        "xfem_sizes": [0.06, 0.03, 0.015],
        "hnn_settings": [[200, 36], [500, 6], [2000, 6]],
        "loss_epochs": [1000, 3000],
        "loss_seeds": 2,
        "variants": {"the paper's": {}, "learning rate 3e-3": {"lr": 3e-3},
                     "learning rate 1e-3": {"lr": 1e-3}, "20 units a layer": {"width": 20},
                     "four hidden layers": {"depth": 4}},
        "variant_epochs": [3000, 6000],
        "misfit_epochs": [200, 1000],
        "misfit_seeds": 2,
        "transfer_children": 8,
        "transfer_delta": 0.1,
        "kernel_population": 9,
        "kernel_reps": 3,
        "hnn": {},
    },
    quick={"fe_levels": [[0.1, 0.005]], "strip_mesh": None, "xfem_sizes": [0.12],
           "hnn_settings": [[20, 2]], "loss_epochs": [10, 20], "loss_seeds": 1,
           "variants": {"the paper's": {}}, "variant_epochs": [20],
           "misfit_epochs": [20], "misfit_seeds": 1, "transfer_children": 2,
           "kernel_population": 2, "kernel_reps": 1,
           "hnn": {"epochs": 20, "transfer_epochs": 10, "n_boundary": 100}},
    needs=("efficiency",),
    fresh_s=136,
    files=("validation_hnn",),
    numbers="validation",
    book_figures=("validation_hnn",),
)


def compute(p: SimpleNamespace, profile: str, store=None) -> SimpleNamespace:
    """Every check of the page for its settings ``p`` (:func:`holocrack.companion.settings`
    of ``"validation"``), the stored GA-HNN runs of experiment III and every check's record
    (:mod:`~holocrack.companion.page_store`) read from (or computed into) ``store`` (the
    profile's by default): the tables and the page's ``numbers`` and ``texts``."""
    positions = {k: Crack.from_center(c, a, np.radians(d)) for k, (c, a, d) in val.POSITIONS.items()}
    exp3 = experiment(3).crack
    where = store_dir(profile, store)

    def rec(fn, **params):  # a record of the store (page_store), computed where missing
        return stored(fn, where, params)

    r = SimpleNamespace(fe=rec(val.fe_checks), conv=rec(val.fe_convergence, levels=p.fe_levels),
                        xf=rec(val.xfem_table, sizes=p.xfem_sizes),
                        per_seed=rec(val.hnn_accuracy, settings_=p.hnn_settings, options=p.hnn))
    r.strip, r.tada = rec(val.tada_strip, mesh=p.strip_mesh)
    r.acc = val.hnn_summary(r.per_seed)
    r.loss = rec(val.hnn_loss, cracks=positions, epochs=p.loss_epochs, seeds=p.loss_seeds, options=p.hnn)
    r.var = {name: rec(val.hnn_loss, cracks={"experiment III": exp3}, epochs=p.variant_epochs, seeds=1,
                       options={**p.hnn, **opts}) for name, opts in p.variants.items()}
    r.runs = stored_best_cracks(3, settings("efficiency", profile), where)
    best = {f"run {x.seed}": Crack(complex(x.x_plus, x.y_plus), complex(x.x_minus, x.y_minus))
            for x in r.runs.itertuples()}
    r.mis = rec(val.misfit_at, n=3, cracks={"true crack": exp3, **best}, epochs=p.misfit_epochs,
                seeds=p.misfit_seeds, hnn=p.hnn)
    r.tr, r.trefftz_F = rec(val.transfer, count=p.transfer_children, delta=p.transfer_delta, hnn=p.hnn)
    r.kern = rec(val.kernel_checks, population=p.kernel_population, reps=p.kernel_reps, hnn=p.hnn)
    texts: dict[str, str] = {}
    r.numbers = {**_model_numbers(p, r), **_loss_numbers(p, r, texts), **_misfit_numbers(p, r)}
    r.texts = texts
    return r


def stored_best_cracks(n: int, eff: SimpleNamespace, store) -> pd.DataFrame:
    """The GA-HNN runs of the efficiency page (Figs. 8, 9) at its settings ``eff`` on
    experiment ``n``, read from the run ``store`` (computed when missing): seed, converged,
    generations, the best crack's tips and its detection error E (eq. (20))."""
    specs = efficiency_specs([n], eff.runs, {"hnn": eff.hnn, "xfem": eff.xfem}, eff.ga, ("ga-hnn",))
    df = table(specs, load_runs(specs, store))
    return df[["seed", "converged", "generations", "x_plus", "y_plus", "x_minus", "y_minus",
               "best_fitness", "detection_error"]].reset_index(drop=True)


def _rows(frame: pd.DataFrame, prefix: str, columns: dict[str, str]) -> dict[str, float]:
    """The first three rows of ``frame`` as numbers ``<prefix>_<key>_<i>``; NaN where a
    profile computes fewer (the rows of the page's tables)."""
    return {f"{prefix}_{key}_{i}": float(frame.iloc[i][col]) if i < len(frame) else float("nan")
            for i in range(3) for key, col in columns.items()}


def _model_numbers(p: SimpleNamespace, r: SimpleNamespace) -> dict[str, float]:
    """The FE, XFEM and HNN checks and the HNN's settings."""
    numbers = {k: float(v) for k, v in r.fe.items() if k != "F_abaqus"}
    numbers["fe_abaqus_F"] = r.fe["F_abaqus"]  # the authors' strains ship with holocrack
    numbers |= {"strip_F": r.strip, "tada_F": r.tada,
                "strip_h_boundary": p.strip_mesh[0] if p.strip_mesh else float("nan"),
                "strip_h_tip": p.strip_mesh[1] if p.strip_mesh else float("nan")}
    numbers |= _rows(r.conv, "conv", {"hb": "h_boundary", "ht": "h_tip", "dofs": "n_dofs",
                                      "cpu": "cpu_s", "change": "strain_change", "kchange": "K_I_change"})
    numbers |= _rows(r.xf, "xfem", {"h": "h", "ms": "cpu_ms", "F1": "F_exp1", "F3": "F_exp3",
                                    "kerr": "K_I_error_pct"})
    numbers |= _rows(r.acc, "acc", {"epochs": "epochs", "seeds": "seeds", "F": "F_median",
                                    "q1": "F_q1", "q3": "F_q3", "min": "F_min", "max": "F_max",
                                    "F02": "F_median_seeds_0_2", "K": "K_I_median"})
    numbers["acc_abaqus_gap_pct"] = 100 * float(r.acc.abaqus_vs_ref.max())
    model = make_model("hnn", experiment(1, load_data=False).problem, **p.hnn)
    numbers |= {"hnn_width": model.units[1], "hnn_depth": len(model.units) - 2,
                "hnn_epochs": model.epochs, "hnn_transfer_epochs": model.transfer_epochs,
                "hnn_lr": model.lr, "hnn_boundary": model.n_boundary,
                "hnn_per_edge": model.n_boundary // 4}
    med = r.tr.groupby("mode").F.median()
    numbers |= {"tr_adam": med["with Adam state"], "tr_moments": med["fresh moments"],
                "tr_fresh": med["fresh"], "tr_children": float(p.transfer_children),
                "tr_delta": float(p.transfer_delta), "tr_trefftz_F": r.trefftz_F}
    return numbers | {f"k_{key}": float(v) for key, v in r.kern.items()}


def _loss_numbers(p: SimpleNamespace, r: SimpleNamespace, texts: dict[str, str]) -> dict[str, float]:
    """The loss table (one text a cell, the seeds' losses) and the variants; fills ``texts``."""
    lo, loss = sorted(p.loss_epochs), r.loss
    numbers = {"loss_e0": float(lo[0]), "loss_e1": float(lo[-1])}
    for j, label in enumerate(val.POSITIONS):
        texts[f"pos_{j}"] = label
        for k, e in enumerate((lo[0], lo[-1])):
            v = loss[(loss.crack == label) & (loss.epochs == e)].sort_values("seed").loss
            texts[f"loss_{j}_{k}"] = ", ".join(f"{x:.1e}" for x in v)
            numbers[f"loss_{j}_{k}_median"] = float(v.median())
    ends = loss.pivot_table(index=["crack", "seed"], columns="epochs", values="loss")
    exp3_losses = loss[loss.crack == list(val.POSITIONS)[-1]].loss
    ve = sorted(p.variant_epochs)
    vals = np.array([[float(f[f.epochs == e].loss.iloc[0]) for e in (ve[0], ve[-1])]
                     for f in r.var.values()])
    texts["var_names"] = ", ".join(list(r.var)[1:]) if len(r.var) > 1 else "none at this profile"
    return numbers | {"loss_rose": float((ends[lo[-1]] > ends[lo[0]]).sum()),
                      "loss_pairs": float(len(ends)), "loss_exp3_min": exp3_losses.min(),
                      "loss_exp3_max": exp3_losses.max(), "var_e0": float(ve[0]),
                      "var_e1": float(ve[-1]), "var_min": float(vals.min()),
                      "var_max": float(vals.max()), "var_paper_e1": float(vals[0, -1])}


def _misfit_numbers(p: SimpleNamespace, r: SimpleNamespace) -> dict[str, float]:
    """Experiment III: the GA-HNN runs' best cracks against the true crack."""
    t, others = r.mis.iloc[0], r.mis.iloc[1:]
    me = sorted(p.misfit_epochs)
    numbers = {"mis_e0": float(me[0]), "mis_e1": float(me[-1])}
    for k, e in enumerate((me[0], me[-1])):
        numbers[f"mis_true_hnn_{k}"] = float(t[f"hnn_{e}"])
        numbers[f"mis_runs_hnn_{k}"] = float(others[f"hnn_{e}"].median())
    lower = sum(all(x[f"hnn_{e}"] < t[f"hnn_{e}"] for e in me) for _, x in others.iterrows())
    return numbers | {"mis_lower": float(lower), "mis_runs": float(len(others)),
                      "mis_true_xfem": float(t.xfem), "mis_runs_xfem": float(others.xfem.median()),
                      "mis_dist_min": float(others.distance.min()),
                      "mis_dist_max": float(others.distance.max()),
                      "runs_converged": float(r.runs.converged.sum()),
                      "runs_generations": float(r.runs.generations.median())}


def hnn_figure(r: SimpleNamespace, p: SimpleNamespace) -> tuple[plt.Figure, pd.DataFrame]:
    """The HNN's misfit per epoch count over the seeds, and its training loss per crack."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(8.4, 4.4))
    ax0.plot(r.per_seed.epochs, r.per_seed.F_ref, ".", color=COLORS["ga-hnn"], alpha=0.5,
             label="seeds")
    ax0.plot(r.acc.epochs, r.acc.F_median, "o-", color="k", label="median")
    ax0.set(xscale="log", yscale="log", xlabel="epochs", ylabel="F at the true crack (experiment I)")
    ax0.legend(fontsize=8)
    for label, g in r.loss.groupby("crack", sort=False):
        m = g.groupby("epochs").loss.median()
        ax1.plot(m.index, m.values, "o-", label=label)
    ax1.set(xscale="log", yscale="log", xlabel="epochs", ylabel="training loss, eq. (9)")
    ax1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    for ax, ticks in ((ax0, r.acc.epochs), (ax1, sorted(p.loss_epochs))):
        ax.set_xticks(list(ticks))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
    fig.tight_layout()
    return fig, r.per_seed


def _table(title: str, frame: pd.DataFrame, names: dict[str, str], formats: dict[str, str]):
    """The columns ``names`` of ``frame``, renamed and formatted, titled ``title``."""
    return titled(frame[list(names)].rename(columns=names).style.hide(axis="index")
                  .format({names[k]: v for k, v in formats.items()})
                  .set_table_styles([{"selector": "td, th", "props": [("padding", "0.1em 0.8em")]}]),
                  title)


def tables(r: SimpleNamespace, p: SimpleNamespace) -> list:
    """The computation's own tables: FE meshes, XFEM sizes, HNN epochs, experiment III."""
    me = sorted(p.misfit_epochs)
    return [
        _table("Reference FE: coarser meshes against the shipped reference (experiment I)", r.conv,
               {"h_boundary": "h boundary (L)", "h_tip": "h tip (L)", "n_dofs": "dofs",
                "cpu_s": "CPU (s)", "strain_change": "strain change", "K_I_change": "K_I change"},
               {"h_boundary": "{:g}", "h_tip": "{:g}", "cpu_s": "{:.1f}", "strain_change": "{:.1e}",
                "K_I_change": "{:.1e}"}),
        _table("XFEM per element size: CPU per evaluation, F at the true cracks, K_I error", r.xf,
               {"h": "h (L)", "cpu_ms": "CPU (ms)", "F_exp1": "F, exp. I", "F_exp3": "F, exp. III",
                "K_I_error_pct": "K_I error (%)"},
               {"h": "{:g}", "cpu_ms": "{:.0f}", "F_exp1": "{:.1e}", "F_exp3": "{:.1e}",
                "K_I_error_pct": "{:.2f}"}),
        _table("HNN at experiment I's crack per epoch count, fresh training, over the seeds", r.acc,
               {"epochs": "epochs", "seeds": "seeds", "F_median": "median F", "F_q1": "Q1",
                "F_q3": "Q3", "F_min": "smallest", "F_max": "largest", "K_I_median": "median K_I"},
               {"F_median": "{:.1e}", "F_q1": "{:.1e}", "F_q3": "{:.1e}", "F_min": "{:.1e}",
                "F_max": "{:.1e}", "K_I_median": "{:.3f}"}),
        _table("Experiment III: the true crack beside the best crack of each stored GA-HNN run",
               r.mis, {"crack": "crack", "distance": "distance (L)", "xfem": "XFEM F"}
               | {f"hnn_{e}": f"HNN F, {e} epochs" for e in me},
               {"distance": "{:.3f}", "xfem": "{:.1e}"} | {f"hnn_{e}": "{:.1e}" for e in me}),
    ]
