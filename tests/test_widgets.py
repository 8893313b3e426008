"""GainPanel: fixed limits, blitted moves against full draws, widening, failed moves, bad arguments."""

import io

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import ipywidgets  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402

from armlib.notebook import frames  # noqa: E402
from armlib.notebook.panel import GainPanel, log_slider, slider  # noqa: E402

T = np.linspace(0.0, 10.0, 301)


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def make_figure():
    """Two axes like the chapters' panels: a log error plot with fixed limits, and estimates (autoscaled)
    with a legend, a dashed mark that moves with c, and a figure title that changes on every move."""
    fig, (ax_e, ax_a) = plt.subplots(1, 2, figsize=(8, 3))
    err, = ax_e.semilogy(T, np.exp(-T) + 1e-16)
    ax_e.set_ylim(1e-9, 1.0)
    ax_e.grid(True)
    est = [ax_a.plot(T, np.sin(T), label=f"a{j}")[0] for j in range(3)]
    mark = ax_a.axhline(0.5, color="k", ls="--")
    ax_a.legend(loc="upper right")
    title = fig.suptitle("")

    def redraw(k, c=0.5):
        err.set_data(T, np.exp(-k * T) + 1e-16)
        for j, ln in enumerate(est):
            # a bump in the middle of k's range: beyond what either end of the slider shows
            ln.set_data(T, (k + 3.0 * np.exp(-((k - 2.0) / 0.05) ** 2)) * np.sin((j + 1) * T / 3))
        mark.set_ydata([c, c])
        title.set_text(f"k = {k:.2f}")

    return fig, redraw


def new_panel(k=1.0, c=0.5):
    fig, redraw = make_figure()
    return GainPanel(fig, redraw, k=slider(k, 0.5, 3.0, 0.01), c=slider(c, -2.0, 2.0, 0.1))


@pytest.fixture
def panel():
    p = new_panel()
    yield p
    plt.close(p.fig)


def full_draw(p) -> np.ndarray:
    """matplotlib's own full draw of the panel's figure as it stands, at the panel's dpi."""
    buf = io.BytesIO()
    p.fig.savefig(buf, format="png", dpi=p.dpi)
    return pixels(buf.getvalue())


def legend_boxes(p) -> np.ndarray:
    """A mask of the image's legend boxes (padded by a pixel), rows from the top."""
    h, w = p.fig.get_size_inches()[::-1] * p.dpi
    mask = np.zeros((round(h), round(w)), bool)
    with p._canvas():
        for ax in p.fig.axes:
            if ax.get_legend() is not None:
                x0, y0, x1, y1 = ax.get_legend().get_window_extent().padded(2).extents
                mask[max(0, int(h - y1)):int(np.ceil(h - y0)), max(0, int(x0)):int(np.ceil(x1))] = True
    return mask


def test_limits_are_fixed_to_the_slider_ends_with_the_notebooks_own_kept(panel):
    ax_e, ax_a = panel.fig.axes
    assert ax_e.get_ylim() == (1e-9, 1.0)                            # set by the notebook: kept
    lo, hi = ax_a.get_ylim()
    assert lo < -3.0 and hi > 3.0 and hi < 3.0 * 1.2                 # k = 3 (the top end) fits, with a margin
    assert not ax_a.get_autoscaley_on() and not ax_a.get_autoscalex_on()


@pytest.mark.parametrize("name, values", [("k", (0.5, 1.2, 3.0, 2.5, 1.0)), ("c", (-2.0, 0.3, 2.0, -1.0))])
def test_every_move_over_a_slider_is_blitted(panel, name, values):
    limits = [(ax.get_xlim(), ax.get_ylim()) for ax in panel.fig.axes]
    n = panel.full_draws
    for v in values:
        before = panel.image.value
        panel.sliders[name].value = v
        assert not panel.last_full_draw and panel.image.value != before and not panel.status.value
    assert panel.full_draws == n
    assert [(ax.get_xlim(), ax.get_ylim()) for ax in panel.fig.axes] == limits


