"""tests/nbval_cache.py: nbval's run kept for the book build, and never a run that failed."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import nbformat
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import nbval_cache  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _notebook(path: pathlib.Path, *sources: str) -> pathlib.Path:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in sources])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, str(path))
    return path


def _nbval(kept: pathlib.Path, *notebooks: pathlib.Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbval-lax",
                           "-p", "tests.nbval_cache", f"--nbval-keep={kept}", *map(str, notebooks)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def test_a_passing_run_is_kept_a_failing_one_is_not(tmp_path):
    good = _notebook(tmp_path / "good.ipynb",
                     "import ipywidgets\nw = ipywidgets.IntSlider(3)\nprint('hello')",
                     "w", "6 * 7")
    bad = _notebook(tmp_path / "bad.ipynb", "x = 1", "raise RuntimeError('no')", "print(x)")
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "bad.ipynb").write_text("an earlier run")           # must not survive a failing run
    run = _nbval(kept, good, bad)
    assert run.returncode != 0, run.stdout[-2000:]               # bad.ipynb fails under nbval
    assert not (kept / "bad.ipynb").exists()

    nb = nbformat.read(str(kept / "good.ipynb"), as_version=4)
    first, view, answer = nb.cells
    assert first.outputs[0]["text"] == "hello\n"
    assert "application/vnd.jupyter.widget-view+json" in view.outputs[0]["data"]
    assert answer.outputs[0]["data"]["text/plain"] == "42"
    assert [c.execution_count for c in nb.cells] == [1, 2, 3]
    assert nb.metadata["language_info"]["pygments_lexer"] == "ipython3"     # as nbclient records it
    state = nb.metadata["widgets"][nbval_cache.WIDGET_STATE]["state"]
    model = view.outputs[0]["data"]["application/vnd.jupyter.widget-view+json"]["model_id"]
    assert state[model]["state"]["value"] == 3

    # the cache the book reads: found by the source notebook (no outputs), with the kept outputs
    cache_dir = tmp_path / "cache"
    nbval_cache.make_cache(kept, cache_dir, [good])
    from jupyter_cache import get_cache

    _, merged = get_cache(str(cache_dir)).merge_match_into_notebook(nbformat.read(str(good), as_version=4))
    assert merged.cells[2].outputs[0]["data"]["text/plain"] == "42"
    assert "widgets" in merged.metadata
    with pytest.raises(SystemExit, match="bad.ipynb"):
        nbval_cache.make_cache(kept, cache_dir, [good, bad])


def test_a_notebook_edited_after_its_run_is_not_matched(tmp_path):
    nb = _notebook(tmp_path / "a.ipynb", "1 + 1")
    kept = tmp_path / "kept"
    kept.mkdir()
    executed = nbformat.read(str(nb), as_version=4)
    executed.cells[0].outputs = [nbformat.v4.new_output("execute_result", {"text/plain": "2"}, execution_count=1)]
    nbformat.write(executed, str(kept / "a.ipynb"))
    _notebook(nb, "1 + 2")                                        # edited since
    with pytest.raises(KeyError):
        nbval_cache.make_cache(kept, tmp_path / "cache", [nb])
