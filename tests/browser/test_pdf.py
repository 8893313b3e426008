"""The whole book as one PDF (``make pdf``: _build/pdf/book.pdf), read back with poppler.

Checked with poppler-utils (pdftotext, pdftohtml, pdffonts, pdftoppm,
pdfimages, pdfinfo), which .ci/run installs:

* the PDF's build read no page again (no notebook ran a third time);
* every chapter starts on a page of its own (the named destination
  ``document-<docname>`` that singlehtml gives each page of the book) whose
  text holds the chapter's title, and each chapter has its "Answer in brief"
  heading (a line of its own) in its pages;
* no raw TeX (``\\begin{``, ``$$``) in the prose, i.e. in any text not set in
  a monospace font (code may spell TeX on purpose): MathJax typeset it all;
* every page carries its number ("7 / 110");
* every font is embedded;
* the first page and the first page of each chapter render, and none is blank;
* every chapter prints figures; the animation prints as a strip of 4 to 6
  frames with its note; each chapter's "Gain sliders" section prints its panel's
  default frame (the image of that size on the section's pages);
* text written for the site or for JupyterLab does not print, text for paper does
  (booksite.MEDIUM_PHRASES);
* the PDF has bookmarks: every chapter's title is one;
* collapsed code (cells tagged hide-input) does not print, their printed
  verdict lines do;
* every link inside the PDF goes to a destination the PDF holds, and no link
  points at the server the book was printed from;
* the numbers glued into the HTML front page are those in the PDF (the PDF
  comes from the same build), and the built site holds the same PDF, linked
  from the front page.

The page count is printed (``-s``; make pdf's report line gives it too).
"""

from __future__ import annotations

import html
import html.parser
import json
import os
import re
import shutil
import subprocess
from urllib.parse import urljoin

import pytest

from booksite import CHROMIUM, MEDIUM_PHRASES, chapter_notebooks, phrases_out_of_place, site_dir, toc_pages

TOOLS = ("pdftotext", "pdffonts", "pdftoppm", "pdfimages", "pdfinfo", "pdftohtml")
# TeX left in the prose: the two markers, and as in test_pages a control
# word (\\sum), a \\( \\) \\[ \\] delimiter or an inline $...$
RAW_TEX = re.compile(r"\\begin\{|\$\$|\\[A-Za-z]{2,}|\\[()\[\]]|\$[^$\s][^$]*\$")
MIN_INK = 0.01           # a rendered page with less than 1 % of dark pixels counts as blank
STRIP_NOTE = re.compile(r"The animation on paper: (\d+) of its (\d+) frames")


def _run(*cmd: str) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def pdf():
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        pytest.skip(f"PDF tests skipped: no {', '.join(missing)} (apt-get install poppler-utils, as .ci/run does)")
    path = site_dir().parent / "pdf" / "book.pdf"
    if not path.is_file():
        if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
            pytest.skip(f"PDF tests skipped: no chromium at {CHROMIUM} to print the book with")
        pytest.fail(f"no PDF at {path}: run `make pdf`")
    return path


@pytest.fixture(scope="module")
def pages(pdf, report) -> list[str]:
    """The text of each page (pdftotext, pages split at form feeds)."""
    text = _run("pdftotext", "-enc", "UTF-8", str(pdf), "-").split("\f")
    if text and not text[-1].strip():
        text = text[:-1]
    n = int(re.search(r"^Pages:\s+(\d+)", _run("pdfinfo", str(pdf)), re.M).group(1))
    assert len(text) == n, f"pdftotext gave {len(text)} pages, pdfinfo {n}"
    report(f"{pdf}: {n} pages, {pdf.stat().st_size / 1e6:.1f} MB")
    return text


@pytest.fixture(scope="module")
def dests(pdf) -> dict[str, int]:
    """Named destination -> page number (pdfinfo -dests)."""
    out = {}
    for line in _run("pdfinfo", "-dests", str(pdf)).splitlines():
        m = re.match(r'\s*(\d+)\s+\[.*\]\s+"(.*)"\s*$', line)
        if m:
            out[m.group(2)] = int(m.group(1))
    return out


