# The public targets are listed by `make help`; CONTRIBUTING.md describes the others.
.DEFAULT_GOAL := help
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
# every kernel and test process imports numpy, scipy, sympy and matplotlib: let the first
# import write their bytecode, so the others need not compile them again
unexport PYTHONDONTWRITEBYTECODE
CHROMIUM ?= /usr/bin/chromium

.PHONY: help book pdf print-pdf test test-steps test-unit test-nbval-a test-nbval-b test-book test-pages test-print test-lab test-pdf-tests nbval-keep book-from-nbval unit lint nbval browser browser-site browser-pages browser-lab browser-pdf screenshots skipped-note chapter lab bench clean

# The pinned stack through uv, which installs it much faster than pip (same versions:
# requirements.txt pins the direct dependencies, and both resolve the rest from the
# same index). Where uv cannot be had, pip does it, without byte-compiling up front.
UV_VERSION := 0.13.15
$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	{ $(PY) -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION) && \
	  $(VENV)/bin/uv pip install --quiet --python $(PY) -r requirements.txt; } || \
	$(PY) -m pip install --quiet --disable-pip-version-check --no-compile -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

help:
	@echo "make book     build the HTML book into _build/html (executes every notebook)"
	@echo "make test     everything CI runs: lint, unit tests, every notebook, the book, its PDF, browser tests"
	@echo "make lab      the notebooks in JupyterLab, sliders live (saves no outputs; ARGS=... for JupyterLab)"
	@echo "make pdf      the HTML book, then the whole book as one PDF: _build/pdf/book.pdf"
	@echo "make chapter  one chapter with the shared pages, CH=p2, into _build/chapter-p2"
	@echo "make browser  the browser and PDF tests over the last make pdf (headless chromium)"
	@echo "make lint     ruff over notebooks/ (code lines within 76 characters, pyflakes)"
	@echo "make bench    the simulator's speed and each chapter's slider latency (tools/bench.py)"
	@echo "make clean    remove _build"
	@echo "make help     this list"

book: $(STAMP)
	rm -rf _build/html _build/jupyter_execute _build/.doctrees
	mkdir -p _build && touch _build/.book-start && echo _config.yml > _build/.book-config
	$(VENV)/bin/jupyter-book build . --warningiserror --nitpick --keep-going

# The PDF: a singlehtml build on the Sphinx environment that `book` has just
# written (_build/.doctrees) reads no source again, so no notebook runs a third
# time, and glue and figures come from the HTML build's execution.
# tests/browser/print_book.py prints it in Debian's chromium once MathJax is done.
# `pdf` always rebuilds `book` first. `print-pdf` prints the last book build and
# refuses when a file it was built from (armlib included) has changed since it
# began, so an armlib change can never leave a stale PDF; book/_static (the print
# stylesheet) is copied afresh and may change.
BOOK_SOURCES := armlib notebooks book _config.yml _toc.yml references.bib requirements.txt pyproject.toml
# the sources changed since the stamp file $(1) (shell words, for a recipe)
CHANGED_SINCE = $$(find $(BOOK_SOURCES) -newer $(1) -type f ! -name '*.pyc' \
    ! -path '*/.ipynb_checkpoints/*' ! -path 'book/_static/*')
pdf: book
	@$(MAKE) --no-print-directory print-pdf

print-pdf: $(STAMP)
	@test -x $(CHROMIUM) || { echo "make pdf: no chromium at $(CHROMIUM) (apt-get install chromium, as .ci/run does)" >&2; exit 1; }
	@test -f _build/.book-start -a -f _build/html/index.html || { echo "print-pdf: no finished HTML build: run make pdf" >&2; exit 1; }
	@changed=$(call CHANGED_SINCE,_build/.book-start); \
	test -z "$$changed" || { echo "print-pdf: changed since the HTML build began (the PDF would be stale; run make pdf):" $$changed >&2; exit 1; }
	rm -rf _build/singlehtml _build/pdf _build/html/book.pdf
	@# the HTML build's own configuration (book-from-nbval's differs): with another, Sphinx
	@# would read every source again, and execute the notebooks
	conf=$$(cat _build/.book-config 2>/dev/null || echo _config.yml) && \
	{ test -f $$conf || { echo "print-pdf: $$conf, the HTML build's configuration, is gone: run make pdf" >&2; exit 1; }; } && \
	$(VENV)/bin/jupyter-book build . --config $$conf --builder singlehtml --warningiserror --nitpick --keep-going --quiet
	CHROMIUM=$(CHROMIUM) $(PY) tests/browser/print_book.py _build/singlehtml _build/pdf/book.pdf
	cp _build/pdf/book.pdf _build/html/book.pdf

unit: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest tests armlib

lint: $(STAMP)
	$(VENV)/bin/ruff check --no-cache notebooks/

nbval: $(STAMP)
	$(PY) -m pytest --nbval-lax notebooks/

