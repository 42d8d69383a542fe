"""The companion: every notebook executes at the quick profile, and the book builds from them.

The notebooks run once (module fixture) with papermill into a temporary copy of ``book/``,
with a temporary run store and figures folder; the book is then built from those executions
with warnings as errors, as ``make book`` does.
"""

from __future__ import annotations

import ast
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest

from holocrack import companion as hc
from holocrack.companion import runner
from holocrack.companion.figure import Figure
from holocrack.companion.figures import (
    FIGURES,
    START_ORDER,
    accuracy,
    accuracy_cost,
    beyond,
    calibration,
    count,
    efficiency,
    epochs,
    experiments,
    fitness,
    noise,
    snapshots,
    start_order,
    uncertainty,
    validation,
)
from holocrack.companion.numbering import REFS

#: notebook parameter names that differ from the settings' names
RENAMED = {"experiment_number": "experiment"}
#: parameters of the notebooks that are not figure settings
PLUMBING = {"profile", "store", "figures_dir", "processes"}


#: what loads a resource: the attribute of a tag that names it
_LOADS = re.compile(r"<(?:script|img|iframe|source|audio|video|embed)\b[^>]*?\ssrc=\"([^\"]*)\""
                    r"|<link\b[^>]*?\shref=\"([^\"]*)\"", re.I)
_CSS_LOADS = re.compile(r"@import\s+(?:url\()?[\"']?([^\"')\s;]+)|url\(\s*[\"']?([^\"')\s]+)", re.I)
_INLINE_SCRIPT = re.compile(r"<script\b(?![^>]*\ssrc=)([^>]*)>(.*?)</script>", re.I | re.S)
_REMOTE = re.compile(r"^(?:[a-z][a-z0-9+.-]*:)?//", re.I)


def remote_loads(html: str) -> list[str]:
    """The remote resources a page loads: script, image, frame and media sources, linked
    style sheets, icons and fonts with an absolute URL, and URLs in executable inline
    scripts (a script that may inject a remote one)."""
    found = [a or b for a, b in _LOADS.findall(html)]
    remote = [u for u in found if _REMOTE.match(u.strip())]
    for attrs, body in _INLINE_SCRIPT.findall(html):
        kind = re.search(r"type=\"([^\"]*)\"", attrs)
        if kind is None or "javascript" in kind.group(1) or "module" in kind.group(1):
            remote += re.findall(r"(?:https?:)?//[\w.-]+\.[a-z]{2,}[^\s\"'<>]*", body)
    return remote


def remote_css_loads(css: str) -> list[str]:
    """The remote URLs a style sheet imports or loads (fonts, images)."""
    return [u for pair in _CSS_LOADS.findall(css) for u in pair if u and _REMOTE.match(u)]


def test_remote_loads_are_found():
    assert remote_loads('<script src="https://cdn.example.org/mathjax.js"></script>') \
        == ["https://cdn.example.org/mathjax.js"]
    assert remote_loads('<link rel="stylesheet" href="//fonts.example.com/a.css">') \
        == ["//fonts.example.com/a.css"]
    assert remote_loads('<script>const U = "https://unpkg.com/thebe@0.8.2/lib/index.js"</script>')
    assert remote_loads('<script src="_static/mathjax/MathJax.js"></script>'
                        '<a href="https://example.org">a link loads nothing</a>'
                        '<script type="text/x-thebe-config">{repo: "x"}</script>') == []
    assert remote_css_loads("@font-face {src: url('https://fonts.example.com/f.woff2')}") \
        == ["https://fonts.example.com/f.woff2"]
    assert remote_css_loads('@import "../basic.css"; a {background: url(img.png)}') == []


#: the paper's label names that are neither English words nor the code's variable names
#: (``rice_mod``, ``GA_param``; not ``mutation``, ``z_hat``)
LATEX_LABELS = sorted({k.split(":", 1)[1] for k in REFS
                       if ("_" in k or k.split(":", 1)[1] in ("linearelasticity", "hyperparam"))
                       and k != "eq:z_hat"}, key=len, reverse=True)


def _prose(html: str) -> str:
    """The text of a page a reader reads: tags, code and scripts removed."""
    html = re.sub(r"<(script|style|pre|code)\b.*?</\1>", " ", html, flags=re.S | re.I)
    return re.sub(r"<[^>]+>", " ", html)


