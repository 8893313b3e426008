"""armlib.notebook.drawing: the panel's canvas draws matplotlib's own pixels (kept texts, kept legends,
ticks laid out once), and its PNG encoder."""

import io
import random
import zlib

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.axis  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from PIL import Image  # noqa: E402

from armlib.notebook import drawing  # noqa: E402
from armlib.notebook.drawing import _PanelCanvas, png_bytes  # noqa: E402

T = np.linspace(0.0, 10.0, 301)


def text_figure():
    """Plain and mathtext texts, rotated, in a legend and a title; one with a rule (a fraction)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(6, 3), dpi=144)
    ax.plot(T, np.sin(T), label=r"$\hat a_1$")
    ax.plot(T, np.cos(T), label="plain")
    ax.set(xlabel="t [s]", ylabel=r"$|\tilde q|$ [rad]", title="left")
    ax.legend(loc="lower left")
    ax2.semilogy(T, np.exp(-T) + 1e-16)
    ax2.set_ylabel(r"$\frac{a}{b}$")
    title = fig.suptitle("λ = 5: S1 met", color="C3")
    return fig, title


def agg_pixels(fig, canvas):
    fig.set_canvas(canvas)
    if isinstance(canvas, _PanelCanvas):
        with canvas.get_renderer().drawing():
            canvas.draw()
    else:
        canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def same_as_plain(fig, kept):
    """The panel's canvas draws what a plain FigureCanvasAgg draws."""
    return np.array_equal(agg_pixels(fig, kept), agg_pixels(fig, FigureCanvasAgg(fig)))


def test_kept_texts_are_pasted_with_the_pixels_of_a_fresh_draw():
    fig, title = text_figure()
    try:
        plain, kept = FigureCanvasAgg(fig), _PanelCanvas(fig)
        ref = agg_pixels(fig, plain)
        assert np.array_equal(agg_pixels(fig, kept), ref)
        r = kept.get_renderer()
        n = r.text_misses
        assert r.text_hits == 0 and n > 20
        assert np.array_equal(agg_pixels(fig, kept), ref)         # every text again, from the store
        # but the one with a rule; the legend's two texts come with its kept pixels
        assert (r.text_hits, r.text_misses, kept.legends.hits) == (n - 3, n + 1, 1)
        title.set_color("C0")                                     # a new colour: the same glyphs, pasted in it
        assert np.array_equal(agg_pixels(fig, kept), agg_pixels(fig, plain))
        assert r.text_hits == 2 * (n - 3)
        title.set_text("λ = 6: S1 met")                           # a new string: drawn afresh
        assert np.array_equal(agg_pixels(fig, kept), agg_pixels(fig, plain))
        with matplotlib.rc_context({"font.sans-serif": ["DejaVu Serif"], "text.hinting": "none"}):
            assert np.array_equal(agg_pixels(fig, kept), agg_pixels(fig, plain))   # the store is emptied
        assert np.array_equal(agg_pixels(fig, kept), agg_pixels(fig, plain))   # and back
        assert r._get_font_height_metrics(title.get_fontproperties()) == (None, None, None)  # outside drawing()
    finally:
        plt.close(fig)


