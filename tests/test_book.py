"""The book's sources: numbered as the paper, and no number typed by hand.

* :data:`~holocrack.companion.numbering.REFS` is what LaTeX numbers in the paper's source
  (checked against ``paper.tex`` where it is at hand, and on a small LaTeX sample always);
* the number test: every number in the prose of a markdown page of the book (``book/*.md``
  and the notebooks' markdown cells) is either pasted by a ``{glue:text}`` role from an
  executed notebook or one of the paper's own values
  (:data:`~holocrack.companion.paper.PAPER_VALUES`); a test shows that it fails when a glued
  number is replaced by the same number typed.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from holocrack import companion as hc
from holocrack.companion.figures import BOOK_FIGURES, FIGURES
from holocrack.companion.numbering import REFS, derive, ref
from holocrack.companion.paper import PAPER_NUMBERS, PAPER_VALUES

#: where the paper's LaTeX source may be (HOLOCRACK_PAPER_TEX overrides)
PAPER_TEX = Path(os.environ.get("HOLOCRACK_PAPER_TEX", "/work/shared/paper/paper.tex"))

#: pages whose numbers are not glued yet, with the reason (the number test skips them)
EXEMPT: dict[str, str] = {}

_ROLE = re.compile(r"\{[a-z:]+\}`[^`]*`")
_CODE = re.compile(r"```.*?```|`[^`]*`", re.S)
_DIRECTIVE_OPTION = re.compile(r"^:[a-z-]+:.*$", re.M)
_LINK_TARGET = re.compile(r"\]\([^)]*\)")
_MATH = re.compile(r"\$\$.*?\$\$(?: \([^)]*\))?|\$[^$]*\$", re.S)
_SCRIPTS = re.compile(r"[_^](\{[^{}]*\}|\\?\w)")
_NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?")


def _math_numbers(text: str) -> str:
    """The values in a math span: indices and exponents' braces dropped, commands too."""
    out = text
    for _ in range(3):  # nested braces
        out = _SCRIPTS.sub(lambda m: m.group(0)[1:] if m.group(1).startswith("{-") or
                           m.group(0).startswith("^") else "", out)
    return re.sub(r"\\[A-Za-z]+", " ", out)


def typed_numbers(text: str) -> list[float]:
    """The numbers a markdown text types by hand: outside roles (glue, paper, doc), code,
    directive options and link targets; in math, values but not indices."""
    text = _CODE.sub(" ", text)
    text = _ROLE.sub(" ", text)
    text = _DIRECTIVE_OPTION.sub(" ", text)
    text = _LINK_TARGET.sub("]", text)
    text = _MATH.sub(lambda m: " " + _math_numbers(m.group(0)) + " ", text)
    return [float(x) for x in _NUMBER.findall(text)]


def not_allowed(text: str) -> list[float]:
    """The typed numbers of ``text`` that are not among the paper's own values."""
    return [x for x in typed_numbers(text) if x not in PAPER_VALUES]


