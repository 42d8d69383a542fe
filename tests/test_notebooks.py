"""The companion: every notebook executes at the quick profile, and the book builds from them.

The notebooks run once (module fixture) with papermill into a temporary copy of ``book/``,
with a temporary run store and figures folder; the book is then built from those executions
with warnings as errors, as ``make book`` does.
"""

from __future__ import annotations

import ast
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from holocrack import companion as hc
from holocrack.companion import runner

#: figure files each notebook writes (PNG, PDF and CSV)
FIGURES = {
    "experiments": ["num_exp"],
    "accuracy": ["model_accuracy_fields", "model_accuracy_sensors"],
    "epochs": ["impact_n_epochs"],
    "fitness": ["fitness_vs_n_gen"],
    "snapshots": ["pop_snapshots"],
    "efficiency": ["box_plot_computation_time", "box_plot_num_generations"],
    "noise": ["noise_sensitivity"],
    "differences": [],
}
#: the numbers file each notebook writes
NUMBERS = {
    "experiments": "num_exp", "accuracy": "model_accuracy", "epochs": "impact_n_epochs",
    "fitness": "fitness_vs_n_gen", "snapshots": "pop_snapshots", "efficiency": "efficiency",
    "noise": "noise_sensitivity", "differences": "differences",
}
#: numbers the prose quotes that are finite even at the quick profile
GLUED_IN_PROSE = {
    "accuracy": ("F_xfem_exp1", "F_hnn_exp1", "sensor_error_hnn_exp1", "field_error_hnn_exp1"),
    "efficiency": ("hnn_median_cpu_exp1", "xfem_over_hnn_cpu_exp3"),
    "noise": ("noise15_hnn_increase", "noise15_xfem_increase"),
}
#: notebook parameter names that differ from the settings' names
RENAMED = {"experiment_number": "experiment"}
#: parameters of the notebooks that are not figure settings
PLUMBING = {"profile", "store", "figures_dir", "processes"}


@pytest.fixture(scope="module")
def companion(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("companion")
    shutil.copytree(hc.ROOT / "book", root / "book",
                    ignore=shutil.ignore_patterns("_build", "results"))
    for name in hc.NOTEBOOKS:
        declared = runner.notebook_parameters(name)
        params = {"profile": "quick", "figures_dir": str(root / "figures")}
        if "store" in declared:
            params["store"] = str(root / "store")
        runner.execute(name, root / "book" / "results", params, log=False)
    return root


def test_notebook_defaults_are_the_paper_profile():
    for name in hc.NOTEBOOKS:
        declared = runner.notebook_parameters(name)
        assert ast.literal_eval(declared["profile"]) == "paper"
        values = {RENAMED.get(k, k): ast.literal_eval(v)
                  for k, v in declared.items() if k not in PLUMBING}
        assert values == hc.PAPER[name], name


def test_settings_quick_keeps_what_the_reader_set():
    paper = hc.settings("noise", "paper")
    assert paper.runs == 10 and paper.levels == [0.0, 0.05, 0.10, 0.15]
    quick = hc.settings("noise", "quick", runs=10, levels=[0.0, 0.2])
    assert quick.runs == hc.QUICK["noise"]["runs"] and quick.levels == [0.0, 0.2]
    with pytest.raises(ValueError, match="unknown parameters"):
        hc.settings("noise", "quick", epochs=3)
    with pytest.raises(ValueError, match="no parameters"):
        runner.execute("noise", Path("unused"), {"nonsense": 1})


def test_every_figure_is_written(companion):
    for figs in FIGURES.values():
        for fig in figs:
            for ext in ("png", "pdf", "csv"):
                path = companion / "figures" / f"{fig}.{ext}"
                assert path.is_file() and path.stat().st_size > 0, path
    assert (companion / "figures" / "paper_vs_ours.csv").is_file()


def _glued(nb) -> dict[str, str]:
    """The glued keys of an executed notebook and their text/plain values."""
    return {o["metadata"]["scrapbook"]["name"]: o["data"].get("text/plain", "")
            for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if o.output_type == "display_data" and "scrapbook" in o.get("metadata", {})}


def test_quoted_numbers_are_glued_not_printed(companion):
    for name, stem in NUMBERS.items():
        numbers = json.loads((companion / "figures" / f"{stem}_numbers.json").read_text())
        assert numbers, name
        nb = nbformat.read(companion / "book" / "results" / f"{name}.ipynb", as_version=4)
        glued = _glued(nb)
        printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                          for o in c.get("outputs", []) if o.output_type == "stream"
                          and o.get("name") == "stdout")
        assert " = " not in printed, f"{name} prints: {printed[:200]}"
        for key, value in numbers.items():
            assert key in glued, f"{name} does not glue {key}"
            if isinstance(value, float) and key in GLUED_IN_PROSE.get(name, ()):
                assert math.isfinite(value), f"{name}: {key} = {value}"


def test_quick_number_xfem_sensor_misfit(companion):
    """XFEM (h = 0.06L) against the reference FE at experiment I's crack: F = 7.0e-5."""
    numbers = json.loads((companion / "figures" / "model_accuracy_numbers.json").read_text())
    assert numbers["F_xfem_exp1"] == pytest.approx(7.0e-5, rel=0.05)
    assert numbers["hnn_over_xfem_F_exp1"] > 10.0


def test_the_run_store_is_reused(companion):
    stored = sorted((companion / "store").glob("*.json"))
    assert stored
    before = {p: p.stat().st_mtime_ns for p in stored}
    runner.execute("snapshots", companion / "again",
               {"profile": "quick", "figures_dir": str(companion / "again"),
                "store": str(companion / "store")}, log=False)
    assert {p: p.stat().st_mtime_ns for p in sorted((companion / "store").glob("*.json"))} \
        == before


def test_book_builds_without_warnings(companion):
    book = companion / "book"
    jb = Path(sys.executable).with_name("jupyter-book")
    res = subprocess.run([str(jb), "build", str(book), "--warningiserror", "--keep-going"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    html = book / "_build" / "html"
    for page in ("intro", "theory", "detection", "validation", "conclusions", "reproduce", "api",
                 *(f"results/{n}" for n in hc.NOTEBOOKS)):
        assert (html / f"{page}.html").is_file(), page
    assert len(list((html / "_images").glob("*.png"))) >= 9
    assert (html / "_images" / "ga_xfem.svg").is_file()
