"""The frame plan: passes run only when enabled, needed by the scene and consumed by the view."""

from __future__ import annotations

import copy

from conftest import scene
from viewer.render.graph.framegraph import DISABLED, NOT_CONSUMED, NOT_NEEDED
from viewer.render.graph.pipeline import plan
from viewer.render.settings import Settings


def runs(p):
    return {s.name for s in p.running}


def test_final_view_runs_the_deferred_chain():
    p = plan(scene("demo:cornell"), Settings())
    assert runs(p) == {"gbuffer", "ao_guard", "ssao", "ssao_blur", "ao_upsample", "screen_lighting", "light_volumes", "bloom",
                       "tonemap", "edge_mask", "antialias"}
    assert p.step("motion_blur").reason == NOT_NEEDED  # nothing moves
    assert "velocity" not in p.targets
    assert p.step("ao_reference").reason == NOT_CONSUMED
    assert p.step("forward").reason == DISABLED
    assert p.step("light_count").reason == NOT_CONSUMED


def test_albedo_view_needs_only_the_gbuffer():
    s = Settings()
    s.render.view = "albedo"
    p = plan(scene("demo:atrium"), s)
    assert runs(p) == {"gbuffer", "debug_view"}
    assert p.step("light_volumes").reason == NOT_CONSUMED
    assert set(p.targets) >= {"albedo", "debug"} and "hdr" not in p.targets


def test_no_punctual_lights_skips_volumes():
    sc = copy.copy(scene("demo:cornell"))
    sc.lights = []
    p = plan(sc, Settings())
    assert p.step("light_volumes").reason == NOT_NEEDED
    assert "screen_lighting" in runs(p)


def test_forward_technique_skips_the_gbuffer():
    s = Settings()
    s.lighting.technique = "forward"
    p = plan(scene("demo:cornell"), s)
    s.aa.mode = "fxaa"
    p = plan(scene("demo:cornell"), s)
    assert runs(p) == {"forward", "bloom", "tonemap", "antialias"}
    assert p.step("gbuffer").reason == NOT_CONSUMED
    assert p.step("ssao").reason == DISABLED
    assert p.step("screen_lighting").reason == DISABLED


def test_prune_off_forces_unneeded_passes():
    sc = copy.copy(scene("demo:cornell"))
    sc.lights = []
    s = Settings()
    s.plan.prune = False
    p = plan(sc, s)
    assert {"light_volumes", "light_count"} <= runs(p)


def test_memory_is_counted_only_for_running_targets():
    s = Settings()
    full = plan(scene("demo:cornell"), s, (100, 100))
    s.render.view = "depth"
    small = plan(scene("demo:cornell"), s, (100, 100))
    assert small.total_bytes < full.total_bytes
    assert full.total_bytes == sum(d.bytes_at((100, 100)) for d in full.targets.values())


def test_ao_settings_shape_the_plan():
    s = Settings()
    s.ssao.blur = False
    s.ssao.resolution = "full"
    p = plan(scene("demo:cornell"), s)
    assert "ssao" in runs(p) and p.step("ssao_blur").reason == DISABLED and p.step("ao_upsample").reason == DISABLED
    assert "ao" in p.step("screen_lighting").reads
    s.ssao.intensity = 0.0
    p = plan(scene("demo:cornell"), s)
    assert p.step("ssao").reason == NOT_NEEDED
    s.ssao.intensity = 1.0
    s.ssao.resolution = "auto"  # half resolution on software GL: the upsample reads the raw AO
    p = plan(scene("demo:cornell"), s, software=True)
    assert p.step("ao_upsample").reads[0] == "ao" and "ao_upsampled" in p.step("screen_lighting").reads
    assert p.targets["ao"].size_for((1280, 720)) == (640, 360)
    p = plan(scene("demo:cornell"), s, software=False)
    assert not p.step("ao_upsample").runs and p.targets["ao"].size_for((1280, 720)) == (1280, 720)
    s = Settings()
    s.ssao.resolution = "half"
    p = plan(scene("demo:cornell"), s, (200, 100))
    assert p.targets["ao"].size_for((200, 100)) == (100, 50)
    s.render.view = "ao_error"
    assert plan(scene("demo:cornell"), s).step("ao_reference").reason == NOT_NEEDED  # no reference handed in
    p = plan(scene("demo:cornell"), s, inputs=("ao_reference",))
    assert {"ssao", "ssao_blur", "ao_reference", "debug_view"} <= runs(p)