def _title(notebook) -> str:
    """The chapter's title: the first '# ' line of its first Markdown cell, as plain text."""
    for cell in json.loads(notebook.read_text())["cells"]:
        if cell["cell_type"] == "markdown":
            for line in "".join(cell["source"]).splitlines():
                if line.startswith("# "):
                    return re.sub(r"[*_`]", "", line[2:].split("$")[0]).strip()
    raise AssertionError(f"{notebook.name}: no '# ' title")


def _flat(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()


@pytest.fixture(scope="module")
def chapters(pages, dests):
    """docname -> (title, first page, last page), for every chapter notebook in _toc.yml."""
    starts = sorted((p, d[len("document-"):]) for d, p in dests.items() if d.startswith("document-"))
    assert starts, "no document-<docname> destinations in the PDF: not the singlehtml build?"
    out = {}
    for nb in chapter_notebooks():
        doc = nb.relative_to(nb.parents[1]).with_suffix("").as_posix()
        first = dests.get(f"document-{doc}")
        assert first, f"{doc}: no destination document-{doc} in the PDF (is it in the book?)"
        later = [p for p, _ in starts if p > first]
        out[doc] = (_title(nb), first, (later[0] - 1) if later else len(pages))
    assert out, "no chapter notebooks in _toc.yml"
    return out


def test_the_pdf_build_read_no_source_again(pdf):
    """The singlehtml build reused the HTML build's environment: nothing was read or executed again.

    Sphinx writes a page's doctree when it reads (and myst-nb executes) the
    page, and reads every page before writing any HTML. A doctree newer than
    the first HTML page written was read again by a later build, the PDF's.
    """
    build = site_dir().parent
    doctrees = list((build / ".doctrees").rglob("*.doctree"))
    html_pages = [build / "html" / f"{doc}.html" for doc in toc_pages()]
    assert doctrees and all(p.is_file() for p in html_pages), f"no HTML build with its doctrees in {build}"
    written = min(p.stat().st_mtime for p in html_pages)
    reread = sorted(str(p.relative_to(build)) for p in doctrees if p.stat().st_mtime > written)
    assert not reread, f"pages read again after the HTML build (executed a third time?): {reread}"


def test_chapters_have_title_and_answer_in_brief(pages, chapters):
    problems = []
    for doc, (title, first, last) in chapters.items():
        if _flat(title) not in _flat(pages[first - 1]):
            problems.append(f"{doc}: title {title!r} not on its first page, {first}: "
                            f"{_flat(pages[first - 1])[:120]!r}")
        lines = [ln.strip() for p in pages[first - 1:last] for ln in p.splitlines()]
        if "Answer in brief" not in lines:
            problems.append(f"{doc}: no 'Answer in brief' heading on pages {first}-{last}")
    assert not problems, "\n  ".join(["chapters in the PDF:"] + problems)


def prose_by_page(pdftohtml_xml: str) -> dict[int, str]:
    """Page -> the text set in any font but a monospace one (code and printed outputs).

    From ``pdftohtml -xml``, which names each text run's font; code may hold
    TeX on purpose (``display(Math(r"\\begin{aligned}..."))``), prose may not.
    """
    mono = {m.group(1) for m in re.finditer(r'<fontspec id="(\d+)"[^>]*family="([^"]*)"', pdftohtml_xml)
            if "mono" in m.group(2).lower()}
    out = {}
    for page in re.finditer(r'<page number="(\d+)".*?</page>', pdftohtml_xml, re.S):
        runs = [html.unescape(re.sub(r"<[^>]+>", "", m.group(2)))
                for m in re.finditer(r'<text [^>]*font="(\d+)"[^>]*>(.*?)</text>', page.group(0), re.S)
                if m.group(1) not in mono]
        out[int(page.group(1))] = "\n".join(runs)
    return out


def test_no_raw_tex(pdf):
    prose = prose_by_page(_run("pdftohtml", "-xml", "-i", "-q", "-stdout", str(pdf)))
    assert len(prose) > 1 and any(prose.values()), "pdftohtml found no text"
    raw = [f"page {i}: {m.group(0)!r} in {_flat(text[max(0, m.start() - 40):m.end() + 40])!r}"
           for i, text in prose.items() for m in RAW_TEX.finditer(text)]
    assert not raw, "raw TeX in the PDF's prose (MathJax did not typeset it):\n  " + "\n  ".join(raw[:20])


def test_raw_tex_check_can_fail():
    xml = ('<pdf2xml><page number="1">'
           '<fontspec id="0" size="12" family="AAAAAA+DejaVuSans" color="#000"/>'
           '<fontspec id="1" size="12" family="CAAAAA+DejaVuSansMono" color="#000"/>'
           '<text top="1" left="1" width="9" height="9" font="1">r&#34;\\begin{aligned}&#34;</text>'
           '<text top="9" left="1" width="9" height="9" font="0">so <b>$$</b>x$$</text>'
           '</page></pdf2xml>')
    assert prose_by_page(xml) == {1: "so $$x$$"}
    found = [m.group(0) for m in RAW_TEX.finditer(r"a \begin{x} $$ \sum b \( c\] $y$ d")]
    assert found == ["\\begin{", "$$", "\\sum", "\\(", "\\]", "$y$"], found
    assert not RAW_TEX.search("τ = g(q) − J⊤F, a 5 % error, costs $5 (dollar) [1] (2)")


def test_every_page_is_numbered(pages):
    n = len(pages)
    unnumbered = [i for i, text in enumerate(pages, 1)
                  if f"{i} / {n}" not in [ln.strip() for ln in text.splitlines()]]
    assert not unnumbered, f"pages without their number 'i / {n}': {unnumbered[:20]}"


def fonts_not_embedded(pdffonts_output: str) -> list[str]:
    """The fonts of a ``pdffonts`` listing whose 'emb' column is not 'yes' (raises if there is none)."""
    lines = pdffonts_output.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("name"))
    emb = lines[head].index(" emb ") + 1
    rows = [ln for ln in lines[head + 2:] if ln.strip()]
    if not rows:
        raise AssertionError("pdffonts lists no font")
    return [ln for ln in rows if ln[emb:emb + 3] != "yes"]


