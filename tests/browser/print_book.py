"""Print the single-page build of the book to one PDF with Debian's chromium.

    python tests/browser/print_book.py _build/singlehtml _build/pdf/book.pdf

``make pdf`` runs it on the ``singlehtml`` build that reuses the HTML build's
Sphinx environment (nothing is executed again). The page is served on
127.0.0.1 from a thread and printed through Playwright with
``executable_path`` (Playwright's own browser download does not work here),
with print.css and print.js from book/_static. Before printing it waits until
MathJax has typeset every formula, every image is loaded and print.js has
built the animation strips, and it fails (exit status 1) when a formula is
not typeset, an image is missing or the page logs an error. Links: the
singlehtml builder writes some cross-page references as ``book/intro.html#x``
(relative to a page one folder down, so broken); every link whose target is
on the page becomes ``#x``, which chromium turns into a link inside the PDF.
A link into the site that the PDF does not hold (an .ipynb download) loses
its href rather than pointing at 127.0.0.1. The PDF is tagged and has bookmarks.
"""

from __future__ import annotations

import functools
import http.server
import pathlib
import re
import sys
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from booksite import CHROMIUM, LAUNCH_ARGS, toc_pages  # noqa: E402

TIMEOUT_MS = 120_000

SETTLE_JS = """async () => {
  if (!window.armlibPrint) throw new Error('print.js is not on the page');
  const strips = await window.armlibPrint.ready;
  if (window.MathJax && MathJax.startup) await MathJax.startup.promise;
  const imgs = [...document.images];
  imgs.forEach(i => { i.loading = 'eager'; });
  await Promise.all(imgs.map(i => i.complete ? null :
      new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
  const math = [...document.querySelectorAll('.math')];
  return {
    strips,
    math: math.length,
    untypeset: math.filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 60)),
    mathErrors: [...document.querySelectorAll('mjx-merror')].map(e => e.textContent.slice(0, 60)),
    brokenImages: imgs.filter(i => i.naturalWidth === 0).map(i => i.src.slice(0, 100)),
  };
}"""

LINKS_JS = """() => {
  let inside = 0, cut = 0, outside = 0;
  const here = location.origin + location.pathname;
  for (const a of document.querySelectorAll('a[href]')) {
    const url = new URL(a.href, location.href);
    if (url.origin !== location.origin) { outside += 1; continue; }
    const id = decodeURIComponent(url.hash.slice(1));
    if (id && document.getElementById(id)) { a.setAttribute('href', '#' + id); inside += 1; }
    else if (!id && url.origin + url.pathname === here) { a.setAttribute('href', '#'); inside += 1; }
    else { a.removeAttribute('href'); cut += 1; }
  }
  return {inside, cut, outside};
}"""


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The site's files, and the root page also at /book.html (see print_book)."""

    root_page = ""

    def do_GET(self):
        if self.path.split("?")[0] == "/searchindex.js":  # singlehtml writes none; the page asks for it
            self.send_response(200)
            self.send_header("Content-Type", "text/javascript")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return
        super().do_GET()

    def translate_path(self, path):
        if path.split("?")[0] == "/book.html":
            path = "/" + self.root_page
        return super().translate_path(path)

    def log_message(self, *args):
        pass


def print_book(site: pathlib.Path, out: pathlib.Path) -> dict:
    from playwright.sync_api import sync_playwright

    page_path = toc_pages()[0] + ".html"  # the root page, which singlehtml fills with the book
    if not (site / page_path).is_file():
        raise SystemExit(f"print_book: no {site / page_path}: build the singlehtml book first (make pdf)")
    # singlehtml writes the root page to book/intro.html with every URL in it
    # (_static/, _images/) relative to the top folder: serve it from there
    handler = functools.partial(type("Handler", (_Handler,), {"root_page": page_path}), directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    errors: list[str] = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=LAUNCH_ARGS)
            page = browser.new_page(viewport={"width": 1000, "height": 1400})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
            page.on("response", lambda r: errors.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None)
            page.set_default_timeout(TIMEOUT_MS)
            page.emulate_media(media="print")
            t0 = time.monotonic()
            page.goto(f"http://127.0.0.1:{server.server_address[1]}/book.html", wait_until="load")
            state = page.evaluate(SETTLE_JS)
            state["typeset_s"] = time.monotonic() - t0
            state["links"] = page.evaluate(LINKS_JS)
            problems = [f"console error: {e}" for e in errors]
            problems += [f"formula not typeset by MathJax: {t!r}" for t in state["untypeset"]]
            problems += [f"MathJax error: {t!r}" for t in state["mathErrors"]]
            problems += [f"image not loaded: {s}" for s in state["brokenImages"]]
            if problems:
                raise SystemExit("print_book: not printed:\n  " + "\n  ".join(problems))
            out.parent.mkdir(parents=True, exist_ok=True)
            t0 = time.monotonic()
            # outline: bookmarks from the headings; tagged: a structure tree, with the images' alt text
            page.pdf(path=str(out), prefer_css_page_size=True, print_background=True, outline=True, tagged=True)
            state["print_s"] = time.monotonic() - t0
            browser.close()
    finally:
        server.shutdown()
        server.server_close()
    return state


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    site, out = pathlib.Path(argv[1]).resolve(), pathlib.Path(argv[2])
    t0 = time.monotonic()
    state = print_book(site, out)
    links = state["links"]
    pages = len(re.findall(rb"/Type /Page\b(?!s)", out.read_bytes()))
    print(f"print_book: {out}, {pages} pages, {out.stat().st_size / 1e6:.1f} MB, in {time.monotonic() - t0:.1f} s "
          f"(load and typeset {state['typeset_s']:.1f} s, print {state['print_s']:.1f} s): "
          f"{state['math']} formulas typeset, {state['strips']} animation frames printed, "
          f"{links['inside']} links inside the book, {links['outside']} to other sites, "
          f"{links['cut']} to site files not in the PDF unlinked")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
