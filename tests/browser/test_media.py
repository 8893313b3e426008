"""Every page on a phone, to a screen reader, and text written for one medium only.

On the shared page loads (conftest ``opened``), at 390 x 844: no page wider than the window, every
display equation wider than its box scrolls in it with its cue, tables scroll in their boxes, numbers
in outputs stay whole, a chapter's "Answer in brief" is on the first screen. At 1280: alt text that
is not a path, figures SVG or 2x, axe-core (node_modules, ``npm ci``) without serious or critical
violations, contents that follow the section in view, check lines without internal labels, text for
one medium only there (booksite.MEDIUM_PHRASES), and book-source.zip. Each page's figure density
and accessibility findings are reported ("measured").
"""

from __future__ import annotations

import json
import re

import pytest

from booksite import MEDIUM_PHRASES, ROOT, VIEWPORT, chapter_notebooks, phrases_out_of_place, toc_pages

PAGES = toc_pages()
PHONE = {"width": 390, "height": 844}
AXE = ROOT / "node_modules" / "axe-core" / "axe.min.js"
PATH_ALT = re.compile(r"(^|/)_images/|\.(png|svg|jpe?g|webp|gif)$", re.I)
PHONE_JS = """async () => {
  if (window.armlibScreen) { window.armlibScreen.markScrolling(); }
  const doc = document.documentElement, vw = doc.clientWidth;
  const shown = e => e.checkVisibility ? e.checkVisibility() : !!e.offsetParent;
  const scroller = el => {
    for (let e = el; e && e !== document.body; e = e.parentElement) {
      const ox = getComputedStyle(e).overflowX;
      if ((ox === 'auto' || ox === 'scroll') && e.clientWidth <= vw) return e;
    }
    return null;
  };
  const eqs = [...document.querySelectorAll('mjx-container[display="true"]')].filter(shown);
  const over = [], bare = [];
  for (const eq of eqs) {
    const math = eq.querySelector('mjx-math') || eq;
    const box = eq.closest('div.math') || eq.parentElement;
    const w = math.getBoundingClientRect().width;
    const r = math.getBoundingClientRect();
    if (w <= box.clientWidth + 1 && r.right <= vw + 1) continue;
    over.push(w);
    const s = scroller(eq);
    if (!s || !s.classList.contains('armlib-scrolls'))
      bare.push((eq.closest('[id]') || {}).id + ': ' + (eq.textContent || '').slice(0, 50));
  }
  const tables = [...document.querySelectorAll('article table')].filter(shown).filter(t => {
    const r = t.getBoundingClientRect();
    return r.right > vw + 1 && !scroller(t);
  }).map(t => t.textContent.trim().slice(0, 60));
  const broken = [...document.querySelectorAll('.armlib-nobr')].filter(shown)
      .filter(s => s.getClientRects().length > 1).map(s => s.textContent);
  const h = [...document.querySelectorAll('article h2')].find(e => /^answer in brief/i.test(e.textContent.trim()));
  return {vw, width: doc.scrollWidth, eqs: eqs.length, over: over.length, bare, tables, broken,
          answerTop: h ? h.getBoundingClientRect().top + window.scrollY : null};
}"""

FIGURES_JS = """() => [...document.querySelectorAll('article img')]
  .filter(i => i.checkVisibility() && i.getBoundingClientRect().width > 50)
  .map(i => ({src: i.currentSrc || i.src, alt: i.getAttribute('alt'), natural: i.naturalWidth,
              shown: i.getBoundingClientRect().width,
              kind: i.closest('.armlib-frames') ? 'panel' : i.closest('div.animation') ? 'animation' : 'figure'}))"""

HIDDEN_TEXT_JS = """(phrases) => {
  const found = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    const el = n.parentElement;
    if (!el || !el.checkVisibility() || el.closest('script, style')) continue;
    for (const p of phrases) if (n.textContent.includes(p)) found.push(p);
  }
  return found;
}"""