def test_fonts_are_embedded(pdf):
    out = _run("pdffonts", str(pdf))
    bad = fonts_not_embedded(out)
    assert not bad, "fonts not embedded:\n  " + "\n  ".join(bad)


def test_fonts_check_can_fail():
    listing = ("name                                 type              encoding         emb sub uni object ID\n"
               "------------------------------------ ----------------- ---------------- --- --- --- ---------\n"
               "AAAAAA+DejaVuSans                    CID TrueType      Identity-H       yes yes yes      4  0\n"
               "Helvetica                            Type 1            WinAnsi          no  no  no       9  0\n")
    assert [ln.split()[0] for ln in fonts_not_embedded(listing)] == ["Helvetica"]


def ink(pdf, page: int) -> float:
    """The fraction of dark pixels of one page rendered by pdftoppm (gray, 30 dpi)."""
    raw = subprocess.run(["pdftoppm", "-gray", "-r", "30", "-f", str(page), "-l", str(page), str(pdf)],
                         check=True, capture_output=True).stdout
    m = re.match(rb"P5\s+(\d+)\s+(\d+)\s+(\d+)\s", raw)
    assert m, f"pdftoppm gave no PGM image for page {page}"
    w, h = int(m.group(1)), int(m.group(2))
    pixels = raw[m.end():m.end() + w * h]
    assert len(pixels) == w * h, f"page {page}: truncated image"
    return sum(1 for v in pixels if v < 160) / (w * h)


