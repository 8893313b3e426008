"""The book on every medium: text for one medium, alt text, figures, check lines, downloads, footer.

* Markdown: ``<!-- only html: X -->`` is X on the site only, ``<!-- only print: X -->`` in the PDF
  only (JupyterLab hides both comments); ``<span class="armlib-notebook-only">`` is dropped from the book.
* Every image gets alt text (its caption's first sentence, else the paragraph before it).
* Printed check lines: ``eq:label`` becomes a link "eq. (14)"; ASCII maths (q~, s^T) Unicode.
* The book's kernels draw inline figures as SVG (IPYTHONDIR holding ``ipython_kernel_config.py``).
* The site holds ``book-source.zip``; chapters' download menus and downloaded notebooks say how to
  run them; the footer gives the build date and commit.
"""

from __future__ import annotations

import datetime
import html
import json
import os
import pathlib
import re
import shutil
import subprocess
import zipfile

from docutils import nodes
from sphinx.application import Sphinx

HERE = pathlib.Path(__file__).parent
ZIP = "book-source.zip"
ZIP_PATHS = ("README.md", "requirements.txt", "pyproject.toml", "references.bib", "armlib", "notebooks", "lab")
_ONLY = re.compile(r"<!--\s*only (html|print):\s*(.*?)\s*-->", re.S)
_NOTEBOOK_ONLY = re.compile(r'<span class="armlib-notebook-only">.*?</span>', re.S)
_CLASS = {"html": "armlib-html-only", "print": "armlib-print-only"}
RUN_NOTE = ("To run this notebook you need armlib, the book's Python package: download "
            f"`{ZIP}` from the book's site (the chapter's download menu), unzip it, and run "
            "`pip install -r requirements.txt && pip install -e .` in its folder; then open the "
            "notebook from `notebooks/` there.")


def _media_markdown(text: str) -> str:
    text = _ONLY.sub(lambda m: f'<span class="{_CLASS[m.group(1)]}">{m.group(2)}</span>', text)
    return _NOTEBOOK_ONLY.sub("", text)


def _source_read(app: Sphinx, docname, source):
    if app.env.doc2path(docname).endswith(".ipynb"):
        nb = json.loads(source[0])
        for cell in nb.get("cells", []):
            if cell.get("cell_type") == "markdown":
                text = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
                cell["source"] = _media_markdown(text)
        source[0] = json.dumps(nb, ensure_ascii=False)
    else:
        source[0] = _media_markdown(source[0])


_TEX = [(r"\\(?:hat|widehat)\s*\{?([A-Za-z]+)\}?", "\\1\u0302"), (r"\\tilde\s*\{?([A-Za-z])\}?", "\\1\u0303"),
        (r"\\dot\s*\{?([A-Za-z])\}?", "\\1\u0307"), (r"\^\\mathsf\{T\}|\^T\b|\^\\top", "\u1d40"),
        (r"\^\{?\\star\}?|\\star", "*"), (r"\\le\b", "\u2264"), (r"\\ge\b", "\u2265"), (r"\\Omega", "\u03a9"),
        (r"\\Lambda", "\u039b"), (r"\\tau", "\u03c4"), (r"\\pi", "\u03c0"), (r"\\sin", "sin"),
        (r"\\max", "max"), (r"\\tfrac12", "1/2"), (r"\\(?:mathrm|mathsf|text)\{([^}]*)\}", "\\1"),
        (r"_\{([^{}]*)\}|_", "\\1"), (r"\\[A-Za-z]+", ""), (r"[{}]", ""), (r"\s+", " ")]


def readable(text: str) -> str:
    """LaTeX left in a caption's text as plain Unicode (a screen reader reads it aloud)."""
    for pattern, repl in _TEX:
        text = re.sub(pattern, repl, text)
    return text.strip()


def first_sentence(text: str, limit: int = 200) -> str:
    text = readable(text)
    m = re.search(r"(?<=[^\s.])\.(?=\s+[A-Z(]|$)", text)
    out = text[:m.start() + 1] if m else text
    return out if len(out) <= limit else out[:limit].rsplit(" ", 1)[0] + "\u2026"


