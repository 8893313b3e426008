"""The gain sliders of the built book, without a kernel: the precomputed panels.

For every chapter page (``CHAPTERS=p2`` keeps some), in headless Chromium at
1280 x 900, as a reader without network sees it:

* the cell tagged "slider-panel" shows one precomputed panel (and no widget
  view), whose one-line note says that the frames are precomputed;
* it has one ``<input type="range">`` per live slider of the executed
  notebook (its widget state is the reference: description, default, range),
  each with at least 9 positions from the live minimum to the live maximum,
  the default among them, and a readout;
* on load, every control is at its default and the picture is the default
  frame, drawn at 2x (image pixels per CSS pixel) or more, with exactly the
  pixels of the live panel's PNG saved in the executed notebook;
* once the panel is near the viewport, its script has fetched and decoded
  every frame, so a move only swaps a source;
* for every slider, one arrow keypress (ArrowRight, or ArrowLeft at the top of
  its range) changes the displayed picture to the right frame, which was
  already decoded when the key was pressed (every frame was, and the new
  source is complete as it is set: no load), and the opposite key brings back
  the default picture; the time from the keydown to the new picture is
  reported, not asserted;
* moving a second slider sends the first back to its default, visibly (its
  control and the status line), when no frame holds both;
* no console error, and nothing is requested from outside the site;
* the page, its images and its frames weigh at most 4 MB (the theme's shared
  assets, loaded once for the whole book, are printed apart).
"""

from __future__ import annotations

import base64
import json
import math
import pathlib
import statistics
from urllib.parse import unquote, urlsplit

import pytest

from booksite import ROOT, chapter_notebooks, site_dir

CHAPTERS = chapter_notebooks()
MIN_POSITIONS = 9
PANEL = ".cell.tag_slider-panel .armlib-frames"
PAGE_LIMIT_BYTES = 4_000_000
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def live_panel(notebook: pathlib.Path) -> tuple[list[dict], bytes]:
    """The sliders of the executed chapter's panel and its image's PNG, from the saved widget state.

    The build keeps the executed notebook in ``_build/.../jupyter_execute``;
    the panel's output names its VBox: sliders in its first child, the image last.
    """
    executed = site_dir().parent / "jupyter_execute" / notebook.relative_to(ROOT)
    assert executed.exists(), f"no executed notebook at {executed}"
    nb = json.loads(executed.read_text())
    state = nb["metadata"]["widgets"][WIDGET_STATE]["state"]
    cells = [c for c in nb["cells"] if "slider-panel" in c.get("metadata", {}).get("tags", [])]
    assert len(cells) == 1, f"{notebook.name}: {len(cells)} cells tagged slider-panel"
    views = [o["data"][WIDGET_VIEW] for o in cells[0]["outputs"] if WIDGET_VIEW in o.get("data", {})]
    assert views, f"{notebook.name}: the slider-panel cell has no widget view"

    def model(ref):
        return state[ref.removeprefix("IPY_MODEL_")]

    box = model(views[0]["model_id"])
    row = model(box["state"]["children"][0])
    image = model(box["state"]["children"][-1])
    assert image["model_name"] == "ImageModel", \
        f"{notebook.name}: the panel's last child is {image['model_name']}"
    png = base64.b64decode(next(b["data"] for b in image["buffers"] if b["path"] == ["value"]))
    out = []
    for ref in row["state"]["children"]:
        m = model(ref)
        s = m["state"]
        log = m["model_name"] == "FloatLogSliderModel"
        base = s.get("base", 10.0) if log else None
        out.append(dict(label=s["description"], value=s["value"],
                        min=base ** s["min"] if log else s["min"],
                        max=base ** s["max"] if log else s["max"]))
    return out, png


def _pixels(data: bytes):
    import io

    import numpy as np
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"))


