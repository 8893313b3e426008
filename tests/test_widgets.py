"""GainPanel: blitting against full draws, failures, pixel density, steady_ylim, time_moves."""

import io

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402

from armlib.notebook.drawing import _legend_extent, _PanelRenderer  # noqa: E402
from armlib.notebook.panel import GainPanel, log_slider, slider, steady_ylim  # noqa: E402

T = np.linspace(0.0, 10.0, 301)


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def make_figure():
    """Two axes like the chapters' panels: a log error plot and estimates with a legend and a title."""
    fig, (ax_e, ax_a) = plt.subplots(1, 2, figsize=(8, 3))
    err, = ax_e.semilogy(T, np.exp(-T) + 1e-16)
    ax_e.set_ylim(1e-9, 1.0)
    ax_e.grid(True)
    est = [ax_a.plot(T, np.sin(T), label=f"a{j}")[0] for j in range(3)]
    mark = ax_a.axhline(0.5, color="k", ls="--")
    ax_a.legend(loc="upper right")
    title = fig.suptitle("")
    state = {"mark": 0.5}

    def redraw(k, c=0.5):
        err.set_data(T, np.exp(-k * T) + 1e-16)
        for j, ln in enumerate(est):
            ln.set_data(T, k * np.sin((j + 1) * T / 3))
        if c != state["mark"]:           # a static-looking artist that changes only sometimes
            mark.set_ydata([c, c])
            state["mark"] = c
        steady_ylim(ax_a)
        title.set_text(f"k = {k:.2f}")

    return fig, redraw


def new_panel(blit=True, k=1.0):
    fig, redraw = make_figure()
    return GainPanel(fig, redraw, blit=blit, k=slider(k, 0.5, 3.0, 0.01), c=slider(0.5, -2.0, 2.0, 0.1))


@pytest.fixture
def panel():
    p = new_panel()
    yield p
    plt.close(p.fig)


def test_one_step_moves_are_blitted_and_match_a_full_draw(panel):
    for v in (1.01, 1.02, 1.03):
        panel.sliders["k"].value = v
        assert not panel.last_full_draw
        blitted = pixels(panel.image.value)
        panel.invalidate()
        panel.update()
        assert panel.last_full_draw
        assert np.array_equal(blitted, pixels(panel.image.value))


def test_blitted_picture_shows_the_new_state(panel):
    before = pixels(panel.image.value)
    panel.sliders["k"].value = 1.05
    after = pixels(panel.image.value)
    assert not panel.last_full_draw
    assert (before != after).any(axis=-1).mean() > 0.005        # the lines and the title moved
    # against savefig of the same state: equal except where lines cross grid, ticks and the legend
    buf = io.BytesIO()
    panel.fig.savefig(buf, format="png", dpi=panel.pixel_dpi)
    ref = pixels(buf.getvalue())
    assert ref.shape == after.shape
    assert (ref != after).any(axis=-1).mean() < 0.03


def test_rescaled_axis_draws_the_whole_figure(panel):
    ylim = panel.fig.axes[1].get_ylim()
    panel.sliders["k"].value = 2.9                               # estimates leave the axis
    assert panel.fig.axes[1].get_ylim() != ylim
    assert panel.last_full_draw
    drawn = pixels(panel.image.value)
    fresh = new_panel(k=2.9)
    try:
        assert fresh.fig.axes[1].get_ylim() == panel.fig.axes[1].get_ylim()
        # same picture as a new panel in the same state, apart from the mark line, which the moved
        # panel also draws over its background (both panels at c = 0.5: same pixels)
        assert np.array_equal(drawn, pixels(fresh.image.value))
    finally:
        plt.close(fresh.fig)


def test_an_artist_that_changes_only_sometimes_is_blitted_and_correct(panel):
    panel.sliders["k"].value = 1.01
    n = panel.full_draws
    panel.sliders["c"].value = -0.3                              # the dashed line moves for the first time
    assert not panel.last_full_draw and panel.full_draws == n      # every data artist is drawn on each move
    moved = pixels(panel.image.value)
    panel.invalidate()
    panel.update()
    assert panel.last_full_draw
    assert np.array_equal(moved, pixels(panel.image.value))


