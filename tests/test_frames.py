"""Precomputed slider frames (armlib.notebook.frames) and the panel's two renderings.

The central check: every frame of a panel's static rendering has exactly the
pixels of the live panel's PNG after ``redraw`` at those gains (a new panel at
the defaults, moved there).
"""

import base64
import json
import math
import pathlib
import re
import sys

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from armlib.notebook import frames  # noqa: E402
from armlib.notebook.panel import GainPanel, log_slider, slider  # noqa: E402
from test_widgets import make_figure, pixels  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = re.compile(r'<script type="application/json" class="armlib-frames-data">(.*?)</script>', re.S)


def panel_data(html: str) -> dict:
    return json.loads(DATA.search(html).group(1))


def frame_pixels(data: dict, key: str) -> np.ndarray:
    src = data["images"][data["frames"][key]["image"]]
    return frames.decode(base64.b64decode(src.split(",", 1)[1]))


def new_panel(k=1.0, c=0.5, small=False, **kw):
    fig, redraw = make_figure()
    fig.set_size_inches(*((2.0, 1.0) if small else (5.0, 2.5)))   # small: for the bookkeeping only
    return GainPanel(fig, redraw, k=slider(k, 0.5, 3.0, 0.01), c=slider(c, -2.0, 2.0, 0.1), **kw)


# ----------------------------------------------------------------------------- positions
def test_positions_span_the_range_with_the_default_and_the_step():
    vals = frames.positions(10, 150, 60, step=5)
    assert len(vals) == 9 and vals[0] == 10 and vals[-1] == 150 and 60 in vals
    assert all(abs((v - 10) / 5 - round((v - 10) / 5)) < 1e-9 for v in vals)   # live slider steps
    log = frames.positions(-3, 1, 0.02, step=0.05, log=True)
    assert len(log) >= 9 and math.isclose(log[0], 1e-3) and math.isclose(log[-1], 10.0) and 0.02 in log
    exps = [math.log10(v) for v in log if v != 0.02]
    assert all(abs((e + 3) / 0.05 - round((e + 3) / 0.05)) < 1e-6 for e in exps)
    top = frames.positions(0.5, 20, 20, step=0.5)                 # default at the top end
    assert len(top) == 9 and top[-1] == 20 and top[0] == 0.5
    assert frames.positions(math.log10(5), 3.0, 100, step=0.05, log=True)[-1] == 1000.0  # no 998 beside it


@pytest.mark.parametrize("args, match", [
    ((1, 1, 1), "lo < hi"), ((0, 1, 2), "outside the slider's range"), ((0, 1, 0.5, 1), "n must be"),
    ((0, float("nan"), 0.5), "hi must be finite"), ((0, 1, "0.5"), "default must be"),
    ((0, 1, 0.5, 10**6), r"n must be an integer in 2..41"),
    ((-1, 1, 0.5, 9, 0, True), "step must be positive"),
])
def test_positions_reject_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        frames.positions(*args)


def test_combinations_one_slider_at_a_time_then_the_grid():
    a = frames.Axis("a", "A", (1, 2, 3), ("1", "2", "3"), 1, grid=(0, 1, 2))
    b = frames.Axis("b", "B", (1, 2, 3, 4), ("1", "2", "3", "4"), 0, grid=(0, 3))
    c = frames.Axis("c", "C", (1, 2), ("1", "2"), 0)
    one = frames.combinations([a, b, c])
    assert one[0] == (1, 0, 0) and len(one) == 1 + 2 + 3 + 1 and len(set(one)) == len(one)
    assert all(sum(x != d for x, d in zip(combo, (1, 0, 0))) <= 1 for combo in one)
    both = frames.combinations([a, b, c], grids=[("a", "b")])
    assert set(one) < set(both) and {(0, 3, 0), (2, 3, 0)} <= set(both) and len(both) == len(one) + 2


def test_encode_keeps_every_pixel():
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (40, 60, 3), dtype=np.uint8)
    mime, data = frames.encode(rgb)
    assert mime == "image/webp" and np.array_equal(frames.decode(data), rgb)
    rgba = rng.integers(0, 256, (40, 60, 4), dtype=np.uint8)
    rgba[::2, :, 3] = 0                                            # colour under full transparency too
    assert np.array_equal(frames.decode(frames.encode(rgba)[1]), rgba)


