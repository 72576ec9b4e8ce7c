"""Baked AO (ssao.baked, issue 16 part 2): the lightmap against the ray-traced reference on a still
scene, the disk cache, what the plan runs, and that an animated scene keeps screen-space AO."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import scene
from viewer.bench.ao import ao_errors
from viewer.bench.stability_scenes import floor_and_box, framed
from viewer.reference.ao import reference_ao
from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.settings import Settings
from viewer.scene import gltf_builder, load_scene
from viewer.scene.baked_ao import bake, bakeable

SIZE = (128, 72)
TEXELS = 8.0  # per R: coarser than the default 20, so that the test bakes in a second or two


@pytest.fixture(scope="module")
def box_scene():
    return floor_and_box().build()


def baked_settings() -> Settings:
    s = Settings()
    s.ssao.baked = True
    s.ssao.baked_texels = TEXELS
    return s


def lighting_ao(make_renderer, sc, cam, settings):
    r = make_renderer(SIZE)
    frame = r.render(sc, cam, settings)
    name = frame.plan.resolve("ao")
    return frame, frame.target(name).astype(np.float32), frame.target("vdepth") > 0


def test_baked_ao_is_closer_to_ray_traced_ao_than_screen_space_ao(make_renderer, box_scene):
    """A box on a floor, seen from above: the lightmap sees the contact the way the reference
    does; SSAO (GTAO 16 + blur) misses part of it. Both against 256 rays per pixel."""
    cam = framed(box_scene, SIZE, direction=(0.5, 0.8, 1.0))
    ref = reference_ao(box_scene, cam, SIZE, ssao_radius(box_scene, Settings()), 256).ao
    frame, baked, covered = lighting_ao(make_renderer, box_scene, cam, baked_settings())
    assert frame.plan.resolve("ao") == "ao_baked" and not frame.plan.step("ssao").runs
    _, ssao, _ = lighting_ao(make_renderer, box_scene, cam, Settings())
    b, s = ao_errors(baked, ref, covered), ao_errors(ssao, ref, covered)
    assert b["ratio"] < 0.6 * s["ratio"] and b["ratio"] < 0.3 and abs(b["bias"]) < 0.02, (b, s)
    darkest = float(np.nanmin(np.where(covered, ref, np.nan)))
    assert np.isfinite(baked[covered]).all() and abs(float(baked[covered].min()) - darkest) < 0.1  # the contact is as dark


def test_the_bake_is_cached_and_keyed_by_what_changes_it(box_scene):
    radius = ssao_radius(box_scene, Settings())
    first = bake(box_scene, radius, 16, texels_per_radius=4.0, refresh=True)
    again = bake(box_scene, radius, 16, texels_per_radius=4.0)
    assert not first.cached and again.cached and first.seconds > 0.0 and again.seconds == 0.0
    assert np.array_equal(first.lightmap, again.lightmap) and first.texels == again.texels > 100
    assert all(np.array_equal(a, b) for a, b in zip(first.uvs, again.uvs))
    other = bake(box_scene, radius * 1.5, 16, texels_per_radius=4.0, refresh=True)
    assert not np.array_equal(other.lightmap.shape, first.lightmap.shape) or not np.allclose(other.lightmap, first.lightmap)
    lm = first.lightmap
    assert lm.dtype == np.float32 and 0.0 <= lm.min() and lm.max() <= 1.0
    assert sum(len(u) for u in first.uvs) >= sum(len(m.positions) for m in box_scene.meshes)  # charts split vertices


def test_the_plan_says_why_and_an_animated_scene_keeps_ssao(make_renderer, tmp_path, box_scene):
    r = make_renderer((64, 36))
    still = r.plan(box_scene, baked_settings())
    assert still.step("baked_ao").runs and "baked once per scene" in still.step("baked_ao").detail
    assert not still.step("ssao").runs
    # The chain's reasons say where it stops: the blur's reader gives way to the baked AO.
    assert "ao_upsample would, but is not needed" in still.step("ssao_blur").detail
    assert "ssao_blur would, but is not consumed" in still.step("ssao").detail
    assert "ssao.baked = false" in r.plan(box_scene, Settings()).step("baked_ao").detail
    path = tmp_path / "tube.gltf"
    path.write_text(json.dumps(gltf_builder.skinned_tube()))
    moving = load_scene(str(path))
    assert not bakeable(moving)
    plan = r.plan(moving, baked_settings())
    assert not plan.step("baked_ao").runs and plan.step("ssao").runs and plan.resolve("ao") != "ao_baked"
    from viewer.render.passes.baked_ao import BakedAOPass  # the plan says "not consumed": SSAO holds "ao"

    assert "only a still scene is baked" in BakedAOPass().not_needed(plan.traits, baked_settings())
    forward = baked_settings()
    forward.lighting.technique = "forward"
    assert "forward" in r.plan(box_scene, forward).step("baked_ao").detail


def test_baked_ao_far_from_the_origin_and_scaled_is_the_same(make_renderer):
    """The atlas is made in texel units about the scene's centre and the rays scale with R: the
    scene 1e5 from the origin, or 1e3 times larger, gives the same AO (within float noise)."""
    from viewer.bench.stability_scenes import transformed

    base = transformed(scene("demo:cornell"), 1.0)
    s = baked_settings()
    s.ssao.baked_texels = 4.0
    out = []
    for scale, offset in ((1.0, (0.0, 0.0, 0.0)), (1.0, (1e5, -1e5, 1e5)), (1e3, (0.0, 0.0, 0.0))):
        sc = transformed(scene("demo:cornell"), scale, offset)
        cam = framed(transformed(scene("demo:cornell"), scale)).translated(offset)
        _, ao, covered = lighting_ao(make_renderer, sc, cam, s)
        out.append(np.where(covered, ao, 0.0))
    assert base is not None and all(np.isfinite(o).all() for o in out)
    assert np.percentile(np.abs(out[1] - out[0]), 99) < 0.02 and np.percentile(np.abs(out[2] - out[0]), 99) < 0.02
