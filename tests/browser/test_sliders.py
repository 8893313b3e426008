"""The gain sliders, live: JupyterLab as ``make lab`` configures it, each chapter as a student runs it.

The test starts its own JupyterLab (lab/jupyter_server_config.py, token, 127.0.0.1,
autosave off) on a copy of notebooks/, so the working tree is never written. Per
chapter (_toc.yml, or LAB_CHAPTERS): open it, require the cells the book collapses
to start collapsed and the top note's link to reach "Gain sliders", run only the
set-up cell and that section (tools/notebooks.py), and move the first slider with
ArrowRight five times; each new picture must differ. Measured: time to a working
panel, keypress-to-picture latency (median). No first-run dialog or toast may show.
"""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import socket
import statistics
import subprocess
import sys
import time
import urllib.request

import pytest

from booksite import ROOT, chapter_notebooks

# LAB_CHAPTERS=p1,p3 runs only those chapters here (`make test` runs one, to stay
# within its time budget on 2 cores; `make browser` runs every chapter)
CHAPTERS = [nb for nb in chapter_notebooks() if nb in chapter_notebooks("LAB_CHAPTERS")]
PANEL_TIMEOUT_S = 240        # a failure bound, not a target: the times are reported
NEW_PICTURE_TIMEOUT_S = 20
PRESSES = 5
_spec = importlib.util.spec_from_file_location("nbtool", ROOT / "tools" / "notebooks.py")
nbtool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nbtool)

