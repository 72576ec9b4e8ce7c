"""Interior views for the AO bench (issue 16, part 1): demo:interior and the atrium's arcade, each
measured against ray-traced AO. The bench reports MAE, bias and the ratio to AO = 1 per view."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scene
from viewer.bench import ao
from viewer.bench.views import ao_views


def test_interior_views_are_listed():
    atrium = dict((name, inside) for name, _, inside in ao_views(scene("demo:atrium"), 16 / 9))
    assert atrium == {"default": False, "arcade": True}
    interior = [name for name, _, inside in ao_views(scene("demo:interior"), 16 / 9) if inside]
    assert interior == ["hall", "door"]


def test_interior_demo_has_hidden_occluders(make_renderer):
    """The hall view sees columns behind columns and the ceiling: covered everywhere, no sky."""
    sc = scene("demo:interior")
    name, cam, _ = ao_views(sc, 16 / 9)[0]
    frame = make_renderer((96, 54)).render(sc, cam)
    assert name == "hall" and (frame.target("vdepth") > 0).all()


def test_bench_reports_each_interior_view(gl):
    rows = ao.run(["demo:interior"], size=(64, 36), methods=("gtao",), samples=(16,), blurs=(True,), frames=1,
                  ref_samples=16, log=lambda *_: None, baked=False)  # baked AO: tests/test_baked_ao.py
    assert [r["view"] for r in rows if r["method"] == "gtao"] == ["hall", "door"]
    assert [r["view"] for r in rows if r["method"] == "gtao, 2 layers"] == ["hall", "door"]
    assert [r["view"] for r in rows if r["method"] == "gtao, guard band 15%"] == ["hall", "door"]
    for r in rows:
        assert r["interior"] and np.isfinite(r["mae"]) and np.isfinite(r["bias"])
        assert 0.0 < r["ratio"] < 1.0, r  # better than AO = 1, and worse than perfect
    assert "hall" in ao.interior_summary(rows)


def test_tuning_fits_on_held_in_views_and_reports_held_out_ones(gl):
    """bench ao --tune: every grid point is measured on every view; the pick is the best held-in
    mean, and the held-out views (demo:interior) are reported, not fitted."""
    from viewer.bench import ao_tune

    rows, best = ao_tune.tune(size=(64, 36), ref_samples=16, powers=(1.0, 1.5), biases=(0.02,), log=lambda *_: None)
    assert len(rows) == 2 and best is min(rows, key=lambda r: r["held_in"])
    for r in rows:
        held_in = np.mean([r[f"{s}/{n}"] for s, n in ao_tune.HELD_IN])
        assert r["held_in"] == pytest.approx(held_in) and np.isfinite(r["held_out"])
    assert {s for s, _ in ao_tune.HELD_OUT}.isdisjoint({s for s, _ in ao_tune.HELD_IN})
    text = ao_tune.report_text(rows, best)
    assert "held out: demo:interior hall, demo:interior door" in text and "fitted on the held-in views" in text


def ratio_with(renderer, sc, cam, ref, **ssao) -> float:
    """GTAO 16 + blur at full resolution with the given ssao settings: its MAE / MAE of AO = 1."""
    from viewer.bench.ao import ao_errors, ssao_frame
    from viewer.render.settings import Settings

    s = Settings()
    s.ssao.resolution = "full"
    for key, value in ssao.items():
        setattr(s.ssao, key, value)
    _, ao, covered = ssao_frame(renderer, sc, cam, s, 1)
    return ao_errors(ao, ref, covered)["ratio"]


def interior_at(make_renderer, size=(192, 108)):
    """demo:interior, the size, a renderer of that size and the default AO radius."""
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.settings import Settings

    sc = scene("demo:interior")
    return sc, size, make_renderer(size), ssao_radius(sc, Settings())


def interior_views_with_reference(sc, size, radius):
    """(name, camera, 128-ray reference AO) for each view of demo:interior."""
    from viewer.reference.ao import reference_ao

    for name, cam, _ in ao_views(sc, size[0] / size[1]):
        yield name, cam, reference_ao(sc, cam, size, radius, 128).ao


def test_a_second_depth_layer_holds_what_the_first_hides_and_helps_ao(make_renderer):
    """ssao.layers = 2 on the interior's views: where the second layer has a surface it lies at
    least the separation behind the first; GTAO marching both layers is closer to the ray-traced
    reference than with one (hall 0.42 -> 0.38 and door 0.56 -> 0.54 at 320x180)."""
    from viewer.render.passes.second_layer import SEPARATION
    from viewer.render.settings import Settings

    sc, size, r, radius = interior_at(make_renderer)
    for name, cam, ref in interior_views_with_reference(sc, size, radius):
        s = Settings()
        s.ssao.layers, s.ssao.resolution, s.render.view = 2, "full", "depth2"
        frame = r.render(sc, cam, s)
        d1, d2 = frame.target("vdepth"), frame.target("vdepth2")
        both = (d1 > 0) & (d2 > 0)
        assert both.mean() > 0.2 and np.all(d2[both] >= d1[both] + SEPARATION * radius * 0.999), name
        ratios = [ratio_with(r, sc, cam, ref, layers=layers, guard_band=0.0) for layers in (1, 2)]  # layers alone
        assert ratios[1] < ratios[0], (name, ratios)
    plan = r.plan(sc, Settings())
    assert not plan.step("second_layer").runs and "ssao.layers = 1" in plan.step("second_layer").detail


def test_the_guard_band_is_the_frame_extended_and_finds_occluders_off_screen(make_renderer):
    """ssao.guard_band = 0.15: the band's centre is the G-buffer's depth (the same rays), and with
    it GTAO is much closer to the ray-traced AO on the interior views (at 320x180: hall 0.42 ->
    0.29, door 0.56 -> 0.21 of AO = 1), where the missing occluders were just off screen."""
    from viewer.render.settings import Settings

    sc, size, r, radius = interior_at(make_renderer)
    for name, cam, ref in interior_views_with_reference(sc, size, radius):
        s = Settings()
        s.ssao.guard_band = 0.15
        frame = r.render(sc, cam, s)
        band, depth = frame.target("vdepth_guard"), frame.target("vdepth")
        my, mx = (band.shape[0] - size[1]) // 2, (band.shape[1] - size[0]) // 2
        assert band.shape[1] - size[0] == 2 * mx and band.shape[0] - size[1] == 2 * my and mx > 20
        centre = band[my:my + size[1], mx:mx + size[0]]
        both = (centre > 0) & (depth > 0)
        assert np.array_equal(centre > 0, depth > 0) and np.percentile(np.abs(centre[both] / depth[both] - 1), 99) < 1e-5
        ratios = [ratio_with(r, sc, cam, ref, guard_band=guard) for guard in (0.0, 0.15)]
        assert ratios[1] < 0.85 * ratios[0], (name, ratios)
    assert r.plan(sc, Settings()).step("ao_guard").runs  # the default
    off = Settings()
    off.ssao.guard_band = 0.0
    plan = r.plan(sc, off)
    assert not plan.step("ao_guard").runs and "ssao.guard_band = 0" in plan.step("ao_guard").detail
