"""The paper's numbering: every figure, equation, table and section label of ``paper.tex``
with the number a reader of the paper sees.

:data:`REFS` was derived once from the paper's LaTeX source by :func:`derive` and is
written out here, so the book needs no copy of the paper; ``tests/test_book.py`` derives it
again when the source is at hand and checks that the two agree. :func:`ref` gives the text
the book prints ("Fig. 4a", "eq. (6)", "Tab. 1", "Sec. 4.1"); the book's own figures are
numbered apart ("Fig. B1", :data:`~holocrack.companion.figures.BOOK_FIGURES`).
"""

from __future__ import annotations

import re

from . import figures  # the registry, read when called (its pages import this module)

__all__ = ["REFS", "derive", "ref"]

#: label of paper.tex (``fig:``, ``eq:``, ``tab:`` or ``sec:`` and the name) -> number.
#: (Its value is not printed in the API pages: the book shows the paper's numbers, not its
#: LaTeX labels.)
#:
#: :meta hide-value:
REFS: dict[str, str] = {
    "sec:introduction": "1",
    "sec:theory": "2",
    "sec:complex_repr_lin_elasticity": "2.1",
    "eq:linearelasticity": "1",
    "eq:BC": "2",
    "eq:km": "3",
    "eq:omega": "4",
    "eq:psi": "5",
    "sec:solution_internal_crack": "2.2",
    "fig:body_with_crack": "1",
    "eq:rice_mod": "6",
    "eq:rototraslatedpotentials": "7",
    "eq:z_hat": "8",
    "sec:HNNs": "2.3",
    "eq:loss_simple": "9",
    "sec:inverse_problem": "3",
    "eq:optimization_equation": "12",
    "eq:obj_function": "13",
    "sec:GA-XFEM": "3.2",
    "eq:fitness_threshold": "15",
    "eq:crossover": "16",
    "eq:mutation": "17",
    "fig:waisman_algorithm": "2",
    "sec:GA-HNNs": "3.3",
    "eq:fitness_switch": "18",
    "fig:NJT_algorithm": "3",
    "sec:num_experiments": "3.4",
    "fig:num_exp_1": "4a",
    "fig:num_exp_2": "4b",
    "fig:num_exp_3": "4c",
    "fig:num_exp": "4",
    "sec:results": "4",
    "sec:convergence": "4.1",
    "tab:GA_param": "1",
    "tab:hyperparam": "2",
    "fig:impact_n_epochs": "5",
    "fig:fitness_vs_n_gen": "6",
    "fig:pop_snapshots": "7",
    "sec:efficiency": "4.2",
    "fig:box_plot_computation_time": "8",
    "fig:box_plot_num_generations": "9",
    "sec:noise_sensitivity": "4.3",
    "eq:noise_formula": "19",
    "eq:crack_det_error": "20",
    "fig:noise_sensitivity": "10",
    "sec:conclusions": "5",
}

_KIND = {"fig": "Fig. {}", "eq": "eq. ({})", "tab": "Tab. {}", "sec": "Sec. {}", "book": "Fig. {}"}


def ref(label: str) -> str:
    """The text that points to ``label``: ``"fig:num_exp"`` -> ``"Fig. 4"``,
    ``"eq:rice_mod"`` -> ``"eq. (6)"``, ``"book:model_accuracy_fields"`` -> ``"Fig. B1"``."""
    kind, _, name = label.partition(":")
    if kind not in _KIND:
        raise KeyError(f"label must start with one of {sorted(_KIND)}: {label!r}")
    number = figures.BOOK_FIGURES[name] if kind == "book" else REFS[label]
    return _KIND[kind].format(number)


_TOKEN = re.compile(
    r"\\begin\{(?P<begin>equation|align|figure|subfigure|table)\}"
    r"|\\end\{(?P<end>align|subfigure|figure)\}"
    r"|(?<!titlespacing)\\(?P<sec>section|subsection)(?P<star>\*?)\{"
    r"|\\label\{(?P<label>[^}]+)\}"
    r"|(?P<newline>\\\\)"
    r"|\\(?P<nonumber>nonumber|notag)\b"
    r"|\\addtocounter\{(?P<counter>\w+)\}\{(?P<delta>-?\d+)\}"
)


def derive(tex: str) -> dict[str, str]:
    """Every ``\\label`` of a LaTeX ``article`` source with the number LaTeX gives it.

    Counts sections and subsections (unstarred), ``equation`` (one number) and ``align``
    (one per row, less ``\\nonumber``), ``figure`` with ``subfigure`` letters, ``table``
    (``\\addtocounter`` honoured, e.g. after a ``longtable`` of nomenclature, which counts
    as a table). Comments are dropped first; ``\\titlespacing\\section`` is no section.
    """
    text = re.sub(r"(?<!\\)%.*", "", tex)
    text = text.replace(r"\begin{longtable}", r"\begin{table}")
    count = {"section": 0, "subsection": 0, "equation": 0, "figure": 0, "table": 0}
    sub = 0
    env: list[str] = []
    align_rows: list[str] = []  # labels waiting for the row's number
    align_numbered = True
    current = ""
    out: dict[str, str] = {}
    for m in _TOKEN.finditer(text):
        if m["sec"]:
            if not m["star"]:
                current = _section(count, m["sec"])
        elif m["begin"]:
            env.append(m["begin"])
            if m["begin"] == "align":
                align_rows, align_numbered = [], True
            elif m["begin"] == "subfigure":
                sub += 1
                current = f"{count['figure']}{'abcdefghij'[sub - 1]}"
            elif m["begin"] in count:
                count[m["begin"]] += 1
                sub, current = (0 if m["begin"] == "figure" else sub), str(count[m["begin"]])
        elif m["end"]:
            if m["end"] == "align":
                _close_align_row(count, align_rows, align_numbered, out)
            if m["end"] == "subfigure":
                current = str(count["figure"])
            if env:
                env.pop()
        elif m["newline"] and env and env[-1] == "align":
            _close_align_row(count, align_rows, align_numbered, out)
            align_rows, align_numbered = [], True
        elif m["nonumber"] and env and env[-1] == "align":
            align_numbered = False
        elif m["counter"] in count:
            count[m["counter"]] += int(m["delta"])
        elif m["label"]:
            if env and env[-1] == "align":
                align_rows.append(m["label"])
            else:
                out[m["label"]] = current
    return out


def _section(count: dict[str, int], kind: str) -> str:
    """Count a ``section`` or ``subsection``; its number."""
    if kind == "section":
        count["section"] += 1
        count["subsection"] = 0
        return str(count["section"])
    count["subsection"] += 1
    return f"{count['section']}.{count['subsection']}"


def _close_align_row(count: dict[str, int], labels: list[str], numbered: bool,
                     out: dict[str, str]) -> None:
    """Number one row of an ``align`` (unless ``\\nonumber``) and its labels."""
    if numbered:
        count["equation"] += 1
        for label in labels:
            out[label] = str(count["equation"])
