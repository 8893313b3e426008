"""Gain sliders that re-simulate and redraw one matplotlib figure in place: ``GainPanel``.

Limits are fixed from ``redraw`` at both ends of every slider; a move blits the changing artists over the
saved background, and only data leaving the limits draws all, wider. The book shows its ``frames``.
"""

import contextlib
import html
import io
import math
import time

import ipywidgets as widgets
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from PIL import Image

from .. import _checks
from . import frames as _frames
from .frames import MAX_GRID, MAX_POSITIONS, MIN_GRID, MIN_POSITIONS

__all__ = ["GainPanel", "slider", "log_slider"]

_SLIDERS = (widgets.FloatSlider, widgets.IntSlider, widgets.FloatLogSlider)


def _range(fn, value, lo, hi, kw, low=-math.inf):
    """Check ``low < lo <= value <= hi``, ``lo < hi``; the label at its own width (JupyterLab's is 80 px)."""
    value, lo, hi = (_checks.finite_scalar(f"{fn}: {k}", v) for k, v in zip(("value", "min", "max"),
                                                                            (value, lo, hi)))
    if not low < lo < hi:
        raise ValueError(f"{fn}: needs {'0 < ' * (low == 0)}min < max, got min={lo:g}, max={hi:g}")
    if not lo <= value <= hi:
        raise ValueError(f"{fn}: value (the default) must lie in [min, max] = [{lo:g}, {hi:g}], "
                         f"got {value:g}")
    kw.setdefault("style", {"description_width": "initial"})


def slider(value, min, max, step=None, description=None, **kw):
    """A FloatSlider from ``min`` to ``max`` (step: a hundredth of the range) that reports finished moves.

    Returns
    -------
    ipywidgets.FloatSlider
        Its label never cut; other keywords go to the widget.

    Raises
    ------
    ValueError
        For an empty range, or a default ``value`` outside it (ipywidgets would clamp it silently).
    """
    _range("slider", value, min, max, kw)
    return widgets.FloatSlider(value=value, min=min, max=max, step=step or (max - min) / 100, **kw,
                               description=description or "", continuous_update=False, readout_format=".3g")


def log_slider(value, min, max, description=None, **kw):
    """A FloatLogSlider from ``min > 0`` to ``max``, a twentieth of a decade a step; as :func:`slider`.

    Returns
    -------
    ipywidgets.FloatLogSlider

    Raises
    ------
    ValueError
        As :func:`slider`, and for ``min <= 0``.
    """
    _range("log_slider", value, min, max, kw, low=0)
    return widgets.FloatLogSlider(value=value, base=10, min=math.log10(min), max=math.log10(max), step=0.05,
                                  **kw, description=description or "", continuous_update=False,
                                  readout_format=".3g")


def _readout(s, value) -> str:
    """The value as the slider's readout gives it (1000, not 1e+03)."""
    text = format(value, s.readout_format or ".3g")
    return np.format_float_positional(float(text), trim="-") if "e+" in text else text


def _data(ax, union) -> np.ndarray:
    """The points that bound the axes' data (``relim``) and ``union``: corners, smallest positive values."""
    ax.relim(visible_only=True)
    d = ax.dataLim
    pts = np.vstack([[[d.x0, d.y0], [d.x1, d.y1], [d.minposx, d.y0], [d.x0, d.minposy]], *union])
    pts = pts[np.isfinite(pts).all(axis=1)]
    if not len(pts):
        return pts
    lo, hi, pos = pts.min(0), pts.max(0), np.where(pts > 0, pts, np.inf).min(0)
    out = np.array([lo, hi, [pos[0], lo[1]], [lo[0], pos[1]]])
    return out[np.isfinite(out).all(axis=1)]


def _leaves(ax, pts, i) -> bool:        # whether the points leave the axes' limits along i (0: x, 1: y)
    lo, hi = sorted((ax.get_xlim, ax.get_ylim)[i]())
    v = pts[:, i]
    if (ax.xaxis, ax.yaxis)[i].get_scale() == "log":
        v, lo, hi = np.log10(v[v > 0]), math.log10(lo), math.log10(hi)
    return bool(v.size) and (v.min() < lo - 1e-9 * (hi - lo) or v.max() > hi + 1e-9 * (hi - lo))