def test_picture_does_not_depend_on_the_moves_before():
    a, b = new_panel(), new_panel()
    try:
        start = pixels(b.image.value)
        for name, v in (("k", 1.01), ("c", 0.6), ("k", 1.02), ("c", 0.5), ("k", 1.0)):
            a.sliders[name].value = v                            # small moves: the axes keep their limits
        assert [ax.get_ylim() for ax in a.fig.axes] == [ax.get_ylim() for ax in b.fig.axes]
        assert np.array_equal(pixels(a.image.value), start)
    finally:
        plt.close(a.fig)
        plt.close(b.fig)


def test_a_move_back_to_an_earlier_scale_reuses_its_picture(panel):
    panel.sliders["k"].value = 2.9                               # rescales the estimates' axis
    assert panel.last_full_draw
    n = panel.full_draws
    panel.sliders["k"].value = 1.0                               # shrinks the axis again
    assert panel.last_full_draw and panel.full_draws == n + 1
    panel.sliders["k"].value = 2.9                               # the first rescaled picture is kept
    assert panel.full_draws == n + 1 and not panel.last_full_draw
    drawn = pixels(panel.image.value)
    panel.invalidate()
    panel.update()
    assert np.array_equal(drawn, pixels(panel.image.value))


def test_without_blit_every_move_draws_in_full():
    p = new_panel(blit=False)
    try:
        n = p.full_draws
        for v in (1.01, 1.02):
            p.sliders["k"].value = v
            assert p.last_full_draw
        assert p.full_draws == n + 2
    finally:
        plt.close(p.fig)


def test_panel_restores_canvas_and_dpi(panel):
    canvas, dpi = panel.fig.canvas, panel.fig.dpi
    panel.sliders["k"].value = 1.2
    assert panel.fig.canvas is canvas and panel.fig.dpi == dpi
    w, h = panel.fig.get_size_inches() * panel.pixel_dpi
    assert pixels(panel.image.value).shape[:2] == (round(h), round(w))


def test_png_is_drawn_at_twice_its_css_size(panel):
    assert panel.density == 2 and panel.pixel_dpi == 2 * panel.dpi
    w_css, h_css = panel.css_size
    assert (w_css, h_css) == (round(8 * panel.dpi), round(3 * panel.dpi))
    assert panel.image.width == str(w_css)                      # the page shows it at its CSS size
    assert pixels(panel.image.value).shape[:2] == (2 * h_css, 2 * w_css)
    assert np.array_equal(pixels(panel.image.value), panel.render())   # the PNG holds render()'s pixels
    with pytest.raises(ValueError, match="density must be a positive number"):
        GainPanel(panel.fig, panel.redraw_fn, density=0, k=slider(1.0, 0.5, 3.0))


def test_failing_redraw_is_reported_and_the_sliders_go_back():
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1], [0, 1])

    def redraw(k):
        if k > 2:
            raise ValueError("k too large for this test")
        line.set_ydata([0, k])

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.5))
    try:
        p.sliders["k"].value = 1.5
        shown = pixels(p.image.value)
        p.sliders["k"].value = 2.5
        assert "k = 2.5: redraw failed: ValueError: k too large" in p.status.value
        assert "back at k = 1.5" in p.status.value
        assert p.sliders["k"].value == 1.5                      # readout and figure agree again
        assert np.array_equal(pixels(p.image.value), shown)
        p.sliders["k"].value = 0.5
        assert p.status.value == "" and p.image.layout.visibility == "visible"
    finally:
        plt.close(fig)