def test_pages_render_and_are_not_blank(pdf, chapters, report):
    sample = {1: "first page"} | {first: doc for doc, (_, first, _) in chapters.items()}
    amounts = {p: ink(pdf, p) for p in sample}
    report("ink: " + ", ".join(f"page {p} ({sample[p]}) {v:.1%}" for p, v in amounts.items()))
    blank = [f"page {p} ({sample[p]}): {v:.2%} dark" for p, v in amounts.items() if v < MIN_INK]
    assert not blank, "blank pages:\n  " + "\n  ".join(blank)


@pytest.fixture(scope="module")
def images(pdf) -> list[dict]:
    """The PDF's images (pdfimages -list): page, width, height, x-ppi."""
    out = []
    for line in _run("pdfimages", "-list", str(pdf)).splitlines()[2:]:
        f = line.split()
        if len(f) > 12 and f[2] == "image":
            out.append({"page": int(f[0]), "width": int(f[3]), "height": int(f[4]), "ppi": int(f[12])})
    return out


def test_chapters_print_figures_and_the_animation_strip(pdf, pages, chapters, images):
    per_page: dict[int, int] = {}
    for im in images:
        per_page[im["page"]] = per_page.get(im["page"], 0) + 1
    problems = [f"{doc}: no image on pages {first}-{last}" for doc, (_, first, last) in chapters.items()
                if not any(per_page.get(p) for p in range(first, last + 1))]
    strips = [(i, int(m.group(1)), int(m.group(2))) for i, text in enumerate(pages, 1)
              for m in STRIP_NOTE.finditer(_flat(text))]
    p1 = [doc for doc in chapters if doc.split("/")[-1].startswith("p1_")]
    if p1:
        _, first, last = chapters[p1[0]]
        if not any(first <= i <= last for i, _, _ in strips):
            problems.append(f"{p1[0]}: its animation prints no strip of frames (pages {first}-{last})")
    for i, n, total in strips:
        if not 4 <= n <= 6 and n != total:
            problems.append(f"page {i}: the animation strip has {n} frames (4 to 6 wanted)")
        if per_page.get(i, 0) < n:
            problems.append(f"page {i}: the strip's note promises {n} frames, the page has "
                            f"{per_page.get(i, 0)} images")
    assert not problems, "\n  ".join(["figures in the PDF:"] + problems)


