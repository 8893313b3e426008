"""Gain sliders that re-simulate and redraw one matplotlib figure in place.

A notebook builds its figure once at the default gains (without showing it:
the panel shows it, so it would appear twice), then wraps it; the panel is the
last expression of its cell:

    panel = GainPanel(fig, redraw, K_D=slider(10, 1, 50), Lambda=slider(5, 1, 20))
    panel

``redraw(**values)`` re-simulates and updates the figure's artists
(``line.set_data``, ``text.set_text`` ...) rather than building a new figure.

One output, two renderings. The displayed panel carries the live widget view
(sliders and a PNG image, for a running kernel: JupyterLab shows it) and, when
the book is built (``armlib.notebook.frames``; the book's Sphinx extension sets
``ARMLIB_FRAMES=1`` for its kernels), an HTML panel of precomputed frames,
each rendered by this panel's own ``redraw`` and drawing code. The book's
configuration takes the widget view out of the HTML ranking, so the static
page shows the precomputed panel; no notebook change is needed for either.

Drawing. The panel renders the figure with one kept Agg canvas at ``density``
times the CSS size (2x: sharp text on high-density screens) into an
``ipywidgets.Image``, and blits: a kept picture of the figure without its
data artists (axes, ticks, labels, legends: what ``_static_key`` describes)
is restored, and every data artist (lines, patches, collections, texts,
images of the axes and of the figure) is drawn over it, in matplotlib's own
order, with the legends' pixels pasted back on top. The kept picture is drawn
again only when something it depends on changes (an axis limit, a label, a
locator), and the last few of them are kept, so a move back to an earlier
scale needs no new drawing. Every picture has this one make-up whatever the
history of moves, so a blitted picture has exactly the pixels of a full draw
of the same state (tested). The canvas (:mod:`armlib.notebook.drawing`) keeps what
a full draw would draw again unchanged: the glyph images of every text, and
each legend's pixels, pasted where and as they were, and it lays each axis's
ticks out once per draw: matplotlib's pixels, at about half the cost.
``steady_ylim`` rescales an axis only when the
data leaves it or shrinks to a small part of it. ``python -m armlib.tools.bench``
measures blitted and full-draw moves for each chapter (the target is 100 ms).
"""

from __future__ import annotations

import collections
import contextlib
import html
import math
import time

import ipywidgets as widgets
import numpy as np
from matplotlib.ticker import MaxNLocator

from . import frames as _frames
from .drawing import _legend_extent, _PanelCanvas, png_bytes

__all__ = ["GainPanel", "slider", "log_slider", "steady_ylim"]

_KEPT_BACKGROUNDS = 6


#: the label at its own width: JupyterLab's default (80 px) cuts "k [N m s/rad]" to "k [N m s/..."
LABEL_STYLE = {"description_width": "initial"}


def slider(value, min, max, step=None, description=None, **kw):
    """A FloatSlider that reports only finished moves (``continuous_update=False``), its label
    never cut (:data:`LABEL_STYLE`, unless ``style`` is given)."""
    step = (max - min) / 100 if step is None else step
    kw.setdefault("style", dict(LABEL_STYLE))
    return widgets.FloatSlider(value=value, min=min, max=max, step=step, description=description or "",
                               continuous_update=False, readout_format=".3g", **kw)


def log_slider(value, min, max, description=None, **kw):
    """A FloatLogSlider between min and max (both > 0), its label never cut, as :func:`slider`'s."""
    if not 0 < min < max:
        raise ValueError(f"log_slider needs 0 < min < max, got min={min}, max={max}")
    kw.setdefault("style", dict(LABEL_STYLE))
    return widgets.FloatLogSlider(value=value, base=10, min=math.log10(min), max=math.log10(max),
                                  step=0.05, description=description or "", continuous_update=False,
                                  readout_format=".3g", **kw)