def test_failing_drawing_is_reported_and_the_figure_matches_the_readout():
    # issue 18, case 4: an artist that cannot be drawn (x and y of different lengths)
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1, 2], [0, 1, 2])

    def redraw(k):
        line.set_data([0, 1, 2], [0, k] if k > 2 else [0, k, k])

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.5))
    try:
        shown = pixels(p.image.value)
        p.sliders["k"].value = 2.5
        assert "k = 2.5: drawing failed:" in p.status.value and "back at k = 1" in p.status.value
        assert p.sliders["k"].value == 1.0
        assert np.array_equal(pixels(p.image.value), shown)
        res = p.time_moves([("k", 3.0), ("k", 1.5)])
        assert len(res["errors"]) == 1 and "k = 3: drawing failed" in res["errors"][0]
        assert p.values() == {"k": 1.0} and p.status.value == ""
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


def test_time_moves_counts_and_restores(panel):
    before, ylim = pixels(panel.image.value), panel.fig.axes[1].get_ylim()
    res = panel.time_moves([("k", 1.01), ("k", 1.02), ("k", 2.9)])
    # back as it was: values, the axis that the last move rescaled, and the picture
    assert panel.fig.axes[1].get_ylim() == ylim and np.array_equal(pixels(panel.image.value), before)
    assert res["moves"] == 3 and res["blits"] == 2 and res["full_draws"] == 1
    assert [r["full_draw"] for r in res["records"]] == [False, False, True]
    assert res["median_ms"] > 0 and res["blit_ms"] > 0 and res["full_ms"] > 0 and not res["errors"]
    assert panel.values() == {"k": 1.0, "c": 0.5}
    r = panel._agg.renderer
    kept_texts = dict(r._texts)
    hits, misses, legends = r.text_hits, r.text_misses, panel._agg.legends.hits
    full = panel.time_moves([("k", 1.01), ("k", 1.02)], full_draw=True)   # each move draws everything
    assert full["full_draws"] == 2 and full["blits"] == 0
    # the unchanged texts pasted, the new titles drawn; the legend pasted by each full draw
    assert r.text_hits - hits > 2 * 10 and r.text_misses - misses >= 2
    assert panel._agg.legends.hits == legends + 2
    assert dict(r._texts) == kept_texts          # and the store as it was: the next moves time as first
    hits, misses = r.text_hits, r.text_misses
    fresh = panel.time_moves([("k", 1.01), ("k", 1.02)], full_draw=True, fresh_texts=True)
    assert fresh["full_draws"] == 2 and r.text_hits == hits and r.text_misses - misses > 2 * 10
    assert dict(r._texts) == kept_texts


def test_time_moves_rejects_bad_moves(panel):
    with pytest.raises(ValueError, match="fresh_texts=True needs full_draw=True"):
        panel.time_moves([("k", 1.01)], fresh_texts=True)
    with pytest.raises(ValueError, match="names slider 'K'"):
        panel.time_moves([("K", 1.5)])
    with pytest.raises(ValueError, match="leaves the slider at 1.0"):
        panel.time_moves([("k", 1.0)])
    with pytest.raises(ValueError, match="at least one move"):
        panel.time_moves([])


def test_panel_rejects_bad_arguments():
    fig, _ = plt.subplots()
    try:
        with pytest.raises(ValueError, match="at least one slider"):
            GainPanel(fig, lambda: None)
        with pytest.raises(ValueError, match="redraw must be callable"):
            GainPanel(fig, None, k=slider(1.0, 0.0, 2.0))
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="0 < min < max"):
        log_slider(1.0, 0.0, 10.0)


def test_steady_ylim_hysteresis_and_errors():
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1], [-0.3, 0.9])
    ax.set_ylim(-5.0, 5.0)
    assert steady_ylim(ax) and ax.get_ylim() == (-0.5, 1.0)
    line.set_ydata([-0.2, 0.5])                 # fits and fills 0.7 / 1.5 >= 0.4: kept
    assert not steady_ylim(ax)
    line.set_ydata([-0.2, 1.3])                 # leaves the axis
    assert steady_ylim(ax) and ax.get_ylim()[1] >= 1.3
    line.set_ydata([2.0, 2.0])                  # flat data still gets a non-empty range around it
    assert steady_ylim(ax)
    lo, hi = ax.get_ylim()
    assert lo < 2.0 < hi
    with pytest.raises(ValueError, match="fill must lie in"):
        steady_ylim(ax, fill=1.5)
    ax.set_yscale("log")
    with pytest.raises(ValueError, match="linear y-axis"):
        steady_ylim(ax)
    plt.close(fig)