@pytest.fixture(scope="module")
def measured(opened, report):
    """docname -> what PHONE_JS finds at 390 px and FIGURES_JS at 1280 px, and the axe violations."""
    if not AXE.is_file():
        pytest.fail(f"no {AXE}: run `npm ci` (make node_modules/.installed; needs nodejs and npm)")
    out = {}
    for doc in PAGES:
        page, _ = opened(doc)
        page.bring_to_front()   # a background tab's timers and frames are throttled
        page.set_viewport_size(PHONE)
        page.evaluate("() => window.scrollTo(0, 0)")
        try:
            phone = page.evaluate(PHONE_JS)
        finally:
            page.set_viewport_size(VIEWPORT)
        page.evaluate("() => window.armlibScreen && window.armlibScreen.markScrolling()")
        figures = page.evaluate(FIGURES_JS)
        if not page.evaluate("() => !!window.axe"):
            page.add_script_tag(path=str(AXE))
        axe = page.evaluate("async () => (await axe.run(document, {resultTypes: ['violations']})).violations"
                            ".map(v => ({id: v.id, impact: v.impact, n: v.nodes.length,"
                            " where: v.nodes.slice(0, 3).map(n => n.target.join(' '))}))")
        out[doc] = {"phone": phone, "figures": figures, "axe": axe}
        dens = ", ".join(f"{f['kind']} {density(f)}" for f in figures) or "none"
        by = {}
        for v in axe:
            by[v["impact"]] = by.get(v["impact"], 0) + v["n"]
        report(f"{doc}: at 390 px {phone['width']} px wide, {phone['over']} of {phone['eqs']} display equations "
               f"wider than their box ({len(phone['bare'])} without a scrolling box and cue); figures: {dens}; "
               f"axe: {sum(by.values())} findings " + json.dumps(by) + " " + " ".join(sorted({v['id'] for v in axe})))
    return out


def density(figure: dict) -> str:
    """'SVG', or the image's pixels per CSS pixel as shown (2.0x)."""
    return "SVG" if figure["src"].endswith(".svg") else f"{figure['natural'] / figure['shown']:.1f}x"


@pytest.mark.parametrize("doc", PAGES)
def test_phone_reads_the_page(measured, doc):
    m = measured[doc]["phone"]
    problems = []
    if m["width"] > m["vw"]:
        problems.append(f"the page is {m['width']} px wide in a {m['vw']} px window (it scrolls sideways)")
    problems += [f"display equation cut off, not in a scrolling box with its cue: {b}" for b in m["bare"]]
    problems += [f"table wider than the window, not in a scrolling box: {t!r}" for t in m["tables"]]
    problems += [f"number broken across lines: {b!r}" for b in m["broken"]]
    if doc.startswith("notebooks/") and (m["answerTop"] is None or m["answerTop"] > PHONE["height"]):
        problems.append(f"'Answer in brief' not on the first screen: at {m['answerTop']} px")
    assert not problems, f"{doc} at {PHONE['width']} px:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("doc", PAGES)
def test_figures_have_alt_text_and_pixels(measured, doc):
    problems = []
    for f in measured[doc]["figures"]:
        if not (f["alt"] or "").strip() or PATH_ALT.search(f["alt"]):
            problems.append(f"alt text {f['alt']!r} says nothing about {f['src'][-60:]}")
        if f["kind"] != "animation" and not f["src"].endswith(".svg") and f["natural"] < 2 * f["shown"] - 1:
            problems.append(f"{f['kind']} {f['src'][-60:]} at {f['natural'] / f['shown']:.2f}x (2x or SVG wanted)")
    assert not problems, f"{doc}:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("doc", PAGES)
def test_no_serious_accessibility_violation(measured, doc):
    bad = [v for v in measured[doc]["axe"] if v["impact"] in ("serious", "critical")]
    assert not bad, f"{doc}: axe-core:\n  " + "\n  ".join(
        f"{v['impact']} {v['id']} ({v['n']} nodes, e.g. {v['where']})" for v in bad)


def notebook_view(markdown: str) -> str:
    """A Markdown cell's text as JupyterLab shows it: HTML comments hidden."""
    return re.sub(r"<!--.*?-->", "", markdown, flags=re.S)


def test_site_and_notebooks_show_only_their_own_phrases(opened):
    site = []
    for doc in PAGES:
        site += opened(doc)[0].evaluate(HIDDEN_TEXT_JS, list(MEDIUM_PHRASES))
    notebook = []
    for nb in chapter_notebooks():
        for cell in json.loads(nb.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] == "markdown":
                text = notebook_view("".join(cell["source"]))
                notebook += [p for p in MEDIUM_PHRASES if p in text]
    problems = phrases_out_of_place({"html": site, "notebook": notebook})
    assert not problems, "text for one medium in another:\n  " + "\n  ".join(problems)