@pytest.fixture(scope="module")
def companion(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("companion")
    shutil.copytree(hc.ROOT / "book", root / "book",
                    ignore=shutil.ignore_patterns("_build", "results"))

    def parameters(name: str) -> dict:
        params = {"profile": "quick", "figures_dir": str(root / "figures")}
        if "store" in runner.notebook_parameters(name):
            params["store"] = str(root / "store")
        return params

    # two at once, as make figures runs them: each after the notebooks whose runs it reads
    assert runner.execute_all(hc.NOTEBOOKS, root / "book" / "results", parameters, jobs=2) == {}
    return root


def test_a_failed_notebook_stops_only_those_that_need_it(tmp_path):
    """efficiency fails (a parameter it does not declare): fitness, which reads its runs,
    is not run and says why; experiments, which needs nothing, runs."""
    def parameters(name: str) -> dict:
        return {"nonsense": 1} if name == "efficiency" else {"profile": "quick",
                                                            "figures_dir": str(tmp_path)}
    failed = runner.execute_all(["fitness", "efficiency", "experiments"], tmp_path, parameters,
                                jobs=2)
    assert failed == {"efficiency": "ValueError: notebook efficiency has no parameters ['nonsense']",
                      "fitness": "not run: it needs efficiency, which did not run"}
    assert (tmp_path / "experiments.ipynb").is_file()
    assert not (tmp_path / "fitness.ipynb").exists()


def test_start_order_and_needs_name_every_notebook_once():
    assert sorted(START_ORDER) == sorted(hc.NOTEBOOKS)
    for name, needs in hc.NEEDS.items():
        assert name in hc.NOTEBOOKS and set(needs) <= set(hc.NOTEBOOKS) - {name}
        # a notebook starts after what it needs, so START_ORDER never waits on a later one
        assert all(START_ORDER.index(d) < START_ORDER.index(name) for d in needs)
    # the longest from an empty store first: the count page's 114 counts (fresh_s 7000 s)
    assert START_ORDER[-1] == "differences" and START_ORDER[0] == "count"


def test_start_order_longest_first_after_what_it_needs():
    pages = (Figure("a", {}, fresh_s=1), Figure("b", {}, fresh_s=9), Figure("c", {}, fresh_s=5))
    assert start_order(pages, {}) == ("b", "c", "a")
    assert start_order(pages, {"b": ("a",)}) == ("c", "a", "b")
    with pytest.raises(ValueError, match="need pages"):
        start_order(pages, {"a": ("b",), "b": ("a",)})
    with pytest.raises(ValueError, match="quick parameters"):
        Figure("d", {"runs": 1}, quick={"epochs": 2})


def test_the_book_lists_every_page_in_the_registry_order():
    toc = (hc.ROOT / "book" / "_toc.yml").read_text()
    assert re.findall(r"file: results/(\w+)", toc) == list(hc.NOTEBOOKS)
    assert sorted(p.stem for p in (hc.ROOT / "notebooks").glob("*.ipynb")) == sorted(hc.NOTEBOOKS)


def test_every_notebook_is_thin():
    """A notebook holds its parameters, a call or two, its plots and its glue: at most 40
    lines of code (blank lines aside); the science is in its page's module."""
    for name in hc.NOTEBOOKS:
        nb = nbformat.read(hc.ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
        lines = [ln for c in nb.cells if c.cell_type == "code" for ln in c.source.splitlines() if ln.strip()]
        assert len(lines) <= 40, f"{name}.ipynb: {len(lines)} lines of code"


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
    for page in FIGURES:
        for fig in page.files:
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
    for page in (f for f in FIGURES if f.numbers):
        name = page.name
        numbers = json.loads((companion / "figures" / f"{page.numbers}_numbers.json").read_text())
        assert numbers, name
        nb = nbformat.read(companion / "book" / "results" / f"{name}.ipynb", as_version=4)
        glued = _glued(nb)
        printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                          for o in c.get("outputs", []) if o.output_type == "stream"
                          and o.get("name") == "stdout")
        assert " = " not in printed, f"{name} prints: {printed[:200]}"
        for key, value in numbers.items():
            assert key in glued, f"{name} does not glue {key}"
            if isinstance(value, float) and key in page.prose:
                assert math.isfinite(value), f"{name}: {key} = {value}"


def test_the_run_store_is_reused(companion):
    stored = sorted((companion / "store").glob("*.json"))
    assert stored
    before = {p: p.stat().st_mtime_ns for p in stored}
    runner.execute("snapshots", companion / "again",
               {"profile": "quick", "figures_dir": str(companion / "again"),
                "store": str(companion / "store")}, log=False)
    assert {p: p.stat().st_mtime_ns for p in sorted((companion / "store").glob("*.json"))} \
        == before


@pytest.fixture(scope="module")
def built_book(companion) -> subprocess.CompletedProcess:
    """``jupyter-book build`` of the executed notebooks (warnings as errors, keep going)."""
    jb = Path(sys.executable).with_name("jupyter-book")
    return subprocess.run([str(jb), "build", str(companion / "book"), "--warningiserror",
                           "--keep-going"], capture_output=True, text=True)


def test_book_builds_without_warnings(companion, built_book):
    assert built_book.returncode == 0, built_book.stdout[-4000:] + built_book.stderr[-4000:]
    html = companion / "book" / "_build" / "html"
    for page in ("intro", "theory", "detection", "validation", "conclusions", "reproduce", "api",
                 *(f"results/{n}" for n in hc.NOTEBOOKS)):
        assert (html / f"{page}.html").is_file(), page
    assert len(list((html / "_images").glob("*.png"))) >= 9


def test_book_loads_nothing_remote(companion, built_book):
    html = companion / "book" / "_build" / "html"
    assert (html / "theory.html").is_file(), built_book.stdout[-2000:]
    _check_offline(html)
    for svg in ("ga_xfem", "short_range", "body_with_crack"):
        path = html / "_images" / f"{svg}.svg"
        assert path.is_file() and "<text" not in path.read_text(), svg  # text drawn as paths


def test_book_is_numbered_as_the_paper(companion, built_book):
    html = companion / "book" / "_build" / "html"
    assert (html / "theory.html").is_file(), built_book.stdout[-2000:]
    _check_paper_numbering(html)


def _check_offline(html: Path) -> None:
    """No page loads a remote resource, no style sheet either; MathJax is local."""
    for page in html.rglob("*.html"):
        assert remote_loads(page.read_text()) == [], page
    for css in html.rglob("*.css"):
        assert remote_css_loads(css.read_text()) == [], css
    theory = (html / "theory.html").read_text()
    assert '<script async="async" src="_static/mathjax/MathJax.js?config=' in theory \
        or 'src="_static/mathjax/MathJax.js?config=' in theory
    assert (html / "_static" / "mathjax" / "MathJax.js").is_file()
    assert (html / "_static" / "mathjax" / "fonts" / "HTML-CSS" / "STIX-Web").is_dir()


def _check_paper_numbering(html: Path) -> None:
    """No label name of the paper's LaTeX in the prose of any page; equations carry the
    paper's numbers (eq. (6) is Rice's representation on the theory page)."""
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, LATEX_LABELS)) + r")\b")
    for page in html.rglob("*.html"):
        if page.name in ("genindex.html", "py-modindex.html", "search.html"):
            continue
        assert pattern.findall(_prose(page.read_text())) == [], page
    theory = _prose((html / "theory.html").read_text())
    assert "(6)" in theory and "Fig. 1" in theory


