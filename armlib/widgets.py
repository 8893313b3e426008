"""Gain sliders that re-simulate and redraw one matplotlib figure in place.

A notebook builds its figure once, draws the default gains as an ordinary
cell output (what the static book shows), then wraps it:

    panel = GainPanel(fig, redraw, K_D=slider(10, 1, 50), Lambda=slider(5, 1, 20))
    panel            # sliders + live image, for a running kernel

``redraw(**values)`` re-simulates and updates the figure's artists
(``line.set_data``, ``text.set_text`` ...) rather than building a new figure.
The panel renders the figure to PNG into an ``ipywidgets.Image`` with one kept
Agg canvas, and blits: the artists that ``redraw`` changed are drawn over a
kept picture of the rest of the figure (axes, ticks, labels), which is drawn
again only when something in it changes (an axis limit, a label, a new
artist). Tick labels are most of the cost of a full draw, so a move that only
changes data costs the simulation plus a few milliseconds. ``steady_ylim``
rescales an axis only when the data leaves it or shrinks to a small part of
it, which keeps most moves on the blitting path and keeps one scale while a
reader compares gains. ``python -m armlib.bench`` measures a move for each
chapter (the target is 100 ms).
"""

from __future__ import annotations

import contextlib
import io
import math
import time

import ipywidgets as widgets
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text
from matplotlib.ticker import MaxNLocator
from PIL import Image

__all__ = ["GainPanel", "slider", "log_slider", "steady_ylim"]


def slider(value, min, max, step=None, description=None, **kw):
    """A FloatSlider that reports only finished moves (``continuous_update=False``)."""
    step = (max - min) / 100 if step is None else step
    return widgets.FloatSlider(value=value, min=min, max=max, step=step, description=description or "",
                               continuous_update=False, readout_format=".3g", **kw)


def log_slider(value, min, max, description=None, **kw):
    """A FloatLogSlider between min and max (both > 0)."""
    if not 0 < min < max:
        raise ValueError(f"log_slider needs 0 < min < max, got min={min}, max={max}")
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


def _leaves(fig):
    """The artists a ``redraw`` updates: every axes' lines, patches, texts, ... and the figure's own."""
    for ax in fig.axes:
        for group in (ax.lines, ax.patches, ax.collections, ax.texts, ax.images, ax.artists):
            yield from group
    for group in (fig.lines, fig.patches, fig.texts, fig.images, fig.artists):
        yield from group


def _static_key(fig, leaves):
    """Everything a kept background picture depends on besides the leaf artists' own contents.

    Artists, locators, formatters and legends enter as the objects themselves
    (compared by identity, and kept alive by the key, so a new object can never
    pass for an old one that happened to live at the same address).
    """
    key = [tuple(fig.get_size_inches()), fig.dpi, tuple(a for a in leaves if a.get_visible())]
    for ax in fig.axes:
        axes_key = [ax.get_visible(), ax.get_position().bounds, ax.get_xlim(), ax.get_ylim(),
                    ax.get_xscale(), ax.get_yscale(), ax.get_xlabel(), ax.get_ylabel(),
                    ax.get_title("left"), ax.get_title(), ax.get_title("right")]
        for axis in (ax.xaxis, ax.yaxis):
            axes_key += [axis.get_major_locator(), axis.get_minor_locator(),
                         axis.get_major_formatter(), axis.get_minor_formatter()]
        leg = ax.get_legend()
        axes_key.append(None if leg is None else (leg, tuple(t.get_text() for t in leg.get_texts())))
        key.append(tuple(axes_key))
    key.append(tuple((leg, tuple(t.get_text() for t in leg.get_texts())) for leg in fig.legends))
    return tuple(key)


