"""``make lab``: its server strips outputs before every save, runs as root, takes ARGS.

The hook is tested through jupyter_server's own contents managers loaded with the
project's config file, the path a save from JupyterLab (autosave included) takes.
"""

import asyncio
import copy
import json
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "lab" / "jupyter_server_config.py"
CHAPTER = sorted((ROOT / "notebooks").glob("p4_*.ipynb"))[0]


def project_config():
    from traitlets.config.loader import PyFileConfigLoader
    return PyFileConfigLoader(CONFIG.name, str(CONFIG.parent)).load_config()


def chapter_with_outputs() -> dict:
    """A chapter as JupyterLab would save it after Run All: outputs, counts, timing, widget state."""
    nb = json.loads(CHAPTER.read_text())
    for i, cell in enumerate(c for c in nb["cells"] if c["cell_type"] == "code"):
        cell["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "verdict\n"},
                           {"output_type": "display_data", "metadata": {},
                            "data": {"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"}}]
        cell["execution_count"] = i + 1
        cell["metadata"]["execution"] = {"iopub.status.busy": "2026-01-01T00:00:00Z"}
    state = {"state": {}, "version_major": 2}
    nb["metadata"]["widgets"] = {"application/vnd.jupyter.widget-state+json": state}
    return nb


def assert_clean_copy_of(saved: dict, original: dict):
    code = [c for c in saved["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)
    assert all("execution" not in c["metadata"] for c in saved["cells"])
    assert "widgets" not in saved["metadata"]
    # everything else is kept: sources, cell ids, tags, mystnb figure metadata, notebook metadata
    strip = [{k: v for k, v in c.items() if k not in ("outputs", "execution_count")}
             for c in original["cells"]]
    for c in strip:
        c.get("metadata", {}).pop("execution", None)
    assert [{k: v for k, v in c.items() if k not in ("outputs", "execution_count")}
            for c in saved["cells"]] == strip
    assert saved["metadata"] == {k: v for k, v in original["metadata"].items() if k != "widgets"}


def contents_manager(root):
    """The contents manager the project config gives the server, on ``root``."""
    from jupyter_server.services.contents.largefilemanager import AsyncLargeFileManager
    cfg = project_config()
    cls = cfg.ServerApp.contents_manager_class
    assert issubclass(cls, AsyncLargeFileManager)    # JupyterLab's default, with the hook
    return cls(config=cfg, root_dir=str(root))


def test_saving_from_make_lab_writes_no_outputs(tmp_path):
    """Case 17 of issue 18: JupyterLab autosaved outputs into notebooks/ and make test then failed."""
    cm = contents_manager(tmp_path)
    nb = chapter_with_outputs()
    model = {"type": "notebook", "format": "json", "content": copy.deepcopy(nb)}
    asyncio.run(cm.save(model, "chapter.ipynb"))
    saved = json.loads((tmp_path / "chapter.ipynb").read_text())
    assert_clean_copy_of(saved, nb)
    # and the repository's own check passes on what was written
    dirty = [i for i, c in enumerate(saved["cells"])
             if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
    assert not dirty


def test_other_files_are_saved_as_they_are(tmp_path):
    cm = contents_manager(tmp_path)
    text = '{"cells": [{"outputs": [1]}]}\n'
    asyncio.run(cm.save({"type": "file", "format": "text", "content": text}, "notes.json"))
    assert (tmp_path / "notes.json").read_text() == text


def make_lab_command(**variables) -> str:
    args = [f"{k}={v}" for k, v in variables.items()]
    out = subprocess.run(["make", "--no-print-directory", "-n", "lab", *args], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    (line,) = [ln for ln in out.splitlines() if " lab " in ln and "jupyter" in ln]
    return line


def test_make_lab_uses_the_config_and_passes_args():
    """Case 16: make lab failed as root and could not pass arguments."""
    line = make_lab_command(LAB_UID=1000, ARGS="--no-browser --port=8899")
    assert f"--config={CONFIG}" in line and "--no-browser --port=8899" in line
    assert "--allow-root" not in line.split() and line.split()[-1] == "notebooks/"


def test_make_lab_allows_root_as_root():
    assert "--allow-root" in make_lab_command(LAB_UID=0).split()