def _figure_numbers(companion: Path, name: str) -> dict:
    """The numbers the executed notebook ``name`` published."""
    stem = next(f.numbers for f in FIGURES if f.name == name)
    return json.loads((companion / "figures" / f"{stem}_numbers.json").read_text())


def _as_published(companion: Path, name: str, numbers: dict) -> bool:
    """``numbers`` (a page's compute) as its executed notebook published them."""
    published = _figure_numbers(companion, name)
    return all(float(v) == pytest.approx(published[k], nan_ok=True) for k, v in numbers.items())


def _quick(name: str):
    return hc.settings(name, "quick")


def test_pages_compute_without_papermill(companion):
    """Each page's ``compute`` at the quick profile, called as a user of the module would
    (no papermill), on the notebooks' store: a number recomputed independently from the
    page's own tables, and the page's numbers equal to what its notebook published."""
    store = companion / "store"
    r = experiments.compute(_quick("experiments"))
    assert [r.numbers[f"sensors_exp{n}"] for n in (1, 2, 3)] == [10, 16, 10]
    assert len(r.sensors) == 36 and r.texts["verdict"] == "reproduced"
    r = efficiency.compute(_quick("efficiency"), store, 1)
    d = r.df[r.df.experiment == 1].groupby("strategy").cpu_seconds.median()
    assert r.numbers["xfem_over_hnn_cpu_exp1"] == pytest.approx(d["ga-xfem"] / d["ga-hnn"], rel=1e-12)
    assert _as_published(companion, "efficiency", r.numbers)
    r = noise.compute(_quick("noise"), store, 1)
    m = r.df.groupby(["strategy", "noise"]).detection_error.mean()
    assert r.numbers["noise15_hnn_increase"] == pytest.approx(
        100 * (m["ga-hnn", 0.15] / m["ga-hnn", 0.0] - 1), rel=1e-12)
    r = epochs.compute(_quick("epochs"), store, 1)
    assert r.numbers["min_any_converging_epochs"] == r.df[r.df.reached].epochs.min()
    r = snapshots.compute(_quick("snapshots"), store, 1)
    assert r.numbers["last_generation"] == r.pop.generation.max() and r.shown[0] == 0
    r = fitness.compute(_quick("fitness"), "quick", store, 1)
    assert r.numbers["hnn_final_fitness"] == pytest.approx(r.hnn.generations.best_fitness.min())
    r = beyond.compute(_quick("beyond"), store, 1)
    t = r.eff[(r.eff.strategy == "ga-trefftz") & (r.eff.experiment == 1)]
    assert r.numbers["trefftz_cpu_exp1"] == pytest.approx(t.cpu_seconds.median(), rel=1e-12)
    assert r.numbers["gen_runs_trefftz"] == (r.gen.strategy == "ga-trefftz").sum()
    r = accuracy_cost.compute(_quick("accuracy_cost"), store)
    assert r.numbers["hnn_err_exp1"] == pytest.approx(100 * np.sqrt(r.numbers["hnn_F_exp1"]))
    fe = r.df[(r.df.model == "FE") & (r.df.experiment == 1)]
    assert fe.F.max() < 1e-4  # a coarser reference mesh stays close to the shipped reference
    r = calibration.compute(_quick("calibration"), store, 1)
    assert _as_published(companion, "calibration", r.numbers)
    assert len(r.runs) == 1 and set(r.summary.layout) == {"I"}
    r = count.compute(_quick("count"), store, 1)
    assert _as_published(companion, "count", r.numbers)
    one = r.runs[r.runs.kind.isin(["internal", "edge"])]  # a two-crack decision holds a "+"
    assert r.numbers["noisy_runs"] == 1 and r.numbers["one_as_two"] == int(
        one.decided_kinds.str.contains("+", regex=False).sum()) and len(r.experiments) == 0