def _alt_text(app: Sphinx, doctree, docname):
    last = None   # the last paragraph before the node, in document order
    for node in doctree.findall(lambda n: isinstance(n, (nodes.paragraph, nodes.image))):
        if isinstance(node, nodes.paragraph):
            if not isinstance(node.parent, nodes.caption):
                last = node
            continue
        if node.get("alt") and not re.search(r"[/\\]|\.(png|svg|jpe?g|webp|gif)$", node["alt"]):
            continue
        figure = node.parent if isinstance(node.parent, nodes.figure) else None
        caption = next(iter(figure.findall(nodes.caption)), None) if figure else None
        if caption is not None and caption.astext().strip():
            node["alt"] = first_sentence(caption.astext())
        else:
            node["alt"] = ("Figure: " + first_sentence(last.astext())) if last else "Figure"


_LABEL = re.compile(r"\beq:[A-Za-z0-9_-]*[A-Za-z0-9]")
# ASCII maths in printed check lines, as the prose writes it
_ASCII = [(re.compile(r"(?<![A-Za-z])([A-Za-z])''"), "\\1\u0308"), (re.compile(r"(?<![A-Za-z])([A-Za-z])'"), "\\1\u0307"),
          (re.compile(r"(?<![A-Za-z])([A-Za-z])~"), "\\1\u0303"), (re.compile(r"(?<![A-Za-z])([A-Za-z])\^T\b"), "\\1\u1d40"),
          (re.compile(r"(?<![A-Za-z])([A-Za-z])\^(?![A-Za-z0-9])"), "\\1\u0302"), (re.compile(r"<="), "\u2264"),
          (re.compile(r">="), "\u2265"), (re.compile(r"\btau\b"), "\u03c4"), (re.compile(r"\bzeta\b"), "\u03b6"),
          (re.compile(r"\bphi\b"), "\u03c6")]


def readable_output(text: str) -> str:
    """A printed line's ASCII maths (q~, a^, s^T, q'', <=, tau) as Unicode."""
    for pattern, repl in _ASCII:
        text = pattern.sub(repl, text)
    return text


def _check_lines(app: Sphinx, doctree, docname):
    """Printed check lines: an equation's label becomes "eq. (14)", linked; ASCII maths Unicode."""
    from sphinx import addnodes

    math = app.env.get_domain("math")
    for block in list(doctree.findall(nodes.literal_block)):
        if not {"output", "stream"} <= set(block["classes"]):
            continue
        text = readable_output(block.astext())
        parts, at = [], 0
        for m in _LABEL.finditer(text):
            ref = math.resolve_xref(app.env, docname, app.builder, "eq", m.group(0),
                                    addnodes.pending_xref(""), nodes.inline())
            if ref is None:
                continue
            parts += [nodes.Text(text[at:m.start()] + "eq.\u00a0"), ref]
            at = m.end()
        if parts:   # children beyond one text: Sphinx writes it as it is (a parsed literal), links and all
            block.children = []
            block += parts + [nodes.Text(text[at:])]
            block.rawsource = ""
        elif text != block.astext():
            block.children = [nodes.Text(text)]
            block.rawsource = text


KERNEL_CONFIG = "ipython_kernel_config.py"


def _book_kernels(app: Sphinx):
    """The book's kernels draw inline figures as SVG: their IPYTHONDIR holds that config."""
    if app.builder.format != "html":
        return
    profile = pathlib.Path(app.outdir).parent / "ipython" / "profile_default"
    profile.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(HERE / KERNEL_CONFIG, profile / KERNEL_CONFIG)
    os.environ["IPYTHONDIR"] = str(profile.parent)