def test_wanted_follows_the_environment(monkeypatch):
    monkeypatch.delenv(frames.ENV, raising=False)
    assert not frames.wanted() and frames.wanted(True) and not frames.wanted(False)
    monkeypatch.setenv(frames.ENV, "1")
    assert frames.wanted() and not frames.wanted(False)
    with pytest.raises(ValueError, match="True, False or None"):
        frames.wanted("yes")


# ----------------------------------------------------------------------------- the panel's frames
@pytest.fixture(scope="module")
def rendered():
    p = new_panel()
    before, values = pixels(p.image.value), p.values()
    html = p.static_html()
    after = (pixels(p.image.value), p.values(), [ax.get_ylim() for ax in p.fig.axes])
    plt.close(p.fig)
    return html, before, values, after


def test_every_frame_is_the_live_png_at_its_gains(rendered):
    html, *_ = rendered
    data = panel_data(html)
    names = [s["name"] for s in data["sliders"]]
    assert len(data["frames"]) == 1 + 8 + 8                        # two sliders, 9 positions each
    live_values = {"k": frames.positions(0.5, 3.0, 1.0, step=0.01),
                   "c": frames.positions(-2.0, 2.0, 0.5, step=0.1)}
    checked = 0
    for key in data["frames"]:
        idx = [int(i) for i in key.split(",")]
        gains = {n: live_values[n][i] for n, i in zip(names, idx)}
        fresh = new_panel()                                        # a new panel at the defaults ...
        try:
            for n, v in gains.items():
                if v != fresh.sliders[n].value:
                    fresh.sliders[n].value = v                     # ... moved there, as a reader would
            assert not fresh.status.value
            assert np.array_equal(frame_pixels(data, key), pixels(fresh.image.value)), \
                f"frame {key} ({gains})"
            checked += 1
        finally:
            plt.close(fresh.fig)
    assert checked == 17


def test_some_frames_widen_an_axis(rendered):
    # the check above covers a frame drawn with wider limits (k = 2, the bump), not only blitted ones
    html, *_ = rendered
    k_at_2 = frames.positions(0.5, 3.0, 1.0, step=0.01).index(2.0)
    assert f"{k_at_2},{panel_data(html)['sliders'][1]['default']}" in panel_data(html)["frames"]
    p = new_panel()
    try:
        ylim = p.fig.axes[1].get_ylim()
        p.sliders["k"].value = 2.0
        assert p.last_full_draw and p.fig.axes[1].get_ylim() != ylim
    finally:
        plt.close(p.fig)


def test_the_panel_is_back_at_its_defaults_after_the_frames(rendered):
    html, before, values, (after, values_after, ylims) = rendered
    assert values_after == values
    assert np.array_equal(after, before)
    data = panel_data(html)
    default_key = ",".join(str(s["default"]) for s in data["sliders"])
    assert np.array_equal(frame_pixels(data, default_key), before)   # the default frame is the default PNG


def test_static_html_controls_and_note(rendered):
    html, *_ = rendered
    data = panel_data(html)
    inputs = re.findall(r'<input class="armlib-frames-range" type="range" min="0" max="(\d+)" step="1" '
                        r'value="(\d+)" data-name="(\w+)"[^>]*disabled>', html)
    assert [(int(m), int(v), n) for m, v, n in inputs] == [(8, 2, "k"), (8, 5, "c")]
    assert re.search(r'<output>1</output>.*<output>0.5</output>', html)
    note = re.search(r'<p class="armlib-frames-note"[^>]*>(.*?)</p>', html).group(1)
    assert note.startswith("Precomputed frames: 9 values per slider, minimum to maximum")
    assert 'width="360" height="180"' in html                      # CSS size; the frames are 2x
    assert frame_pixels(data, "2,5").shape == (360, 720, 3)


