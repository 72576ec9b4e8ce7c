"""The dynamic-resolution controller under a synthetic cost model (no timing): it converges to
a scale that meets the target, does not oscillate, comes back up when the load goes away, and
goes to full size when the view stops."""

from __future__ import annotations

import numpy as np

from viewer.app.dynamic_resolution import DynamicResolution


def frame_ms(scale: float, fixed: float, per_full_frame: float, rng=None) -> float:
    """A frame costs a fixed part plus a part proportional to its pixels; +-15 % noise."""
    noise = 1.0 + (rng.uniform(-0.15, 0.15) if rng is not None else 0.0)
    return (fixed + per_full_frame * scale * scale) * noise


def run(controller, frames, fixed, per_full_frame, rng):
    scales = []
    for _ in range(frames):
        scales.append(controller.scale)
        controller.update(frame_ms(controller.scale, fixed, per_full_frame, rng), moving=True)
    return scales


def test_converges_to_a_scale_that_meets_the_target_and_stays():
    rng = np.random.default_rng(1)
    c = DynamicResolution(target_ms=33.0)
    scales = run(c, 300, fixed=6.0, per_full_frame=300.0, rng=rng)
    settled = scales[100:]
    assert len(set(settled)) <= 2, sorted(set(settled))  # no oscillation: at most one step of dither
    s = settled[-1]
    assert frame_ms(s, 6.0, 300.0) <= 33.0  # meets the target without noise
    assert frame_ms(min(s + 4 * c.step, 1.0), 6.0, 300.0) > 0.9 * 33.0 or s == 1.0  # and is not needlessly low
    assert scales.index(s) < 40, "it gets there within a second or two"


def test_comes_back_up_when_the_load_goes_away():
    rng = np.random.default_rng(2)
    c = DynamicResolution(target_ms=33.0)
    run(c, 150, fixed=6.0, per_full_frame=600.0, rng=rng)  # heavy: low scale
    low = c.scale
    scales = run(c, 150, fixed=6.0, per_full_frame=20.0, rng=rng)  # light again: 26 ms at full size
    assert low < 0.35 and scales[-1] == 1.0


def test_clamps_to_the_floor_when_even_that_is_too_slow():
    c = DynamicResolution(target_ms=33.0, min_scale=0.25)
    scales = run(c, 100, fixed=50.0, per_full_frame=300.0, rng=None)
    assert scales[-1] == 0.25 and min(scales) == 0.25


def test_a_still_view_is_drawn_full_size_at_once():
    c = DynamicResolution(target_ms=33.0)
    run(c, 60, fixed=6.0, per_full_frame=300.0, rng=None)
    assert c.scale < 0.5
    assert c.update(500.0, moving=False) == 1.0
    assert c.render_size((1280, 720)) == (1280, 720)
    c.scale = 0.25
    assert c.render_size((1280, 720)) == (320, 180) and c.render_size((3, 1)) == (1, 1)


def test_one_slow_frame_does_not_move_it():
    c = DynamicResolution(target_ms=33.0)
    run(c, 100, fixed=6.0, per_full_frame=20.0, rng=None)  # fast: full size
    assert c.scale == 1.0
    c.update(400.0, moving=True)  # a hiccup (a shader compiles, a file loads)
    for _ in range(3):
        c.update(frame_ms(1.0, 6.0, 20.0), moving=True)
    assert c.scale == 1.0


def test_below_full_resolution_the_window_turns_the_ao_guard_band_off():
    """The guard band (on by default) is one more depth pass over 1.69x the pixels: frames drawn
    below full size leave it out, the full-size frame after the view stops has it."""
    from conftest import scene
    from viewer.app.dynamic_resolution import settings_at_scale
    from viewer.render.graph.pipeline import plan
    from viewer.render.settings import Settings

    s = Settings()
    assert s.ssao.guard_band > 0.0
    assert settings_at_scale(s, 1.0) is s
    reduced = settings_at_scale(s, 0.5)
    assert reduced.ssao.guard_band == 0.0 and s.ssao.guard_band > 0.0  # a copy: the window's settings stay
    s.render.moving_effects = "all"  # every effect as set: only the band goes
    reduced = settings_at_scale(s, 0.5)
    reduced.ssao.guard_band = s.ssao.guard_band
    assert reduced == s  # nothing else changed
    s.render.moving_effects = "reduced"
    sc = scene("demo:atrium")
    assert plan(sc, s, (320, 180)).step("ao_guard").runs
    assert not plan(sc, settings_at_scale(s, 0.5), (320, 180)).step("ao_guard").runs


def test_reduced_effects_while_moving():
    """render.moving_effects = reduced: a frame below full size leaves out AA (but temporal AA),
    motion blur and SSAO (bloom and shadows stay), the panel says which, and the full-size frame
    keeps them all."""
    from conftest import scene
    from viewer.app.dynamic_resolution import left_out_while_moving, settings_at_scale
    from viewer.app.panel import status_moving
    from viewer.render.graph.pipeline import plan
    from viewer.render.settings import Settings

    s = Settings()
    sc = scene("demo:atrium")
    moving = plan(sc, settings_at_scale(s, 0.5), (320, 180), render_size=(160, 90))
    assert not any(moving.step(p).runs for p in ("antialias", "ssao", "motion_blur"))
    assert moving.step("bloom").runs and moving.step("shadow_map").runs
    assert left_out_while_moving(s, 0.5) == ("aa", "motion_blur", "ssao") and left_out_while_moving(s, 1.0) == ()
    assert status_moving(left_out_while_moving(s, 0.5)) == "moving: aa, motion blur, ssao off"
    full = plan(sc, settings_at_scale(s, 1.0), (320, 180))
    assert full.step("antialias").runs and full.step("ssao").runs
    s.aa.mode = "taa"  # the AA made for a moving view stays, and resolves up to the window
    taa = plan(sc, settings_at_scale(s, 0.5), (320, 180), render_size=(160, 90))
    assert taa.step("taa").runs and left_out_while_moving(s, 0.5) == ("motion_blur", "ssao")
