"""The gain-slider panels of the static book (``armlib.notebook.frames``): made, then shipped.

* ``builder-inited`` (HTML builders): ``ARMLIB_FRAMES=1`` goes into the
  environment of the kernels that myst-nb starts, so a displayed ``GainPanel``
  carries its precomputed panel (``text/html``) beside the widget view. Only
  the book's kernels make frames (here, or ``make test``'s nbval run, which
  sets the variable itself since the book is built from that run); JupyterLab
  and a plain ``make nbval`` do not pay for them
  (``ARMLIB_FRAMES=0 make chapter CH=p2`` skips them for a quicker look).
* ``html-page-context``, on a page with a panel: each frame (a ``data:`` URI
  in the cell output) is written once to ``_images/armlib-frames/`` under the
  hash of its bytes and referenced from there (a quarter fewer bytes than
  base64, cached by the browser, fetched only when the panel comes near), and
  ``armlib_frames.js`` is added to that page alone.
* The ipywidgets state that myst-nb embeds in a page with widget outputs is
  dropped while no widget JavaScript is configured (``nb_ipywidgets_js: {}``):
  nothing would read it, and it holds the live panel's PNG.
"""

from __future__ import annotations

import base64
import hashlib
import os
import pathlib
import re

from sphinx.application import Sphinx

ENV = "ARMLIB_FRAMES"          # armlib.notebook.frames.ENV (not imported: the book build needs no armlib)
JS = "armlib_frames.js"
FRAMES_DIR = "_images/armlib-frames"
_PANEL = re.compile(r'<div class="armlib-frames".*?class="armlib-frames-data">.*?</script></div>', re.S)
_DATA_URI = re.compile(r"data:image/(webp|png);base64,([A-Za-z0-9+/=]+)")
_WIDGET_STATE = "application/vnd.jupyter.widget-state+json"


def _frames_for_kernels(app: Sphinx):
    # ARMLIB_FRAMES=0 in the environment skips the frames (a quicker look at a chapter's text;
    # the slider panels then show as text)
    if app.builder.format == "html" and os.environ.get(ENV) != "0":
        os.environ[ENV] = "1"


def _ship_panels(app: Sphinx, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if scripts is not None and not getattr(app.config, "nb_ipywidgets_js", None):
        scripts[:] = [js for js in scripts if getattr(js, "attributes", {}).get("type") != _WIDGET_STATE]
    body = context.get("body") or ""
    if 'class="armlib-frames"' not in body:
        return
    outdir = pathlib.Path(app.builder.outdir) / FRAMES_DIR
    outdir.mkdir(parents=True, exist_ok=True)

    def to_file(match):
        ext, data = match.group(1), base64.b64decode(match.group(2))
        name = f"{hashlib.sha256(data).hexdigest()[:32]}.{ext}"
        path = outdir / name
        if not path.exists():
            path.write_bytes(data)
        return context["pathto"](f"{FRAMES_DIR}/{name}", 1)

    context["body"] = _PANEL.sub(lambda m: _DATA_URI.sub(to_file, m.group(0)), body)
    app.add_js_file(JS, loading_method="defer")      # this page only (Sphinx resets the list per page)


def setup(app: Sphinx):
    app.connect("builder-inited", _frames_for_kernels)
    # before offline_pages (priority 900), which de-duplicates the page's final script list
    app.connect("html-page-context", _ship_panels, priority=500)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