def test_the_count_page_counts_the_experiments_reference_data(tmp_path):
    """An experiment's count as a page record (hypotheses of at most no crack: no search):
    experiment II's cracked data decided as no crack, decisively, the fit not explaining
    them, and read back from the store the same; experiments other than 1-3 refused by name
    before anything is computed."""
    from types import SimpleNamespace

    from holocrack.companion.page_store import stored

    rec = stored(count.experiment_count, tmp_path, {"number": 2, "max_cracks": 0})
    assert stored(count.experiment_count, tmp_path, {"number": 2, "max_cracks": 0}) == rec
    t = count.experiments_table([rec], [2])
    row = t.iloc[0]
    assert len(t) == 1 and row["hyp."] == 1 and math.isnan(row["E"])
    assert [row[k] for k in ("experiment", "decided", "right", "decisive", "explained")] == [
        "II", "none", False, True, False]
    for bad in ([4], [True], "1"):
        p = SimpleNamespace(configurations={"grid": {"internal": 1}}, levels=[0.05], max_cracks=0,
                            experiments=bad)
        with pytest.raises(ValueError, match="experiments must be a list of 1, 2 and 3"):
            count.compute(p, tmp_path)
    assert not (tmp_path / "count").exists()


def test_validation_and_uncertainty_pages_compute_without_papermill(companion):
    """The two pages that compute outside the store: our reference FE against the authors'
    Abaqus strains (an independent code) at F = 1.01e-6, and the uncertainty's scatter
    ratio the median of the page's own table."""
    r = validation.compute(_quick("validation"), "quick", companion / "store")
    assert r.numbers["fe_abaqus_F"] == pytest.approx(1.01e-6, rel=0.02)
    assert r.numbers["hnn_per_edge"] == r.numbers["hnn_boundary"] // 4
    r = uncertainty.compute(_quick("uncertainty"), companion / "store", 1)
    assert r.numbers["validation_median_ratio"] == pytest.approx(
        float(np.median(r.val.empirical / r.val.predicted)), rel=1e-9)
    r = accuracy.compute(_quick("accuracy"), companion / "store")
    assert r.numbers["F_xfem_exp1"] == pytest.approx(7.0e-5, rel=0.05)
