"""nbval's run of the notebooks, kept for the book build: in `make test` each notebook runs once.

``python -m pytest --nbval-lax -p tests.nbval_cache --nbval-keep DIR notebooks/...``
runs the notebooks as nbval always does and writes each notebook whose every
cell passed to DIR, under its path in the repository, with what the kernel
sent: each cell's outputs and, at the end, what nbclient would put in the
notebook's metadata (the kernel's language_info, the widget state). A
notebook about to run loses its earlier kept run first.
``python tests/nbval_cache.py DIR CACHE`` then puts them in a new
jupyter-cache, and the book is built with ``execute_notebooks: cache`` on it
(Makefile, ``book-from-nbval``): the book shows the outputs of this very
run, and no notebook is executed a second time.

Never stale: ``make test`` empties DIR before the run; ``book-from-nbval``
refuses to build once any source (armlib included) has changed since the
run began, when a chapter is missing from DIR (its nbval failed), and when
the build executes a notebook itself; the cache is made afresh each time.
``make book`` on its own uses no cache.
"""

from __future__ import annotations

import copy
import json
import pathlib
import shutil
import tempfile

import nbformat
import pytest

# run in the kernel after a notebook's last cell: what nbclient puts in nb.metadata, the
# kernel's language_info (the book highlights code with its pygments lexer) and the widget
# state (the browser test of the static panels reads the live panel's PNG there)
_METADATA_CODE = """
import json as _j, sys as _s
_m = {{"language_info": get_ipython().kernel.language_info}}
if "ipywidgets" in _s.modules:
    from ipywidgets import Widget as _W
    _m["widgets"] = _W.get_manager_state(drop_defaults=False)
with open({path!r}, "w") as _f:
    _j.dump(_m, _f)
"""
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
ROOT = pathlib.Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption("--nbval-keep", default=None, metavar="DIR",
                     help="write each notebook nbval ran without a failure, with its outputs, to DIR")


class _Keeper:
    def __init__(self, root: pathlib.Path):
        self.root = root
        self.failed: set = set()      # notebooks (nbval's file nodes) with a cell that did not pass

    def pytest_collection_finish(self, session):
        # a notebook about to run has no kept run until it passes again (none from an earlier run)
        for nb_file in {i.parent for i in session.items if hasattr(i.parent, "nb")}:
            (self.root / kept_name(pathlib.Path(nb_file.path))).unlink(missing_ok=True)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(self, item, call):
        outcome = yield
        if not outcome.get_result().passed:
            self.failed.add(item.parent)

    @pytest.hookimpl(tryfirst=True)
    def pytest_runtest_teardown(self, item, nextitem):
        nb_file = item.parent
        if not hasattr(nb_file, "nb") or (nextitem is not None and nextitem.parent is nb_file):
            return        # not an nbval cell, or not the notebook's last cell: its kernel lives on
        if nb_file in self.failed or nb_file.kernel is None or not nb_file.kernel.is_alive():
            return
        cells = [i for i in nb_file.session.items if i.parent is nb_file]
        nb = copy.deepcopy(nb_file.nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        if len(code) != len(cells) or any(c.test_outputs is None for c in cells):
            return        # a cell was not run (deselected, or skipped)
        for n, (cell, ran) in enumerate(zip(code, cells), start=1):
            cell.outputs = copy.deepcopy(ran.test_outputs)
            cell.execution_count = n
            for out in cell.outputs:
                if out.get("output_type") == "execute_result":
                    out["execution_count"] = n
        meta = _kernel_metadata(nb_file.kernel)
        nb.metadata["language_info"] = meta["language_info"]
        if meta.get("widgets", {}).get("state"):
            nb.metadata["widgets"] = {WIDGET_STATE: meta["widgets"]}
        out = self.root / kept_name(pathlib.Path(nb_file.path))
        out.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, str(out))


def kept_name(path: pathlib.Path) -> pathlib.Path:
    """Where a notebook's kept run goes, under the keeping folder: its path in the repository."""
    path = path.resolve()
    return path.relative_to(ROOT) if path.is_relative_to(ROOT) else pathlib.Path(path.name)


def _kernel_metadata(kernel) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "metadata.json"
        msg_id = kernel.execute_cell_input(_METADATA_CODE.format(path=str(path)), allow_stdin=False)
        kernel.await_reply(msg_id, timeout=60)
        kernel.await_idle(msg_id, timeout=60)
        if not path.exists():
            raise RuntimeError(f"nbval_cache: the kernel wrote no metadata to {path}")
        return json.loads(path.read_text())


def pytest_configure(config):
    root = config.getoption("nbval_keep")
    if root:
        config.pluginmanager.register(_Keeper(pathlib.Path(root).resolve()), "nbval-keeper")


def make_cache(kept: pathlib.Path, cache_dir: pathlib.Path, notebooks: list[pathlib.Path]) -> None:
    """A new jupyter-cache at ``cache_dir`` holding the kept run of each of ``notebooks``.

    A notebook missing from ``kept`` is an error: the book would execute it again.
    """
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    missing = [str(p) for p in notebooks if not (kept / kept_name(p)).exists()]
    if missing:
        raise SystemExit(f"nbval kept no run of {missing} in {kept} (a cell failed, or it did not run)")
    if cache_dir.exists():
        shutil.rmtree(cache_dir)
    cache = get_cache(str(cache_dir))
    for p in notebooks:
        nb = nbformat.read(str(kept / kept_name(p)), as_version=4)
        cache.cache_notebook_bundle(CacheBundleIn(nb, str(p.resolve())), check_validity=False, overwrite=True)
        source = nbformat.read(str(p), as_version=4)
        cache.match_cache_notebook(source)       # KeyError if the book would not find it


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "browser"))
    from booksite import chapter_notebooks

    make_cache(pathlib.Path(sys.argv[1]).resolve(), pathlib.Path(sys.argv[2]).resolve(), chapter_notebooks())
