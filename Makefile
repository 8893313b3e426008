# make book : build the HTML book into _build/html (executes every notebook)
# make pdf  : the HTML book, then the whole book as one PDF: _build/pdf/book.pdf, also _build/html/book.pdf
# make test : unit tests, nbval over every notebook, the book and its PDF, then the browser and PDF tests
# make browser: headless Chromium over the built book and the live sliders, and the PDF tests (needs make pdf first)
# make lint : ruff over notebooks/ (code lines within 76 characters, pyflakes)
# make chapter CH=p2: one chapter with the shared pages, into _build/chapter-p2 (for authors)
# make lab  : JupyterLab on notebooks/, for the gain sliders
# make bench: python -m armlib.bench
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# the venv's kernel spec wins over any user-level one; armlib is installed
# into the venv in editable mode (pip install -e .), so any kernel of it imports it
export JUPYTER_PATH := $(CURDIR)/$(VENV)/share/jupyter
# no global MPLBACKEND: a kernel started with MPLBACKEND=Agg does not use the
# inline backend, so a figure cell would show "<Figure size ...>" instead of the
# figure (in the book and in JupyterLab). Only plain-Python tests get Agg.
unexport MPLBACKEND
export PYDEVD_DISABLE_FILE_VALIDATION := 1
CHROMIUM ?= /usr/bin/chromium

.PHONY: book pdf test unit lint nbval browser chapter lab bench clean

$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

book: $(STAMP)
	rm -rf _build/html _build/jupyter_execute _build/.doctrees
	$(VENV)/bin/jupyter-book build . --warningiserror --nitpick --keep-going

# The PDF: a singlehtml build on the Sphinx environment that `book` has just
# written (_build/.doctrees) reads no source again, so no notebook runs a third
# time, and glue and figures come from the HTML build's execution. `pdf` always
# rebuilds `book` first: nothing older than the current armlib can reach the PDF.
# tests/browser/print_book.py prints it in Debian's chromium once MathJax is done.
pdf: book
	@test -x $(CHROMIUM) || { echo "make pdf: no chromium at $(CHROMIUM) (apt-get install chromium, as .ci/run does)" >&2; exit 1; }
	rm -rf _build/singlehtml _build/pdf _build/html/book.pdf
	$(VENV)/bin/jupyter-book build . --builder singlehtml --warningiserror --nitpick --keep-going --quiet
	CHROMIUM=$(CHROMIUM) $(PY) tests/browser/print_book.py _build/singlehtml _build/pdf/book.pdf
	cp _build/pdf/book.pdf _build/html/book.pdf

unit: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest tests armlib

lint: $(STAMP)
	$(VENV)/bin/ruff check --no-cache notebooks/

nbval: $(STAMP)
	$(PY) -m pytest --nbval-lax notebooks/

# nbval and the book build each execute every notebook in one kernel at a time:
# run them side by side (2 cores); the PDF is printed after the book, while
# nbval still runs; then the browser and PDF tests against the new book.
# Without chromium there is no PDF: the book alone, and the tests say SKIPPED.
BOOK_OR_PDF := $(if $(wildcard $(CHROMIUM)),pdf,book)
test: unit lint
	@$(MAKE) --no-print-directory -j2 --output-sync=target nbval $(BOOK_OR_PDF)
	@$(MAKE) --no-print-directory browser

browser: $(STAMP)
	ARMLIB_BROWSER=1 CHROMIUM=$(CHROMIUM) $(PY) -m pytest tests/browser -q -rs
	@test -x $(CHROMIUM) || echo "*** browser tests were SKIPPED: no chromium at $(CHROMIUM) (apt-get install chromium, as .ci/run does) ***"
	@command -v pdftotext >/dev/null || echo "*** PDF tests were SKIPPED: no pdftotext (apt-get install poppler-utils, as .ci/run does) ***"

# a quick look at one chapter while writing it: the chapter as the root page,
# with notation, lemmas and references (the front page's glue needs every chapter)
CH ?= p1
chapter: $(STAMP)
	@nb=$$(ls notebooks/$(CH)_*.ipynb) && out=_build/chapter-$(CH) && rm -rf $$out && mkdir -p $$out && \
	printf 'format: jb-book\nroot: %s\nchapters:\n  - file: book/notation\n  - file: book/lemmas\n  - file: book/references\n' \
	    "$${nb%.ipynb}" > $$out/_toc.yml && \
	$(VENV)/bin/jupyter-book build . --toc $$out/_toc.yml --path-output $$out --warningiserror --nitpick --keep-going && \
	echo "open $$out/_build/html/$${nb%.ipynb}.html"

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks/

bench: $(STAMP)
	$(PY) -m armlib.bench

clean:
	rm -rf _build .pytest_cache
