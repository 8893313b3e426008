"""Precomputed slider frames: the gain-slider panel of the static book.

A live ``GainPanel`` needs a kernel. For the rendered book it renders, with
its own ``redraw``, one frame for each of a set of slider positions, and this
module turns those frames into a small HTML panel: one plain
``<input type="range">`` per slider (keyboard-usable, with a readout), a status
line naming the combination on show, the picture, and the frames themselves.
``book/_static/armlib_frames.js`` (no library) swaps the pictures; without it
the panel shows the default frame and disabled controls.

Which combinations exist (``combinations``): every slider alone at each of
its positions, the others at their defaults, and optionally the full grid of
two interacting sliders (7 of each one's values, ``spread``). Positions
(``positions``) span a slider's whole live range, are snapped to the live
slider's step, and include its default.

Frames are encoded as lossless WebP (``encode``): the decoded pixels are
exactly the live panel's PNG pixels (tested), at 40 to 60 % of the bytes of a
PNG, which keeps a chapter page with all its frames within its weight budget.
This module knows nothing of ipywidgets or matplotlib: ``GainPanel``
supplies the sliders (as ``Axis``) and a function that renders one frame.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import json
import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["ENV", "Axis", "wanted", "positions", "spread", "combinations", "encode", "decode", "static_panel"]

#: set to "1" (the book build's extension does) to make a displayed GainPanel carry its frames
ENV = "ARMLIB_FRAMES"
MIN_POSITIONS, MIN_GRID = 9, 7
_ERROR_CHARS = 300


def wanted(flag=None) -> bool:
    """Whether a panel on display should carry precomputed frames.

    ``flag`` True or False decides; None follows the environment variable
    ``ARMLIB_FRAMES`` ("1": yes), which the book build sets for its kernels.
    """
    if flag is None:
        return os.environ.get(ENV, "") == "1"
    if not isinstance(flag, bool):
        raise ValueError(f"frames must be True, False or None, got {flag!r}")
    return flag


@dataclass(frozen=True)
class Axis:
    """One slider of the static panel: its precomputed values and their readouts.

    ``values`` are in increasing order, ``default`` is the index of the
    slider's default among them, ``grid`` the indices that also enter a
    two-slider grid (empty when the slider is in none).
    """

    name: str
    label: str
    values: tuple
    texts: tuple
    default: int
    grid: tuple = ()

    def __post_init__(self):
        if len(self.values) < 2 or len(self.texts) != len(self.values):
            raise ValueError(f"Axis {self.name!r}: needs >= 2 values, each with a readout text")
        if not 0 <= self.default < len(self.values):
            raise ValueError(f"Axis {self.name!r}: default index {self.default} "
                             f"outside 0..{len(self.values) - 1}")


def _snap(x, lo, step):
    """x on the grid lo + k step (the positions a live slider can take), to 12 digits."""
    if step:
        x = lo + round((x - lo) / step) * step
    return float(f"{x:.12g}")


def positions(lo, hi, default, n=MIN_POSITIONS, step=None, log=False) -> list:
    """``n`` values from ``lo`` to ``hi`` (both included), one of them ``default``.

    The default splits the range in two; the other ``n - 1`` values go to
    the two parts in proportion to their lengths (at least one to a part that
    is not empty) and are evenly spaced within each. With ``log``, ``lo``,
    ``hi`` and ``step`` are base-10 exponents (as in a ``FloatLogSlider``)
    and the spacing is even in the exponent. Each value but the default is
    snapped to the slider's ``step`` (on the exponent for ``log``), so that
    the live slider can take it. Returns sorted floats (fewer than ``n``
    only if the step is too coarse for ``n`` distinct values).

    >>> positions(10, 150, 60, step=5)
    [10.0, 25.0, 45.0, 60, 80.0, 95.0, 115.0, 130.0, 150.0]
    >>> [round(v, 4) for v in positions(-3, 1, 1.0, n=5, step=0.05, log=True)]
    [0.001, 0.01, 0.1, 1.0, 10.0]
    """
    for label, v in (("lo", lo), ("hi", hi), ("default", default)):
        numeric = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
        if not numeric or not math.isfinite(v):
            raise ValueError(f"positions: {label} must be a finite number, got {v!r}")
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"positions: n must be an integer >= 2, got {n!r}")
    if not lo < hi:
        raise ValueError(f"positions: needs lo < hi, got lo={lo}, hi={hi}")
    if step is not None and (isinstance(step, bool) or not isinstance(step, (int, float)) or not step > 0):
        raise ValueError(f"positions: step must be a positive number or None, got {step!r}")
    if log and not default > 0:
        raise ValueError(f"positions: a log slider's default must be > 0, got {default}")
    d = math.log10(default) if log else float(default)
    if not lo - 1e-9 * (hi - lo) <= d <= hi + 1e-9 * (hi - lo):
        raise ValueError(f"positions: default {default} lies outside the slider's range")
    d = min(max(d, lo), hi)
    left = 0 if d <= lo else min(max(1, round((n - 1) * (d - lo) / (hi - lo))), n - 1 - (d < hi))
    right = n - 1 - left
    xs = list(np.linspace(lo, d, left + 1)[:-1]) + list(np.linspace(d, hi, right + 1)[1:])
    half = 0.5 * (step or 0.0)
    snapped = set()
    for x in xs:
        x = min(max(_snap(x, lo, step), lo), hi)
        # within half a step of an end or of the default: that end (the live slider stops there)
        near = [e for e in (lo, hi, d) if abs(x - e) < half - 1e-12]
        snapped.add(float(near[0]) if near else x)
    snapped |= {float(lo), float(hi)}
    vals = {float(f"{10.0 ** e:.12g}") for e in snapped} if log else snapped
    vals = {v for v in vals if not math.isclose(v, default, rel_tol=1e-9, abs_tol=1e-12)}
    return sorted(vals | {default})


def spread(n_values: int, default: int, n: int) -> tuple:
    """``n`` of the indices ``0 .. n_values - 1``, evenly spread: both ends and ``default`` among them.

    The evenly spaced indices, rounded; the one nearest the default becomes
    the default; any gap left by rounding is filled at the middle of the
    widest gap.

    >>> spread(9, 2, 7)
    (0, 2, 3, 4, 5, 7, 8)
    """
    if not 2 <= n <= n_values:
        raise ValueError(f"spread: needs 2 <= n <= {n_values}, got n={n}")
    if not 0 <= default < n_values:
        raise ValueError(f"spread: default index {default} outside 0..{n_values - 1}")
    picks = [round(x) for x in np.linspace(0, n_values - 1, n)]
    if default not in picks:
        inner = range(1, n - 1) if 0 < default < n_values - 1 else range(n)
        picks[min(inner, key=lambda i: abs(picks[i] - default))] = default
    chosen = sorted(set(picks))
    while len(chosen) < n:
        a, b = max(zip(chosen, chosen[1:]), key=lambda ab: ab[1] - ab[0])
        chosen = sorted(chosen + [(a + b) // 2])
    return tuple(chosen)


def combinations(axes, grids=()) -> list:
    """The index tuples that get a frame: the defaults, each axis alone, each grid in full.

    ``grids`` holds pairs of axis names; a pair's combinations are
    ``axes[i].grid x axes[j].grid`` with the other axes at their defaults.
    The defaults come first; no combination twice.
    """
    names = [a.name for a in axes]
    base = tuple(a.default for a in axes)
    out, seen = [], set()

    def add(c):
        if c not in seen:
            seen.add(c)
            out.append(c)

    add(base)
    for i, a in enumerate(axes):
        for k in range(len(a.values)):
            add(base[:i] + (k,) + base[i + 1:])
    for pair in grids:
        i, j = (names.index(p) for p in pair)
        for ki, kj in itertools.product(axes[i].grid, axes[j].grid):
            c = list(base)
            c[i], c[j] = ki, kj
            add(tuple(c))
    return out


def encode(pixels: np.ndarray) -> tuple:
    """``(mime type, bytes)`` of an (H, W, 3 or 4) uint8 frame: lossless WebP, exact pixels.

    ``exact=True`` keeps the colour of fully transparent pixels too, so an
    RGBA frame decodes to the very same array.
    """
    from PIL import Image, features

    pixels = np.ascontiguousarray(pixels)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (3, 4):
        raise ValueError(f"encode: needs an (H, W, 3|4) uint8 array, got {pixels.dtype} {pixels.shape}")
    image = Image.fromarray(pixels, "RGB" if pixels.shape[2] == 3 else "RGBA")
    buf = io.BytesIO()
    if features.check("webp"):
        # the fastest lossless effort that still models the image (method 1, quality 0): about
        # 20 ms a frame, 40 % of a PNG's bytes; more effort saves a fifth of the bytes at 2-3x the time
        image.save(buf, format="webp", lossless=True, quality=0, method=1, exact=True)
        return "image/webp", buf.getvalue()
    image.save(buf, format="png", compress_level=6)        # a Pillow built without WebP
    return "image/png", buf.getvalue()


def decode(data: bytes) -> np.ndarray:
    """The pixels of an encoded frame (or of a PNG), as an (H, W, 3|4) uint8 array."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as image:
        image.load()
        return np.asarray(image.convert("RGBA" if "A" in image.getbands() else "RGB"))


