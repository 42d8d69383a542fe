# holocrack companion book (jupyter-book 1.x, Sphinx). Built offline from the notebooks
# that `make figures` executed into book/results/; nothing is executed here.
title: "holocrack: crack detection by holomorphic neural networks"
author: the holocrack authors
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, "**.ipynb_checkpoints"]

execute:
  execute_notebooks: "off"

parse:
  myst_enable_extensions: [dollarmath, amsmath, colon_fence, deflist]

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false

launch_buttons:
  notebook_interface: jupyterlab

sphinx:
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
    - holocrack.companion.sphinx_ext
  config:
    # offline math: MathJax 2 from the pinned jupyter-server-mathjax, copied into _static by
    # holocrack.companion.sphinx_ext, which also turns Sphinx's own numbering off (numfig):
    # equations and figures carry the paper's numbers
    mathjax_path: "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"
    mathjax2_config:
      tex2jax: {inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]], processEscapes: true,
                processClass: "math|output_area", ignoreClass: ".*"}
      "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null}
      showMathMenu: false
    nb_output_stderr: remove
    autodoc_member_order: bysource
    autodoc_default_options: {members: true, show-inheritance: false}
    napoleon_numpy_docstring: true
    napoleon_google_docstring: false
    html_show_sourcelink: false
    myst_heading_anchors: 3
