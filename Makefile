# make book : build the HTML book into _build/html (executes every notebook)
# make test : unit tests, nbval over every notebook, the book build, then the browser tests
# make browser: headless Chromium over the built book and the live sliders (needs make book first)
# make lint : ruff over notebooks/ (code lines within 76 characters, pyflakes)
# make chapter CH=p2: one chapter with the shared pages, into _build/chapter-p2 (for authors)
# make lab  : JupyterLab on notebooks/, for the gain sliders; saves no outputs (lab/jupyter_server_config.py);
#             as root it adds --allow-root; more options with ARGS, e.g. make lab ARGS="--no-browser --port=8899"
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

.PHONY: book test unit lint nbval browser chapter lab bench clean

$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

book: $(STAMP)
	rm -rf _build/html _build/jupyter_execute _build/.doctrees
	$(VENV)/bin/jupyter-book build . --warningiserror --nitpick --keep-going

unit: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest tests armlib

lint: $(STAMP)
	$(VENV)/bin/ruff check --no-cache notebooks/

nbval: $(STAMP)
	$(PY) -m pytest --nbval-lax notebooks/

# nbval and the book build each execute every notebook in one kernel at a time:
# run them side by side (2 cores), then the browser tests against the new book
test: unit lint
	@$(MAKE) --no-print-directory -j2 --output-sync=target nbval book
	@$(MAKE) --no-print-directory browser

browser: $(STAMP)
	ARMLIB_BROWSER=1 CHROMIUM=$(CHROMIUM) $(PY) -m pytest tests/browser -q -rs
	@test -x $(CHROMIUM) || echo "*** browser tests were SKIPPED: no chromium at $(CHROMIUM) (apt-get install chromium, as .ci/run does) ***"

# a quick look at one chapter while writing it: the chapter as the root page,
# with notation, lemmas and references (the front page's glue needs every chapter)
CH ?= p1
chapter: $(STAMP)
	@nb=$$(ls notebooks/$(CH)_*.ipynb) && out=_build/chapter-$(CH) && rm -rf $$out && mkdir -p $$out && \
	printf 'format: jb-book\nroot: %s\nchapters:\n  - file: book/notation\n  - file: book/lemmas\n  - file: book/references\n' \
	    "$${nb%.ipynb}" > $$out/_toc.yml && \
	$(VENV)/bin/jupyter-book build . --toc $$out/_toc.yml --path-output $$out --warningiserror --nitpick --keep-going && \
	echo "open $$out/_build/html/$${nb%.ipynb}.html"

# the server's config strips outputs before every save (autosave too); root needs --allow-root,
# the usual case in a container
LAB_UID ?= $(shell id -u)
lab: $(STAMP)
	$(VENV)/bin/jupyter lab --config=$(CURDIR)/lab/jupyter_server_config.py $(if $(filter 0,$(LAB_UID)),--allow-root) $(ARGS) notebooks/

bench: $(STAMP)
	$(PY) -m armlib.bench

clean:
	rm -rf _build .pytest_cache