def _note(axes, grids) -> str:
    """The panel's one-line note: the frames are precomputed, and which values exist."""
    counts = sorted({len(a.values) for a in axes})
    count = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]} to {counts[-1]}"
    by_name = {a.name: a for a in axes}
    grid = "".join(f"; {by_name[p].label} and {by_name[q].label} also together "
                   f"({len(by_name[p].grid)} x {len(by_name[q].grid)})" for p, q in grids)
    return (f"Precomputed frames: {count} values per slider, minimum to maximum, one slider at a time "
            f"(the others at their defaults){grid}; every value is live in JupyterLab.")


def static_panel(axes, frame, grids=(), css_size=None, title="") -> str:
    """The HTML of a precomputed panel: render every combination with ``frame``.

    ``frame(values)`` gets ``{name: value}`` and returns the picture as an
    (H, W, 3|4) uint8 array, or raises: a combination whose frame raises is
    kept as its error message, shown in the status line when a reader moves
    there (as the live panel does, the controls then go back). ``css_size``
    is the picture's (width, height) in CSS pixels; ``title`` its alt text's
    start.
    """
    axes = list(axes)
    if not axes:
        raise ValueError("static_panel needs at least one Axis")
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise ValueError(f"static_panel: axis names repeat: {names}")
    for pair in grids:
        if len(pair) != 2 or len(set(pair)) != 2 or any(p not in names for p in pair):
            raise ValueError(f"static_panel: a grid is a pair of two different axis names "
                             f"from {names}, got {pair!r}")
        for p in pair:
            if len(axes[names.index(p)].grid) < 2:
                raise ValueError(f"static_panel: axis {p!r} is in a grid but has no grid positions")
    combos = combinations(axes, grids)
    images, index, frames = [], {}, {}
    for combo in combos:
        values = {a.name: a.values[k] for a, k in zip(axes, combo)}
        key = ",".join(map(str, combo))
        try:
            pixels = frame(values)
        except Exception as exc:   # the live panel reports it in its status line; so does this one
            frames[key] = {"error": f"{type(exc).__name__}: {exc}"[:_ERROR_CHARS]}
            continue
        mime, data = encode(pixels)
        src = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
        if src not in index:                                   # identical frames are stored once
            index[src] = len(images)
            images.append(src)
        frames[key] = {"image": index[src]}
        if css_size is None:
            css_size = (pixels.shape[1], pixels.shape[0])
    default_key = ",".join(str(a.default) for a in axes)
    if "image" not in frames[default_key]:
        raise ValueError(f"static_panel: the default frame failed: {frames[default_key]['error']}")
    data = {"version": 1, "sliders": [dict(name=a.name, label=a.label, texts=list(a.texts), default=a.default)
                                      for a in axes],
            "grids": [list(p) for p in grids], "frames": frames, "images": images,
            "title": title}
    payload = json.dumps(data, ensure_ascii=False, separators=(",", ":")).replace("</", "<\\/")
    esc = html.escape
    controls = []
    for a in axes:
        values = ", ".join(a.texts)
        controls.append(
            f'<label class="armlib-frames-control" style="display:grid;'
            f'grid-template-columns:minmax(4em,auto) 1fr 3.5em;align-items:center;gap:0.4em">'
            f'<span>{esc(a.label)}</span>'
            f'<input class="armlib-frames-range" type="range" min="0" max="{len(a.values) - 1}" step="1" '
            f'value="{a.default}" data-name="{esc(a.name)}" aria-valuetext="{esc(a.texts[a.default])}" '
            f'title="{esc(a.label)}: {esc(values)}" disabled>'
            f'<output>{esc(a.texts[a.default])}</output></label>')
    shown = ", ".join(f"{a.label} = {a.texts[a.default]}" for a in axes)
    w, h = css_size
    alt = f"{title} at {shown}" if title else f"The panel's figure at {shown}"
    return (f'<div class="armlib-frames" style="margin:0.5em 0">'
            f'<p class="armlib-frames-note" style="margin:0 0 0.4em;font-size:0.9em">'
            f'{esc(_note(axes, grids))}</p>'
            f'<div class="armlib-frames-controls" style="display:grid;'
            f'grid-template-columns:repeat(auto-fill,minmax(17em,1fr));gap:0.2em 1.5em">'
            + "".join(controls) + '</div>'
            f'<p class="armlib-frames-status" aria-live="polite" style="margin:0.3em 0;font-size:0.9em">'
            f'Shown: {esc(shown)}.</p>'
            f'<img class="armlib-frames-image" src="{images[frames[default_key]["image"]]}" width="{w}" '
            f'height="{h}" alt="{esc(alt)}" style="max-width:100%;height:auto">'
            f'<script type="application/json" class="armlib-frames-data">{payload}</script></div>')