class _HiddenInputCells(html.parser.HTMLParser):
    """The cells tagged hide-input in an HTML page: their source and their printed lines."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.cells: list[dict] = []
        self._stack: list[tuple[str, str | None]] = []  # (tag, role) of open elements

    def _role(self):
        return next((r for _, r in reversed(self._stack) if r), None)

    def handle_starttag(self, tag, attrs):
        if tag in ("br", "img", "hr", "meta", "link", "input", "wbr"):
            return
        classes = (dict(attrs).get("class") or "").split()
        role = None
        if tag == "div" and "cell" in classes and "tag_hide-input" in classes:
            self.cells.append({"source": "", "printed": []})
            role = "cell"
        elif self.cells and self._role():
            if "cell_input" in classes:
                role = "source"
            elif "cell_output" in classes:
                role = "output"
            elif tag == "pre" and self._role() == "output":
                self.cells[-1]["printed"].append("")
                role = "printed"
        self._stack.append((tag, role))

    def handle_endtag(self, tag):
        while self._stack:
            if self._stack.pop()[0] == tag:
                break

    def handle_data(self, data):
        role = self._role()
        if role == "source":
            self.cells[-1]["source"] += data
        elif role == "printed":
            self.cells[-1]["printed"][-1] += data


def test_collapsed_code_stays_collapsed_and_its_verdict_prints(pdf, pages, report):
    single = site_dir().parent / "singlehtml" / f"{toc_pages()[0]}.html"
    if not single.is_file():
        pytest.fail(f"no {single}: run `make pdf`")
    page = single.read_text(encoding="utf-8")
    parser = _HiddenInputCells()
    parser.feed(page)
    assert parser.cells, "no cell tagged hide-input in the book"
    everywhere = re.sub(r"\s+", "", html.unescape(re.sub(r"<[^>]+>", "", page)))
    text = re.sub(r"\s+", "", "".join(pages))
    problems, verdicts = [], 0
    for cell in parser.cells:
        # the cell's longest source line that occurs nowhere else in the book must not print
        lines = sorted((ln.strip() for ln in cell["source"].splitlines()), key=len, reverse=True)
        unique = [ln for ln in lines if len(ln) >= 20 and everywhere.count(re.sub(r"\s+", "", ln)) == 1]
        if unique and re.sub(r"\s+", "", unique[0]) in text:
            problems.append(f"collapsed code printed: {unique[0][:70]!r}")
        for out in cell["printed"]:
            first = next((ln for ln in out.splitlines() if ln.strip()), "")
            verdicts += bool(first)
            if first and re.sub(r"\s+", "", first) not in text:
                problems.append(f"the verdict line of a collapsed check is missing: {first[:70]!r}")
    report(f"{len(parser.cells)} collapsed cells, {verdicts} printed verdict lines")
    assert not problems, "\n  ".join(["collapsed cells in the PDF:"] + problems)


def _link_dests(pdf) -> tuple[list[str], list[str]]:
    """The link annotations of the PDF: named destinations (internal) and URIs."""
    data = pdf.read_bytes()

    def name(raw: bytes) -> str:
        return re.sub(rb"#([0-9A-Fa-f]{2})", lambda m: bytes([int(m.group(1), 16)]), raw).decode("utf-8", "replace")

    internal = [name(m.group(1)) for m in re.finditer(rb"/Subtype /Link[^>]*?/Dest /([^\s/>\]]+)", data)]
    uris = [m.group(1).decode("latin-1") for m in re.finditer(rb"/URI \(([^)]*)\)", data)]
    return internal, uris


def test_internal_links_work(pdf, dests, report):
    internal, uris = _link_dests(pdf)
    report(f"{len(internal)} links inside the PDF, {len(uris)} to other sites")
    assert len(internal) >= 50, f"only {len(internal)} internal links in the PDF (equations, theorems, figures)"
    missing = sorted({d for d in internal if d not in dests})
    assert not missing, f"links to destinations the PDF lacks: {missing[:20]}"
    local = [u for u in uris if re.match(r"(file:|https?://(127\.0\.0\.1|localhost)[:/])", u)]
    assert not local, f"links to the print server or local files: {local[:10]}"


def test_pdf_matches_the_html_build_and_the_site_holds_it(pdf, pages, dests):
    root = site_dir()
    front = (root / f"{toc_pages()[0]}.html").read_text(encoding="utf-8")
    glued = [html.unescape(v) for v in re.findall(r'<span class="pasted-text">([^<]*)</span>', front)]
    assert glued, "the HTML front page has no glued numbers"
    front_pages = min(p for d, p in dests.items() if d.startswith("document-")) - 1
    # in order, ignoring white space (a table cell may wrap "5e-09" after its hyphen,
    # which only -raw keeps)
    raw = _run("pdftotext", "-raw", "-enc", "UTF-8", "-f", "1", "-l", str(front_pages), str(pdf), "-")
    text = re.sub(r"\s+", "", raw).replace("\u2212", "-")
    stale, at = [], 0
    for v in glued:
        found = text.find(re.sub(r"\s+", "", v).replace("\u2212", "-"), at)
        if found < 0:
            stale.append(v)
        else:
            at = found + 1
    assert not stale, f"front-page numbers of the HTML build missing from the PDF (a stale PDF?): {stale}"

    copy = root / "book.pdf"
    assert copy.is_file() and copy.read_bytes() == pdf.read_bytes(), \
        f"the built site's {copy} is not the PDF {pdf}"
    page_url = f"http://site/{toc_pages()[0]}.html"
    hrefs = [urljoin(page_url, h) for h in re.findall(r'<a [^>]*href="([^"]+\.pdf)"', front)]
    assert "http://site/book.pdf" in hrefs, f"the front page does not link to book.pdf (pdf links: {hrefs})"


def panel_defaults(single_html: str) -> dict[str, list[str]]:
    """docname -> the src of each slider panel's default picture, from the single-page build."""
    parts = re.split(r'<span id="document-([^"]+)"></span>', single_html)
    return {parts[i]: re.findall(r'<img class="armlib-frames-image" src="([^"]+)"', parts[i + 1])
            for i in range(1, len(parts) - 1, 2)}