def steady_ylim(ax, fill: float = 0.4, nbins: int = 5) -> bool:
    """Fit the y-limits of a linear axis to its data, with hysteresis.

    The limits are kept while the data lies inside them and spans at least
    ``fill`` of their height; otherwise they become the round tick values
    (``MaxNLocator(nbins)``) just enclosing the data. Returns True when the
    limits changed. All of the axes' data counts (``ax.relim()``), lines from
    ``axhline`` included.

    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> line, = ax.plot([0, 1], [0.0, 0.93])
    >>> _ = ax.set_ylim(0.0, 5.0)                  # the data fills 0.19 of this: too little
    >>> ylim = lambda: tuple(float(v) for v in ax.get_ylim())
    >>> steady_ylim(ax), ylim()
    (True, (0.0, 1.0))
    >>> line.set_ydata([0.0, 0.81]); steady_ylim(ax), ylim()   # still fits: kept
    (False, (0.0, 1.0))
    >>> line.set_ydata([0.0, 0.21]); steady_ylim(ax), ylim()   # fills too little: shrunk
    (True, (0.0, 0.25))
    >>> plt.close(fig)
    """
    if not 0 < fill < 1:
        raise ValueError(f"steady_ylim: fill must lie in (0, 1), got {fill}")
    if ax.get_yscale() != "linear":
        raise ValueError(f"steady_ylim works on a linear y-axis, this one is {ax.get_yscale()!r}")
    ax.relim()
    lo, hi = ax.dataLim.intervaly
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return False                                   # no data (or non-finite data): leave the limits alone
    y0, y1 = ax.get_ylim()
    if y0 <= lo and hi <= y1 and (hi - lo) >= fill * (y1 - y0):
        return False
    if hi - lo <= 1e-12 * max(1.0, abs(hi)):
        lo, hi = lo - 0.5 * max(1.0, abs(lo)), hi + 0.5 * max(1.0, abs(hi))
    ticks = MaxNLocator(nbins).tick_values(lo, hi)
    below, above = ticks[ticks <= lo], ticks[ticks >= hi]
    new = (float(below.max()) if below.size else lo, float(above.min()) if above.size else hi)
    ax.set_ylim(*new)
    return new != (y0, y1)


def _data_artists(owner, groups):
    """The owner's data artists (members of ``groups``) in matplotlib's drawing order."""
    members = {id(a) for group in groups for a in group}
    found = [a for a in owner.get_children() if id(a) in members]
    return sorted(found, key=lambda a: a.get_zorder())       # stable: insertion order among equals


def _layers(fig):
    """Per axes (in drawing order) its data artists, then the figure's own: what every picture redraws."""
    axes = sorted(fig.axes, key=lambda a: a.get_zorder())
    per_axes = [(ax, _data_artists(ax, (ax.lines, ax.patches, ax.collections, ax.texts, ax.images,
                                         ax.artists))) for ax in axes]
    own = _data_artists(fig, (fig.lines, fig.patches, fig.texts, fig.images, fig.artists))
    return per_axes, own


def _legend_key(leg):
    return None if leg is None else (leg, leg.get_visible(), tuple(t.get_text() for t in leg.get_texts()))


def _static_key(fig, axes):
    """Everything the kept picture (the figure without its data artists) depends on.

    Locators, formatters and legends enter as the objects themselves (compared
    by identity, and kept alive by the key, so a new object can never pass
    for an old one that happened to live at the same address).
    """
    key = [tuple(fig.get_size_inches()), fig.dpi, tuple(fig.get_facecolor()),
           tuple(_legend_key(leg) for leg in fig.legends)]
    for ax in axes:
        axes_key = [ax, ax.get_visible(), ax.get_position().bounds, ax.get_xlim(), ax.get_ylim(),
                    ax.get_xscale(), ax.get_yscale(), ax.get_xlabel(), ax.get_ylabel(),
                    ax.get_title("left"), ax.get_title(), ax.get_title("right"), ax.axison]
        for axis in (ax.xaxis, ax.yaxis):
            axes_key += [axis.get_major_locator(), axis.get_minor_locator(),
                         axis.get_major_formatter(), axis.get_minor_formatter()]
        axes_key.append(_legend_key(ax.get_legend()))
        key.append(tuple(axes_key))
    return tuple(key)


