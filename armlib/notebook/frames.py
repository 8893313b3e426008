"""Precomputed slider frames: the gain-slider panel of the static book.

A ``GainPanel`` renders a frame per combination of slider positions (``combinations``), and
``static_panel`` makes an HTML panel of range inputs, a status line and the pictures (lossless WebP,
``encode``), which ``book/_static/armlib_frames.js`` swaps. No ipywidgets or matplotlib here.
"""

import base64
import html
import io
import itertools
import json
import math
import os
from dataclasses import dataclass

import numpy as np
from PIL import Image

from .. import _checks

__all__ = ["ENV", "Axis", "wanted", "positions", "spread", "combinations", "encode", "decode", "static_panel"]

#: set to "1" (the book build's extension does) to make a displayed GainPanel carry its frames
ENV = "ARMLIB_FRAMES"
MIN_POSITIONS, MIN_GRID = 9, 7
MAX_POSITIONS, MAX_GRID = 41, 15       # a chapter page holds every frame


def wanted(flag=None) -> bool:
    """Whether a panel on display carries precomputed frames: ``flag``, or if None ``ARMLIB_FRAMES=1``.

    Raises
    ------
    ValueError
        If ``flag`` is not True, False or None.
    """
    if flag is None:
        return os.environ.get(ENV, "") == "1"
    if not isinstance(flag, bool):
        raise ValueError(f"frames must be True, False or None, got {flag!r}")
    return flag


@dataclass(frozen=True)
class Axis:
    """One slider of the static panel: increasing ``values``, their readout ``texts``, the ``default``'s
    index and the indices in a two-slider ``grid`` (empty: none).

    Raises
    ------
    ValueError
        For fewer than 2 values, a readout missing, or a default index out of range.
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


def positions(lo, hi, default, n=MIN_POSITIONS, step=None, log=False) -> list:
    """``n`` values from ``lo`` to ``hi`` (both included), one of them ``default``.

    The others spread evenly over both sides of the default, snapped to the slider's ``step``; with
    ``log``, ``lo``, ``hi`` and ``step`` are base-10 exponents (as in a ``FloatLogSlider``).

    Returns
    -------
    list of float
        Sorted (fewer than ``n`` only if the step is too coarse).

    Raises
    ------
    ValueError
        For a non-finite bound or default, ``n`` not in 2..41, ``lo >= hi``, ``step <= 0``, or a default
        outside the range.

    >>> positions(10, 150, 60, step=5)
    [10.0, 25.0, 45.0, 60, 80.0, 95.0, 115.0, 130.0, 150.0]
    """
    lo, hi = (_checks.finite_scalar(f"positions: {k}", v) for k, v in (("lo", lo), ("hi", hi)))
    _checks.integer("positions: n", n, 2, MAX_POSITIONS)
    if not lo < hi:
        raise ValueError(f"positions: needs lo < hi, got lo={lo}, hi={hi}")
    if step is not None:
        _checks.positive_scalar("positions: step", step)
    d = _checks.positive_scalar("positions: a log slider's default", default) if log else default
    d = math.log10(d) if log else _checks.finite_scalar("positions: default", d)
    if not lo - 1e-9 * (hi - lo) <= d <= hi + 1e-9 * (hi - lo):
        raise ValueError(f"positions: default {default} lies outside the slider's range")
    d = min(max(d, lo), hi)
    left = 0 if d <= lo else min(max(1, round((n - 1) * (d - lo) / (hi - lo))), n - 1 - (d < hi))
    xs = list(np.linspace(lo, d, left + 1)[:-1]) + list(np.linspace(d, hi, n - left)[1:])
    half = 0.5 * (step or 0.0)
    snapped = set()
    for x in xs:
        x = min(max(float(f"{lo + round((x - lo) / step) * step if step else x:.12g}"), lo), hi)
        # within half a step of an end or of the default: that end (the live slider stops there)
        near = [e for e in (lo, hi, d) if abs(x - e) < half - 1e-12]
        snapped.add(float(near[0]) if near else x)
    snapped |= {float(lo), float(hi)}
    vals = {float(f"{10.0 ** e:.12g}") for e in snapped} if log else snapped
    vals = {v for v in vals if not math.isclose(v, default, rel_tol=1e-9, abs_tol=1e-12)}
    return sorted(vals | {default})


def spread(n_values: int, default: int, n: int) -> tuple:
    """``n`` of the indices ``0 .. n_values - 1``, evenly spread, both ends and ``default`` among them.

    Returns a tuple of indices; raises ValueError unless ``2 <= n <= n_values`` and the default is one.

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
    """The index tuples that get a frame: the defaults first, each axis alone, each grid (a pair of
    axis names: their ``grid`` indices crossed, the others at their defaults); none twice."""
    names, base = [a.name for a in axes], tuple(a.default for a in axes)

    def at(**index):
        return tuple(index.get(n, d) for n, d in zip(names, base))

    out = [base] + [at(**{a.name: k}) for a in axes for k in range(len(a.values))]
    for p, q in grids:
        g = {a.name: a.grid for a in axes}
        out += [at(**{p: i, q: j}) for i, j in itertools.product(g[p], g[q])]
    return list(dict.fromkeys(out))


