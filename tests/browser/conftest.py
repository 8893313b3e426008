"""Browser tests: the built book and the live sliders, in headless Chromium.

They run only when asked for (``make browser``, which sets ARMLIB_BROWSER=1),
never as part of ``pytest tests``: they need the built book in _build/html
(or BOOK_HTML=<dir>) and Debian's chromium at /usr/bin/chromium (or CHROMIUM).
Without chromium every test is skipped with that reason.
"""

from __future__ import annotations

import functools
import http.server
import os
import pathlib
import shutil
import sys
import threading

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from booksite import CHROMIUM, LAUNCH_ARGS, VIEWPORT, short_url, site_dir  # noqa: E402

if os.environ.get("ARMLIB_BROWSER") != "1":
    # `pytest tests` collects nothing here; `make browser` opts in
    collect_ignore_glob = ["test_*.py", "booksite.py"]


@pytest.fixture(scope="session")
def chromium():
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.skip(f"browser tests skipped: no chromium at {CHROMIUM} "
                    "(apt-get install chromium, or set CHROMIUM=<path>)")
    return CHROMIUM


@pytest.fixture(scope="session")
def browser(chromium):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium, args=LAUNCH_ARGS)
        yield b
        b.close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # keep pytest output clean
        pass


@pytest.fixture(scope="session")
def site(chromium):
    """The built book served on 127.0.0.1 from a thread; yields its base URL."""
    root = site_dir()
    if not (root / "index.html").exists():
        pytest.fail(f"no built book at {root}: run `make book` first (or set BOOK_HTML)")
    handler = functools.partial(_QuietHandler, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture(scope="session")
def opened(browser, site):
    """``opened(docname)``: the built page, loaded once per session and shared by the tests.

    A chapter page costs seconds of CPU to load (MathJax typesets hundreds of
    formulas), and three test modules read each one. The page is opened at
    1280 x 900 with every console error, request and failed response recorded
    from the start in ``log``; the call returns ``(page, log)`` once MathJax
    has typeset and the network is idle. A test that changes a page leaves
    it idle (the P1 animation paused). test_static_sliders, which moves the
    precomputed sliders and leaves one off its default, runs after the page
    and reading tests (pytest's order of modules).
    """
    ctx = browser.new_context(viewport=VIEWPORT, service_workers="block")
    pages = {}

    def _open(docname):
        if docname in pages:
            return pages[docname]
        page = ctx.new_page()
        log = {"console": [], "requests": [], "failed": []}
        page.on("console", lambda m: log["console"].append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: log["console"].append(f"uncaught: {e}"))
        page.on("request", lambda r: log["requests"].append(r.url))
        page.on("requestfailed", lambda r: log["failed"].append(f"{short_url(r.url)}: {r.failure}"))
        page.on("response", lambda r: log["failed"].append(f"{short_url(r.url)}: HTTP {r.status}")
                if r.status >= 400 else None)
        page.goto(f"{site}/{docname}.html", wait_until="load")
        # MathJax typesets after load; wait for its startup promise when it is on the page
        page.wait_for_function("() => !document.querySelector('.math') || "
                               "(window.MathJax && MathJax.startup && MathJax.startup.promise)",
                               timeout=15000)
        page.evaluate("async () => { if (window.MathJax && MathJax.startup) await MathJax.startup.promise; }")
        page.wait_for_load_state("networkidle")
        pages[docname] = (page, log)
        return pages[docname]

    yield _open
    ctx.close()


@pytest.fixture(scope="session")
def screenshots_dir() -> pathlib.Path:
    """_build/screenshots next to the _build/html under test."""
    out = site_dir().parent / "screenshots"
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    return out


#: lines the tests report (page heights, visible code lines, page counts): printed
#: in a section of the terminal summary, so that `make test`'s log shows them
#: although pytest captures the output of passing tests
MEASURED: list[str] = []


@pytest.fixture(scope="session")
def report():
    """``report(line)``: print ``line`` now and in the summary's "measured" section."""
    def add(line: str):
        print(line)
        MEASURED.append(line)
    return add


def pytest_terminal_summary(terminalreporter):
    if MEASURED:
        terminalreporter.section("measured")
        for line in MEASURED:
            terminalreporter.write_line(line)
