"""No broken link in the built book: every internal link finds its page and anchor.

Read from the HTML files themselves (no browser needed, but it runs with the
browser tests because it needs the built book). For every ``<a href>`` on every
page of the site:

* a link inside the site must name a file that exists, and its ``#fragment``
  (if any) must be an ``id`` on that page;
* no link may go to a placeholder (booksite.placeholder_links).
"""

from __future__ import annotations

import html.parser
import posixpath
from urllib.parse import unquote, urlsplit

import pytest

from booksite import placeholder_links, site_dir


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.hrefs = set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("id", "name"):
            if a.get(key):
                self.ids.add(a[key])
        if tag == "a" and a.get("href") is not None:
            self.hrefs.append(a["href"])


@pytest.fixture(scope="module")
def pages():
    root = site_dir()
    if not (root / "index.html").exists():
        pytest.fail(f"no built book at {root}: run `make book` first (or set BOOK_HTML)")
    out = {}
    for path in root.rglob("*.html"):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(("_static/", "_sources/")):
            continue
        parser = _Page()
        parser.feed(path.read_text(encoding="utf-8", errors="replace"))
        out[rel] = parser
    return out


def test_internal_links_resolve(pages, report):
    root = site_dir()
    broken, checked = [], 0
    for rel, page in sorted(pages.items()):
        for href in page.hrefs:
            parts = urlsplit(href)
            if parts.scheme or parts.netloc or href.startswith(("mailto:", "javascript:")):
                continue
            checked += 1
            target = rel if not parts.path else posixpath.normpath(
                posixpath.join(posixpath.dirname(rel), unquote(parts.path)))
            if target.endswith("/") or (root / target).is_dir():
                target = posixpath.join(target, "index.html")
            if not (root / target).is_file():
                broken.append(f"{rel}: {href} (no file {target})")
                continue
            frag = unquote(parts.fragment)
            if frag and target.endswith(".html"):
                ids = pages[target].ids if target in pages else set()
                if frag not in ids:
                    broken.append(f"{rel}: {href} (no id {frag!r} on {target})")
    report(f"{checked} internal links on {len(pages)} pages")
    assert checked > 100, f"only {checked} internal links found: is the site built?"
    assert not broken, f"{len(broken)} broken internal links:\n  " + "\n  ".join(broken[:40])


def test_no_placeholder_links(pages):
    bad = [f"{rel}: {u}" for rel, page in sorted(pages.items())
           for u in placeholder_links(h for h in page.hrefs if urlsplit(h).scheme in ("http", "https"))]
    assert not bad, "links to placeholders:\n  " + "\n  ".join(bad)