class GainPanel:
    """Sliders bound to ``redraw(**values)`` on a reused figure.

    Attributes: ``sliders`` (name -> widget), ``image`` (the PNG view),
    ``status`` (an error of the last ``redraw``, if any), ``widget`` (the whole
    panel), ``last_ms`` (the last update, value change to new PNG, in ms),
    split into ``last_redraw_ms`` (``redraw``: simulation and artist updates)
    and ``last_png_ms`` (figure to PNG); ``last_full_draw`` (whether that PNG
    needed a full draw, or was blitted) and ``full_draws`` (how many updates
    so far drew the whole figure). ``blit=False`` draws the whole figure on
    every update.
    """

    def __init__(self, fig, redraw, dpi: float = 72, blit: bool = True, **sliders):
        if not sliders:
            raise ValueError("GainPanel needs at least one slider")
        if not callable(redraw):
            raise ValueError(f"GainPanel: redraw must be callable, got {type(redraw).__name__}")
        self.fig = fig
        self.redraw_fn = redraw
        self.dpi = dpi
        self.blit = blit
        self.sliders = sliders
        for name, s in sliders.items():
            if not s.description:
                s.description = name
            s.observe(self._changed, names="value")
        self.image = widgets.Image(format="png")
        self.status = widgets.HTML()
        self.widget = widgets.VBox([widgets.HBox(list(sliders.values()), layout=widgets.Layout(flex_flow="row wrap")),
                                    self.status, self.image])
        self.last_ms = self.last_redraw_ms = self.last_png_ms = float("nan")
        self.last_full_draw, self.full_draws, self.updates = True, 0, 0
        self._agg = None
        self._bg = self._bg_key = None          # kept background picture and what it depends on
        self._dynamic: list = []                 # artists drawn over it, in drawing order
        self._legend_pixels: list = []           # legends' pixels, pasted over the artists of their axes
        if blit:
            with self._agg_canvas() as agg:      # a clean start: afterwards only what redraw changes is stale
                agg.draw()
        self.update()

    def invalidate(self):
        """Forget the kept background: the next update draws the whole figure.

        Needed only after changing the figure outside ``redraw`` in a way the
        panel cannot see (``_static_key`` lists what it does see).
        """
        self._bg = self._bg_key = None

    def values(self) -> dict:
        return {name: s.value for name, s in self.sliders.items()}

    def _changed(self, _change):
        self.update()

    def update(self):
        """Re-simulate, redraw the artists, refresh the image (and time it)."""
        t0 = time.perf_counter()
        try:
            self.redraw_fn(**self.values())
            msg = ""
        except Exception as exc:  # a bad slider combination: its error is shown above the figure
            msg = f"<span style='color:#b00'>{type(exc).__name__}: {exc}</span>"
        t1 = time.perf_counter()
        png = self.png()
        t2 = time.perf_counter()
        self.image.value = png
        self.last_redraw_ms, self.last_png_ms = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        self.last_ms = (time.perf_counter() - t0) * 1e3
        self.status.value = msg
        self.updates += 1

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

    def time_moves(self, moves, restore: bool = True) -> dict:
        """Move sliders one at a time, as a reader would, and time each update.

        ``moves`` is a sequence of ``(name, value)``. Each move is timed from
        setting the value to the new PNG in the panel's image: wall clock
        (``ms``) and this process's CPU time (``cpu_ms``, what the wall time
        would be on an idle machine), with ``redraw_ms``/``png_ms`` and whether
        the figure was drawn in full or blitted. Returns the medians
        (``median_ms``, ``cpu_ms``, ``redraw_ms``, ``png_ms``), ``blit_ms`` and
        ``full_ms`` (medians over the blitted and the fully drawn moves, NaN
        when there were none), their counts, ``max_ms``, the per-move records
        and the error messages of moves whose ``redraw`` failed. With
        ``restore``, the sliders are then set back to where they were.

        Raises ValueError for an unknown slider name or a move that does not
        change its slider's value (the widget fires no update, so there is
        nothing to time).
        """
        start, records = self.values(), []
        try:
            for k, (name, value) in enumerate(moves):
                if name not in self.sliders:
                    raise ValueError(f"time_moves: move {k} names slider {name!r}; the panel has {list(self.sliders)}")
                n0, t0, c0 = self.updates, time.perf_counter(), time.process_time()
                self.sliders[name].value = value
                wall, cpu = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
                if self.updates == n0:
                    raise ValueError(f"time_moves: move {k} ({name} = {value!r}) leaves the slider at "
                                     f"{self.sliders[name].value!r}, so nothing is redrawn")
                records.append(dict(name=name, value=self.sliders[name].value, ms=wall, cpu_ms=cpu,
                                    redraw_ms=self.last_redraw_ms, png_ms=self.last_png_ms,
                                    full_draw=self.last_full_draw, error=self.status.value))
        finally:
            if restore:
                for name, value in start.items():
                    self.sliders[name].value = value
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

    @contextlib.contextmanager
    def _agg_canvas(self):
        """The kept Agg canvas, attached to the figure at the panel's dpi for the duration."""
        fig, shown = self.fig, self.fig.canvas
        if isinstance(shown, FigureCanvasAgg):
            agg = shown
        elif self._agg is None:
            agg = self._agg = FigureCanvasAgg(fig)  # attaches itself to fig
        else:
            agg = self._agg
            fig.set_canvas(agg)
        dpi = fig.dpi
        try:
            if dpi != self.dpi:
                fig.set_dpi(self.dpi)
            yield agg
        finally:
            if fig.dpi != dpi:
                fig.set_dpi(dpi)
            fig.set_canvas(shown)

    def png(self) -> bytes:
        """The figure as PNG at ``self.dpi``, drawn by an Agg canvas kept for the panel's lifetime.

        ``fig.savefig`` would cost about twice as much per move: on an
        inline-backend figure it makes a new renderer every time (so every tick
        label's layout is computed afresh), and with a layout engine it draws
        the figure twice. ``fig.canvas`` and ``fig.dpi`` are restored
        afterwards, so the figure displays as before.

        Blitting. The artists changed since the last draw are the stale ones
        among the axes' and the figure's own artists (lines, patches, texts,
        collections, images). If each of them was drawn over the kept
        background last time, and nothing the background depends on has
        changed (``_static_key``: axes limits, scales, locators, labels,
        titles, legends, which artists are visible), the background is
        restored, those artists are drawn, and the pixels of their axes'
        legends are pasted back on top. Otherwise the whole figure is drawn
        once more without the changed artists (those changed before, and the
        axes' and figure's texts) to make a new background, and the same
        steps follow. So every picture has
        the same make-up, and a blitted PNG has exactly the pixels of a full
        draw of the same state (tested). It differs from ``savefig`` only
        where a changed line crosses a grid line, tick or spine, which it
        covers, and under a legend, which hides the lines completely (as
        with ``framealpha=1``).
        """
        with self._agg_canvas() as agg:
            self._draw(agg)
            w, h = agg.get_width_height(physical=True)
            image = Image.frombuffer("RGBA", (w, h), agg.buffer_rgba(), "raw", "RGBA", 0, 1)
            if self.fig.get_facecolor()[3] == 1:
                image = image.convert("RGB")     # opaque figure: no alpha channel to encode
        buf = io.BytesIO()
        # fastest zlib level: the PNG only travels to the page, and encoding is a few ms less
        image.save(buf, format="png", compress_level=1)
        return buf.getvalue()

    def _draw(self, agg):
        fig = self.fig
        leaves = list(_leaves(fig))
        changed = [a for a in leaves if a.stale and a.get_visible()]
        key = _static_key(fig, leaves)
        known = {id(a) for a in self._dynamic}          # the list keeps them alive: ids stay theirs
        if self.blit and self._bg is not None and key == self._bg_key and all(id(a) in known for a in changed):
            agg.restore_region(self._bg)
            self._draw_dynamic(agg)
            self.last_full_draw = False
            return
        self.last_full_draw, self.full_draws = True, self.full_draws + 1
        if not self.blit:
            agg.draw()
            return
        # the new background leaves out every artist that has changed so far
        alive = {id(a) for a in leaves}
        dynamic = {id(a): a for a in self._dynamic if id(a) in alive}
        dynamic.update((id(a), a) for a in changed)
        # texts too, changed or not: a redraw often rewrites a title to the same string first and to
        # a new one on the next move, which would otherwise cost one more full draw; they are cheap
        dynamic.update((id(a), a) for a in leaves if isinstance(a, Text) and a.get_visible())
        order = {id(a): i for i, a in enumerate(leaves)}
        self._dynamic = sorted(dynamic.values(), key=lambda a: (_owner_rank(fig, a), a.get_zorder(), order[id(a)]))
        hidden = [a for a in self._dynamic if not a.get_animated()]
        for a in hidden:
            a.set_animated(True)
        try:
            agg.draw()
        finally:
            for a in hidden:
                a.set_animated(False)
        renderer = agg.get_renderer()
        self._bg = agg.copy_from_bbox(fig.bbox)
        self._bg_key = _static_key(fig, leaves)   # after the draw: a layout engine may move axes
        # a legend stays above the lines of its axes: its pixels (box and what lies under it) are
        # pasted back after them, so it is never drawn again (legends are most of a blit's cost)
        owners = {a.axes for a in self._dynamic}
        legends = [ax.get_legend() for ax in fig.axes if ax in owners and ax.get_legend() is not None]
        self._legend_pixels = [agg.copy_from_bbox(leg.get_window_extent(renderer).padded(1))
                               for leg in legends if leg.get_visible()]
        self._draw_dynamic(agg)

    def _draw_dynamic(self, agg):
        renderer = agg.get_renderer()
        in_axes = [a for a in self._dynamic if a.axes is not None]
        for a in in_axes:
            a.draw(renderer)
        for region in self._legend_pixels:
            agg.restore_region(region)
        for a in self._dynamic[len(in_axes):]:
            a.draw(renderer)

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def _owner_rank(fig, artist):
    """Drawing order of the artist's owner: its axes' place in ``fig.axes``, figure artists last."""
    ax = getattr(artist, "axes", None)
    return fig.axes.index(ax) if ax is not None and ax in fig.axes else len(fig.axes)