def test_transparent_figure_keeps_its_alpha_channel():
    fig, ax = plt.subplots()
    fig.patch.set_alpha(0.0)
    line, = ax.plot([0, 1], [0, 1])
    p = GainPanel(fig, lambda k: line.set_ydata([0, k]), k=slider(1.0, 0.0, 2.0, 0.5))
    try:
        assert Image.open(io.BytesIO(p.image.value)).mode == "RGBA"
    finally:
        plt.close(fig)
    q = new_panel()
    try:
        assert Image.open(io.BytesIO(q.image.value)).mode == "RGB"
    finally:
        plt.close(q.fig)


def test_new_ticks_each_move_are_drawn(panel):
    # a redraw that replaces the locator (set_yticks) must not be blitted over the old ticks
    ax = panel.fig.axes[1]
    inner = panel.redraw_fn

    def redraw(k, c=0.5):
        inner(k, c)
        ax.set_yticks([-k, 0.0, k])

    panel.redraw_fn = redraw
    for v in (1.1, 1.2):
        panel.sliders["k"].value = v
        assert panel.last_full_draw
        drawn = pixels(panel.image.value)
        panel.invalidate()
        panel.update()
        assert np.array_equal(drawn, pixels(panel.image.value))


def test_arrow_moves_step_up_then_below_the_start():
    fig, ax = plt.subplots()
    line, = ax.plot([0, 1], [0, 1])
    p = GainPanel(fig, lambda k, P: line.set_ydata([0, k * P]),
                  k=slider(2.8, 0.0, 3.0, 0.1), P=log_slider(1.0, 0.01, 100.0))
    try:
        assert [round(v, 10) for _, v in p.arrow_moves("k", 3)] == [2.9, 3.0, 2.5]
        assert [round(v, 10) for _, v in p.arrow_moves("P", 2)] == [round(10 ** 0.05, 10), round(10 ** 0.1, 10)]
        res = p.time_moves(p.arrow_moves("k", 2))
        assert res["moves"] == 2 and p.values()["k"] == 2.8
        with pytest.raises(ValueError, match="no slider 'K'"):
            p.arrow_moves("K", 1)
        with pytest.raises(ValueError, match="count must be a positive integer"):
            p.arrow_moves("k", 0)
    finally:
        plt.close(fig)


def test_slider_labels_are_never_cut():
    """Issue 18, case 19: JupyterLab gives a label 80 px and cuts the rest ("lambda [1..."); P4's
    "k [N m s/rad]" and P2's "k_D [N m s/rad]" are wider (85 and 102 px in Chromium here). The
    panel's sliders take the label's own width; a style of one's own is kept."""
    for s in (slider(1.0, 0.0, 2.0, description="k [N m s/rad]"),
              log_slider(10.0, 1.0, 100.0, description="k_D [N m s/rad]")):
        assert s.style.description_width == "initial"
    assert slider(1.0, 0.0, 2.0, style={"description_width": "120px"}).style.description_width == "120px"


def test_the_panel_draws_with_kept_texts(panel):
    panel.invalidate()
    panel.sliders["k"].value = 1.01
    r = panel._agg.renderer
    assert isinstance(r, _PanelRenderer) and panel.last_full_draw and r.text_hits > 10               # the axes' texts, drawn before


def test_kept_legend_pixels_cover_the_legend(panel):
    panel.invalidate()
    panel.update()
    leg = panel.fig.axes[1].get_legend()
    with panel._agg_canvas() as agg:
        extent = leg.get_window_extent(agg.get_renderer())       # laid out afresh
        assert extent.bounds == _legend_extent(leg).bounds and extent.width > 20