def encode(pixels: np.ndarray) -> tuple:
    """Encode an (H, W, 3|4) uint8 frame as lossless WebP.

    Returns
    -------
    (str, bytes)
        The mime type and bytes, which decode to the same array (``exact``: transparent pixels keep colour).

    Raises
    ------
    ValueError
        For another dtype or shape, or a picture without pixels.
    """
    pixels = np.ascontiguousarray(pixels)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (3, 4) or 0 in pixels.shape[:2]:
        raise ValueError(f"encode: pixels must be an (H, W, 3|4) uint8 array of at least one row and one "
                         f"column, got {pixels.dtype} {pixels.shape}")
    image = Image.fromarray(pixels, "RGB" if pixels.shape[2] == 3 else "RGBA")
    buf = io.BytesIO()
    image.save(buf, format="webp", lossless=True, quality=0, method=1, exact=True)   # fastest lossless
    return "image/webp", buf.getvalue()


def decode(data: bytes) -> np.ndarray:
    """The pixels of an encoded frame (or of a PNG), as an (H, W, 3|4) uint8 array."""
    with Image.open(io.BytesIO(data)) as image:
        image.load()
        return np.asarray(image.convert("RGBA" if "A" in image.getbands() else "RGB"))


def static_panel(axes, frame, css_size, grids=(), title="") -> str:
    """The HTML of a precomputed panel, every combination rendered by ``frame``.

    Parameters
    ----------
    axes : list of Axis
    frame : callable
        ``frame({name: value})`` gives the (H, W, 3|4) uint8 picture, or raises: the status line shows why.
    css_size : (int, int)
        The picture's width and height in CSS pixels.
    grids : pairs of axis names
    title : str
        The start of the picture's alt text.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        For no axes, repeated names, a grid that is not a pair of grid axes, or a failing default frame.
    """
    axes = list(axes)
    names = [a.name for a in axes]
    if not axes or len(set(names)) != len(names):
        raise ValueError(f"static_panel: axes must be at least one Axis, names all different, got {names}")
    for pair in grids:
        if len(pair) != 2 or len(set(pair)) != 2 or any(len(a.grid) < 2 for a in axes if a.name in pair) \
                or not set(pair) <= set(names):
            raise ValueError(f"static_panel: a grid must be two different axis names of {names}, each "
                             f"with grid positions, got {pair!r}")
    images, index, frames = [], {}, {}
    for combo in combinations(axes, grids):
        values = {a.name: a.values[k] for a, k in zip(axes, combo)}
        key = ",".join(map(str, combo))
        try:
            pixels = frame(values)
        except Exception as exc:   # the live panel reports it in its status line; so does this one
            frames[key] = {"error": f"{type(exc).__name__}: {exc}"[:300]}
            continue
        mime, data = encode(pixels)
        src = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
        if src not in index:                                   # identical frames are stored once
            index[src] = len(images)
            images.append(src)
        frames[key] = {"image": index[src]}
    default_key = ",".join(str(a.default) for a in axes)
    if "image" not in frames[default_key]:
        raise ValueError(f"static_panel: the default frame failed: {frames[default_key]['error']}")
    data = {"version": 1, "sliders": [dict(name=a.name, label=a.label, texts=list(a.texts), default=a.default)
                                      for a in axes],
            "grids": [list(p) for p in grids], "frames": frames, "images": images, "title": title}
    payload = json.dumps(data, ensure_ascii=False, separators=(",", ":")).replace("</", "<\\/")
    esc = html.escape
    controls = [f'<label class="armlib-frames-control" style="display:grid;'
                f'grid-template-columns:minmax(4em,auto) 1fr 3.5em;align-items:center;gap:0.4em">'
                f'<span>{esc(a.label)}</span>'
                f'<input class="armlib-frames-range" type="range" min="0" max="{len(a.values) - 1}" step="1" '
                f'value="{a.default}" data-name="{esc(a.name)}" aria-valuetext="{esc(a.texts[a.default])}" '
                f'title="{esc(a.label)}: {esc(", ".join(a.texts))}" disabled>'
                f'<output>{esc(a.texts[a.default])}</output></label>' for a in axes]
    shown = ", ".join(f"{a.label} = {a.texts[a.default]}" for a in axes)
    counts = sorted({len(a.values) for a in axes})
    by_name = dict(zip(names, axes))
    count = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]} to {counts[-1]}"
    grid = "".join(f"; {by_name[p].label} and {by_name[q].label} also together "
                   f"({len(by_name[p].grid)} x {len(by_name[q].grid)})" for p, q in grids)
    note = (f"Precomputed frames: {count} values per slider, minimum to maximum, one slider at a time "
            f"(the others at their defaults){grid}; every value is live in JupyterLab.")
    w, h = css_size
    alt = f"{title} at {shown}" if title else f"The panel's figure at {shown}"
    return (f'<div class="armlib-frames" style="margin:0.5em 0">'
            f'<p class="armlib-frames-note" style="margin:0 0 0.4em;font-size:0.9em">{esc(note)}</p>'
            f'<div class="armlib-frames-controls" style="display:grid;'
            f'grid-template-columns:repeat(auto-fill,minmax(17em,1fr));gap:0.2em 1.5em">'
            + "".join(controls) + '</div>'
            f'<p class="armlib-frames-status" aria-live="polite" style="margin:0.3em 0;font-size:0.9em">'
            f'Shown: {esc(shown)}.</p>'
            f'<img class="armlib-frames-image" src="{images[frames[default_key]["image"]]}" width="{w}" '
            f'height="{h}" alt="{esc(alt)}" style="max-width:100%;height:auto">'
            f'<script type="application/json" class="armlib-frames-data">{payload}</script></div>')