def legend_figure():
    """An axes legend of 8 entries over a grid, clear of the data below it, and a figure legend
    above the axes."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(7, 3), dpi=144)
    fig.subplots_adjust(top=0.75)
    lines = [ax.plot(T, np.sin(T + j) - 1, label=f"a{j}")[0] for j in range(8)]
    ax.set_ylim(-2.2, 3.0)
    ax.grid(True)
    leg = ax.legend(ncol=4, fontsize=8, loc="upper right")
    ax2.plot(T, np.cos(T), label="cos")
    fig_leg = fig.legend(handles=ax2.lines, loc="upper center")
    return fig, ax, lines, leg, fig_leg


def test_kept_legends_are_pasted_only_while_nothing_they_depend_on_changed():
    fig, ax, lines, leg, fig_leg = legend_figure()
    try:
        kept = _PanelCanvas(fig)
        store = kept.legends
        assert same_as_plain(fig, kept) and (store.hits, store.misses) == (0, 2)
        assert same_as_plain(fig, kept) and (store.hits, store.misses) == (2, 2)
        lines[0].set_color("k")               # the plotted line, not its legend handle: still pasted
        lines[1].set_ydata(np.cos(T) - 1.2)
        assert same_as_plain(fig, kept) and (store.hits, store.misses) == (4, 2)
        changes = [                                                # and how many legends it concerns
            (lambda: leg.get_texts()[3].set_color("C3"), 1),       # a legend text, through its setter
            (lambda: leg.legend_handles[5].set_linewidth(4), 1),   # a handle
            (lambda: leg.get_frame().set_facecolor("0.9"), 1),     # the frame
            (lambda: ax.set_facecolor("#fff8e0"), 1),              # what lies under it
            (lambda: ax.set_position([0.1, 0.2, 0.35, 0.5]), 1),   # the box it is anchored to
            (lambda: leg.set_loc("lower left"), 1),                # its place
            (lambda: fig.set_dpi(100), 2),                         # the renderer
        ]
        for k, (change, legends) in enumerate(changes):
            misses = store.misses
            change()
            assert same_as_plain(fig, kept)
            assert store.misses == misses + legends, k             # drawn again (the other pasted)
            assert same_as_plain(fig, kept) and store.misses == misses + legends, k   # then kept again
        with matplotlib.rc_context({"lines.dash_capstyle": "round"}):   # any setting empties the store
            misses = store.misses
            assert same_as_plain(fig, kept) and store.misses == misses + 2
        assert same_as_plain(fig, kept) and store.misses == misses + 4       # and again on the way back
        hits, misses = store.hits, store.misses
        leg.set_loc("best")                                        # placed by the data: never kept
        assert same_as_plain(fig, kept)
        lines[1].set_ydata(np.cos(T) + 1)
        assert same_as_plain(fig, kept)
        assert (store.hits, store.misses) == (hits + 2, misses) and leg not in store._kept   # the figure's
        assert "draw" not in vars(leg) and "draw" not in vars(fig_leg)   # the legends' own draw, back
    finally:
        plt.close(fig)


def test_legend_pixels_are_pasted_only_onto_the_pixels_they_were_drawn_on():
    """A line under the legend (drawn before it, as without blitting): the kept pixels are pasted
    while the line stays, and the legend is drawn again when it moves."""
    fig, ax, lines, leg, _ = legend_figure()
    try:
        kept = _PanelCanvas(fig)
        lines[2].set_ydata(np.full_like(T, 2.6))          # across the legend's box
        assert same_as_plain(fig, kept)
        for y, drawn in ((2.6, 0), (2.5, 1), (2.5, 0), (-1.5, 1), (-1.0, 0)):
            lines[2].set_ydata(np.full_like(T, y))
            misses = kept.legends.misses
            assert same_as_plain(fig, kept)
            assert kept.legends.misses == misses + drawn, y
    finally:
        plt.close(fig)


def test_ticks_are_laid_out_once_per_draw(monkeypatch):
    fig, _ = text_figure()
    calls = []
    update = matplotlib.axis.Axis._update_ticks

    def counting(self):
        calls.append(self)
        return update(self)

    monkeypatch.setattr(matplotlib.axis.Axis, "_update_ticks", counting)
    try:
        agg_pixels(fig, FigureCanvasAgg(fig))
        axes_axis = {axis for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)}
        assert set(calls) == axes_axis and len(calls) >= 2 * len(axes_axis)   # matplotlib: two or three each
        calls.clear()
        assert same_as_plain(fig, _PanelCanvas(fig))
        calls.clear()
        agg_pixels(fig, _PanelCanvas(fig))
        assert sorted(map(id, calls)) == sorted(map(id, axes_axis))   # the panel's canvas: once each
        assert not any("_update_ticks" in vars(axis) for axis in axes_axis)   # the memo is gone
    finally:
        plt.close(fig)


def decoded(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)))


@pytest.mark.parametrize("shape", [(547, 1584, 3), (461, 1297, 4), (40, 60, 3), (1, 1, 4)])
def test_png_holds_the_pixels(shape):
    rng = np.random.default_rng(1)
    rgba = np.full((*shape[:2], 4), 255, np.uint8)
    rgba[..., :3] = rng.integers(0, 4, (*shape[:2], 3), np.uint8) * 60     # flat colours, like a plot
    rgba[::7, ::5, 3] = 90
    pixels = rgba[..., :shape[2]]                     # an RGB view of an RGBA canvas, as the panel passes
    png = png_bytes(pixels)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and np.array_equal(decoded(png), pixels)
    idat = png[png.index(b"IDAT") + 4:png.index(b"IEND") - 8]
    assert idat[:2] == b"\x78\x01"
    rows = zlib.decompress(idat)                      # one valid zlib stream: Adler-32 checked
    assert len(rows) == shape[0] * (shape[1] * shape[2] + 1)
    assert pixels.nbytes < drawing._SPLIT_BYTES or drawing._cores() < 2 or drawing._helper is not None


def test_png_of_the_two_halves_is_the_png_of_the_whole(monkeypatch):
    rng = np.random.default_rng(2)
    pixels = rng.integers(0, 255, (300, 500, 3), np.uint8)
    monkeypatch.setattr(drawing, "_cores", lambda: 2)
    monkeypatch.setattr(drawing, "_SPLIT_BYTES", 1)
    split = png_bytes(pixels)
    monkeypatch.setattr(drawing, "_SPLIT_BYTES", 1 << 60)
    whole = png_bytes(pixels)
    assert split != whole and np.array_equal(decoded(split), decoded(whole))


def test_adler32_of_joined_strings():
    rnd = random.Random(3)
    for _ in range(200):
        a = rnd.randbytes(rnd.randrange(0, 3000))
        b = rnd.randbytes(rnd.randrange(0, 100_000))
        assert drawing._adler32_joined(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(a + b)
    big = bytes([255]) * 6_000_000                   # sums far past the modulus
    assert drawing._adler32_joined(zlib.adler32(big), zlib.adler32(big), len(big)) == zlib.adler32(big + big)
