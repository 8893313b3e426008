"""How a :class:`armlib.notebook.panel.GainPanel` draws its figure: matplotlib's own pixels, at less cost.

A panel draws the same figure again and again with a few artists changed.
The canvas (``_PanelCanvas``) makes that cheaper in three ways, each giving
exactly the pixels a plain ``FigureCanvasAgg`` draw gives (tested against one):

* ``_PanelRenderer`` keeps the glyph images of every text it draws and pastes
  them when the same text is drawn again at the same place;
* ``_LegendStore`` keeps each legend's drawn pixels and pastes them when
  nothing the legend's drawing depends on has changed;
* ``_ticks_once`` lets each axis lay out its ticks once per figure draw
  (matplotlib computes them three times: for the ticks, for the axis
  label's place, for the spine's extent).

``png_bytes`` then encodes the picture with zlib's fastest level, on two
cores in two halves at once.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import math
import os
import struct
import zlib

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.font_manager import fontManager, get_font
from matplotlib.legend import Legend

_KEPT_TEXTS = 1000


#: the settings a text's glyphs depend on besides its own properties (font lookup, hinting, mathtext)
_TEXT_RC = tuple(k for k in mpl.rcParams if k.split(".")[0] in ("font", "text", "mathtext"))


class _GlyphRecorder:
    """Stands in for the C++ Agg renderer while a text is drawn: passes every call on, and keeps
    the glyph images (``draw_text_image``). Any other call (a mathtext rule) marks the text as
    not replayable."""

    def __init__(self, agg):
        self.agg, self.glyphs, self.replayable = agg, [], True

    def draw_text_image(self, image, x, y, angle, gc):
        self.glyphs.append((np.array(image, copy=True), x, y, angle))
        self.agg.draw_text_image(image, x, y, angle, gc)

    def __getattr__(self, name):
        self.replayable = False
        return getattr(self.agg, name)


class _PanelRenderer(RendererAgg):
    """The panel's Agg renderer: a text drawn again as it was drawn before costs only its pasting.

    With matplotlib's glyph-by-glyph text drawing, texts are most of a full
    draw (about 1 ms per short label: shaping the string, then FreeType
    rendering every glyph at its sub-pixel offset). While the panel draws
    (``drawing()``), this renderer keeps, for each text it draws, the glyph
    images FreeType made, keyed by everything they depend on: the string,
    its font properties, its position and angle in pixels, antialiasing,
    font features and language (and the renderer's size and dpi, fixed for
    a renderer); the ``font.*``, ``text.*`` and ``mathtext.*`` settings
    empty the store when they change. A text drawn with the same key gets
    the same images pasted by the same ``draw_text_image`` calls, in its
    current colour and clip: the pixels of drawing it afresh (tested). It
    also answers matplotlib's per-font height metrics (the ascent, descent
    and line gap that every text layout reads from the font's tables) from
    a store, computed as ``Text._get_layout`` computes them. Texts with
    rules (mathtext fractions, roots) and TeX are drawn as usual. Outside
    ``drawing()`` it is a plain ``RendererAgg``.
    """

    def __init__(self, width, height, dpi):
        super().__init__(width, height, dpi)
        self._texts = collections.OrderedDict()      # key -> glyph images and places, most recent last
        self._heights = {}                           # font properties -> (ascent, descent, line gap)
        self._rc = None
        self._active = False
        self.text_hits = self.text_misses = 0

    def forget_texts(self):
        """Empty the store: every text is laid out and drawn afresh."""
        self._texts.clear()
        self._heights.clear()

    def kept_texts(self):
        """What the store holds, for :meth:`keep_only`."""
        return self._texts.copy(), self._heights.copy(), self._rc

    def keep_only(self, kept):
        """Put the store back as :meth:`kept_texts` found it."""
        texts, heights, self._rc = kept
        self._texts, self._heights = texts.copy(), heights.copy()

    @contextlib.contextmanager
    def drawing(self):
        """Keep and reuse texts for the duration (the figure's dpi is this renderer's)."""
        rc = tuple(repr(mpl.rcParams[k]) for k in _TEXT_RC)
        if rc != self._rc:
            self._texts.clear()
            self._heights.clear()
            self._rc = rc
        self._active = True
        try:
            yield self
        finally:
            self._active = False

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        if not self._active or ismath == "TeX":
            return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        more = None if mtext is None else (mtext.get_fontfeatures(), mtext.get_language())
        key = (s, ismath, tuple(vars(prop).items()), x, y, angle, gc.get_antialiased(), more)
        glyphs = self._texts.get(key)
        if glyphs is not None:
            self.text_hits += 1
            self._texts.move_to_end(key)
            for image, gx, gy, gangle in glyphs:
                self._renderer.draw_text_image(image, gx, gy, gangle, gc)
            return
        self.text_misses += 1
        recorder = _GlyphRecorder(self._renderer)
        self._renderer = recorder
        try:
            super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        finally:
            self._renderer = recorder.agg
        if recorder.replayable:
            self._texts[key] = tuple(recorder.glyphs)
            while len(self._texts) > _KEPT_TEXTS:
                self._texts.popitem(last=False)

    def _get_font_height_metrics(self, prop):
        # read by matplotlib's Text._get_layout when a renderer has it; (None, None, None) falls back
        if not self._active:
            return None, None, None
        key = tuple(vars(prop).items())
        out = self._heights.get(key)
        if out is None:
            out = None, None, None
            font = get_font(fontManager._find_fonts_by_props(prop))
            for table_name, gap_key, ascent_key, descent_key in (
                    ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
                    ("hhea", "lineGap", "ascent", "descent")):
                table = font.get_sfnt_table(table_name)
                if table is None:
                    continue
                units_per_em = font.get_sfnt_table("head")["unitsPerEm"]
                scale = 1 / units_per_em * prop.get_size_in_points() * self.dpi / 72
                out = table[ascent_key] * scale, -table[descent_key] * scale, table[gap_key] * scale
                break
            self._heights[key] = out
        return out


def _legend_extent(leg):
    """A just-drawn legend's window extent: its frame, which ``Legend.draw`` sets to the extent of
    the legend's box (so the box need not be laid out again, as ``get_window_extent`` does)."""
    patch = leg.legendPatch
    return patch.get_bbox().transformed(patch.get_transform())