def _version(srcdir: pathlib.Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(srcdir), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
    except OSError:
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


# what Jupyter Book puts in repository_url when _config.yml names no repository
JB_DEFAULT_REPOSITORY = "https://github.com/executablebooks/jupyter-book"


def _footer(app: Sphinx, config):
    stamp = os.environ.get("SOURCE_DATE_EPOCH")
    day = (datetime.datetime.fromtimestamp(int(stamp), datetime.timezone.utc) if stamp
           else datetime.datetime.now(datetime.timezone.utc)).strftime("%Y-%m-%d")
    parts = [f"Built {day}"]
    commit = _version(pathlib.Path(app.srcdir))
    if commit:
        parts.append(f"from commit <code>{commit}</code>")
    text = " ".join(parts) + "."
    repo = (config.html_theme_options or {}).get("repository_url")
    if repo and repo.rstrip("/") != JB_DEFAULT_REPOSITORY:
        text += f' Found an error? <a href="{repo.rstrip("/")}/issues">Report it</a>.'
    else:
        text += " Found an error? Tell the authors (no public repository is configured yet)."
    config.html_theme_options["extra_footer"] = f'<p class="armlib-footer">{text}</p>'


def _download_menu(app: Sphinx, pagename, templatename, context, doctree):
    if context.get("page_source_suffix") != ".ipynb":
        return
    for group in context.get("header_buttons", []):
        if group.get("label") == "download-buttons":
            group["buttons"].insert(1, {
                "type": "link", "url": context["pathto"](ZIP, 1), "text": "armlib .zip",
                "tooltip": "The book's source with armlib, which the notebook needs: "
                           "unzip, pip install -e . (see its README)",
                "icon": "fas fa-file-zipper", "label": "download-book-source-button"})


_ANIM_IMG = re.compile(r'<img id="(_anim_img[0-9a-f]+)"')
_ANIM_SLIDER = re.compile(r'<input id="(_anim_slider[0-9a-f]+)"')
_FIGCAPTION = re.compile(r"<figcaption>(.*?)</figcaption>", re.S)


def _accessible_body(app: Sphinx, pagename, templatename, context, doctree):
    """Names for what matplotlib's animation player and the bibliography leave unnamed."""
    body = context.get("body") or ""
    if "_anim_img" in body:
        def img(m):
            cap = _FIGCAPTION.search(body, m.end())
            text = re.sub(r'<span class="caption-number">.*?</span>|<[^>]+>', "", cap.group(1)) if cap else ""
            alt = html.escape("Animation: " + first_sentence(html.unescape(text)) if text else "Animation")
            return f'<img id="{m.group(1)}" alt="{alt}"'
        body = _ANIM_IMG.sub(img, body)
        body = _ANIM_SLIDER.sub(lambda m: f'<input id="{m.group(1)}" aria-label="Animation frame"', body)
    # docutils' citation list: role="list" around children that are not list items
    body = body.replace('<div role="list" class="citation-list">', '<div class="citation-list">')
    body = body.replace(' role="doc-biblioentry"', "")
    context["body"] = body


def _write_downloads(app: Sphinx, exc):
    if exc is not None or app.builder.name != "html":
        return
    out, src = pathlib.Path(app.outdir), pathlib.Path(app.srcdir)
    with zipfile.ZipFile(out / ZIP, "w", zipfile.ZIP_DEFLATED) as zf:
        for top in ZIP_PATHS:
            base = src / top
            files = [base] if base.is_file() else sorted(p for p in base.rglob("*") if p.is_file())
            for p in files:
                rel = p.relative_to(src)
                if "__pycache__" in rel.parts or ".ipynb_checkpoints" in rel.parts or p.suffix == ".pyc":
                    continue
                zf.write(p, f"book-source/{rel.as_posix()}")
    for nb_path in (out / "_sources").rglob("*.ipynb"):
        nb = json.loads(nb_path.read_text(encoding="utf-8"))
        note = {"cell_type": "markdown", "id": "armlib-run-note", "metadata": {}, "source": RUN_NOTE}
        if not any(c.get("id") == note["id"] for c in nb["cells"]):
            nb["cells"].insert(0, note)
            nb_path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")


def setup(app: Sphinx):
    app.connect("config-inited", _footer)
    app.connect("builder-inited", _book_kernels)
    app.connect("source-read", _source_read)
    app.connect("doctree-resolved", _alt_text)
    app.connect("doctree-resolved", _check_lines)
    app.connect("html-page-context", _download_menu, priority=600)   # after the theme's buttons (501)
    app.connect("html-page-context", _accessible_body, priority=600)
    app.connect("build-finished", _write_downloads)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