def test_gain_sliders_print_their_default_frame(pdf, pages, chapters, images, report):
    from PIL import Image

    single = site_dir().parent / "singlehtml"
    panels = panel_defaults((single / f"{toc_pages()[0]}.html").read_text(encoding="utf-8"))
    problems = []
    for doc, (_, first, last) in chapters.items():
        heading = next((i for i in range(first, last + 1)
                        if "Gain sliders" in [ln.strip() for ln in pages[i - 1].splitlines()]), None)
        if heading is None:
            problems.append(f"{doc}: no 'Gain sliders' heading on pages {first}-{last}")
            continue
        srcs = panels.get(doc, [])
        if not srcs:
            problems.append(f"{doc}: no slider panel in the single-page build (the PDF has nothing to print)")
        for src in srcs:
            with Image.open(single / src.split("?")[0].lstrip("./").replace("../", "")) as im:
                size = im.size
            found = [im for im in images if heading <= im["page"] <= last
                     and (im["width"], im["height"]) == size]
            report(f"{doc}: 'Gain sliders' on pages {heading}-{last}; its default frame {size[0]} x {size[1]} "
                   + (f"printed on page {found[0]['page']} at {found[0]['ppi']} ppi" if found else "NOT printed"))
            if not found:
                problems.append(f"{doc}: no {size[0]} x {size[1]} image (the panel's default frame) "
                                f"on pages {heading}-{last}")
    assert not problems, "\n  ".join(["slider panels in the PDF:"] + problems)


def test_panel_defaults_can_fail():
    html_ = ('<span id="document-a"></span><img class="armlib-frames-image" src="x.webp">'
             '<span id="document-b"></span><p>no panel</p>')
    assert panel_defaults(html_) == {"a": ["x.webp"], "b": []}


def test_only_paper_text_prints(pages):
    text = _flat(" ".join(pages))
    problems = phrases_out_of_place({"print": [p for p in MEDIUM_PHRASES if p in text]})
    assert not problems, "text for one medium in the PDF:\n  " + "\n  ".join(problems)


def test_chapters_are_bookmarks(pdf, chapters):
    xml = _run("pdftohtml", "-xml", "-i", "-q", "-stdout", "-f", "1", "-l", "1", str(pdf))
    marks = [_flat(html.unescape(re.sub(r"<[^>]+>", "", m))) for m in re.findall(r"<item[^>]*>(.*?)</item>", xml, re.S)]
    assert marks, "the PDF has no bookmarks (outline)"
    # pdftohtml drops the space where a bookmark's heading wrapped: compare without spaces
    flat = [re.sub(r"\s+", "", m) for m in marks]
    missing = [t for t, _, _ in chapters.values() if not any(re.sub(r"\s+", "", t) in m for m in flat)]
    assert not missing, f"chapters without a bookmark: {missing} (bookmarks: {marks[:12]})"


def test_figure_density_in_the_pdf(images, chapters, report):
    """Reported: each chapter's raster images and their pixel density (vector figures are not images)."""
    for doc, (_, first, last) in chapters.items():
        ppi = sorted(im["ppi"] for im in images if first <= im["page"] <= last)
        report(f"{doc} in the PDF: {len(ppi)} raster images" + (f", {ppi[0]} to {ppi[-1]} ppi" if ppi else ""))
    assert images, "no image in the PDF"