# make test's nbval keeps what it ran (tests/nbval_cache.py): each notebook whose
# every cell passed, with its outputs and widget state, goes to $(KEPT); the
# book is then built from that run (book-from-nbval), so no notebook runs
# twice. nbval-keep NB="p1 p4" runs those chapters (all if NB is empty), with
# the precomputed frames on (ARMLIB_FRAMES=1), as the book's kernels have them.
KEPT := _build/nbval
NB ?=
nbval-keep: $(STAMP)
	@mkdir -p $(KEPT) && test -f $(KEPT)/.start || touch $(KEPT)/.start
	ARMLIB_FRAMES=1 $(PY) -m pytest --nbval-lax -p tests.nbval_cache --nbval-keep=$(KEPT) --durations=5 \
	    $(if $(strip $(NB)),$(foreach c,$(NB),$(wildcard notebooks/$(c)_*.ipynb)),notebooks/)

# The book's kernels draw inline figures as SVG (book/_ext/media.py points a book
# build's kernels at this IPython config); so do those of make test's nbval run,
# which the book is built from.
KERNEL_DIR := _build/ipython
nbval-keep: export IPYTHONDIR := $(CURDIR)/$(KERNEL_DIR)
nbval-keep: $(KERNEL_DIR)/profile_default/ipython_kernel_config.py
$(KERNEL_DIR)/profile_default/ipython_kernel_config.py: book/_ext/ipython_kernel_config.py
	mkdir -p $(@D) && cp $< $@

# axe-core, which the browser tests inject for the accessibility check (package-lock.json)
node_modules/.installed: package.json package-lock.json
	npm ci --no-audit --no-fund --loglevel=error && touch $@
browser browser-pages: node_modules/.installed

# The book from the kept run, with execute_notebooks: cache on a jupyter-cache
# made from it afresh; its configuration, $(KEPT_CONFIG), stays for print-pdf.
# Refused when a source (armlib included) has changed since that run began
# (its outputs would be stale), when a chapter has no kept run (its nbval
# failed), and when the build executes a notebook itself; `make book` alone
# always executes.
KEPT_CONFIG := .book-from-nbval.yml
book-from-nbval: $(STAMP)
	@test -f $(KEPT)/.start || { echo "book-from-nbval: no kept nbval run in $(KEPT) (make test makes one)" >&2; exit 1; }
	@changed=$(call CHANGED_SINCE,$(KEPT)/.start); \
	test -z "$$changed" || { echo "book-from-nbval: changed since the nbval run began (its outputs would be stale; run make book):" $$changed >&2; exit 1; }
	rm -rf _build/html _build/jupyter_execute _build/.doctrees $(KEPT)-cache
	touch -r $(KEPT)/.start _build/.book-start && echo $(KEPT_CONFIG) > _build/.book-config
	$(PY) tests/nbval_cache.py $(KEPT) $(KEPT)-cache
	@$(PY) -c 'import sys, yaml; c = yaml.safe_load(open("_config.yml")); \
	    c["execute"].update(execute_notebooks="cache", cache=sys.argv[2]); yaml.safe_dump(c, open(sys.argv[1], "w"))' \
	    $(KEPT_CONFIG) $(KEPT)-cache && \
	$(VENV)/bin/jupyter-book build . --config $(KEPT_CONFIG) --warningiserror --nitpick --keep-going 2>&1 | tee $(KEPT)/book.log; \
	test "$${PIPESTATUS[0]}" -eq 0 || exit 1; \
	! grep -F "Executing notebook" $(KEPT)/book.log || { echo "book-from-nbval: a notebook was executed again (not matched in the cache)" >&2; exit 1; }
	@# in cache mode myst-nb writes jupyter_execute/ without the outputs: the kept runs are the executed notebooks
	cd $(KEPT) && find notebooks -name '*.ipynb' -exec cp {} ../jupyter_execute/{} \;

# make test: every step once, as one graph on 2 cores (make -j2 keeps both
# busy): nbval in two jobs of two chapters (of similar length) -> the book from
# their run -> the page tests and the PDF print -> the PDF tests; the unit
# tests and the live-slider test in JupyterLab fill the gaps. -k: every step
# whose inputs exist runs, whether or not others failed.
# Without chromium there is no PDF, and the browser and PDF tests say SKIPPED.
PRINT := $(if $(wildcard $(CHROMIUM)),print-pdf)
# The live-slider test in JupyterLab runs each chapter's sliders again: make
# test runs it on TEST_LAB_CHAPTERS, beside the
# small notebook that checks the two renderings; make browser runs it on all.
TEST_LAB_CHAPTERS := p1
TEST_NBVAL_A := p2 p3
TEST_NBVAL_B := p1 p4
test: lint
	rm -rf $(KEPT) && mkdir -p $(KEPT) && touch $(KEPT)/.start
	@$(MAKE) --no-print-directory -j2 -k --output-sync=target test-steps T0=$$(date +%s)