class GainPanel:
    """Sliders bound to ``redraw(**values)``, which updates the artists of a figure built once.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Drawn at the defaults, and closed: the panel shows it. Legends need a fixed ``loc``.
    redraw : callable
        Re-simulates and updates artists (``line.set_data``, ``text.set_text``), not axis limits.
    dpi, screen_dpi : float
        The picture's pixels per inch (the book shows it at 2x); CSS pixels per inch at its widest.
    frames : bool or None
        Carry precomputed frames for the book (None: when ``ARMLIB_FRAMES=1``).
    positions, grid, grid_positions :
        Frames per slider; two slider names whose combinations get frames too, with how many of each.
    **sliders :
        Name -> :func:`slider`, :func:`log_slider` or an ipywidgets Float-, Int- or FloatLogSlider.

    Raises
    ------
    ValueError
        For a ``fig`` that is not a Figure, a slider of another kind, or an argument out of range.

    Attributes: ``sliders``, ``image``, ``status`` (why the last move failed: it was undone), ``widget``,
    ``last_full_draw``, ``full_draws``, ``last_redraw_ms``, ``last_png_ms`` (redraw, then drawing to PNG).
    """

    def __init__(self, fig, redraw, dpi: float = 144, screen_dpi: float = 101, frames=None,
                 positions: int = MIN_POSITIONS, grid=None, grid_positions: int = MIN_GRID, **sliders):
        if not isinstance(fig, Figure):
            raise ValueError(f"GainPanel: fig must be a matplotlib Figure, got {type(fig).__name__}")
        if not callable(redraw) or not sliders:
            raise ValueError(f"GainPanel needs a callable redraw (got {type(redraw).__name__}) and at "
                             f"least one slider (got {len(sliders)})")
        for name, s in sliders.items():
            if not isinstance(s, _SLIDERS) or getattr(s, "base", 10) != 10:
                raise ValueError(f"GainPanel: slider {name!r} must be an ipywidgets FloatSlider, IntSlider "
                                 f"or FloatLogSlider of base 10, got {s!r}")
        for label, v in (("dpi", dpi), ("screen_dpi", screen_dpi)):
            if not 0 < _checks.finite_scalar(f"GainPanel: {label}", v) <= 600:
                raise ValueError(f"GainPanel: {label} must lie in (0, 600], got {v}")
        _frames.wanted(frames)
        _checks.integer("GainPanel: positions", positions, MIN_POSITIONS, MAX_POSITIONS)
        _checks.integer("GainPanel: grid_positions", grid_positions, MIN_GRID, min(positions, MAX_GRID))
        if grid is not None and (isinstance(grid, str) or len(tuple(grid)) != 2 or len(set(grid)) != 2
                                 or not set(grid) <= set(sliders)):
            raise ValueError(f"GainPanel: grid must be two different slider names of {list(sliders)}, "
                             f"got {grid!r}")
        self.fig, self.redraw_fn, self.dpi, self.sliders = fig, redraw, dpi, sliders
        self.frames, self.positions, self.grid, self.grid_positions = frames, positions, grid, grid_positions
        w, h = fig.get_size_inches()
        self.css_size = (round(w * dpi / 2), round(h * dpi / 2))          # the book's frames
        self.image = widgets.Image(format="png", layout=widgets.Layout(
            width="100%", max_width=f"{round(w * screen_dpi)}px", height="auto"))
        self.status = widgets.HTML()
        row = widgets.HBox(list(sliders.values()), layout=widgets.Layout(flex_flow="row wrap"))
        self.widget = widgets.VBox([row, self.status, self.image])
        self.last_redraw_ms = self.last_png_ms = float("nan")
        self.last_full_draw, self.full_draws, self._holding = True, 0, False
        self._agg = self._background = self._view = self._shown = None
        self._scan_ends()
        for name, s in sliders.items():
            s.description = s.description or name
            s.observe(lambda _: self._holding or self.update(), names="value")
        self.update()

    def _tracked(self) -> list:
        """Every child of the figure and of its axes (not the axes): those whose changes count."""
        return [a for owner in (self.fig, *self.fig.axes) for a in owner.get_children()
                if not isinstance(a, Axes)]

    def _unstale(self):
        for a in self._tracked():
            a.stale = False

    def _scan_ends(self):
        """``redraw`` at each end of each slider: which artists change, and the data each axis must hold."""
        self._auto = {ax: [i for i, on in enumerate((ax.get_autoscalex_on(), ax.get_autoscaley_on())) if on]
                      for ax in self.fig.axes}
        self._union, self._changing, defaults = {ax: () for ax in self._auto}, set(), self.values()
        for name, s in self.sliders.items():
            log = isinstance(s, widgets.FloatLogSlider)
            for end in (10.0 ** s.min, 10.0 ** s.max) if log else (s.min, s.max):
                self._unstale()
                try:
                    self.redraw_fn(**{**defaults, name: end})
                    union = {ax: [_data(ax, u)] for ax, u in self._union.items()}
                except Exception:  # noqa: BLE001 -- reported when a reader moves there
                    continue
                self._changing |= {a for a in self._tracked() if a.stale}
                self._union = union

    def _widen(self, first=False) -> bool:
        """Autoscale to the data so far, fixing all limits (``first``) or those it leaves; whether any."""
        widened = False
        for ax, dirs in self._auto.items():
            pts = _data(ax, self._union[ax])
            out = dirs if first else [i for i in dirs if _leaves(ax, pts, i)]
            if out and len(pts):
                self._union[ax], widened = [pts], True
                ax.update_datalim(pts)                               # after _data's relim
                ax.set_autoscalex_on(0 in out)
                ax.set_autoscaley_on(1 in out)
                ax.autoscale_view()
                ax.set_xlim(ax.get_xlim())                           # autoscaling off
                ax.set_ylim(ax.get_ylim())
        return widened

    def _layers(self) -> list:
        """``(owner, artists)`` drawn on every move: per axes, then figure, from the lowest changing z up."""
        out = []
        for owner in [*sorted(self.fig.axes, key=lambda ax: ax.get_zorder()), self.fig]:
            kids = [a for a in owner.get_children() if a is not owner.patch and not isinstance(a, Axes)]
            if isinstance(owner, Axes):
                skip = [] if owner.axison and owner.get_frame_on() else list(owner.spines.values())
                skip += [] if owner.axison else [owner.xaxis, owner.yaxis]     # as Axes.draw leaves them
                kids = [a for a in kids if a not in skip]
            z = [a.get_zorder() for a in kids if a in self._changing]
            if z:
                out.append((owner, sorted((a for a in kids if a.get_zorder() >= min(z)),
                                          key=lambda a: a.get_zorder())))
        return out

    def _view_key(self):
        return [(ax.get_xlim(), ax.get_ylim(), ax.get_xscale(), ax.get_yscale(), ax.get_position().bounds)
                for ax in self.fig.axes], tuple(self.fig.get_size_inches())

    @contextlib.contextmanager
    def _canvas(self):
        """The panel's Agg canvas, attached to the figure at the panel's dpi for the duration."""
        fig, shown, dpi = self.fig, self.fig.canvas, self.fig.dpi
        self._agg = self._agg or FigureCanvasAgg(fig)
        fig.set_canvas(self._agg)
        try:
            fig.set_dpi(self.dpi)
            yield self._agg
        finally:
            fig.set_dpi(dpi)
            fig.set_canvas(shown)

    def render(self) -> np.ndarray:
        """The figure as the panel draws it now, an (H, W, 3|4) uint8 array (RGB when opaque): blitted,
        unless a limit changed, an artist the slider ends left alone changed, or data left the limits."""
        with self._canvas() as canvas:
            first = self._background is None
            full = first or self._view_key() != self._view or any(
                a.stale and a not in self._changing for a in self._tracked())
            full = self._widen(first) or full                  # after the check: widening stales the axes
            layers = self._layers()
            if full:
                hidden = [a for _, arts in layers for a in arts
                          if not (a.get_animated() or isinstance(a, Legend))]
                for a in hidden:
                    a.set_animated(True)
                try:
                    canvas.draw()
                finally:
                    for a in hidden:
                        a.set_animated(False)
                self._background = canvas.copy_from_bbox(self.fig.bbox)
                # a legend above changing artists is pasted back as the background has it
                self._legends = {a: canvas.copy_from_bbox(a.get_window_extent().padded(1))
                                 for _, arts in layers for a in arts if isinstance(a, Legend)}
                self._view, self.full_draws = self._view_key(), self.full_draws + 1
            else:
                canvas.restore_region(self._background)
            for owner, arts in layers:
                for a in arts:
                    if isinstance(a, Legend):
                        canvas.restore_region(self._legends[a])
                    else:
                        owner.draw_artist(a)
            self.last_full_draw = full
            self._unstale()
            rgba = np.asarray(canvas.buffer_rgba())
            return (rgba[..., :3] if self.fig.get_facecolor()[3] == 1 else rgba).copy()

    def png(self) -> bytes:
        """:meth:`render` as PNG (zlib's fastest level: the picture only travels to the page)."""
        buf = io.BytesIO()
        Image.fromarray(self.render()).save(buf, "png", compress_level=1)
        return buf.getvalue()

    def values(self) -> dict:
        """The sliders' values, name -> value."""
        return {name: s.value for name, s in self.sliders.items()}

    def update(self):
        """Re-simulate and redraw at the sliders' values; a failure is reported in ``status`` and undone."""
        values, t0, t1 = self.values(), time.perf_counter(), None
        try:
            self.redraw_fn(**values)
            t1 = time.perf_counter()
            png = self.png()
        except Exception as exc:  # noqa: BLE001 -- a bad slider combination, or an artist that cannot draw
            return self._failed(values, f"{'redraw' if t1 is None else 'drawing'} failed: "
                                        f"{type(exc).__name__}: {exc}")
        self.image.value, self.image.layout.visibility = png, "visible"
        self._shown, self.status.value = values, ""
        self.last_redraw_ms, self.last_png_ms = (t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3

    def _describe(self, values) -> str:
        return ", ".join(f"{self.sliders[n].description} = {_readout(self.sliders[n], v)}"
                         for n, v in values.items())

    def _failed(self, values, why):
        self.last_redraw_ms = self.last_png_ms = float("nan")
        msg, back = f"{self._describe(values)}: {why}", self._shown
        try:
            if back is None or back == values:
                raise LookupError("no figure to go back to")
            self._holding = True
            for name, v in back.items():
                self.sliders[name].value = v
            self.redraw_fn(**back)
            self.image.value = self.png()
            msg += f". The sliders are back at {self._describe(back)}."
        except Exception as exc:  # noqa: BLE001
            self.image.layout.visibility, self._shown = "hidden", None
            msg += (". No figure is shown." if isinstance(exc, LookupError) else
                    f". Going back failed too ({type(exc).__name__}: {exc}); no figure is shown.")
        finally:
            self._holding = False
        self.status.value = f"<span style='color:#b00'>{html.escape(msg)}</span>"

    def _back_to(self, snapshot):
        """``redraw`` at the snapshot's values, then its limits (those that differ) and data."""
        values, limits, union = snapshot
        self.redraw_fn(**values)
        self._union = dict(union)
        for ax, (xlim, ylim) in limits.items():
            if ax.get_xlim() != xlim:
                ax.set_xlim(xlim)
            if ax.get_ylim() != ylim:
                ax.set_ylim(ylim)

    def axes_for_frames(self) -> list:
        """The sliders as :class:`armlib.notebook.frames.Axis`: positions over each range, and default."""
        out = []
        for name, s in self.sliders.items():
            pos = _frames.positions(s.min, s.max, s.value, self.positions, step=float(s.step) or None,
                                    log=isinstance(s, widgets.FloatLogSlider))
            if len(pos) < MIN_POSITIONS:
                raise ValueError(f"GainPanel frames: slider {name!r} has only {len(pos)} distinct positions "
                                 f"(its step {s.step} is too coarse for {self.positions})")
            pos = sorted({int(round(v)) for v in pos}) if isinstance(s, widgets.IntSlider) else pos
            default = pos.index(s.value)
            grid = _frames.spread(len(pos), default, self.grid_positions) if name in (self.grid or ()) else ()
            out.append(_frames.Axis(name=name, label=s.description, values=tuple(pos), default=default,
                                    texts=tuple(_readout(s, v) for v in pos), grid=grid))
        return out

    def static_html(self) -> str:
        """The precomputed panel (``frames.static_panel``), each frame as if moved there from the defaults."""
        axes, start = self.axes_for_frames(), self.values()
        if self._shown != start:
            raise ValueError(f"GainPanel: no figure on show at {self._describe(start)} "
                             f"({self.status.value}), so there are no defaults to make frames from")
        defaults = (start, {ax: (ax.get_xlim(), ax.get_ylim()) for ax in self.fig.axes}, dict(self._union))

        def frame(values):
            self._back_to(defaults)
            self.redraw_fn(**values)
            return self.render()

        try:
            return _frames.static_panel(axes, frame, grids=[tuple(self.grid)] if self.grid else [],
                                        css_size=self.css_size, title="The panel's figure")
        finally:
            self._back_to(defaults)
            self.image.value = self.png()

    def _repr_mimebundle_(self, include=None, exclude=None, **kwargs):
        bundle = self.widget._repr_mimebundle_(include=include, exclude=exclude, **kwargs)
        if _frames.wanted(self.frames):
            bundle = dict(bundle or {})
            bundle["text/html"] = self.static_html()
        return bundle
