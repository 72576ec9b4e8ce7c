"""Debug views say what they show (issue 17, item 14): the G-buffer overlay's tiles are named,
the heat maps and the AO error carry a colour bar with its range, and an empty view says why.
The colour bar is checked against the view itself: the ramp that the legend draws is the one the
shader paints, pixel for pixel."""

from __future__ import annotations

import numpy as np

from conftest import scene
from viewer.cli import main
from viewer.render.legend import Legend, annotate, heat_rgb, legend_for, overlay_tiles
from viewer.render.settings import Settings


def test_the_legend_ramp_is_the_shaders_heat_map(make_renderer):
    """The lights view paints heat(n / heat_max) for n light volumes: the numpy ramp of the
    legend gives the same colours (the view's target is RGBA8, so within one level)."""
    s = Settings()
    s.render.view = "lights"
    frame = make_renderer((160, 90)).render(scene("demo:atrium"), None, s)
    counts = frame.target("light_count")
    counts = counts[..., 0] if counts.ndim == 3 else counts
    image = frame.image().astype(int)
    lit = counts > 0
    assert lit.mean() > 0.3 and len(np.unique(counts[lit])) >= 4
    want = np.round(heat_rgb(counts[lit] / s.debug.heat_max) * 255).astype(int)
    assert np.abs(image[lit] - want).max() <= 1


def test_a_rendered_heat_map_carries_its_colour_bar_and_range(tmp_path, capsys):
    out = tmp_path / "lights.png"
    assert main(["render", "demo:atrium", "--view", "lights", "--size", "320x180", "-o", str(out)]) == 0
    from PIL import Image

    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    w, h = 320, 180
    bw = min(256, w - 16)
    x0, y0 = w - bw - 8, h - 10 - 22
    row = img[y0 + 5, x0:x0 + bw]
    want = np.round(heat_rgb((np.arange(bw) + 0.5) / bw) * 255).astype(int)
    assert np.abs(row - want).max() <= 1  # the bar is there, in the view's colours
    legend = legend_for_view("demo:atrium", "lights")
    assert legend.scale == "heat" and legend.hi == Settings().debug.heat_max and not legend.empty


def legend_for_view(spec, view, size=(96, 54)):
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.render.renderer import Renderer

    ctx = create_headless_context()
    r = Renderer(ctx, size)
    try:
        s = Settings()
        s.render.view = view
        return legend_for(r.render(scene(spec), None, s))
    finally:
        r.release()
        release_context(ctx)


def test_an_empty_view_says_why(tmp_path, capsys):
    """No point or spot light: the lights view is black, and says so (stderr and on the image);
    a single still frame's velocity view likewise."""
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "lights.png"
    assert main(["render", str(obj), "--view", "lights", "--size", "160x90", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "view lights: no point or spot lights in this scene" in err
    from PIL import Image

    img = np.asarray(Image.open(out).convert("L"))
    assert (img[4:40] > 200).sum() > 50  # the message is written on the black picture
    assert "nothing moved since the previous frame" in legend_for_view("demo:atrium", "velocity").empty
    assert legend_for_view("demo:atrium", "final") is None


def test_gbuffer_overlay_tiles_are_named_where_they_are_drawn():
    legend = legend_for_view("demo:atrium", "gbuffer", (320, 180))
    names = [n for n, _ in legend.tiles]
    assert names[0] == "final" and {"albedo", "normal", "depth"} <= set(names)
    assert legend.tiles[1][1] == overlay_tiles((320, 180), len(names))[1] == (80, 0, 80, 60)
    plain = np.full((180, 320, 3), 128, np.uint8)
    labelled = annotate(plain, legend)
    changed = np.argwhere(np.any(labelled != plain, axis=-1))
    for name, (x, y, tw, th) in legend.tiles:  # a label in each tile's top-left corner, nowhere else
        inside = (changed[:, 1] >= x) & (changed[:, 1] < x + tw) & (changed[:, 0] >= y) & (changed[:, 0] < y + 16)
        assert inside.any(), name
    tops = np.array([y for _, (x, y, tw, th) in legend.tiles])
    assert all(np.min(np.abs(tops - r)) < 16 for r in changed[:, 0])


def test_the_panel_shows_the_legend(gl, make_renderer):
    from conftest import PanelDriver

    d = PanelDriver(gl, make_renderer((64, 64)), scene("demo:cornell"))
    try:
        d.legend = Legend("light volumes covering each pixel", "heat", 0.0, 16.0, "lights", "why it is empty")
        d.frame()
        d.frame()
        assert "legend.bar" in d.panel.rects and "legend.empty" in d.panel.rects
        d.legend = None
        d.panel.rects.clear()
        d.frame()
        assert "legend.bar" not in d.panel.rects
    finally:
        d.close()
