# Jupyter Book v1 configuration. Every notebook is executed at build time;
# a cell error or any Sphinx warning fails the build (Makefile passes -W).
title: Impedance and adaptive control of robot arms
author: The armlib authors
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, .venv, "**.ipynb_checkpoints", .pytest_cache, tests, armlib]

execute:
  execute_notebooks: force
  timeout: 300
  allow_errors: false
  stderr_output: show
  run_in_temp: false

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

html:
  use_download_button: true  # download-.ipynb button on every chapter
  home_page_in_navbar: true
  favicon: book/_static/favicon.png  # without one, every first page load logs a 404

# No repository is configured, so the book has no launch buttons and no
# repository links (README, "Publishing", says which settings turn them on).

# One bibliography for the whole book: chapters cite with {cite:t}`key`,
# book/references.md lists the cited works.
bibtex_bibfiles:
  - references.bib

sphinx:
  extra_extensions:
    - sphinx_proof
    - sphinx-mathjax-offline
  local_extensions:
    offline_pages: book/_ext  # de-duplicated scripts, no CDN stylesheet from to_jshtml
    static_panels: book/_ext  # the gain-slider panels' precomputed frames (armlib.notebook.frames)
    media: book/_ext  # text for one medium, alt text, SVG figures, book-source.zip, the footer
  config:
    html_context:
      default_mode: light  # without it sphinx-book-theme logs "invalid theme mode"
    html_static_path: [book/_static]
    html_css_files: [armlib.css, print.css]  # compact checks, a phone's layout; the print layout (make pdf; a reader's own print too)
    html_js_files: [armlib.js, print.js]  # equations that scroll, the problem box on a phone, contents, full-size figures
    html_use_index: false       # no index entries: no empty Index page
    html_domain_indices: false  # no Proof Index of raw labels
    # Self-contained pages: myst-nb would add require.js and the ipywidgets
    # embed manager from a CDN to every page whose notebook carries widget
    # state. No widget JS is loaded: a gain-slider panel's output carries,
    # beside the live widget view (JupyterLab shows that), an HTML panel of
    # precomputed frames (armlib.notebook.frames, made during this build only), and the
    # widget view is taken out of the HTML ranking so that the page shows it.
    nb_ipywidgets_js: {}
    nb_mime_priority_overrides:  # the HTML pages and the single page the PDF is printed from
      - ["html", "application/vnd.jupyter.widget-view+json", null]
      - ["singlehtml", "application/vnd.jupyter.widget-view+json", null]
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    bibtex_reference_style: author_year
    numfig: true
    math_numfig: true
    math_eqref_format: "({number})"
    suppress_warnings: []