@contextlib.contextmanager
def _ticks_once(fig):
    """For the duration (one draw of ``fig``), each axis computes its ticks and their labels'
    extents once, not three times.

    ``Axis._update_ticks`` and ``Axis._get_ticklabel_bboxes`` depend only on the
    axis's view limits, locators, formatters and tick properties, none of which
    a figure's draw changes (the view limits are settled at their first use);
    Axis.draw, the axis label's placement and the spines' extents each ask for
    them again. The memo is an attribute of each axis for the duration only.
    """
    axes_axis = [axis for ax in fig.axes for axis in getattr(ax, "_axis_map", {}).values()]
    for axis in axes_axis:
        update, boxes = axis._update_ticks, axis._get_ticklabel_bboxes
        ticks_memo, boxes_memo = [], {}

        def update_once(update=update, memo=ticks_memo):
            if not memo:
                memo.append(update())
            return memo[0]

        def boxes_once(ticks, renderer, boxes=boxes, memo=boxes_memo, ticks_memo=ticks_memo):
            if not (ticks_memo and ticks is ticks_memo[0]):
                return boxes(ticks, renderer)
            if id(renderer) not in memo:
                memo[id(renderer)] = boxes(ticks, renderer)
            return memo[id(renderer)]

        axis._update_ticks, axis._get_ticklabel_bboxes = update_once, boxes_once
    try:
        yield
    finally:
        for axis in axes_axis:
            vars(axis).pop("_update_ticks", None)
            vars(axis).pop("_get_ticklabel_bboxes", None)