def test_a_blitted_picture_is_a_full_draw_but_under_the_legend(panel):
    """The blit pastes the legend back as the background has it: matplotlib's full draw shows the lines
    that pass under the legend's translucent frame there, the blit does not. Everywhere else the pixels
    are the same, exactly."""
    under = {}
    for v in (2.9, 0.7):                                             # the lines reach the legend, or not
        panel.sliders["k"].value = v
        assert not panel.last_full_draw
        differ = (pixels(panel.image.value) != full_draw(panel)).any(axis=-1)
        assert not (differ & ~legend_boxes(panel)).any()
        under[v] = differ.sum()
    assert under[2.9] > 0 and under[0.7] == 0


def test_a_move_that_leaves_the_limits_widens_them_once_and_keeps_them(panel):
    ax_a = panel.fig.axes[1]
    lo, hi = ax_a.get_ylim()
    panel.sliders["k"].value = 2.0                                   # the bump: amplitude 5
    assert panel.last_full_draw and panel.full_draws == 2
    lo2, hi2 = ax_a.get_ylim()
    assert lo2 < -5.0 < 5.0 < hi2 and lo2 < lo and hi2 > hi
    for v in (1.0, 3.0, 2.0, 0.5):                                  # inside the wider limits: blitted
        panel.sliders["k"].value = v
        assert not panel.last_full_draw and ax_a.get_ylim() == (lo2, hi2)
    assert panel.full_draws == 2


def test_a_picture_does_not_depend_on_the_moves_before(panel):
    fresh = new_panel(k=2.0, c=-1.0)
    try:
        for name, v in (("c", 1.0), ("k", 0.6), ("c", -1.0), ("k", 2.0)):
            panel.sliders[name].value = v
        assert np.array_equal(pixels(panel.image.value), pixels(fresh.image.value))
    finally:
        plt.close(fresh.fig)


def test_a_static_artist_that_changes_is_drawn_in_full(panel):
    """A change the ends did not show (here the x-label) draws the whole figure: no stale pixels."""
    inner = panel.redraw_fn

    def redraw(k, c=0.5):
        inner(k, c)
        panel.fig.axes[0].set_xlabel(f"t [s], k = {k:.2f}")

    panel.redraw_fn = redraw
    for v in (1.2, 1.3):
        panel.sliders["k"].value = v
        assert panel.last_full_draw
        differ = (pixels(panel.image.value) != full_draw(panel)).any(axis=-1)
        assert not (differ & ~legend_boxes(panel)).any()


def test_the_picture_is_the_figure_at_the_panel_dpi_and_restores_the_figure(panel):
    canvas, dpi = panel.fig.canvas, panel.fig.dpi
    panel.sliders["k"].value = 1.2
    assert panel.fig.canvas is canvas and panel.fig.dpi == dpi
    assert pixels(panel.image.value).shape[:2] == (3 * panel.dpi, 8 * panel.dpi)
    assert panel.image.layout.width == "100%" and panel.image.layout.max_width == f"{8 * 101}px"


def test_a_transparent_figure_keeps_its_alpha_channel():
    fig, ax = plt.subplots()
    fig.patch.set_alpha(0.0)
    line, = ax.plot([0, 1], [0, 1])
    p = GainPanel(fig, lambda k: line.set_ydata([0, k]), k=slider(1.0, 0.0, 2.0, 0.5))
    try:
        assert Image.open(io.BytesIO(p.image.value)).mode == "RGBA"
    finally:
        plt.close(fig)


def test_a_failing_redraw_is_reported_and_undone():
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1], [0, 1])

    def redraw(k):
        if k > 2:
            raise ValueError("k too large for this test")
        line.set_ydata([0, k])

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.5))
    try:
        p.sliders["k"].value = 1.5
        shown = p.image.value
        p.sliders["k"].value = 2.5
        assert "k = 2.5: redraw failed: ValueError: k too large" in p.status.value
        assert "back at k = 1.5" in p.status.value and p.sliders["k"].value == 1.5
        assert p.image.value == shown
        p.sliders["k"].value = 0.5
        assert p.status.value == "" and p.image.layout.visibility == "visible"
    finally:
        plt.close(fig)