PANEL_JS = """() => {
  const cell = document.querySelector('.cell.tag_slider-panel');
  const panels = cell ? cell.querySelectorAll('.armlib-frames') : [];
  if (panels.length !== 1) return {panels: panels.length};
  const p = panels[0];
  const data = JSON.parse(p.querySelector('script.armlib-frames-data').textContent);
  const img = p.querySelector('img.armlib-frames-image');
  const inputs = [...p.querySelectorAll('input')];
  return {
    panels: 1, ready: p.dataset.armlibReady === '1', frames: p.dataset.armlibFrames,
    widgetScripts: cell.querySelectorAll('script[type="application/vnd.jupyter.widget-view+json"]').length,
    note: p.querySelector('.armlib-frames-note').textContent.trim(),
    inputs: inputs.map(i => ({type: i.type, min: +i.min, max: +i.max, step: i.step, value: +i.value,
                              disabled: i.disabled,
                              readout: i.parentElement.querySelector('output').textContent,
                              label: i.parentElement.querySelector('span').textContent})),
    data, src: img.src, complete: img.complete, naturalWidth: img.naturalWidth,
    cssWidth: img.getBoundingClientRect().width, widthAttr: +img.getAttribute('width'),
    status: p.querySelector('.armlib-frames-status').textContent,
  };
}"""

# register, before a keypress, what happens to the picture: the time from the keydown on
# control j to the image showing a new, loaded source (measured in the page), how many frames
# were decoded at the keydown, and whether the new source was complete when set ('at once')
# or needed a load
ARM_JS = """(j) => {
  const p = document.querySelector('.cell.tag_slider-panel .armlib-frames');
  const img = p.querySelector('img.armlib-frames-image');
  const input = p.querySelectorAll('input')[j];
  const before = img.src;
  window.__armlibMove = null;
  let t0 = null, swapped = null, decoded = null;
  input.addEventListener('keydown', () => { t0 = performance.now(); decoded = p.dataset.armlibFrames; },
                         {once: true, capture: true});
  const done = (shown) => { window.__armlibMove = {ms: performance.now() - t0, swapMs: swapped - t0, decoded,
                                                   shown, src: img.src, before, value: +input.value}; };
  const obs = new MutationObserver(() => {
    if (t0 === null || img.src === before) return;
    obs.disconnect();
    swapped = performance.now();
    if (img.complete && img.naturalWidth > 0) done('at once');
    else img.addEventListener('load', () => done('after a load'), {once: true});
  });
  obs.observe(img, {attributes: true, attributeFilter: ['src']});
  window.__armlibObserver = obs;
  input.focus();
  return document.activeElement === input;
}"""

STATE_JS = """() => {
  const p = document.querySelector('.cell.tag_slider-panel .armlib-frames');
  return {values: [...p.querySelectorAll('input')].map(i => +i.value),
          readouts: [...p.querySelectorAll('output')].map(o => o.textContent),
          src: p.querySelector('img.armlib-frames-image').src,
          status: p.querySelector('.armlib-frames-status').textContent};
}"""


def _frame_src(data: dict, combo) -> str:
    key = ",".join(map(str, combo))
    frame = data["frames"].get(key)
    assert frame and "image" in frame, f"no frame for {key}: {frame}"
    rel = data["images"][frame["image"]]
    return rel


def _abs(page_url: str, rel: str) -> str:
    from urllib.parse import urljoin
    return urljoin(page_url, rel)


def np_equal(a, b) -> bool:
    return a.shape == b.shape and bool((a == b).all())


def _close(text: str, x: float) -> bool:
    return math.isclose(float(text), x, rel_tol=5e-3, abs_tol=1e-12)


def _disk(root: pathlib.Path, url: str) -> pathlib.Path:
    return root / unquote(urlsplit(url).path).lstrip("/")