def _pages() -> dict[str, str]:
    """Every markdown text of the book: ``book/*.md`` and the notebooks' markdown cells."""
    pages = {p.name: p.read_text() for p in sorted((hc.ROOT / "book").glob("*.md"))}
    for name in hc.NOTEBOOKS:
        nb = nbformat.read(hc.ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
        pages[f"{name}.ipynb"] = "\n\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    return pages


def test_numbering_is_the_papers():
    if not PAPER_TEX.is_file():
        pytest.skip(f"the paper's source is not at {PAPER_TEX}")
    assert derive(PAPER_TEX.read_text()) == REFS


def test_derive_counts_as_latex():
    tex = r"""
\titlespacing\section{0pt}{1pt}{1pt}
\section*{Nomenclature}
\begin{longtable}{ll} a & b \end{longtable}
\addtocounter{table}{-1}
\section{One}\label{sec:one}
\begin{equation}\label{eq:a} x \end{equation}
\begin{align} y &= 1 \\ z &= 2 \label{eq:b} \end{align}
\begin{align} u &= 1 \nonumber \\ v &= 2 \label{eq:c} \end{align}
% \begin{equation}\label{eq:commented} \end{equation}
\subsection{Two}\label{sec:two}
\begin{figure}\begin{subfigure}{1}\label{fig:fa}\end{subfigure}
\begin{subfigure}{1}\label{fig:fb}\end{subfigure}\label{fig:f}\end{figure}
\begin{table}\label{tab:t}\end{table}
\begin{equation}\label{eq:d} w \end{equation}
"""
    assert derive(tex) == {"sec:one": "1", "eq:a": "1", "eq:b": "3", "eq:c": "4",
                           "sec:two": "1.1", "fig:fa": "1a", "fig:fb": "1b", "fig:f": "1",
                           "tab:t": "1", "eq:d": "5"}


def test_refs_read_as_the_paper():
    assert ref("fig:num_exp") == "Fig. 4"
    assert ref("fig:num_exp_2") == "Fig. 4b"
    assert ref("eq:rice_mod") == "eq. (6)"
    assert ref("tab:GA_param") == "Tab. 1"
    assert ref("sec:efficiency") == "Sec. 4.2"
    assert ref("book:validation_hnn") == "Fig. B1"  # the book's first own figure
    assert ref("book:model_accuracy_fields") == "Fig. B2"
    assert set(BOOK_FIGURES.values()).isdisjoint({v for k, v in REFS.items() if k.startswith("fig:")})
    with pytest.raises(KeyError):
        ref("fig:no_such_figure")


def test_every_page_row_has_a_paper_value():
    for page in FIGURES:
        for row in page.comparisons:
            assert row.paper_text or row.key in PAPER_NUMBERS, (page.name, row.quantity)


def test_the_paper_values_are_the_papers():
    if not PAPER_TEX.is_file():
        pytest.skip(f"the paper's source is not at {PAPER_TEX}")
    tex = PAPER_TEX.read_text()
    stated = {float(x) for x in re.findall(r"(?<![\w.])\d+(?:\.\d+)?", tex)}
    # written a/L = 3/10; the year of Waisman et al., cited by key; the paper's own year of
    # publication (Eng. Fract. Mech. 2026), which its source does not print
    stated |= {0.3, 2010, 2026}
    assert PAPER_VALUES <= stated, sorted(PAPER_VALUES - stated)


@pytest.mark.parametrize("page", sorted(_pages()))
def test_no_number_typed_by_hand(page):
    if page in EXEMPT:
        pytest.skip(EXEMPT[page])
    assert not_allowed(_pages()[page]) == [], page


def test_the_number_test_fails_on_a_typed_number():
    text = _pages()["conclusions.md"]
    glued = "{glue:text}`results/efficiency.ipynb::hnn_median_cpu_exp3:.1f`"
    assert glued in text and not_allowed(text) == []
    typed = text.replace(glued, "54.1")
    assert not_allowed(typed) == [54.1]
    assert not_allowed("a median of 54 s") == []  # 54 is the paper's own (Fig. 7e)
    assert not_allowed(r"the misfit $\mathcal F = 7.8\cdot10^{-5}$") == [7.8]
    assert not_allowed(r"$\delta_4$, $N_{\sigma}$, {paper}`eq:km`, `P2`") == []


def test_no_label_name_of_the_paper_in_the_sources():
    """A label of the paper's LaTeX is only ever the argument of a role or an equation
    label, never prose ("eq. rice_mod", "fig. num_exp", "tab. GA_param")."""
    names = {k.split(":", 1)[1] for k in REFS}
    pattern = re.compile(r"\b(?:eqs?|figs?|tab|sec)\.\s+(" + "|".join(map(re.escape, names)) + r")\b",
                         re.I)
    for page, text in _pages().items():
        assert not pattern.findall(text), page


def test_an_equation_named_by_its_label_in_a_docstring_reads_with_its_number():
    """The API page shows docstrings: ``eq. (crossover)`` there reads ``eq. (16)``, and every
    equation a docstring of the package names by a label is one of the paper's."""
    from holocrack.companion.sphinx_ext import _EQ_LABEL, resolve_labels

    assert resolve_labels("below eq. (crossover)::") == "below eq. (16)::"
    assert resolve_labels("eqs. (mutation), eq. (8), eq. (x2)") == "eqs. (17), eq. (8), eq. (x2)"
    for path in sorted((hc.ROOT / "holocrack").rglob("*.py")):
        if path.name == "sphinx_ext.py":  # names the pattern itself
            continue
        for _, name in _EQ_LABEL.findall(path.read_text()):
            assert f"eq:{name}" in REFS, (path.name, name)


def test_verdicts_follow_from_their_intervals():
    from holocrack.companion import verdicts

    assert verdicts.resolved(-0.03, 2.57, -1, 10) == "not resolved with 10 runs"
    assert verdicts.resolved(-2.0, -0.1, -1, 10) == "reproduced"
    assert verdicts.resolved(0.1, 2.0, -1, 10) == "reversed"
    assert verdicts.resolved(0.1, 2.0, -1, 1) == "not resolved with 1 run"
    lo, hi = verdicts.clopper_pearson(0, 5)
    assert lo == 0.0 and hi == pytest.approx(0.5218, abs=1e-4)  # 1 - 0.025 ** (1 / 5)
    lo, hi = verdicts.clopper_pearson(3, 15)
    assert lo == pytest.approx(0.0433, abs=1e-4) and hi == pytest.approx(0.4809, abs=1e-4)
    x = [1.0, 2.0, 3.0, 4.0]
    lo, hi = verdicts.bootstrap(lambda i: np.asarray(x)[i].mean(-1), len(x))
    assert 1.0 <= lo < 2.5 < hi <= 4.0


def test_noise_verdicts_from_paired_intervals():
    """Ten seeds, two strategies: GA-HNN's error doubles at 15 %, GA-XFEM's scatters about
    its noise-free mean; the increase is resolved for one, the ranking for neither order
    unless the intervals say so."""
    import pandas as pd

    from holocrack.companion import noise_study

    rng = np.random.default_rng(1)
    rows = []
    for seed in range(10):
        base = 0.05 + 0.02 * rng.random()
        for s, factor in (("ga-hnn", 3.1), ("ga-xfem", 1.0)):
            for m, f in ((0.0, 1.0), (0.15, factor)):
                rows.append({"strategy": s, "noise": m, "seed": seed,
                             "detection_error": base * f * (1 + 0.3 * rng.standard_normal() * (m > 0))})
    df = pd.DataFrame(rows)
    iv = noise_study.noise_intervals(df)
    texts = noise_study.noise_verdicts(iv, {"ga-hnn": 210, "ga-xfem": 270})
    assert texts["increase_hnn"] == "reproduced" and texts["increase_xfem"] == "not reproduced"
    assert texts["grows_hnn"] == "every noisy level"
    assert texts["ranking_verdict"] == "reversed"  # GA-HNN clearly the more affected here
    one = noise_study.noise_intervals(df[df.seed == 0])
    assert noise_study.noise_verdicts(one, {"ga-hnn": 210, "ga-xfem": 270})["verdict"] \
        == "not resolved with 1 run"


def test_stagnation_leaves_out_the_generation_that_meets_the_radius():
    """Flat from generation 3 until the crack that meets the radius in generation 8: the
    search stagnates from 3, not 8."""
    import pandas as pd

    from holocrack.companion import analysis

    g = pd.DataFrame({"generation": range(9),
                      "best_fitness": [1.0, 0.5, 0.3, 0.1, 0.1, 0.1, 0.1, 0.1, 0.001]})
    assert analysis.stagnation(g, "radius") == 3
    assert analysis.stagnation(g, "max_generations") == 8
    assert analysis.fall_after(g, 1, "radius") == pytest.approx(5.0)


def test_the_authors_abaqus_strains_ship_with_holocrack():
    from holocrack.companion import validation

    path = validation.ABAQUS_EXP1
    assert path.is_file() and path.is_relative_to(hc.ROOT / "holocrack" / "data" / "validation")
    assert (path.parent / "README.md").is_file() and (path.parent / "NOTICE.md").is_file()
    assert validation.fe_checks()["F_abaqus"] < 1e-4


def test_the_api_page_has_a_section_per_module():
    """Every module of the package, and every page of the companion, once, under its own
    heading, followed by its docstring; no other companion module."""
    text = (hc.ROOT / "book" / "api.md").read_text()
    headed = re.findall(r"^### `([\w.]+)`\n\n```\{eval-rst\}\n\.\. automodule:: ([\w.]+)\n(?:   :.*\n)*```",
                        text, re.M)
    assert all(a == b for a, b in headed)
    core = sorted(f"holocrack.{p.stem}" for p in (hc.ROOT / "holocrack").glob("*.py")
                  if p.stem not in ("__init__", "__main__"))
    pages = ["holocrack.companion.figures", *(f"holocrack.companion.figures.{n}" for n in hc.NOTEBOOKS)]
    assert sorted(a for a, _ in headed) == sorted(core + pages)
    assert len(re.findall(r"automodule::", text)) == len(headed)