def test_a_failing_drawing_is_reported_and_undone():
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1, 2], [0, 1, 2])

    def redraw(k):
        line.set_data([0, 1, 2], [0, k] if k > 2 else [0, k, k])   # x and y of different lengths

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.5))
    try:
        shown = pixels(p.image.value)
        p.sliders["k"].value = 2.5
        assert "k = 2.5: drawing failed:" in p.status.value and "back at k = 1" in p.status.value
        assert p.sliders["k"].value == 1.0 and np.array_equal(pixels(p.image.value), shown)
    finally:
        plt.close(fig)


def test_failing_defaults_show_no_figure():
    fig, ax = plt.subplots()

    def redraw(k):
        raise RuntimeError("no model for this test")

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.5))
    try:
        assert "k = 1: redraw failed: RuntimeError: no model" in p.status.value
        assert "No figure is shown" in p.status.value and p.image.layout.visibility == "hidden"
    finally:
        plt.close(fig)


@pytest.mark.parametrize("call, match", [
    (lambda f, r: GainPanel(f.axes[0], r, k=slider(1, 0, 2)), "fig must be a matplotlib Figure"),
    (lambda f, r: GainPanel(f, r, k=3.0), "slider 'k' must be an ipywidgets FloatSlider"),
    (lambda f, r: GainPanel(f, r, k=ipywidgets.FloatLogSlider(base=2)), "of base 10"),
    (lambda f, r: GainPanel(f, None, k=slider(1, 0, 2)), "needs a callable redraw"),
    (lambda f, r: GainPanel(f, r), "at least one slider"),
    (lambda f, r: slider(5.0, 0.0, 2.0), r"value \(the default\) must lie in \[min, max\] = \[0, 2\], got 5"),
    (lambda f, r: slider(1.0, 2.0, 2.0), "needs min < max"),
    (lambda f, r: log_slider(1e-4, 1e-3, 1.0), r"value \(the default\) must lie in"),
    (lambda f, r: log_slider(1.0, 0.0, 10.0), "needs 0 < min < max"),
    (lambda f, r: GainPanel(f, r, positions=10**7, k=slider(1, 0, 2)),
     "positions must be an integer in 9..41, got 10000000"),
    (lambda f, r: GainPanel(f, r, positions=5, k=slider(1, 0, 2)), "positions must be an integer in"),
    (lambda f, r: GainPanel(f, r, grid_positions=10**6, k=slider(1, 0, 2)),
     "grid_positions must be an integer in 7..9"),
    (lambda f, r: GainPanel(f, r, dpi=0, k=slider(1, 0, 2)), r"dpi must lie in \(0, 600\]"),
    (lambda f, r: GainPanel(f, r, frames="yes", k=slider(1, 0, 2)), "True, False or None"),
    (lambda f, r: GainPanel(f, r, grid=("k", "K"), k=slider(1, 0, 2), c=slider(1, 0, 2)),
     "grid must be two different slider names"),
    (lambda f, r: frames.encode(np.zeros((0, 5, 3), np.uint8)), "at least one row and one column"),
    (lambda f, r: frames.encode(np.zeros((4, 5, 3))), r"must be an \(H, W, 3\|4\) uint8 array"),
])
def test_bad_arguments_are_refused_before_any_work(call, match):
    fig, _ = plt.subplots(figsize=(2, 1))
    calls = []
    try:
        with pytest.raises(ValueError, match=match):
            call(fig, lambda **values: calls.append(values))
        assert not calls                                       # refused before any redraw
    finally:
        plt.close(fig)


def test_slider_labels_are_never_cut():
    for s in (slider(1.0, 0.0, 2.0, description="k [N m s/rad]"),
              log_slider(10.0, 1.0, 100.0, description="k_D [N m s/rad]")):
        assert s.style.description_width == "initial"
    assert slider(1.0, 0.0, 2.0, style={"description_width": "120px"}).style.description_width == "120px"