@pytest.mark.skipif(not CHAPTERS, reason="no chapter notebooks in _toc.yml")
@pytest.mark.parametrize("notebook", CHAPTERS, ids=lambda p: p.stem)
def test_static_panel(opened, site, notebook, report):
    live, live_png = live_panel(notebook)
    docname = notebook.relative_to(ROOT).with_suffix("").as_posix()
    page, log = opened(docname)       # shared with the other page tests; loaded, MathJax done
    console, requests = log["console"], log["requests"]
    url = f"{site}/{docname}.html"
    info = page.evaluate(PANEL_JS)
    assert info["panels"] == 1, f"{docname}: {info['panels']} precomputed panels in the slider-panel cell"
    assert info["widgetScripts"] == 0, f"{docname}: the widget view is rendered too"
    page.locator(PANEL).scroll_into_view_if_needed()
    # a reader's keypress meets an idle page: MathJax has typeset (opened waited), and the
    # panel, once near the viewport, has fetched and decoded every frame (the script says when)
    try:
        page.wait_for_function(f"() => document.querySelector('{PANEL}').dataset.armlibFrames",
                               timeout=30000)
    except Exception:  # noqa: BLE001 -- reported below, with the rest
        pass
    page.evaluate("() => new Promise(r => requestIdleCallback(r, {timeout: 2000}))")
    info = page.evaluate(PANEL_JS)
    data, inputs = info["data"], info["inputs"]
    problems = []
    n_images = len(data["images"])
    if info["frames"] != f"{n_images} of {n_images} decoded":
        problems.append(f"the frames were not all preloaded within 30 s: {info.get('frames')} "
                        f"(of {n_images})")
    if not info["ready"]:
        problems.append("armlib_frames.js did not set up the panel")
    note = info["note"]
    if "precomputed" not in note.lower() or "\n" in note or len(note) > 300:
        problems.append(f"the note is not one line saying the frames are precomputed: {note!r}")

    # one range control per live slider, over the live range, default included
    if len(inputs) != len(live):
        problems.append(f"{len(inputs)} range controls for {len(live)} live sliders")
    for inp, s, sl in zip(inputs, live, data["sliders"]):
        texts, n = sl["texts"], inp["max"] - inp["min"] + 1
        name = s["label"]
        if inp["type"] != "range" or inp["disabled"] or inp["step"] != "1":
            problems.append(f"{name}: control {inp}")
        if inp["label"] != name:
            problems.append(f"{name}: labelled {inp['label']!r}")
        if n < MIN_POSITIONS or len(texts) != n:
            problems.append(f"{name}: {n} positions ({len(texts)} readouts), want >= {MIN_POSITIONS}")
        if not (_close(texts[0], s["min"]) and _close(texts[-1], s["max"])):
            problems.append(f"{name}: positions {texts[0]} .. {texts[-1]}, "
                            f"live range {s['min']} .. {s['max']}")
        if inp["value"] != sl["default"] or not _close(inp["readout"], s["value"]):
            problems.append(f"{name}: starts at position {inp['value']} ({inp['readout']}), "
                            f"live default {s['value']}")
    # the default picture, at 2x or more
    defaults = [sl["default"] for sl in data["sliders"]]
    default_src = _abs(url, _frame_src(data, defaults))
    if info["src"] != default_src:
        problems.append(f"the picture on load is {info['src']}, not the default frame {default_src}")
    if not info["complete"] or info["naturalWidth"] < 2 * info["widthAttr"]:
        problems.append(f"default picture {info['naturalWidth']} px wide for {info['widthAttr']} CSS px")
    # ... and it has the pixels of the live panel's PNG at the end of the build's run
    default_file = _disk(site_dir(), default_src)
    if not np_equal(_pixels(default_file.read_bytes()), _pixels(live_png)):
        problems.append("the default frame is not the live panel's PNG (the executed notebook's image)")
    # every position a reader can reach shows a figure: the live range holds no failing gains
    failed = {k: f["error"] for k, f in data["frames"].items() if "error" in f}
    if failed:
        problems.append(f"{len(failed)} of {len(data['frames'])} frames failed, e.g. "
                        + "; ".join(f"positions ({k}): {e}" for k, e in list(failed.items())[:3]))
    assert not problems, f"{docname}:\n  " + "\n  ".join(problems)

    # every slider: one keypress shows the next frame, decoded before the key was pressed; the
    # opposite key restores the default. The time, in-page from the keydown, is reported.
    timings = []
    for j, sl in enumerate(data["sliders"]):
        up = sl["default"] < len(sl["texts"]) - 1
        key, back = ("ArrowRight", "ArrowLeft") if up else ("ArrowLeft", "ArrowRight")
        want = sl["default"] + (1 if up else -1)
        combo = defaults[:j] + [want] + defaults[j + 1:]
        assert page.evaluate(ARM_JS, j), f"{docname}: control {j} cannot take the focus"
        page.keyboard.press(key)
        try:
            page.wait_for_function("() => window.__armlibMove", timeout=2000)
        except Exception as exc:
            st = page.evaluate(STATE_JS)
            raise AssertionError(f"{docname}: {key} on {sl['label']} did not change the picture "
                                 f"(state {st})") from exc
        move = page.evaluate("() => window.__armlibMove")
        assert move["value"] == want, f"{docname}: {key} moved {sl['label']} to {move['value']}, not {want}"
        assert move["src"] == _abs(url, _frame_src(data, combo)), f"{docname}: wrong frame for {combo}"
        assert move["decoded"] == f"{n_images} of {n_images} decoded" and move["shown"] == "at once", \
            f"{docname}: {key} on {sl['label']}: the next picture was not decoded at the keypress " \
            f"(frames {move['decoded']!r}, picture {move['shown']})"
        page.keyboard.press(back)
        st = page.evaluate(STATE_JS)
        assert st["values"] == defaults and st["src"] == default_src, \
            f"{docname}: {back} did not bring back the default picture ({st})"
        timings.append(move["ms"])

    # a second slider moved: the first goes back to its default, visibly
    if len(data["sliders"]) >= 2:
        first = 0 if defaults[0] < len(data["sliders"][0]["texts"]) - 1 else None
        if first is not None:
            page.locator(f"{PANEL} input").nth(0).focus()
            page.keyboard.press("ArrowRight")
            page.locator(f"{PANEL} input").nth(1).focus()
            key = "ArrowRight" if defaults[1] < len(data["sliders"][1]["texts"]) - 1 else "ArrowLeft"
            page.keyboard.press(key)
            st = page.evaluate(STATE_JS)
            both = ",".join(map(str, [defaults[0] + 1, st["values"][1]] + defaults[2:]))
            if both not in data["frames"]:
                assert st["values"][0] == defaults[0], \
                    f"{docname}: the first slider did not go back ({st})"
                assert data["sliders"][0]["label"] in st["status"] and "went back" in st["status"], \
                    f"{docname}: the status line does not say that " \
                    f"{data['sliders'][0]['label']} went back: {st['status']!r}"

    offsite = sorted({u for u in requests if urlsplit(u).scheme not in ("data", "blob", "about")
                      and urlsplit(u).hostname != "127.0.0.1"})
    assert not offsite, f"{docname}: requests off the site: {offsite}"
    assert not console, f"{docname}: console errors: {console}"
    frame_requests = [u for u in requests if "/armlib-frames/" in u]
    assert frame_requests, f"{docname}: no frame was fetched"

    # weight: the page, its images and every frame, from the files the site serves
    root = site_dir()
    images = page.evaluate("() => [...document.images].map(i => i.src)")
    files = {_disk(root, url)} | {_disk(root, u) for u in images if urlsplit(u).scheme == "http"}
    frame_files = {_disk(root, _abs(url, src)) for src in data["images"]}
    files |= frame_files
    missing = [str(f) for f in files if not f.exists()]
    assert not missing, f"{docname}: files not found: {missing}"
    weight = sum(f.stat().st_size for f in files)
    frames_weight = sum(f.stat().st_size for f in frame_files)
    shared = sum(_disk(root, u).stat().st_size for u in set(requests)
                 if urlsplit(u).hostname == "127.0.0.1" and "/_static/" in u and _disk(root, u).exists())
    report(f"{notebook.stem}: {len(inputs)} sliders, {len(data['frames'])} combinations, "
           f"{len(data['images'])} frames ({frames_weight / 1e6:.2f} MB); page with images and frames "
           f"{weight / 1e6:.2f} MB (limit {PAGE_LIMIT_BYTES / 1e6:.0f} MB), shared theme assets "
           f"{shared / 1e6:.2f} MB; keypress to new picture (decoded before the key): "
           f"median {statistics.median(timings):.1f} ms, max {max(timings):.1f} ms")
    assert weight <= PAGE_LIMIT_BYTES, f"{docname}: page with its frames weighs {weight / 1e6:.2f} MB"


