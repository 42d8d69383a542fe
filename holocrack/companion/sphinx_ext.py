"""The book's Sphinx extension: the paper's numbering, and math that renders offline.

* the role ``{paper}`fig:num_exp``` prints "Fig. 4" (``eq:`` "eq. (6)", ``tab:`` "Tab. 1",
  ``sec:`` "Sec. 4.1", ``book:`` the book's own "Fig. B1"), from
  :data:`~holocrack.companion.numbering.REFS`;
* a displayed equation labelled with one of the paper's equation labels (``$$ ... $$
  (rice_mod)``) carries the paper's number, also where ``{eq}`` points to it;
* a docstring that names an equation by the paper's LaTeX label, ``eq. (crossover)``, reads
  with the paper's number on the API page, ``eq. (16)`` (:func:`resolve_labels`);
* MathJax is served from the book itself: the MathJax 2 of the pinned package
  ``jupyter-server-mathjax`` is copied into ``_static/mathjax`` (HTML-CSS output, STIX web
  fonts, all local; ``book/_config.yml`` points ``mathjax_path`` there), so the built HTML
  loads no script, style sheet or font from the network (sphinx-thebe's scripts, which name
  a CDN for live code this book does not offer, are dropped).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

import jupyter_server_mathjax
from docutils import nodes
from sphinx.application import Sphinx
from sphinx.domains.math import MathDomain

from .numbering import REFS, ref

__all__ = ["PaperMathDomain", "paper_role", "resolve_labels", "setup"]

class PaperMathDomain(MathDomain):
    """The math domain, numbering an equation with a paper label by the paper's number."""

    def note_equation(self, docname: str, labelid: str, location: Any = None) -> None:
        """As Sphinx, but ``labelid`` of :data:`REFS` (as ``eq:<labelid>``) gets its paper
        number; other equations are numbered ``B1, B2, ...`` (the book's own)."""
        paper = REFS.get(f"eq:{labelid}")
        super().note_equation(docname, labelid, location)
        if paper is not None:
            self.equations[labelid] = (docname, paper)
        else:
            self.equations[labelid] = (docname, f"B{self.equations[labelid][1]}")


#: ``eq. (name)``, ``eqs. (name)``: an equation named by a LaTeX label instead of its number.
_EQ_LABEL = re.compile(r"\b(eqs?\.\s*)\(([A-Za-z][\w]*)\)")


def resolve_labels(text: str) -> str:
    """``text`` with every ``eq. (name)`` whose ``eq:name`` is a label of the paper
    (:data:`REFS`) written with the paper's number, ``eq. (16)``; numbers and other names
    are left as they are."""
    return _EQ_LABEL.sub(lambda m: f"{m.group(1)}({REFS[f'eq:{m.group(2)}']})"
                         if f"eq:{m.group(2)}" in REFS else m.group(0), text)


def _resolve_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    """autodoc's docstring lines with :func:`resolve_labels` applied (in place)."""
    lines[:] = [resolve_labels(line) for line in lines]


def paper_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    """``{paper}`fig:num_exp``` -> the text "Fig. 4" (an unknown label is an error)."""
    try:
        return [nodes.inline(rawtext, ref(text.strip()), classes=["paper-ref"])], []
    except KeyError as exc:
        msg = inliner.reporter.error(f"paper: {exc}", line=lineno)
        return [inliner.problematic(rawtext, rawtext, msg)], [msg]


def _paper_numbers_only(app: Sphinx, config) -> None:
    """No Sphinx numbering of figures and equations (``sphinx_jupyterbook_latex`` turns
    ``numfig`` on): every number the book shows is the paper's, or the book's own "B" one."""
    config.numfig = False
    config.math_numfig = False


def _copy_mathjax(app: Sphinx, exc: Exception | None) -> None:
    """Copy the packaged MathJax into the built HTML's ``_static/mathjax``."""
    if exc is not None or app.builder.format != "html":
        return

    source = Path(jupyter_server_mathjax.__file__).parent / "static"
    target = Path(app.outdir) / "_static" / "mathjax"
    if not (target / "MathJax.js").is_file():  # the accessibility extension loads from a CDN
        shutil.copytree(source, target, dirs_exist_ok=True, ignore=shutil.ignore_patterns("a11y"))


def _drop_thebe(app: Sphinx, pagename: str, templatename: str, context: dict, doctree) -> None:
    """Drop sphinx-thebe's scripts (jupyter-book adds them; this book has no live code and
    they name a CDN)."""
    scripts = context.get("script_files", [])
    context["script_files"] = [js for js in scripts if "thebe" not in str(js).lower()
                               and "thebe" not in str(getattr(js, "attributes", {})).lower()]


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the role, the math domain, the docstrings' equation labels, the local
    MathJax."""
    app.setup_extension("sphinx.ext.autodoc")  # its event, before connecting to it
    app.add_role("paper", paper_role)
    app.add_domain(PaperMathDomain, override=True)
    app.connect("config-inited", _paper_numbers_only, priority=900)
    app.connect("build-finished", _copy_mathjax)
    app.connect("html-page-context", _drop_thebe)
    app.connect("autodoc-process-docstring", _resolve_docstring)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