# the test's own user settings: only autosave off (the quiet start is lab/'s own)
LAB_SETTINGS = {"@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False}}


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
    cmd = [sys.executable, "-m", "jupyterlab", f"--config={ROOT / 'lab' / 'jupyter_server_config.py'}",
           "--no-browser", "--ip=127.0.0.1", f"--port={port}",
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


OPEN_JS = """async (path) => {
  // open one notebook, make it current, wait until its kernel is idle; seconds to that
  const app = window.jupyterapp;
  await app.restored;
  const t0 = performance.now();
  const nb = await app.commands.execute('docmanager:open', {path, factory: 'Notebook'});
  await nb.context.ready;
  await nb.sessionContext.ready;
  app.shell.activateById(nb.id);
  while (app.shell.currentWidget !== nb) await new Promise(r => setTimeout(r, 50));
  while (nb.sessionContext.session?.kernel?.status !== 'idle') await new Promise(r => setTimeout(r, 50));
  (window.__armlib = window.__armlib || {})[path] = {nb};
  return (performance.now() - t0) / 1000;
}"""

VIEW_JS = """(path) => {
  // per cell: collapsed in JupyterLab, its type and line count
  const nb = window.__armlib[path].nb;
  return nb.content.widgets.map(c => ({hidden: c.inputHidden, type: c.model.type,
                                       lines: c.model.sharedModel.getSource().split('\\n').length}));
}"""

FOLLOW_NOTE_JS = """async (path) => {
  // click the top note's link; does the Gain sliders heading come into the notebook's view?
  const nb = window.__armlib[path].nb;
  const a = nb.content.widgets[0].node.querySelector('a[href$="#heading=Gain-sliders"]');
  if (!a) return {link: false};
  a.click();
  const head = nb.content.widgets.find(c => c.model.type === 'markdown'
      && c.model.sharedModel.getSource().startsWith('## Gain sliders'));
  const inView = () => {   // the heading itself, whole, inside the notebook's area
    const h = head.node.isConnected && head.node.querySelector('h2');
    if (!h) return false;
    const box = h.getBoundingClientRect(), view = nb.content.node.getBoundingClientRect();
    return box.bottom > box.top && box.top >= view.top - 1 && box.bottom <= view.bottom + 1;
  };
  const t0 = performance.now();
  while (!inView() && performance.now() - t0 < 10000) await new Promise(r => setTimeout(r, 100));
  return {link: true, inView: inView(), scroll: nb.content.outerNode?.scrollTop,
          current: window.jupyterapp.shell.currentWidget === nb,
          widgets: [...window.jupyterapp.shell.widgets('main')].map(w => w.title.label)};
}"""

RUN_CELLS_JS = """async ([path, indices]) => {
  // run these cells, one after another, as a student selecting each and pressing Shift+Enter
  const app = window.jupyterapp;
  const nb = window.__armlib[path].nb;
  const errors = [];
  for (const i of indices) {
    nb.content.activeCellIndex = i;
    nb.content.deselectAll();
    const ok = await app.commands.execute('notebook:run-cell');
    for (const o of nb.content.widgets[i].model.outputs.toJSON())
      if (o.output_type === 'error') errors.push(`cell ${i}: ${o.ename}: ${o.evalue}`);
    if (ok === false && !errors.length) errors.push(`cell ${i}: did not run`);
  }
  return errors;
}"""

MARK_PANEL_JS = """(path) => {
  // tag the slider-panel cell for the locators and scroll it into view
  const nb = window.__armlib[path].nb;
  document.querySelectorAll('[data-armlib-test]').forEach(e => e.removeAttribute('data-armlib-test'));
  const cells = nb.content.widgets;
  const i = cells.findIndex(c => (c.model.getMetadata('tags') || []).includes('slider-panel'));
  if (i < 0) return -1;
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

# before a keypress: from the keydown on the focused handle to the panel's picture
# showing a new source, decoded, at the next frame (measured in the page)
ARM_JS = """(handle) => {
  const cell = document.querySelector("[data-armlib-test='slider-panel']");
  const img = () => cell.querySelector('.jp-OutputArea-output img');
  const before = img().src;
  window.__armlibMove = null;
  let t0 = null;
  handle.addEventListener('keydown', () => { t0 = performance.now(); }, {once: true, capture: true});
  const obs = new MutationObserver(async () => {
    const now = img();
    if (t0 === null || !now || now.src === before) return;
    obs.disconnect();
    const src = now.src;
    try { await now.decode(); } catch (e) { /* reported as not decoded */ }
    await new Promise(r => requestAnimationFrame(() => r()));
    window.__armlibMove = {ms: performance.now() - t0, decoded: now.complete && now.naturalWidth > 0,
                           src, before};
  });
  obs.observe(cell, {subtree: true, childList: true, attributes: true, attributeFilter: ['src']});
  handle.focus();
  return document.activeElement === handle;
}"""

IDLE_JS = """async (path) => {
  const nb = window.__armlib[path].nb;
  while (nb.sessionContext.session?.kernel?.status !== 'idle') await new Promise(r => setTimeout(r, 20));
}"""

NOTICES_JS = """() => ({
  toasts: [...document.querySelectorAll('.Toastify__toast')].map(t => t.textContent.trim()),
  dialogs: [...document.querySelectorAll('.jp-Dialog')].map(d => d.textContent.trim().slice(0, 200)),
})"""


def _wait(page, predicate, arg, timeout_s, what):
    try:
        page.wait_for_function(predicate, arg=arg, timeout=timeout_s * 1000)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}") from exc


@pytest.fixture(scope="module")
def lab_page(browser, lab):
    """One JupyterLab page on the test's server, loaded; yields (page, page errors)."""
    base, token = lab
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base}/lab/workspaces/armlib-test?reset&token={token}", wait_until="domcontentloaded")
    _wait(page, "() => window.jupyterapp && jupyterapp.shell", None, 90, "JupyterLab to load")
    page.evaluate("() => jupyterapp.restored")
    yield page, errors
    ctx.close()


def _close(page, rel):
    try:  # free the CPU and memory for the next chapter
        page.evaluate("async p => { const nb = window.__armlib[p].nb; await nb.sessionContext.shutdown();"
                      " nb.dispose(); }", rel)
    except Exception:  # noqa: BLE001, S110 -- the test's own outcome is what matters
        pass


@pytest.mark.skipif(not CHAPTERS, reason="no chapter notebooks in _toc.yml")
@pytest.mark.parametrize("notebook", CHAPTERS, ids=lambda p: p.stem)
def test_sliders_section_alone(lab_page, notebook, report):
    page, page_errors = lab_page
    rel = notebook.relative_to(ROOT).as_posix()
    cells = json.loads(notebook.read_text())["cells"]
    run = nbtool.sliders_alone({"cells": cells})
    try:
        kernel_s = page.evaluate(OPEN_JS, rel)
        view = page.evaluate(VIEW_JS, rel)
        assert len(view) == len(cells), f"{rel}: JupyterLab shows {len(view)} cells of {len(cells)}"
        wrong = [i for i, (c, v) in enumerate(zip(cells, view)) if v["hidden"] != nbtool.source_hidden_wanted(c)]
        assert not wrong, f"{rel}: cells {wrong} are not collapsed as the book collapses them"
        open_lines = sum(v["lines"] for v in view if v["type"] == "code" and not v["hidden"])
        code_lines = sum(v["lines"] for v in view if v["type"] == "code")
        note = page.evaluate(FOLLOW_NOTE_JS, rel)
        assert note["link"], f"{rel}: the first cell has no link to its #heading=Gain-sliders"
        assert note["inView"], f"{rel}: the top note's link does not bring 'Gain sliders' into view: {note}"

        t_run = time.monotonic()
        errors = page.evaluate(RUN_CELLS_JS, [rel, run])
        assert not errors, f"{rel}: the set-up and the sliders section failed in JupyterLab: {errors}"
        index = page.evaluate(MARK_PANEL_JS, rel)
        assert index == run[-1], f"{rel}: the slider-panel cell is {index}, the section's last is {run[-1]}"
        cell = page.locator("[data-armlib-test='slider-panel']")
        handle = cell.locator(".widget-slider .noUi-handle").first
        img = cell.locator(".jp-OutputArea-output img").first
        try:
            handle.wait_for(state="visible", timeout=PANEL_TIMEOUT_S * 1000)
            img.wait_for(state="attached", timeout=PANEL_TIMEOUT_S * 1000)
        except Exception as exc:
            raise AssertionError(f"{rel}: the slider panel (cell {index}) did not render its widgets "
                                 f"(page errors: {page_errors})") from exc
        _wait(page, "i => i.complete && i.naturalWidth > 0", img.element_handle(), 30, f"{rel}'s picture")
        panel_s = time.monotonic() - t_run
        assert cell.locator(".armlib-frames").count() == 0, f"{rel}: JupyterLab shows a precomputed panel"
        natural, shown = page.evaluate("i => [i.naturalWidth, i.getBoundingClientRect().width]", img.element_handle())
        # the panel draws 144 px per inch and shows the picture at most 101 CSS px per inch
        assert natural >= 1.4 * shown - 1, f"{rel}: the live PNG is {natural} px wide for {shown:.0f} CSS px"

        readout = cell.locator(".widget-readout").first
        values, moves = [readout.inner_text()], []
        first_hash = page.evaluate(IMAGE_HASH_JS, img.element_handle())
        for k in range(PRESSES):
            page.evaluate(IDLE_JS, rel)
            assert page.evaluate(ARM_JS, handle.element_handle()), f"{rel}: the slider handle takes no focus"
            page.keyboard.press("ArrowRight")
            _wait(page, "() => window.__armlibMove", None, NEW_PICTURE_TIMEOUT_S,
                  f"{rel}: a new picture after ArrowRight {k + 1} ({values[-1]})")
            move = page.evaluate("() => window.__armlibMove")
            assert move["decoded"], f"{rel}: the new picture after ArrowRight {k + 1} was not decoded"
            moves.append(move["ms"])
            values.append(readout.inner_text())
            if k == 0:
                assert page.evaluate(IMAGE_HASH_JS, img.element_handle()) != first_hash, \
                    f"{rel}: the picture's bytes did not change with the slider ({values})"
        assert len(set(values)) == len(values), f"{rel}: ArrowRight did not move the slider each time: {values}"
        report(f"{notebook.stem}: kernel idle {kernel_s:.1f} s after opening; working panel "
               f"{panel_s:.1f} s after running cells {run} (set-up and Gain sliders only); "
               f"keypress to new picture: median {statistics.median(moves):.0f} ms "
               f"({', '.join(f'{m:.0f}' for m in moves)}; slider {values[0]} -> {values[-1]}); "
               f"{open_lines} of {code_lines} code lines open")
    finally:
        _close(page, rel)


def test_one_output_two_renderings(lab_page):
    """With frames on, the panel's output carries the widget view and the precomputed
    HTML panel; JupyterLab shows the live widget, not the precomputed panel."""
    page, _ = lab_page
    try:
        page.evaluate(OPEN_JS, TWO_RENDERINGS)
        cells = _two_renderings_notebook()["cells"]
        errors = page.evaluate(RUN_CELLS_JS, [TWO_RENDERINGS, list(range(len(cells)))])
        assert not errors, f"{TWO_RENDERINGS}: {errors}"
        assert page.evaluate(MARK_PANEL_JS, TWO_RENDERINGS) >= 0
        cell = page.locator("[data-armlib-test='slider-panel']")
        cell.locator(".widget-slider .noUi-handle").first.wait_for(state="visible", timeout=20000)
        outputs = page.evaluate(OUTPUTS_JS, TWO_RENDERINGS)
        assert any("application/vnd.jupyter.widget-view+json" in o["types"] and o["frames"] for o in outputs), \
            f"the panel's output does not carry both renderings: {outputs}"
        assert cell.locator(".armlib-frames").count() == 0, "JupyterLab shows the precomputed panel"
        assert cell.locator(".jp-OutputArea-output img").count() >= 1, "JupyterLab shows no live picture"
    finally:
        _close(page, TWO_RENDERINGS)


def test_a_quiet_start(lab_page):
    """After every notebook above: no toast (the news consent, an update) and no dialog
    has shown in the page; lab/ turns them off, the test's own settings do not."""
    page, _ = lab_page
    page.wait_for_timeout(3000)   # time for a toast still to come, when this test runs alone
    notices = page.evaluate(NOTICES_JS)
    assert notices == {"toasts": [], "dialogs": []}, f"JupyterLab showed: {notices}"