def test_phrase_check_can_fail():
    assert phrases_out_of_place({"html": ["On this page", "Press play", "Precomputed frames"], "notebook": ["Press play"],
                                 "print": ["On paper"]}) == []
    assert phrases_out_of_place({"html": ["On paper"], "print": []})
    assert phrases_out_of_place({"notebook": ["On this page"]})
    assert notebook_view("a <!-- only html: On this page --> b") == "a  b"


def test_a_download_can_run(opened):
    """book-source.zip holds what a chapter needs; each chapter links it and its notebook says how."""
    import zipfile

    from booksite import site_dir

    root = site_dir()
    with zipfile.ZipFile(root / "book-source.zip") as zf:
        names = set(zf.namelist())
    need = {"book-source/README.md", "book-source/requirements.txt", "book-source/pyproject.toml",
            "book-source/armlib/__init__.py"}
    problems = [f"book-source.zip lacks {n}" for n in sorted(need - names)]
    for nb in chapter_notebooks():
        doc = nb.relative_to(ROOT).with_suffix("").as_posix()
        if f"book-source/{doc}.ipynb" not in names:
            problems.append(f"book-source.zip lacks {doc}.ipynb")
        page, _ = opened(doc)
        hrefs = page.evaluate("() => [...document.querySelectorAll('.dropdown-download-buttons a')]"
                              ".map(a => a.getAttribute('href'))")
        if not any(h and h.endswith("book-source.zip") for h in hrefs):
            problems.append(f"{doc}: the download menu does not offer book-source.zip ({hrefs})")
        first = json.loads((root / "_sources" / f"{doc}.ipynb").read_text(encoding="utf-8"))["cells"][0]
        if "book-source.zip" not in "".join(first["source"]):
            problems.append(f"{doc}: the downloaded notebook's first cell does not say how to get armlib")
    assert not problems, "\n  ".join(problems)


CONTENTS_JS = """async () => {
  const links = [...document.querySelectorAll('#pst-page-toc-nav a.nav-link[href^="#"]')];
  const frame = () => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  const wrong = [];
  let tried = 0;
  for (const a of links) {
    const el = document.getElementById(decodeURIComponent(a.hash.slice(1)));
    const sec = el && (el.matches('section') ? el : el.closest('section'));
    const h = sec && sec.querySelector(':scope > :is(h2, h3, h4)');
    if (!h) { wrong.push(a.hash + ': no heading'); continue; }
    const want = h.getBoundingClientRect().top + window.scrollY - (window.innerHeight * 0.3 - 30);   // just above the marking line
    window.scrollTo(0, want);
    await frame(); await frame();
    if (Math.abs(window.scrollY - want) > 2) continue;   // the page ends before: the last section is marked
    tried += 1;
    const act = [...document.querySelectorAll('#pst-page-toc-nav a.active')].map(x => x.hash);
    if (act.length !== 1 || act[0] !== a.hash) wrong.push(`${a.hash} in view, marked: ${act.join(', ') || 'none'}`);
  }
  window.scrollTo(0, 0);
  return {n: links.length, tried, wrong};
}"""


@pytest.mark.parametrize("doc", [d for d in PAGES if d.startswith("notebooks/")])
def test_contents_follow_the_section_in_view(opened, doc):
    page = opened(doc)[0]
    page.bring_to_front()   # a background tab gets few animation frames: each scroll would wait for them
    r = page.evaluate(CONTENTS_JS)
    assert r["tried"] >= 3 and not r["wrong"], f"{doc}: right-hand contents ({r['tried']} of {r['n']} tried):\n  " \
        + "\n  ".join(r["wrong"])


@pytest.mark.parametrize("doc", [d for d in PAGES if d.startswith("notebooks/")])
def test_check_lines_name_no_internal_label(opened, doc):
    """A printed line says "eq. (14)" (a link), not the label eq:p4-drift that the notebook prints."""
    found = opened(doc)[0].evaluate(r"""() => [...document.querySelectorAll('div.cell_output pre')]
        .map(p => p.textContent).filter(t => /\b(eq|thm|fig|lem|prf):[A-Za-z0-9-]+/.test(t))
        .map(t => t.trim().slice(0, 90))""")
    assert not found, f"{doc}: printed lines with internal labels:\n  " + "\n  ".join(found)
