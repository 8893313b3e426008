"""Every page of the built book, as a reader without network sees it.

For each page in _toc.yml: no console errors, no request to any host but the
test's own server, every math element rendered by the bundled MathJax and no
raw TeX left in the visible text, every image loaded; a chapter's slider
panel is the precomputed one, with its note. Problem 1 also carries its
animation, which must play. With ARMLIB_SCREENSHOTS=1 (``make screenshots``)
a full-page screenshot of each page goes to _build/screenshots/.
"""

from __future__ import annotations

import os
import re
from urllib.parse import urlsplit

import pytest

from booksite import configured_repository, short_url as _short, toc_pages

PAGES = toc_pages()
SCREENSHOTS = os.environ.get("ARMLIB_SCREENSHOTS") == "1"

# visible prose must not contain TeX delimiters or control words once MathJax ran
RAW_TEX = re.compile(r"\$\$|\\\[|\\\]|\\\(|\\\)|\\[A-Za-z]{2,}|\$[^$\s][^$]*\$")

TEXT_NODES_JS = """() => {
  const skip = 'pre, code, script, style, textarea, mjx-container, .highlight, .cell_input, .MathJax';
  const out = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    const el = n.parentElement;
    if (!el || el.closest(skip) || !n.textContent.trim()) continue;
    if (el.checkVisibility && !el.checkVisibility()) continue;
    out.push(n.textContent);
  }
  return out;
}"""

MATH_JS = """() => {
  const math = [...document.querySelectorAll('.math')];
  return {
    n: math.length,
    rendered: document.querySelectorAll('mjx-container').length,
    unrendered: math.filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.trim().slice(0, 80)),
    errors: [...document.querySelectorAll('mjx-merror, [data-mjx-error]')].map(e => (e.getAttribute('data-mjx-error') || e.textContent).slice(0, 80)),
  };
}"""

IMAGES_JS = """async () => {
  const imgs = [...document.images];
  imgs.forEach(i => { i.loading = 'eager'; });
  await Promise.all(imgs.map(i => i.complete ? null :
      new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
  return imgs.map(i => ({src: i.currentSrc || i.src, w: i.naturalWidth, alt: i.alt}));
}"""


CHAPTER_JS = """async () => {
  const launch = [...document.querySelectorAll('.dropdown-launch-buttons a')].map(a => a.href);
  const dl = [...document.querySelectorAll('a[href$=".ipynb"]')].map(a => a.href)
      .filter(h => new URL(h).origin === location.origin);  // the download button, not Colab
  let dlStatus = null;
  if (dl.length) dlStatus = (await fetch(dl[0])).status;
  const panel = document.querySelector('.cell.tag_slider-panel');
  const note = panel && panel.querySelector('.armlib-frames .armlib-frames-note');
  return {launch, dl, dlStatus, panel: !!panel, note: note && note.textContent.trim()};
}"""


@pytest.mark.parametrize("docname", PAGES)
def test_page_is_self_contained_and_rendered(opened, request, docname):
    page, log = opened(docname)   # shared by the page tests (conftest): its log runs from its opening
    images = page.evaluate(IMAGES_JS)
    math = page.evaluate(MATH_JS)
    texts = page.evaluate(TEXT_NODES_JS)
    if SCREENSHOTS:   # a full-page PNG of a 15,000 px page costs seconds of CPU: on request
        shots = request.getfixturevalue("screenshots_dir")   # emptied once, only when asked for
        page.screenshot(path=str(shots / (docname.replace("/", "__") + ".png")), full_page=True)

    problems = []
    problems += [f"console error: {m}" for m in log["console"]]
    problems += [f"failed request: {m}" for m in log["failed"]]
    offsite = sorted({_short(u) for u in log["requests"]
                      if urlsplit(u).scheme not in ("data", "blob", "about")
                      and urlsplit(u).hostname != "127.0.0.1"})
    problems += [f"request off the site: {u}" for u in offsite]
    problems += [f"math not rendered by MathJax: {t!r}" for t in math["unrendered"]]
    problems += [f"MathJax error: {t!r}" for t in math["errors"]]
    raw = sorted({m.group(0) + " in " + repr(t.strip()[:80]) for t in texts for m in RAW_TEX.finditer(t)})
    problems += [f"raw TeX in visible text: {r}" for r in raw]
    problems += [f"image not loaded (naturalWidth 0): {_short(i['src'])}" for i in images if i["w"] == 0]
    if docname.startswith("notebooks/"):  # a chapter: no dead launch buttons, .ipynb download, slider note
        ch = page.evaluate(CHAPTER_JS)
        if configured_repository() is None and ch["launch"]:
            problems.append(f"launch buttons with no repository configured: {ch['launch']}")
        if not ch["dl"] or ch["dlStatus"] != 200:
            problems.append(f"no working .ipynb download ({ch['dl'][:1]}: {ch['dlStatus']})")
        if not ch["panel"]:
            problems.append("no cell tagged slider-panel")
        elif not (ch["note"] and ch["note"].lower().startswith("precomputed frames")):
            problems.append(f"the slider panel is not the precomputed one with its note "
                            f"(note: {(ch['note'] or '')[:80]!r}; tests/browser/test_static_sliders.py "
                            "checks the panel itself)")
    assert not problems, f"{docname}:\n  " + "\n  ".join(problems)


def test_mathjax_is_bundled_and_renders(opened):
    """The notation page is all math: MathJax must come from _static and typeset it."""
    page, log = opened("book/notation")
    mathjax = [u for u in log["requests"] if "mathjax" in u.lower()]
    assert mathjax and all(urlsplit(u).hostname == "127.0.0.1" for u in mathjax), mathjax
    math = page.evaluate(MATH_JS)
    assert math["n"] > 5 and not math["unrendered"], math
    assert page.locator("mjx-container[display='true']").count() >= 3, "display equations not typeset"


def test_problem1_has_its_animation(opened):
    p1 = [d for d in PAGES if d.split("/")[-1].startswith("p1_")]
    assert p1, "no Problem 1 page in _toc.yml"
    page, log = opened(p1[0])
    anim = page.locator("div.animation")
    assert anim.count() >= 1, "Problem 1: no matplotlib (to_jshtml) animation on the page"
    img = anim.first.locator("img[id^='_anim_img']")
    slider = anim.first.locator("input.anim-slider")
    assert img.count() == 1 and slider.count() == 1, "Problem 1: the animation lacks its frame image or slider"
    n_frames = int(slider.get_attribute("max") or 0) + 1
    assert n_frames > 1, f"Problem 1: the animation has {n_frames} frame(s)"
    first = img.get_attribute("src")
    assert page.evaluate("i => i.naturalWidth", img.element_handle()) > 0, "Problem 1: animation frame not drawn"
    anim.first.locator("button[title='Play']").click()
    page.wait_for_function("([i, s]) => i.src !== s", arg=[img.element_handle(), first], timeout=5000)
    anim.first.locator("button[title='Pause']").click()     # the page is shared: stop the timer
    assert not log["console"], f"Problem 1: console errors while playing: {log['console']}"