class _LegendStore:
    """Each legend's pixels, drawn once and pasted while nothing they depend on changes.

    A legend costs a large part of a full draw (its boxes are laid out again
    at every level of packing), yet in a panel it never changes. A legend drawn
    on the canvas leaves its pixels in a rectangle around its frame (the
    frame's extent, padded by the frame's half line width and 2 px). Kept
    with them: the pixels that were there before, the place it was anchored
    to (the axes or figure box, in pixels), its ``loc``, the renderer's size
    and dpi, and all of matplotlib's settings. Afterwards, every artist of the
    legend (texts, handles, frame, boxes) is marked as drawn: any setter marks
    it stale again. A later draw pastes the kept pixels only if the anchor,
    ``loc``, renderer and settings are the same, no artist of the legend is
    stale, and the pixels there are exactly those it was drawn on: then the
    same drawing calls would make the same pixels. Otherwise it is drawn as
    usual (and kept again). Legends placed at ``loc="best"`` (which depends
    on the data) and legends with a shadow are always drawn.
    """

    def __init__(self):
        self._kept = {}                 # legend -> (context, (r0, r1, c0, c1), before, after)
        self._rc = None
        self.hits = self.misses = 0

    def forget(self):
        self._kept.clear()

    @contextlib.contextmanager
    def pasting(self, fig):
        """For the duration (one draw of ``fig``), its legends are pasted where they can be."""
        rc = dict(dict.items(mpl.rcParams))     # raw values: reading "backend" may switch it
        if rc != self._rc:
            self._kept.clear()
            self._rc = rc
        legends = [leg for leg in (*fig.legends, *(ax.get_legend() for ax in fig.axes))
                   if leg is not None]
        for leg in legends:
            leg.draw = (lambda renderer, leg=leg: self._draw(leg, renderer))
        try:
            yield
        finally:
            for leg in legends:
                vars(leg).pop("draw", None)

    @staticmethod
    def _context(leg, renderer):
        return (renderer.width, renderer.height, renderer.dpi,
                tuple(leg.get_bbox_to_anchor().bounds), leg._loc)

    def _draw(self, leg, renderer):
        if (not leg.get_visible() or leg._loc == 0 or leg.shadow
                or type(renderer) not in (RendererAgg, _PanelRenderer)):
            self._kept.pop(leg, None)
            return Legend.draw(leg, renderer)
        pixels = np.asarray(renderer.buffer_rgba())
        context = self._context(leg, renderer)
        kept = self._kept.get(leg)
        artists = leg.findobj()
        if kept is not None and kept[0] == context and not any(a.stale for a in artists):
            (r0, r1, c0, c1), before, after = kept[1:]
            if np.array_equal(pixels[r0:r1, c0:c1], before):
                pixels[r0:r1, c0:c1] = after
                self.hits += 1
                return
        self.misses += 1
        self._kept.pop(leg, None)
        under = pixels.copy()
        Legend.draw(leg, renderer)
        for a in artists:
            a.stale = False
        box = _legend_extent(leg)
        pad = math.ceil(leg.legendPatch.get_linewidth() * renderer.dpi / 72 / 2) + 2
        h, w = pixels.shape[:2]
        r0, r1 = max(0, math.floor(h - box.y1) - pad), min(h, math.ceil(h - box.y0) + pad)
        c0, c1 = max(0, math.floor(box.x0) - pad), min(w, math.ceil(box.x1) + pad)
        changed = np.any(pixels != under, axis=2)
        changed[r0:r1, c0:c1] = False
        if r0 < r1 and c0 < c1 and not changed.any():        # it drew nothing outside the rectangle
            self._kept[leg] = (context, (r0, r1, c0, c1), under[r0:r1, c0:c1].copy(),
                               pixels[r0:r1, c0:c1].copy())