# each step says when it began and ended (seconds into the graph) and how long it took
T0 ?= 0
STEP = +@t=$$(date +%s); $(MAKE) --no-print-directory $(1); rc=$$?; e=$$(date +%s); \
	echo "make test: $@ ran from $$((t - $(T0))) s to $$((e - $(T0))) s ($$((e - t)) s)$$( [ $$rc = 0 ] || echo ', FAILED')"; exit $$rc
# Order: the two nbval jobs first; the unit tests take the first free core; the
# book as soon as both nbval jobs are done (the live-slider test waits for it:
# make would otherwise start that first and hold the book back by its whole run;
# so when nbval fails, it does not run either).
test-steps: test-nbval-a test-nbval-b test-unit test-book test-print test-pages test-lab test-pdf-tests
test-nbval-a: ; $(call STEP,nbval-keep NB="$(TEST_NBVAL_A)")
test-nbval-b: ; $(call STEP,nbval-keep NB="$(TEST_NBVAL_B)")
test-book: test-nbval-a test-nbval-b ; $(call STEP,book-from-nbval)
test-print: test-book ; $(if $(PRINT),$(call STEP,print-pdf),@true)
test-pages: test-book ; $(call STEP,browser-pages)
test-unit: ; $(call STEP,unit)
test-lab: | test-book ; $(call STEP,browser-lab LAB_CHAPTERS=$(TEST_LAB_CHAPTERS))
test-pdf-tests: test-print ; $(call STEP,browser-pdf)

BROWSER_TESTS := ARMLIB_BROWSER=1 CHROMIUM=$(CHROMIUM) $(PY) -m pytest -q -rs
PDF_TESTS := tests/browser/test_pdf.py tests/browser/test_links.py
LAB_TEST := tests/browser/test_sliders.py
LAB_CHAPTERS ?=
browser: $(STAMP)
	LAB_CHAPTERS=$(LAB_CHAPTERS) $(BROWSER_TESTS) tests/browser
	@$(MAKE) --no-print-directory skipped-note

# the built site's pages (reading, rendering, static sliders), and the live sliders
browser-site: browser-pages browser-lab
browser-pages: $(STAMP)
	$(BROWSER_TESTS) tests/browser $(addprefix --ignore=,$(PDF_TESTS) $(LAB_TEST))

browser-lab: $(STAMP)
	LAB_CHAPTERS=$(LAB_CHAPTERS) $(BROWSER_TESTS) $(LAB_TEST)

# full-page screenshots of every page of the built book into _build/screenshots/
screenshots: $(STAMP)
	ARMLIB_SCREENSHOTS=1 $(BROWSER_TESTS) tests/browser/test_pages.py -k self_contained

browser-pdf: $(STAMP)
	$(BROWSER_TESTS) $(PDF_TESTS)
	@$(MAKE) --no-print-directory skipped-note

skipped-note:
	@test -x $(CHROMIUM) || echo "*** browser tests were SKIPPED: no chromium at $(CHROMIUM) (apt-get install chromium, as .ci/run does) ***"
	@command -v pdftotext >/dev/null || echo "*** PDF tests were SKIPPED: no pdftotext (apt-get install poppler-utils, as .ci/run does) ***"

# a quick look at one chapter while writing it: the chapter as the root page,
# with notation, lemmas and references (the front page's glue needs every chapter).
# Its links to other chapters cannot resolve there: only those warnings
# ({doc} to an absent page, "ref.doc") are suppressed; every other one fails.
CH ?= p1
chapter: $(STAMP)
	@nb=$$(ls notebooks/$(CH)_*.ipynb) && out=_build/chapter-$(CH) && rm -rf $$out && mkdir -p $$out && \
	printf 'format: jb-book\nroot: %s\nchapters:\n  - file: book/notation\n  - file: book/lemmas\n  - file: book/references\n' \
	    "$${nb%.ipynb}" > $$out/_toc.yml && \
	conf=.chapter-$(CH).yml && trap 'rm -f '$$conf EXIT && \
	$(PY) -c 'import sys, yaml; c = yaml.safe_load(open("_config.yml")); \
	    c["sphinx"]["config"]["suppress_warnings"] = ["ref.doc"]; yaml.safe_dump(c, open(sys.argv[1], "w"))' $$conf && \
	$(VENV)/bin/jupyter-book build . --config $$conf --toc $$out/_toc.yml --path-output $$out \
	    --warningiserror --nitpick --keep-going && \
	echo "open $$out/_build/html/$${nb%.ipynb}.html"

# the server's config strips outputs before every save (autosave too); root needs --allow-root,
# the usual case in a container
LAB_UID ?= $(shell id -u)
lab: $(STAMP)
	$(VENV)/bin/jupyter lab --config=$(CURDIR)/lab/jupyter_server_config.py $(if $(filter 0,$(LAB_UID)),--allow-root) $(ARGS) notebooks/

bench: $(STAMP)
	$(PY) tools/bench.py

clean:
	rm -rf _build .pytest_cache