def _describe(values, sliders) -> str:
    return ", ".join(f"{sliders[n].description or n} = {_readout(sliders[n], v)}" for n, v in values.items())


def _readout(s, value) -> str:
    """The value as the slider's readout format gives it (Python's reading; 1000, not 1e+03)."""
    fmt = getattr(s, "readout_format", None) or ".3g"
    try:
        text = format(value, fmt)
    except (TypeError, ValueError):
        text = f"{value:.3g}" if isinstance(value, float) else str(value)
    if "e+" in text and abs(float(text)) < 1e15:
        text = np.format_float_positional(float(text), trim="-")
    return text


class GainPanel:
    """Sliders bound to ``redraw(**values)`` on a reused figure.

    Arguments: ``dpi`` is the figure's size on screen in CSS pixels per
    inch, ``density`` how many image pixels go to a CSS pixel (2: sharp
    text on high-density screens); ``blit=False`` draws the whole figure on
    every update. For the static book (``armlib.notebook.frames``): ``frames``
    (None: when ``ARMLIB_FRAMES=1``, as in the book build; True/False
    force it), ``positions`` per slider (>= 9), and ``grid``, a pair of slider
    names that also get every combination of ``grid_positions`` (>= 7) of
    their values.

    Attributes: ``sliders`` (name -> widget), ``image`` (the PNG view),
    ``status`` (why the last move failed, if it did), ``widget`` (the whole
    panel), ``last_ms`` (the last update, value change to new PNG, in ms),
    split into ``last_redraw_ms`` (``redraw``: simulation and artist updates)
    and ``last_png_ms`` (figure to PNG); ``last_full_draw`` (whether that PNG
    needed a new kept picture, or was blitted) and ``full_draws`` (how many
    updates so far drew one).

    A move that fails (``redraw`` or the drawing raises) is reported in the
    status line with the gains that failed, and the sliders go back to the
    last gains that drew, whose figure is shown again: readouts and figure
    always agree.
    """

    def __init__(self, fig, redraw, dpi: float = 72, blit: bool = True, density: float = 2,
                 frames=None, positions: int = _frames.MIN_POSITIONS, grid=None,
                 grid_positions: int = _frames.MIN_GRID, **sliders):
        if not sliders:
            raise ValueError("GainPanel needs at least one slider")
        if not callable(redraw):
            raise ValueError(f"GainPanel: redraw must be callable, got {type(redraw).__name__}")
        for label, v in (("dpi", dpi), ("density", density)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"GainPanel: {label} must be a positive number, got {v!r}")
        _frames.wanted(frames)                                   # checks the flag
        if isinstance(positions, bool) or not isinstance(positions, int) or positions < _frames.MIN_POSITIONS:
            raise ValueError(f"GainPanel: positions must be an integer >= {_frames.MIN_POSITIONS}, "
                             f"got {positions!r}")
        if (isinstance(grid_positions, bool) or not isinstance(grid_positions, int)
                or not _frames.MIN_GRID <= grid_positions <= positions):
            raise ValueError(f"GainPanel: grid_positions must be an integer from {_frames.MIN_GRID} to "
                             f"positions ({positions}), got {grid_positions!r}")
        if grid is not None and (isinstance(grid, str) or len(tuple(grid)) != 2 or len(set(grid)) != 2
                                 or any(g not in sliders for g in grid)):
            raise ValueError(f"GainPanel: grid must be two different slider names of {list(sliders)}, "
                             f"got {grid!r}")
        self.fig = fig
        self.redraw_fn = redraw
        self.dpi, self.density, self.blit = dpi, density, blit
        self.frames, self.positions, self.grid, self.grid_positions = frames, positions, grid, grid_positions
        self.sliders = sliders
        for name, s in sliders.items():
            if not s.description:
                s.description = name
            s.observe(self._changed, names="value")
        w, h = fig.get_size_inches() * dpi
        self.css_size = (round(w), round(h))
        self.image = widgets.Image(format="png", width=str(self.css_size[0]))
        self.status = widgets.HTML()
        row = widgets.HBox(list(sliders.values()), layout=widgets.Layout(flex_flow="row wrap"))
        self.widget = widgets.VBox([row, self.status, self.image])
        self.last_ms = self.last_redraw_ms = self.last_png_ms = float("nan")
        self.last_full_draw, self.full_draws, self.updates = True, 0, 0
        self._agg = None
        self._kept = collections.OrderedDict()   # static key -> (picture, legend pixels), most recent last
        self._shown = None                       # the values of the figure on show
        self._holding = False                    # True while the panel sets its own sliders back
        self.update()

    @property
    def pixel_dpi(self) -> float:
        """The dpi of the rendered picture: CSS pixels per inch times the density."""
        return self.dpi * self.density

    def invalidate(self):
        """Forget the kept pictures and legends: the next update draws the whole figure.

        Needed only after changing the figure outside ``redraw`` in a way the
        panel cannot see (``_static_key`` lists what it does see; a legend
        changed in place, not through its setters).
        """
        self._kept.clear()
        if self._agg is not None:
            self._agg.legends.forget()

    def values(self) -> dict:
        return {name: s.value for name, s in self.sliders.items()}

    def _changed(self, _change):
        if not self._holding:
            self.update()

    def update(self):
        """Re-simulate, redraw the artists, refresh the image (and time it).

        Any exception of ``redraw`` or of the drawing is caught and reported
        in ``status``; the sliders then go back to the values on show.
        """
        values = self.values()
        t0 = time.perf_counter()
        t1 = None
        try:
            self.redraw_fn(**values)
            t1 = time.perf_counter()
            png = self.png()
        except Exception as exc:  # a bad slider combination, or an artist that cannot be drawn
            self._failed(values, exc, "redraw" if t1 is None else "drawing")
        else:
            t2 = time.perf_counter()
            self.image.value = png
            self.image.layout.visibility = "visible"
            self._shown = values
            self.status.value = ""
            self.last_redraw_ms, self.last_png_ms = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        self.last_ms = (time.perf_counter() - t0) * 1e3
        self.updates += 1

    def _set_quietly(self, values):
        """Set the sliders to ``values`` without the update each change would fire."""
        self._holding = True
        try:
            for name, v in values.items():
                self.sliders[name].value = v
        finally:
            self._holding = False

    def _failed(self, values, exc, stage):
        self.invalidate()                        # a draw that raised may have left the canvas half done
        self.last_redraw_ms = self.last_png_ms = float("nan")
        msg = f"{_describe(values, self.sliders)}: {stage} failed: {type(exc).__name__}: {exc}"
        back = self._shown
        if back is not None and back != values:
            self._set_quietly(back)
            try:
                self.redraw_fn(**back)
                self.image.value = self.png()
                msg += f". The sliders are back at {_describe(back, self.sliders)}."
            except Exception as exc2:
                self.invalidate()
                self.image.layout.visibility = "hidden"
                self._shown = None
                msg += f". Going back failed too ({type(exc2).__name__}: {exc2}); no figure is shown."
        else:
            self.image.layout.visibility = "hidden"   # no figure that matches the readouts
            self._shown = None
            msg += ". No figure is shown."
        self.status.value = f"<span style='color:#b00'>{html.escape(msg)}</span>"

    def arrow_moves(self, name: str, count: int) -> list:
        """``count`` presses of ArrowRight on slider ``name``, as ``(name, value)`` moves.

        Each press moves one step up from the slider's current value (for a
        log slider, one step of the exponent); once a press would pass the top,
        the presses go the same number of steps below the start instead.
        """
        if name not in self.sliders:
            raise ValueError(f"arrow_moves: no slider {name!r}; the panel has {list(self.sliders)}")
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise ValueError(f"arrow_moves: count must be a positive integer, got {count!r}")
        s = self.sliders[name]
        log = isinstance(s, widgets.FloatLogSlider)
        v0, hi = (math.log10(s.value), s.max) if log else (s.value, s.max)
        out = []
        for k in range(1, count + 1):
            v = v0 + k * s.step
            v = v if v <= hi else v0 - k * s.step
            out.append((name, 10 ** v if log else v))
        return out

    def time_moves(self, moves, restore: bool = True, full_draw: bool = False,
                   fresh_texts: bool = False) -> dict:
        """Move sliders one at a time, as a reader would, and time each update.

        ``moves`` is a sequence of ``(name, value)``. Each move is timed from
        setting the value to the new PNG in the panel's image: wall clock
        (``ms``) and this process's CPU time (``cpu_ms``, what the wall time
        would be on an idle machine), with ``redraw_ms``/``png_ms`` and whether
        the figure was drawn in full or blitted. With ``full_draw``, the kept
        pictures are forgotten before each move, so that every move draws the
        whole figure, as a move that rescales an axis does; texts drawn before
        at the same place (axis labels, tick labels) are pasted from the
        canvas's store, and so are the legends. With ``fresh_texts`` too, the
        store of texts is emptied before each move: every text is laid out and
        rendered afresh, as if every tick label had moved (an upper bound).
        Returns the medians (``median_ms``, ``cpu_ms``, ``redraw_ms``,
        ``png_ms``), ``blit_ms`` and ``full_ms`` (medians over the blitted and
        the fully drawn moves, NaN when there were none), their counts,
        ``max_ms``, the per-move records and the error messages of moves that
        failed. With ``restore``, the panel is then put back as it was:
        sliders, axes limits, picture and the canvas's store of texts (so that
        the moves timed next are timed as if first).

        Raises ValueError for an unknown slider name or a move that does not
        change its slider's value (the widget fires no update, so there is
        nothing to time).
        """
        if fresh_texts and not full_draw:
            raise ValueError("time_moves: fresh_texts=True needs full_draw=True (a blitted move "
                             "draws only the data artists' texts)")
        renderer = getattr(self._agg, "renderer", None)          # the panel's, at its dpi
        texts = renderer.kept_texts() if renderer is not None else None
        start, records = self._snapshot(), []
        try:
            for k, (name, value) in enumerate(moves):
                if name not in self.sliders:
                    raise ValueError(f"time_moves: move {k} names slider {name!r}; "
                                     f"the panel has {list(self.sliders)}")
                if full_draw:
                    self._kept.clear()
                    if fresh_texts and renderer is not None:
                        renderer.forget_texts()
                n0, t0, c0 = self.updates, time.perf_counter(), time.process_time()
                self.sliders[name].value = value
                wall, cpu = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
                if self.updates == n0:
                    raise ValueError(f"time_moves: move {k} ({name} = {value!r}) leaves the slider at "
                                     f"{self.sliders[name].value!r}, so nothing is redrawn")
                records.append(dict(name=name, value=value, ms=wall, cpu_ms=cpu,
                                    redraw_ms=self.last_redraw_ms, png_ms=self.last_png_ms,
                                    full_draw=self.last_full_draw, error=self.status.value))
        finally:
            if restore:
                self._restore(start)
                if texts is not None and self._agg.renderer is renderer:
                    renderer.keep_only(texts)
        if not records:
            raise ValueError("time_moves needs at least one move")

        def med(key, rows):
            return float(np.median([r[key] for r in rows])) if rows else float("nan")
        full = [r for r in records if r["full_draw"]]
        blit = [r for r in records if not r["full_draw"]]
        return dict(median_ms=med("ms", records), cpu_ms=med("cpu_ms", records),
                    redraw_ms=med("redraw_ms", records), png_ms=med("png_ms", records),
                    blit_ms=med("ms", blit), full_ms=med("ms", full), blits=len(blit), full_draws=len(full),
                    max_ms=max(r["ms"] for r in records), moves=len(records), records=records,
                    errors=[r["error"] for r in records if r["error"]])

    # ------------------------------------------------------------------ drawing
    @contextlib.contextmanager
    def _agg_canvas(self):
        """The kept Agg canvas (a :class:`_PanelCanvas`, whatever the figure's own canvas), attached
        to the figure at the panel's pixel dpi, its renderer keeping texts, for the duration."""
        fig, shown = self.fig, self.fig.canvas
        if self._agg is None:
            agg = self._agg = _PanelCanvas(fig)  # attaches itself to fig
        else:
            agg = self._agg
            fig.set_canvas(agg)
        dpi = fig.dpi
        try:
            if dpi != self.pixel_dpi:
                fig.set_dpi(self.pixel_dpi)
            with agg.get_renderer().drawing():
                yield agg
        finally:
            if fig.dpi != dpi:
                fig.set_dpi(dpi)
            fig.set_canvas(shown)

    def render(self) -> np.ndarray:
        """The figure as it stands, as the panel draws it: an (H, W, 3) uint8 array (4 if transparent).

        ``fig.canvas`` and ``fig.dpi`` are restored afterwards, so the figure
        displays as before. The array is a copy.
        """
        with self._agg_canvas() as agg:
            return self._drawn(agg).copy()

    def _drawn(self, agg) -> np.ndarray:
        """Draw the figure on ``agg``; its pixels as a view of the canvas (RGB if opaque)."""
        self._draw(agg)
        rgba = np.asarray(agg.buffer_rgba())
        return rgba[..., :3] if self.fig.get_facecolor()[3] == 1 else rgba

    def png(self) -> bytes:
        """The figure as PNG at ``pixel_dpi``, drawn by an Agg canvas kept for the panel's lifetime.

        ``fig.savefig`` would cost about twice as much per move: on an
        inline-backend figure it makes a new renderer every time (so every tick
        label's layout is computed afresh), and with a layout engine it draws
        the figure twice. The fastest zlib level: the PNG only travels to the page.

        The picture differs from ``savefig`` only where a data artist crosses
        a spine or a tick (it is drawn above them) and under a legend, which
        hides the data artists completely (as with ``framealpha=1``).
        """
        with self._agg_canvas() as agg:
            return png_bytes(self._drawn(agg))      # render()'s pixels, without its copy

    def _draw(self, agg):
        fig = self.fig
        per_axes, own = _layers(fig)
        axes = [ax for ax, _ in per_axes]
        key = _static_key(fig, axes)
        kept = self._kept.get(key) if self.blit else None
        if kept is None:
            self.last_full_draw, self.full_draws = True, self.full_draws + 1
            if not self.blit:
                agg.draw()
                return
            kept = self._keep_background(agg, fig, per_axes, own)
        else:
            self._kept.move_to_end(key)
            self.last_full_draw = False
        picture, legend_pixels = kept
        renderer = agg.get_renderer()
        agg.restore_region(picture)
        for _, artists in per_axes:
            for a in artists:
                a.draw(renderer)
        for region in legend_pixels:
            agg.restore_region(region)
        for a in own:
            a.draw(renderer)

    def _keep_background(self, agg, fig, per_axes, own):
        """Draw the figure without its data artists and keep the picture (and the legends' pixels)."""
        data = [a for _, artists in per_axes for a in artists] + own
        hidden = [a for a in data if not a.get_animated()]
        for a in hidden:
            a.set_animated(True)
        try:
            agg.draw()
        finally:
            for a in hidden:
                a.set_animated(False)
        picture = agg.copy_from_bbox(fig.bbox)
        # a legend stays above the data of its axes: its pixels (box and what lies under it) are
        # pasted back after them, so it is never drawn again (legends are most of a blit's cost)
        legends = [ax.get_legend() for ax, _ in per_axes if ax.get_legend() is not None]
        legend_pixels = [agg.copy_from_bbox(_legend_extent(leg).padded(1))
                         for leg in legends if leg.get_visible()]
        axes = [ax for ax, _ in per_axes]
        kept = (picture, legend_pixels)
        self._kept[_static_key(fig, axes)] = kept       # the key after the draw: layouts move axes
        while len(self._kept) > _KEPT_BACKGROUNDS:
            self._kept.popitem(last=False)
        return kept

    # ------------------------------------------------------------ static book
    def _snapshot(self):
        """The values on show and every axes' limits (and autoscale flags): what ``_restore`` needs."""
        limits = {ax: (ax.get_xlim(), ax.get_ylim(), ax.get_autoscalex_on(), ax.get_autoscaley_on())
                  for ax in self.fig.axes}
        return self.values(), limits

    def _back_to(self, snapshot):
        """``redraw`` at the snapshot's values, then its axes limits (which ``steady_ylim`` may have kept)."""
        values, limits = snapshot
        self.redraw_fn(**values)
        for ax, (xlim, ylim, autox, autoy) in limits.items():
            ax.set_xlim(xlim, auto=None)
            ax.set_ylim(ylim, auto=None)
            ax.set_autoscalex_on(autox)
            ax.set_autoscaley_on(autoy)

    def _restore(self, snapshot):
        """Put sliders, figure and picture back as they were at the snapshot."""
        values = snapshot[0]
        self._set_quietly(values)
        try:
            self._back_to(snapshot)
            png = self.png()
        except Exception as exc:
            self._failed(values, exc, "going back")
            return
        self.image.value = png
        self.image.layout.visibility = "visible"
        self._shown = values
        self.status.value = ""

    def frame(self, values: dict) -> np.ndarray:
        """The picture this panel shows when moved from its defaults straight to ``values``.

        The defaults are the values on show when the precomputed frames are
        made (``static_html``); the figure is first put back in that state
        (``redraw`` at the defaults, then the axes limits as they were), so
        that a frame does not depend on the frames drawn before it.
        """
        if self._defaults is None:
            raise ValueError("GainPanel.frame is for use inside static_html")
        self._back_to(self._defaults)
        self.redraw_fn(**values)
        return self.render()

    _defaults = None

    def axes_for_frames(self) -> list:
        """The sliders as ``armlib.notebook.frames.Axis``: positions over each live range, with the defaults."""
        out = []
        grid = tuple(self.grid or ())
        for name, s in self.sliders.items():
            log = isinstance(s, widgets.FloatLogSlider)
            if log and getattr(s, "base", 10) != 10:
                raise ValueError(f"GainPanel frames: slider {name!r} is a log slider of base {s.base}; "
                                 "only 10 is supported")
            if not all(hasattr(s, k) for k in ("min", "max", "step", "value")):
                raise ValueError(f"GainPanel frames: slider {name!r} ({type(s).__name__}) "
                                 "has no numeric range")
            step = float(s.step) if s.step else None
            pos = _frames.positions(s.min, s.max, s.value, self.positions, step=step, log=log)
            if len(pos) < _frames.MIN_POSITIONS:
                raise ValueError(f"GainPanel frames: slider {name!r} has only {len(pos)} distinct positions "
                                 f"(its step {s.step} is too coarse for {self.positions})")
            if isinstance(s, widgets.IntSlider):
                pos = sorted({int(round(v)) for v in pos})
            default = pos.index(s.value)
            # a grid slider's grid values are some of its own values, so the controls stay evenly spaced
            on_grid = _frames.spread(len(pos), default, self.grid_positions) if name in grid else ()
            out.append(_frames.Axis(name=name, label=s.description or name, values=tuple(pos),
                                    texts=tuple(_readout(s, v) for v in pos), default=default, grid=on_grid))
        return out

    def static_html(self) -> str:
        """The precomputed panel (``armlib.notebook.frames.static_panel``), rendered by this panel's ``redraw``.

        Afterwards the panel is back at the values it showed before.
        """
        axes = self.axes_for_frames()
        start = self.values()
        if self._shown != start:
            raise ValueError(f"GainPanel: no figure on show at {_describe(start, self.sliders)} "
                             f"({self.status.value}), so there are no defaults to make frames from")
        self._defaults = self._snapshot()
        try:
            return _frames.static_panel(axes, self.frame, grids=[tuple(self.grid)] if self.grid else [],
                                        css_size=self.css_size, title="The panel's figure")
        finally:
            snapshot, self._defaults = self._defaults, None
            self._restore(snapshot)

    def _repr_mimebundle_(self, include=None, exclude=None, **kwargs):
        bundle = self.widget._repr_mimebundle_(include=include, exclude=exclude, **kwargs)
        if _frames.wanted(self.frames):
            bundle = dict(bundle or {})
            bundle["text/html"] = self.static_html()
        return bundle
