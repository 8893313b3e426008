"""The gain sliders, live: JupyterLab on 127.0.0.1, every chapter run, one slider moved.

The test starts its own JupyterLab (token, 127.0.0.1, --allow-root as root) on
a copy of notebooks/ in a temporary folder, with autosave off, so the chapters
in the working tree are never written. Every chapter in _toc.yml (or those
LAB_CHAPTERS names: ``make test`` runs one, ``make browser`` all four, which
costs about three minutes of CPU) is opened in one JupyterLab page and all of
them run all cells at once (no cell may raise).
Then, one chapter at a time on an otherwise idle kernel set: find the cell
tagged "slider-panel", focus the handle of its first slider, press ArrowRight,
and require that the panel's PNG (its bytes, hashed in the page) changes
within 2 s.

The chapters run as a student runs them, without precomputed frames; each
live PNG must be drawn at twice its CSS size. One small extra notebook, run in
the same JupyterLab, turns frames on (ARMLIB_FRAMES=1, as the book build does)
before it shows a panel: its output must carry both renderings (the widget
view and the precomputed HTML panel of ``armlib.notebook.frames``), and JupyterLab must
show the live widget only. (Making frames for all four chapters here as well
would only repeat, at about 20 s of CPU, what the book build does.)
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from booksite import ROOT, chapter_notebooks

# LAB_CHAPTERS=p1,p3 runs only those chapters here (`make test` runs one, to stay
# within its time budget on 2 cores; `make browser` runs every chapter)
CHAPTERS = [nb for nb in chapter_notebooks() if nb in chapter_notebooks("LAB_CHAPTERS")]
RUN_ALL_TIMEOUT_S = 240
CHANGE_WITHIN_S = 2.0

LAB_SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false",
                                                                       "checkForUpdates": False},
}


TWO_RENDERINGS = "two_renderings.ipynb"
TWO_RENDERINGS_SOURCE = [
    "import os\nos.environ['ARMLIB_FRAMES'] = '1'   # as the book build's kernels have it",
    "import matplotlib.pyplot as plt\nfrom armlib.notebook.panel import GainPanel, slider\n"
    "fig, ax = plt.subplots(figsize=(3, 2))\nline, = ax.plot([0, 1], [0, 1])\nax.set_ylim(-5, 5)\n"
    "def redraw(a):\n    line.set_ydata([0, a])\nplt.close(fig)",
    "GainPanel(fig, redraw, a=slider(1.0, -4.0, 4.0, 1.0))",
]


def _two_renderings_notebook() -> dict:
    """A notebook whose last cell (tagged slider-panel) shows a panel with frames turned on."""
    cells = [{"cell_type": "code", "execution_count": None, "id": f"c{i}", "outputs": [], "source": src,
              "metadata": {"tags": ["slider-panel"]} if i == len(TWO_RENDERINGS_SOURCE) - 1 else {}}
             for i, src in enumerate(TWO_RENDERINGS_SOURCE)]
    return {"cells": cells, "nbformat": 4, "nbformat_minor": 5,
            "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(chromium, tmp_path_factory):
    """JupyterLab serving a copy of notebooks/; yields (base URL, token)."""
    tmp = tmp_path_factory.mktemp("lab")
    work = tmp / "work"
    shutil.copytree(ROOT / "notebooks", work / "notebooks",
                    ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    (work / TWO_RENDERINGS).write_text(json.dumps(_two_renderings_notebook()))
    settings = tmp / "settings"
    for rel, value in LAB_SETTINGS.items():
        (settings / rel).parent.mkdir(parents=True, exist_ok=True)
        (settings / rel).write_text(json.dumps(value))
    port, token = _free_port(), secrets.token_hex(16)
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}  # the kernel's inline backend
    env.update(PYTHONPATH=str(ROOT), JUPYTER_PATH=str(ROOT / ".venv" / "share" / "jupyter"),
               JUPYTER_CONFIG_DIR=str(tmp / "config"), JUPYTER_RUNTIME_DIR=str(tmp / "runtime"),
               IPYTHONDIR=str(tmp / "ipython"), PYDEVD_DISABLE_FILE_VALIDATION="1")
    env.pop("ARMLIB_FRAMES", None)  # as in `make lab`; the extra notebook turns frames on itself
    cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1", f"--port={port}",
           f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={work}",
           "--LabApp.expose_app_in_browser=True", f"--LabApp.user_settings_dir={settings}",
           f"--LabApp.workspaces_dir={tmp / 'workspaces'}", "--ServerApp.port_retries=0"]
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    log = open(tmp / "lab.log", "wb")
    proc = subprocess.Popen(cmd, env=env, cwd=work, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2) as r:
                if r.status == 200:
                    break
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"JupyterLab did not start:\n{(tmp / 'lab.log').read_text()[-3000:]}")
        time.sleep(0.3)
    yield base, token
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    log.close()


OPEN_AND_RUN_JS = """async (paths) => {
  // open every chapter in this one JupyterLab and start "run all cells" in each
  const app = window.jupyterapp;
  await app.restored;
  const sleep = ms => new Promise(r => setTimeout(r, ms));
  window.__armlib = {};
  for (const path of paths) {
    const nb = await app.commands.execute('docmanager:open', {path, factory: 'Notebook'});
    await nb.context.ready;
    await nb.sessionContext.ready;
    app.shell.activateById(nb.id);
    while (app.shell.currentWidget !== nb) await sleep(50);  // run-all acts on the current notebook
    const state = window.__armlib[path] = {nb, done: false, ok: false, errors: []};
    app.commands.execute('notebook:run-all-cells').then(ok => {
      nb.content.widgets.forEach((c, i) => {
        if (c.model.type !== 'code') return;
        for (const o of c.model.outputs.toJSON())
          if (o.output_type === 'error') state.errors.push(`cell ${i}: ${o.ename}: ${o.evalue}`);
      });
      state.ok = ok === true;
      state.done = true;
    }, err => { state.errors.push(String(err)); state.done = true; });
  }
}"""

RUN_STATE_JS = """() => Object.fromEntries(Object.entries(window.__armlib || {}).map(
    ([p, s]) => [p, {done: s.done, ok: s.ok, errors: s.errors}]))"""

MARK_PANEL_JS = """async (path) => {
  // show this chapter, tag its slider-panel cell for the locators, scroll it into view
  const app = window.jupyterapp;
  const nb = window.__armlib[path].nb;
  app.shell.activateById(nb.id);
  while (app.shell.currentWidget !== nb) await new Promise(r => setTimeout(r, 50));
  document.querySelectorAll('[data-armlib-test]').forEach(e => e.removeAttribute('data-armlib-test'));
  const cells = nb.content.widgets;
  const i = cells.findIndex(c => (c.model.getMetadata('tags') || []).includes('slider-panel'));
  if (i < 0) return -1;
  nb.content.activeCellIndex = i;
  cells[i].node.setAttribute('data-armlib-test', 'slider-panel');
  cells[i].node.scrollIntoView({block: 'center'});
  return i;
}"""

OUTPUTS_JS = """(path) => {
  // the MIME types of the slider-panel cell's outputs, and whether its HTML is the precomputed panel
  const nb = window.__armlib[path].nb;
  const cell = nb.content.widgets.find(c => (c.model.getMetadata('tags') || []).includes('slider-panel'));
  return cell.model.outputs.toJSON().map(o => ({types: Object.keys(o.data || {}),
      frames: String((o.data || {})['text/html'] || '').includes('armlib-frames')}));
}"""

IMAGE_HASH_JS = """async (img) => {
  if (!img.src) return null;
  const buf = await (await fetch(img.src)).arrayBuffer();
  const digest = await crypto.subtle.digest('SHA-256', buf);
  return [...new Uint8Array(digest)].map(b => b.toString(16).padStart(2, '0')).join('');
}"""


def _wait_loaded(page, predicate, timeout_s, what):
    try:
        page.wait_for_function(predicate, timeout=timeout_s * 1000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}") from exc


@pytest.fixture(scope="module")
def ran(browser, lab):
    """Every chapter open in one JupyterLab page with all cells run; stem -> (page, state, seconds, errors)."""
    base, token = lab
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base}/lab/workspaces/armlib-test?reset&token={token}", wait_until="domcontentloaded")
    _wait_loaded(page, "() => window.jupyterapp && jupyterapp.shell", 90, "JupyterLab to load")
    paths = {nb.stem: nb.relative_to(ROOT).as_posix() for nb in CHAPTERS}
    paths["two_renderings"] = TWO_RENDERINGS
    t0 = time.monotonic()
    page.evaluate(OPEN_AND_RUN_JS, list(paths.values()))
    out, pending = {}, dict(paths)
    while pending and time.monotonic() - t0 < RUN_ALL_TIMEOUT_S:
        time.sleep(0.5)
        states = page.evaluate(RUN_STATE_JS)
        for stem, rel in list(pending.items()):
            if states.get(rel, {}).get("done"):
                out[stem] = (page, states[rel], time.monotonic() - t0, errors)
                del pending[stem]
    for stem in pending:
        out[stem] = (page, {"done": False, "ok": False, "errors": []}, time.monotonic() - t0, errors)
    yield out
    ctx.close()


@pytest.mark.skipif(not CHAPTERS, reason="no chapter notebooks in _toc.yml")
@pytest.mark.parametrize("notebook", CHAPTERS, ids=lambda p: p.stem)
def test_slider_redraws_the_panel(ran, notebook, report):
    page, state, run_s, page_errors = ran[notebook.stem]
    rel = notebook.relative_to(ROOT).as_posix()
    try:
        assert state["done"], f"{rel}: run all cells did not finish in {RUN_ALL_TIMEOUT_S} s"
        assert state["ok"] and not state["errors"], f"{rel}: cells failed in JupyterLab: {state['errors']}"

        index = page.evaluate(MARK_PANEL_JS, rel)
        assert index >= 0, f"{rel}: no cell tagged 'slider-panel'"
        cell = page.locator("[data-armlib-test='slider-panel']")
        handle = cell.locator(".widget-slider .noUi-handle").first
        img = cell.locator(".jp-OutputArea-output img").first
        try:
            handle.wait_for(state="visible", timeout=20000)
            img.wait_for(state="attached", timeout=20000)
        except Exception as exc:
            raise AssertionError(f"{rel}: the slider panel (cell {index}) did not render its widgets "
                                 f"(page errors: {page_errors})") from exc
        page.wait_for_function("i => i.complete && i.naturalWidth > 0", arg=img.element_handle(), timeout=10000)
        assert cell.locator(".armlib-frames").count() == 0, f"{rel}: JupyterLab shows a precomputed panel"
        natural, shown = page.evaluate("i => [i.naturalWidth, i.getBoundingClientRect().width]", img.element_handle())
        assert natural >= 2 * shown - 1, f"{rel}: the live PNG is {natural} px wide for {shown:.0f} CSS px"
        before = page.evaluate(IMAGE_HASH_JS, img.element_handle())
        readout = cell.locator(".widget-readout").first
        value_before = readout.inner_text() if readout.count() else None

        handle.focus()
        t_key = time.monotonic()
        page.keyboard.press("ArrowRight")
        after, elapsed = before, 0.0
        while elapsed < CHANGE_WITHIN_S:
            page.wait_for_timeout(50)
            after = page.evaluate(IMAGE_HASH_JS, img.element_handle())
            elapsed = time.monotonic() - t_key
            if after != before:
                break
        value_after = readout.inner_text() if readout.count() else None
        assert value_after != value_before, f"{rel}: ArrowRight did not move the slider ({value_before})"
        assert after != before, (f"{rel}: the panel image did not change within {CHANGE_WITHIN_S} s "
                                 f"of moving the slider {value_before} -> {value_after}")
        report(f"{notebook.stem}: all cells ran in {run_s:.1f} s (chapters in parallel), slider "
               f"{value_before} -> {value_after}, new image after {elapsed * 1e3:.0f} ms")
    finally:
        try:  # free the CPU for the next chapter's slider
            page.evaluate("p => window.__armlib[p].nb.sessionContext.shutdown()", rel)
        except Exception:
            pass


def test_one_output_two_renderings(ran):
    """With frames on, the panel's output carries the widget view and the precomputed
    HTML panel; JupyterLab shows the live widget, not the precomputed panel."""
    page, state, _, page_errors = ran["two_renderings"]
    try:
        assert state["done"] and state["ok"] and not state["errors"], f"{TWO_RENDERINGS}: {state}"
        assert page.evaluate(MARK_PANEL_JS, TWO_RENDERINGS) >= 0
        cell = page.locator("[data-armlib-test='slider-panel']")
        cell.locator(".widget-slider .noUi-handle").first.wait_for(state="visible", timeout=20000)
        outputs = page.evaluate(OUTPUTS_JS, TWO_RENDERINGS)
        assert any("application/vnd.jupyter.widget-view+json" in o["types"] and o["frames"] for o in outputs), \
            f"the panel's output does not carry both renderings: {outputs}"
        assert cell.locator(".armlib-frames").count() == 0, "JupyterLab shows the precomputed panel"
        assert cell.locator(".jp-OutputArea-output img").count() >= 1, "JupyterLab shows no live picture"
    finally:
        try:
            page.evaluate("p => window.__armlib[p].nb.sessionContext.shutdown()", TWO_RENDERINGS)
        except Exception:
            pass
