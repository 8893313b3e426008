"""``make lab``: its server strips outputs before every save, runs as root, takes ARGS,
starts quietly; and each chapter's Gain sliders section runs after the set-up cell alone.

The hook is tested through jupyter_server's own contents managers loaded with the
project's config file, the path a save from JupyterLab (autosave included) takes.
The sliders section is run with nbclient in a fresh kernel, as a student in
JupyterLab runs it (the inline backend, no precomputed frames); the times are
reported in the "measured" lines at the end of the module, never asserted.
"""

import asyncio
import copy
import importlib.util
import json
import pathlib
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "lab" / "jupyter_server_config.py"
CHAPTER = sorted((ROOT / "notebooks").glob("p4_*.ipynb"))[0]
CHAPTERS = sorted((ROOT / "notebooks").glob("p[0-9]_*.ipynb"))
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
_spec = importlib.util.spec_from_file_location("nbtool", ROOT / "tools" / "notebooks.py")
nbtool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nbtool)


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
    """A save from JupyterLab (an autosave too) writes the notebook without outputs."""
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
    """make lab starts JupyterLab with the project's config and passes ARGS on."""
    line = make_lab_command(LAB_UID=1000, ARGS="--no-browser --port=8899")
    assert f"--config={CONFIG}" in line and "--no-browser --port=8899" in line
    assert "--allow-root" not in line.split() and line.split()[-1] == "notebooks/"


def test_make_lab_allows_root_as_root():
    assert "--allow-root" in make_lab_command(LAB_UID=0).split()


def test_make_lab_starts_quietly():
    """No news consent toast, no update check: the lab's own settings (lab/settings) say so."""
    cfg = project_config()
    settings = pathlib.Path(cfg.LabApp.app_settings_dir)
    assert settings.parent == CONFIG.parent
    overrides = json.loads((settings / "overrides.json").read_text())
    notification = overrides["@jupyterlab/apputils-extension:notification"]
    assert notification["fetchNews"] == "false" and notification["checkForUpdates"] is False
    assert cfg.LabApp.news_url is None
    assert cfg.LabApp.check_for_updates_class == "jupyterlab.NeverCheckForUpdate"


@pytest.fixture(scope="module")
def measured(request):
    lines = []
    yield lines.append
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if lines and reporter and capture:
        with capture.global_and_fixture_disabled():
            reporter.write_sep("-", "measured")
            for line in lines:
                reporter.write_line(line)


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: p.stem)
def test_sliders_section_runs_after_the_set_up_alone(path, measured, monkeypatch):
    """The first code cell, then the Gain sliders section's code cells, in a fresh kernel:
    the slider-panel cell shows the live panel (its widget view, a widget that exists)."""
    import nbformat
    from nbclient import NotebookClient
    monkeypatch.delenv("MPLBACKEND", raising=False)   # the kernel's inline backend, as in lab
    monkeypatch.delenv("ARMLIB_FRAMES", raising=False)
    nb = nbformat.read(str(path), as_version=4)
    keep = nbtool.sliders_alone(nb)
    nb.cells = [nb.cells[i] for i in keep]
    tags = [c.metadata.get("tags", []) for c in nb.cells]
    assert sum("slider-panel" in t for t in tags) == 1 and "slider-panel" in tags[-1], tags
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    t0 = time.monotonic()
    with client.setup_kernel():
        t1 = time.monotonic()
        for k, cell in enumerate(nb.cells):
            client.execute_cell(cell, k)       # raises CellExecutionError on an error
            if k == 0:
                t2 = time.monotonic()
    t3 = time.monotonic()
    outputs = nb.cells[-1].outputs
    views = [o["data"][WIDGET_VIEW] for o in outputs if WIDGET_VIEW in o.get("data", {})]
    assert len(views) == 1, f"{path.name}: the slider-panel cell shows {[o.get('data', {}).keys() for o in outputs]}"
    assert views[0]["model_id"] in client.widget_state, f"{path.name}: the panel's widget was never created"
    errors = [o for c in nb.cells for o in c.outputs if o["output_type"] == "error"]
    assert not errors, errors
    measured(f"{path.stem}: panel through the sliders section alone in {t3 - t0:.1f} s "
             f"(kernel start {t1 - t0:.1f} s, set-up cell {t2 - t1:.1f} s, section {t3 - t2:.1f} s; "
             f"cells {keep})")