SYNTHETIC_STATE_JS = """() => {
  const p = document.querySelector('.armlib-frames');
  return {ready: p.dataset.armlibReady === '1', values: [...p.querySelectorAll('input')].map(i => +i.value),
          src: p.querySelector('img').src, status: p.querySelector('.armlib-frames-status').textContent,
          data: JSON.parse(p.querySelector('script.armlib-frames-data').textContent)};
}"""


def test_panel_logic_on_a_synthetic_panel(browser, tmp_path):
    """The script's rules on a small panel with a grid and a failing position, outside the book.

    Sliders a and b form a 7 x 7 grid, c does not; c's top value fails. A
    grid move keeps its partner, any other move sends the others back to
    their defaults, and a failing position reports its error and goes back.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armlib.notebook.panel import GainPanel, slider

    fig, ax = plt.subplots(figsize=(2, 1))
    line, = ax.plot([0, 1], [0, 1])
    ax.set_ylim(-10, 10)

    def redraw(a, b, c):
        if c > 2.5:
            raise ValueError("c too large here")
        line.set_ydata([a - b, c])

    panel = GainPanel(fig, redraw, grid=("a", "b"), a=slider(0.0, -4, 4, 0.5), b=slider(1.0, -4, 4, 0.5),
                      c=slider(1.0, 0.0, 3.0, 0.25))
    html = panel.static_html()
    plt.close(fig)
    js = (ROOT / "book" / "_static" / "armlib_frames.js").read_text()
    page_file = tmp_path / "panel.html"
    page_file.write_text(f"<!doctype html><meta charset='utf-8'><body>{html}<script>{js}</script></body>")
    ctx = browser.new_context()
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(page_file.as_uri())
        st = page.evaluate(SYNTHETIC_STATE_JS)
        assert st["ready"], "the script did not set up the panel"
        defaults = [s["default"] for s in st["data"]["sliders"]]
        inputs = page.locator("input")
        # a grid move keeps its partner
        inputs.nth(0).focus()
        page.keyboard.press("ArrowRight")
        inputs.nth(1).focus()
        page.keyboard.press("ArrowLeft")
        st = page.evaluate(SYNTHETIC_STATE_JS)
        a_idx = st["data"]["sliders"][0]
        assert st["values"][:2] != defaults[:2] and "went back" not in st["status"], st
        want = ",".join(map(str, st["values"]))
        assert want in st["data"]["frames"], f"no grid frame {want} shown"
        # c moved: a and b go back to their defaults, and the line says so
        inputs.nth(2).focus()
        page.keyboard.press("ArrowLeft")
        st = page.evaluate(SYNTHETIC_STATE_JS)
        assert st["values"][:2] == defaults[:2] and st["values"][2] == defaults[2] - 1, st
        assert "a, b went back to their defaults" in st["status"], st["status"]
        # c at its top fails: the message, and the controls back at what is shown
        shown_src = st["src"]
        page.keyboard.press("End")
        st = page.evaluate(SYNTHETIC_STATE_JS)
        assert "ValueError: c too large here" in st["status"] and "back at" in st["status"], st["status"]
        assert st["values"][2] == defaults[2] - 1 and st["src"] == shown_src, st
        assert not errors, errors
        assert a_idx["texts"][0] == "-4" and a_idx["texts"][-1] == "4"
    finally:
        ctx.close()
