"""What the browser tests know about the book: its pages, chapters, build and browser."""

from __future__ import annotations

import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--disable-quic",
               "--disable-dev-shm-usage"]


#: the window the built pages are read in by the tests: the width README's reading conventions are written for
VIEWPORT = {"width": 1280, "height": 900}


def short_url(url: str, n: int = 100) -> str:
    """``url``, cut to ``n`` characters for a message (a data: URI can be megabytes)."""
    return url if len(url) <= n else url[:n] + "..."


def site_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("BOOK_HTML", ROOT / "_build" / "html")).resolve()


def toc_pages() -> list[str]:
    """Every page in _toc.yml, as its docname (book/intro, notebooks/p1_...)."""
    import yaml

    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    pages = []

    def walk(entries):
        for e in entries or []:
            if "file" in e:
                pages.append(str(pathlib.PurePosixPath(e["file"]).with_suffix("")))
            walk(e.get("sections"))
            for part in e.get("parts", []) or []:
                walk(part.get("chapters"))

    pages.append(str(pathlib.PurePosixPath(toc["root"]).with_suffix("")))
    walk(toc.get("chapters"))
    for part in toc.get("parts", []) or []:
        walk(part.get("chapters"))
    return pages


def chapter_notebooks(env: str = "CHAPTERS") -> list[pathlib.Path]:
    """The chapters in _toc.yml that are notebooks and exist.

    ``CHAPTERS=p2,p3`` keeps only those (for a ``make chapter`` build,
    tested with ``BOOK_HTML=_build/chapter-p2/_build/html``); ``env`` names
    another variable read the same way (the live-slider test's LAB_CHAPTERS).
    """
    keep = [c for c in os.environ.get(env, "").split(",") if c]
    return [ROOT / f"{p}.ipynb" for p in toc_pages() if (ROOT / f"{p}.ipynb").exists()
            and (not keep or any(pathlib.PurePosixPath(p).name.startswith(c + "_") for c in keep))]


# hosts reserved for examples (RFC 2606 / 6761): a link there is a placeholder
_PLACEHOLDER_SUFFIXES = (".example", ".invalid", ".test", ".localhost")
_PLACEHOLDER_DOMAINS = ("example.com", "example.org", "example.net")
# services a launch button or a repository button links to
_LAUNCH_HOSTS = ("mybinder.org", "colab.research.google.com", "github.com", "deepnote.com")


def configured_repository() -> str | None:
    """The repository URL _config.yml publishes the book from, or None."""
    import yaml

    config = yaml.safe_load((ROOT / "_config.yml").read_text()) or {}
    url = (config.get("repository") or {}).get("url")
    return url.rstrip("/") if url else None


def placeholder_links(urls) -> list[str]:
    """The URLs among ``urls`` that go to a placeholder.

    A placeholder is a host reserved for examples, or, while _config.yml names
    no repository, any link to a launch service or a code host (every such
    link would be built from an invented repository).
    """
    from urllib.parse import urlsplit

    repo = configured_repository()
    bad = []
    for url in urls:
        host = (urlsplit(url).hostname or "").lower()
        if host.endswith(_PLACEHOLDER_SUFFIXES) or any(
                host == d or host.endswith("." + d) for d in _PLACEHOLDER_DOMAINS):
            bad.append(url)
        elif repo is None and any(host == h or host.endswith("." + h) for h in _LAUNCH_HOSTS):
            bad.append(url)
    return sorted(set(bad))


#: phrases written for one medium, and the media where they may appear ("html": the site's
#: pages, "print": the PDF, "notebook": the Markdown as JupyterLab shows it)
MEDIUM_PHRASES = {
    "On this page": {"html"},
    "Press play": {"html", "notebook"},
    "On paper": {"print"},
    "Precomputed frames": {"html"},
}


def phrases_out_of_place(found: dict[str, list[str]]) -> list[str]:
    """``found``: medium -> the phrases seen there; what is where it does not belong, or missing everywhere."""
    out = [f"{p!r} in the {medium}, written for {sorted(MEDIUM_PHRASES[p])}"
           for medium, seen in found.items() for p in set(seen) if medium not in MEDIUM_PHRASES[p]]
    seen_anywhere = {p for seen in found.values() for p in seen}
    out += [f"{p!r} appears in none of {sorted(m)}" for p, m in MEDIUM_PHRASES.items()
            if p not in seen_anywhere and m & set(found)]
    return out