def test_a_failing_position_keeps_its_message_and_the_live_panel_agrees():
    fig, ax = plt.subplots(figsize=(3, 2))
    line, = ax.plot([0, 1], [0, 1])

    def redraw(k):
        if k > 2.5:
            raise ValueError(f"k = {k} is too large for this test")
        line.set_ydata([0, k])

    p = GainPanel(fig, redraw, k=slider(1.0, 0.0, 3.0, 0.25))
    try:
        data = panel_data(p.static_html())
        assert data["sliders"][0]["texts"][-1] == "3"
        top = str(len(data["sliders"][0]["texts"]) - 1)
        assert data["frames"][top] == {"error": "ValueError: k = 3.0 is too large for this test"}
        p.sliders["k"].value = 3.0                                 # the live panel: same error, goes back
        assert "ValueError: k = 3.0 is too large" in p.status.value and p.values() == {"k": 1.0}
    finally:
        plt.close(fig)


def test_grid_of_two_sliders():
    p = new_panel(grid=("k", "c"), small=True)
    try:
        html = p.static_html()
        data = panel_data(html)
        k, c = data["sliders"]
        assert data["grids"] == [["k", "c"]]
        assert len(k["texts"]) == 9 and len(c["texts"]) == 9         # the grid takes 7 of each slider's 9
        n_grid = sum(1 for key in data["frames"]
                     if all(int(i) != s["default"] for i, s in zip(key.split(","), (k, c))))
        assert n_grid == 6 * 6                                     # 7 x 7 minus the default row and column
        assert "k and c also together (7 x 7)" in html
    finally:
        plt.close(p.fig)


def test_a_slider_too_coarse_for_its_frames_is_refused():
    fig, redraw = make_figure()
    try:
        coarse = GainPanel(fig, redraw, k=slider(1.0, 0.5, 3.0, 0.5))    # 6 steps: fewer than 9 values
        with pytest.raises(ValueError, match="only 6 distinct positions"):
            coarse.static_html()
    finally:
        plt.close(fig)


def test_one_output_two_renderings(monkeypatch):
    monkeypatch.delenv(frames.ENV, raising=False)
    p = new_panel(small=True)
    try:
        live = p._repr_mimebundle_()
        assert "application/vnd.jupyter.widget-view+json" in live and "text/html" not in live
        monkeypatch.setenv(frames.ENV, "1")                        # as in the book build
        both = p._repr_mimebundle_()
        assert "application/vnd.jupyter.widget-view+json" in both
        assert 'class="armlib-frames"' in both["text/html"]
        assert "text/html" not in new_panel(frames=False, small=True)._repr_mimebundle_()
    finally:
        plt.close("all")


def test_log_slider_positions_in_the_panel():
    fig, ax = plt.subplots(figsize=(3, 2))
    line, = ax.plot([0, 1], [0, 1])
    p = GainPanel(fig, lambda P: line.set_ydata([0, math.log10(P)]), P=log_slider(1.0, 1e-3, 10.0))
    try:
        (axis,) = p.axes_for_frames()
        assert math.isclose(axis.values[0], 1e-3) and math.isclose(axis.values[-1], 10.0)
        assert axis.values[axis.default] == 1.0 and len(axis.values) == 9
        assert axis.texts[0] == "0.001" and axis.texts[-1] == "10"
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- the book's side
def test_the_extension_writes_frames_to_files(tmp_path, rendered):
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    try:
        import static_panels
    finally:
        sys.path.pop(0)
    html, *_ = rendered
    added = []

    class App:
        class builder:
            outdir = str(tmp_path)
        class config:
            nb_ipywidgets_js = {}
        add_js_file = staticmethod(lambda name, **kw: added.append(name))

    class State:
        attributes = {"type": "application/vnd.jupyter.widget-state+json"}

    context = {"body": "<p>before</p>" + html, "pathto": lambda p, resource: "../" + p,
               "script_files": ["a.js", State()]}
    static_panels._ship_panels(App, "notebooks/p0", "page.html", context, None)
    body = context["body"]
    assert "data:image" not in body and added == ["armlib_frames.js"] and context["script_files"] == ["a.js"]
    data = panel_data(body)
    files = sorted((tmp_path / "_images" / "armlib-frames").iterdir())
    assert len(files) == len(data["images"]) and all(src.startswith("../_images/armlib-frames/")
                                                     for src in data["images"])
    original = panel_data(html)
    for src_new, src_old in zip(data["images"], original["images"]):
        assert (tmp_path / src_new[3:]).read_bytes() == base64.b64decode(src_old.split(",", 1)[1])