class _PanelCanvas(FigureCanvasAgg):
    """A FigureCanvasAgg whose renderer is a :class:`_PanelRenderer` and whose ``draw`` lays out
    each axis's ticks once and pastes kept legends (``legends``, a :class:`_LegendStore`)."""

    def __init__(self, figure=None):
        super().__init__(figure)
        self.legends = _LegendStore()

    def get_renderer(self):
        w, h = self.get_width_height(physical=True)
        key = w, h, self.figure.dpi
        if self._lastKey != key:
            self.renderer = _PanelRenderer(w, h, self.figure.dpi)
            self._lastKey = key
        return self.renderer

    def draw(self):
        with _ticks_once(self.figure), self.legends.pasting(self.figure):
            super().draw()


_ADLER_BASE = 65521
_SPLIT_BYTES = 1 << 18          # a picture's rows above this size are compressed in two halves at once
_helper = None                  # the thread that compresses the first half


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                                    # not on Linux
        return os.cpu_count() or 1


def _rows(pixels: np.ndarray) -> np.ndarray:
    """The PNG rows of an (H, W, C) uint8 array: a filter byte (0, "none") and the row's pixels."""
    h, w, c = pixels.shape
    raw = np.empty((h, w * c + 1), np.uint8)
    raw[:, 0] = 0
    # the rows' pixels as an (H, W, C) view of raw, filled a channel at a time: one long strided
    # loop each, four times faster than copying pixel by pixel from a view of an RGBA canvas
    view = np.ndarray((h, w, c), np.uint8, buffer=raw, offset=1, strides=(w * c + 1, c, 1))
    for ch in range(c):
        view[..., ch] = pixels[..., ch]
    return raw


def _deflate(pixels: np.ndarray, last: bool):
    """The PNG rows of ``pixels`` as a raw deflate stream at zlib's fastest level, their Adler-32
    and length. A stream that is not ``last`` ends byte-aligned and open (a sync flush), so that
    another can follow it."""
    data = memoryview(_rows(pixels)).cast("B")
    c = zlib.compressobj(1, zlib.DEFLATED, -15)
    body = c.compress(data) + c.flush(zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)
    return body, zlib.adler32(data), data.nbytes


def _adler32_joined(a1: int, a2: int, len2: int) -> int:
    """The Adler-32 of two byte strings joined, from theirs (``len2``: the second's length):
    A = A1 + A2 - 1 and B = B1 + B2 + len2 (A1 - 1), modulo 65521."""
    lo1, hi1, lo2, hi2 = a1 & 0xFFFF, a1 >> 16, a2 & 0xFFFF, a2 >> 16
    lo = (lo1 + lo2 - 1) % _ADLER_BASE
    hi = (hi1 + hi2 + len2 * (lo1 - 1)) % _ADLER_BASE
    return lo | hi << 16


def _zlib_stream(pixels: np.ndarray) -> bytes:
    """The PNG rows of ``pixels`` as one zlib stream at the fastest level (78 01). On two cores the
    two halves are packed and compressed at once (numpy and zlib let go of the GIL), the
    second half's deflate stream following the first's."""
    global _helper
    if pixels.nbytes < _SPLIT_BYTES or _cores() < 2:
        body, adler, _ = _deflate(pixels, True)
        return b"\x78\x01" + body + struct.pack(">I", adler)
    if _helper is None:
        _helper = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="armlib-png")
    k = pixels.shape[0] // 2
    first = _helper.submit(_deflate, pixels[:k], False)
    body2, adler2, n2 = _deflate(pixels[k:], True)
    body1, adler1, _ = first.result()
    return b"\x78\x01" + body1 + body2 + struct.pack(">I", _adler32_joined(adler1, adler2, n2))


def png_bytes(pixels: np.ndarray) -> bytes:
    """A PNG of an (H, W, 3|4) uint8 array: no row filter, zlib's fastest level.

    Plots are mostly flat colour, where the unfiltered rows compress about as
    well as Pillow's adaptive filters, at half the encoding time.
    """
    h, w, c = pixels.shape

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", w, h, 8, 2 if c == 3 else 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", _zlib_stream(pixels))
            + chunk(b"IEND", b""))
