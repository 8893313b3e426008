"""Notebooks are committed without outputs, and JupyterLab opens them as the book shows them.

The rule is tools/notebooks.py's: every code cell the book collapses or removes
(hide-input, remove-input, remove-cell) starts collapsed in JupyterLab
(``jupyter.source_hidden``), no other cell does, and no cell hides its outputs.
"""

import copy
import importlib.util
import json
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(ROOT.joinpath("notebooks").glob("*.ipynb"))
_spec = importlib.util.spec_from_file_location("nbtool", ROOT / "tools" / "notebooks.py")
nbtool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nbtool)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_no_outputs(path):
    nb = json.loads(path.read_text())
    dirty = [i for i, c in enumerate(nb["cells"])
             if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
    assert not dirty, f"{path.name}: cells {dirty} carry outputs; clear them before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_tags_and_jupyterlab_metadata_agree(path):
    found = nbtool.problems(json.loads(path.read_text()))
    assert not found, (f"{path.name}: " + "; ".join(found)
                       + "; run .venv/bin/python tools/notebooks.py --fix")


def _cell(kind, tags=(), **jupyter):
    meta = {"tags": list(tags)} if tags else {}
    if jupyter:
        meta["jupyter"] = jupyter
    cell = {"cell_type": kind, "id": f"x{len(tags)}{kind}", "metadata": meta, "source": "x = 1"}
    if kind == "code":
        cell.update(outputs=[], execution_count=None)
    return cell


def test_the_check_fails_on_each_kind_of_disagreement():
    cases = [_cell("code", ["hide-input"]),                      # collapsed in the book, open in lab
             _cell("code", ["remove-cell"], source_hidden=False),
             _cell("code", source_hidden=True),                  # visible in the book, hidden in lab
             _cell("markdown", ["remove-cell"], source_hidden=True),  # a lab-only note, hidden
             _cell("code", ["hide-input"], source_hidden=True, outputs_hidden=True)]
    for cell in cases:
        nb = {"cells": [cell], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
        assert len(nbtool.problems(nb)) == 1, cell


def test_fix_makes_them_agree_keeps_the_rest_and_is_idempotent(tmp_path):
    path = tmp_path / "chapter.ipynb"
    original = json.loads(NOTEBOOKS[0].read_text())
    nb = copy.deepcopy(original)
    for cell in nb["cells"]:
        cell["metadata"].pop("jupyter", None)
    nb["cells"][0]["metadata"]["jupyter"] = {"source_hidden": True, "outputs_hidden": True}
    path.write_text(nbtool.dumps(nb))
    assert nbtool.main(["--check", str(path)]) == 1
    assert nbtool.main(["--fix", str(path)]) == 0
    once = path.read_text()
    assert nbtool.main(["--check", str(path)]) == 0
    nbtool.main(["--fix", str(path)])
    assert path.read_text() == once
    fixed = json.loads(once)
    hidden = [i for i, c in enumerate(fixed["cells"]) if c["metadata"].get("jupyter", {}).get("source_hidden")]
    assert hidden and hidden == [i for i, c in enumerate(fixed["cells"]) if c["cell_type"] == "code"
                      and {"hide-input", "remove-input", "remove-cell"} & set(c["metadata"].get("tags", []))]
    for before, after in zip(original["cells"], fixed["cells"]):   # ids, tags, sources, other metadata kept
        strip = lambda c: {**c, "metadata": {k: v for k, v in c["metadata"].items() if k != "jupyter"}}
        assert strip(before) == strip(after)
