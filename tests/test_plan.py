"""Simulate only what a scene calls for: the plan of each demo and of real scenes, written by hand
from what the scene contains; pruning never changes the image; re-planning and resources."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import diff_image, save_failure, scene, shared_asset
from viewer.render.lighting.brightness import ENV_BRDF_MAX, peak_radiance
from viewer.render.graph.diagnostics import gl_object_counts
from viewer.render.graph.framegraph import DISABLED, NOT_NEEDED
from viewer.render.graph.scene_traits import SceneTraits
from viewer.render.graph.pipeline import plan
from viewer.render.settings import Settings
from viewer.scene.model import Camera

# What every default frame runs whatever the scene: raster, AO (its guard band's depth, then at
# half resolution and upsampled: plans here are for software GL), the screen pass, tone mapping and
# the masked AA (all enabled by default, and every scene here has triangles).
AO = {"ao_guard", "ssao", "ssao_blur", "ao_upsample"}
BASE = {"gbuffer", "screen_lighting", "tonemap", "edge_mask", "antialias"} | AO


def runs(p) -> set[str]:
    return {s.name for s in p.running}


def terms_off(p, name="screen_lighting") -> set[str]:
    """Terms left out, but the background: it is off by default (lighting.environment_background)."""
    return {t for t, why in p.step(name).terms.items() if why is not None and t != "background"}


def with_settings(**changes) -> Settings:
    s = Settings()
    for key, value in changes.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    return s


# ---- expected plans, from each scene's content -------------------------------------------------
# Each entry: scene, settings changes, passes that run, screen terms left out, and why.
EXPECTED = [
    # Lamps are emissive spheres with point lights, two spots, a sun (which casts shadows);
    # nothing blends or moves.
    ("demo:atrium", {}, BASE | {"shadow_map", "light_volumes", "bloom"}, set()),
    # The ceiling quad is emissive, one point light below it, no directional light at all.
    ("demo:cornell", {}, BASE | {"light_volumes", "bloom"}, {"directional"}),
    # No emission, but point and spot lights (and near-mirror spheres under a key light).
    ("demo:spheres", {}, BASE | {"shadow_map", "light_volumes", "bloom"}, {"emission"}),
    # With the procedural rig at 0 lights, only the directional key is left: no volumes. The
    # roughness-0.05 spheres still make highlights far above the bloom threshold.
    ("demo:spheres?lights=0", {}, BASE | {"shadow_map", "bloom"}, {"emission"}),
    # Tiled technique: the lights are binned and shaded from the lists instead of volumes.
    ("demo:atrium", {"lighting__technique": "tiled"}, BASE | {"shadow_map", "light_tiles", "tiled_lighting", "bloom"}, set()),
    # The forward reference shades everything in one pass: no G-buffer, AO or screen pass.
    ("demo:cornell", {"lighting__technique": "forward", "aa__mode": "fxaa"}, {"forward", "bloom", "tonemap", "antialias"}, None),
    # AO intensity 0: AO would multiply by one, so neither AO pass runs.
    ("demo:atrium", {"ssao__intensity": 0.0}, BASE - AO | {"shadow_map", "light_volumes", "bloom"}, set()),
    # Shadows switched off: no shadow map.
    ("demo:atrium", {"shadows__enabled": False}, BASE | {"light_volumes", "bloom"}, set()),
]
# Files are lit by the studio environment: its prefilter pass runs (once; later frames keep it);
# the viewer's key light (files without lights get a key and a fill) casts shadows.
FILE = BASE | {"environment", "shadow_map"}
# A still model framed by its default view lies all on screen: the AO guard band has nothing to add.
FRAMED = FILE - {"ao_guard"}
SHARED = [
    # Emissive maps; no lights in the file, so the default rig of two directional lights.
    ("DamagedHelmet/glTF-Binary/DamagedHelmet.glb", {}, FRAMED | {"bloom"}, set()),
    # An animation moves the boxes: velocity and motion blur. Rough white-ish boxes under
    # 3.1 W/m^2 of directional light can pass the knee (0.8), so bloom stays.
    ("BoxAnimated/glTF-Binary/BoxAnimated.glb", {}, FILE | {"motion_blur", "bloom"}, {"emission"}),
    # BLEND materials: the transparent pass. No point or spot light, so no light lists for it.
    ("AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb", {}, FRAMED | {"transparent", "bloom"}, {"emission"}),
    # A rough (roughness 1) box of albedo 0.8, dimmed, in a uniform environment: no pixel can
    # reach the knee, so no bloom (the studio's softboxes, 12 times brighter, would reach it).
    ("Box/glTF/Box.gltf", {"render__exposure": 0.4, "lighting__environment": "uniform"}, BASE - {"ao_guard"} | {"shadow_map"},
     {"emission"}),
]


@pytest.mark.parametrize("spec,changes,expected,off", EXPECTED, ids=[f"{e[0]}{e[1] or ''}" for e in EXPECTED])
def test_demo_plan_matches_hand_written_expectation(spec, changes, expected, off):
    p = plan(scene(spec), with_settings(**changes), (320, 180))
    assert runs(p) == expected, f"unexpected: {runs(p) ^ expected}"
    if off is not None:
        assert terms_off(p) == off
    for step in p.skipped:
        assert step.reason and step.detail  # every skipped pass says why


@pytest.mark.parametrize("path,changes,expected,off", SHARED, ids=[s[0].split("/")[0] for s in SHARED])
def test_real_scene_plan_matches_hand_written_expectation(path, changes, expected, off):
    p = plan(scene(str(shared_asset(path))), with_settings(**changes), (320, 180))
    assert runs(p) == expected, f"unexpected: {runs(p) ^ expected}"
    assert terms_off(p) == off


def test_velocity_target_only_when_something_moves():
    still = plan(scene("demo:atrium"), Settings(), (320, 180))
    assert "velocity" not in still.targets and "velocity" not in still.step("gbuffer").writes
    moving = plan(scene(str(shared_asset("BoxAnimated/glTF-Binary/BoxAnimated.glb"))), Settings(), (320, 180))
    assert "velocity" in moving.targets


def test_transparent_pass_reads_the_tile_lists_when_there_are_lights():
    sc = copy.copy(scene(str(shared_asset("AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb"))))
    from viewer.scene.model import Light

    sc.lights = list(sc.lights) + [Light("point", position=(0, 1, 1), intensity=5.0, range=3.0)]
    p = plan(sc, Settings(), (320, 180))
    assert p.step("light_tiles").runs and p.step("light_tiles").writes == ("transparent_lists",)
    assert p.step("light_tiles").bytes > 0  # the lists' buffer is counted
    assert not p.step("tiled_lighting").runs  # volumes light the opaque surfaces


# ---- the bloom bound ---------------------------------------------------------------------------


def environment_weights(f0, c_diff, a, b):
    """shaders/common/environment.glsl's weights of the prefiltered radiance and of the
    irradiance, in numpy, from the BRDF table's (A, B)."""
    e_ss = a + b
    fss_ess = f0 * a + b
    f_avg = f0 + (1 - f0) / 21
    fms_ems = fss_ess * f_avg / (1 - (1 - e_ss) * f_avg) * (1 - e_ss)
    return fss_ess, fms_ems + c_diff * np.maximum(1 - fss_ess - fms_ems, 0)


def test_environment_brdf_stays_under_its_bound():
    from viewer.render.lighting.ibl import dfg_table

    t = dfg_table().astype(np.float64)
    for f0, c_diff in ((0.04, 1.0), (0.04, 0.0), (1.0, 0.0), (0.5, 0.5)):
        spec, diffuse = environment_weights(f0, c_diff, t[..., 0], t[..., 1])
        assert (spec + diffuse).max() <= ENV_BRDF_MAX + c_diff


@pytest.mark.parametrize("spec", ["Box/glTF/Box.gltf", "StanfordBunny/stanford-bunny.obj", "demo:spheres?lights=0"])
def test_no_pixel_exceeds_the_bloom_bound(make_renderer, spec):
    """The bound that lets bloom be skipped must hold for every pixel, including grazing ones."""
    sc = scene(spec if spec.startswith("demo:") else str(shared_asset(spec)))
    s = Settings()
    s.bloom.enabled = False
    s.aa.mode = "none"
    peak = peak_radiance(SceneTraits.of(sc), s)
    assert peak is not None
    for direction in [(0.6, 0.45, 1.0), (0.0, 0.02, 1.0), (-1.0, 0.9, 0.2)]:  # incl. grazing
        cam = Camera.framing(sc.bounds(), direction=direction, aspect=16 / 9)
        hdr = make_renderer((192, 108)).render(sc, cam, s).target("hdr")[..., :3].astype(np.float64)
        assert np.isfinite(hdr).all()
        assert hdr.max() <= peak, f"{hdr.max()} > bound {peak}"


# ---- pruning never changes the image --------------------------------------------------------------

# (scene, settings changes, the passes or terms the pruned plan must skip as not needed)
PRUNE_CASES = [
    ("demo:atrium", {}, {"motion_blur"}),  # static: no motion blur, no velocity
    ("demo:cornell", {}, {"motion_blur", "term:directional"}),
    ("demo:spheres", {}, {"motion_blur", "term:emission"}),
    ("demo:atrium", {"ssao__intensity": 0.0}, AO),
    ("demo:spheres?lights=0", {"lighting__technique": "tiled"}, {"light_tiles", "tiled_lighting"}),
    ("shared:DamagedHelmet/glTF-Binary/DamagedHelmet.glb", {}, {"light_volumes", "ao_guard"}),  # all on screen
    ("shared:Box/glTF/Box.gltf", {"render__exposure": 0.4, "lighting__environment": "uniform"},
     {"bloom", "light_volumes", "transparent", "ao_guard"}),
    ("shared:Box/glTF/Box.gltf", {"lighting__environment": "studio"}, {"light_volumes", "transparent", "ao_guard"}),
    ("demo:cornell", {"lighting__technique": "forward"}, {"transparent"}),
]


def test_the_guard_band_is_pruned_only_where_the_scene_is_all_on_screen():
    """ao_guard is not needed when the still scene's bounds project inside the frame (a framed
    model): GTAO reads the band only off screen, where it would hold sky. A camera close up or
    turned away keeps it (the image staying the same is PRUNE_CASES' job)."""
    from viewer.render.camera import FrameCamera
    from viewer.render.graph.framegraph import plan_frame
    from viewer.render.graph.pipeline import standard_passes
    from viewer.render.graph.views import find_view
    from viewer.render.graph.scene_traits import bounds_on_screen
    from viewer.scene.model import Camera

    sc = scene("demo:spheres")
    lo, hi = (np.asarray(b) for b in sc.bounds())
    centre, size = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
    far = Camera(position=tuple(centre + [0.0, 0.0, 3.0 * size]), target=tuple(centre), fov_y=40.0, near=0.1, far=10 * size)
    close = Camera(position=tuple(centre + [0.0, 0.0, 0.3 * size]), target=tuple(centre), fov_y=40.0, near=0.01, far=10 * size)
    away = Camera(position=far.position, target=tuple(centre + [0.0, 0.0, 6.0 * size]), fov_y=40.0, near=0.1, far=10 * size)
    build = lambda cam: FrameCamera.build(cam, (320, 180))
    assert bounds_on_screen(sc, build(far))
    assert not bounds_on_screen(sc, build(close)) and not bounds_on_screen(sc, build(away))
    assert SceneTraits.of(sc, camera=build(far)).scene_on_screen
    assert not SceneTraits.of(sc).scene_on_screen  # no camera: not known, so kept
    p = plan_frame(standard_passes(), SceneTraits.of(sc, camera=build(far)), Settings(), find_view("final"), (320, 180), (320, 180))
    assert not p.step("ao_guard").runs and "on screen" in p.step("ao_guard").detail


def _load(spec):
    return scene(str(shared_asset(spec[7:]))) if spec.startswith("shared:") else scene(spec)


@pytest.mark.parametrize("spec,changes,skips", PRUNE_CASES, ids=[f"{c[0].split('/')[-1]}{c[1] or ''}" for c in PRUNE_CASES])
def test_pruned_render_equals_forced_render(make_renderer, spec, changes, skips):
    sc = _load(spec)
    pruned_settings = with_settings(**changes)
    forced_settings = with_settings(**changes, plan__prune=False)
    size = (192, 108)
    pruned = make_renderer(size).render(sc, None, pruned_settings)
    # Not needed, or not consumed because what reads it is not needed (light_tiles for tiled shading).
    skipped = {s.name for s in pruned.plan.skipped if s.reason != DISABLED} | {f"term:{t}" for t in terms_off(pruned.plan)}
    assert skips <= skipped, f"expected {skips} to be skipped, skipped {skipped}"
    forced = make_renderer(size).render(sc, None, forced_settings)
    assert {t for t in skips if not t.startswith("term:")} <= {s.name for s in forced.plan.running}
    assert not terms_off(forced.plan)  # forced: every term compiled in
    a, b = pruned.image(), forced.image()
    diff = np.abs(a.astype(int) - b.astype(int)).max()
    if diff > 1:
        save_failure(f"prune_{spec.split('/')[-1]}", pruned=a, forced=b, diff=diff_image(a, b))
    assert diff <= 1, f"pruning changed the image by {diff}/255"


# ---- re-planning and resources ------------------------------------------------------------------


def test_replans_only_when_scene_settings_or_output_change(make_renderer):
    sc = scene("demo:cornell")
    r = make_renderer((64, 36))
    s = Settings()
    r.render(sc, None, s)
    r.render(sc, None, s)
    r.render(sc, None, s.copy())  # equal settings, another object
    assert r.plans_made == 1
    s2 = s.copy()
    s2.bloom.intensity = 0.1
    r.render(sc, None, s2)
    assert r.plans_made == 2
    s2.render.view = "albedo"
    r.render(sc, None, s2)
    assert r.plans_made == 3
    moved = Camera((0.1, 1.0, 3.9), (0.0, 1.0, 0.0), fov_y=38.0, near=0.05, far=10.0)
    s2.render.view = "final"
    r.render(sc, moved, s2)  # the camera moved: motion blur is needed now
    assert r.plans_made == 4
    assert r.render(sc, moved, s2).plan.step("motion_blur").reason == NOT_NEEDED  # still again
    assert r.plans_made == 5
    r.render(sc, moved, s2)
    assert r.plans_made == 5


def test_switching_views_releases_targets_without_leaking(gl, make_renderer):
    sc = scene("demo:spheres")
    r = make_renderer((64, 36))
    final, albedo = Settings(), Settings()
    albedo.render.view = "albedo"
    r.render(sc, None, final)
    r.render(sc, None, albedo)
    assert not r.pool.has("hdr") and not r.pool.has("bloom_0")  # dropped with the plan
    r.render(sc, None, final)
    assert r.pool.has("hdr")
    before = gl_object_counts(gl)
    for _ in range(100):
        r.render(sc, None, albedo)
        r.render(sc, None, final)
    after = gl_object_counts(gl)
    assert after == before, {k: (before[k], after[k]) for k in before if before[k] != after[k]}


def test_a_drag_keeps_the_motion_targets_and_still_frames_free_them_later(gl, make_renderer):
    """Frames of a drag alternate between moving and still (issue 17, item 17): the velocity and
    motion-blur targets the still frames drop are taken up again, not reallocated; after
    KEEP_FRAMES still frames they are released, and GL objects do not grow."""
    from viewer.render.graph.targets import KEEP_FRAMES

    sc = scene("demo:spheres")
    r = make_renderer((64, 36))
    s = Settings()
    cams = [Camera((0.1 * k, 1.0, 4.0), (0.0, 1.0, 0.0), fov_y=38.0, near=0.05, far=10.0) for k in range(12)]
    r.render(sc, cams[0], s)
    r.render(sc, cams[1], s)
    assert r.pool.has("velocity") and r.pool.has("hdr_temp")
    made = (r.pool.texture("velocity").glo, r.pool.texture("hdr_temp").glo)
    before = gl_object_counts(gl)
    for k in range(2, 12):
        still = r.render(sc, cams[k - 1], s)  # the same camera again: nothing moved
        assert not still.plan.step("motion_blur").runs and not r.pool.has("velocity")
        moving = r.render(sc, cams[k], s)
        assert moving.plan.step("motion_blur").runs
        assert (r.pool.texture("velocity").glo, r.pool.texture("hdr_temp").glo) == made, "reallocated"
    assert gl_object_counts(gl) == before
    r.render(sc, cams[11], s)
    assert gl_object_counts(gl) == before  # still parked, one frame after
    for _ in range(KEEP_FRAMES):  # KEEP_FRAMES frames after the one that dropped them
        r.render(sc, cams[11], s)
    after = gl_object_counts(gl)
    assert after["texture"] < before["texture"], (before, after)  # the parked targets are gone


def test_viewer_plan_plans_the_frame_viewer_render_draws(make_renderer, tmp_path, capsys):
    """An animated file: `viewer plan` plans the one instant `viewer render` draws (no motion),
    `--time T --shutter S` the motion over the shutter, `--playing` the window's frame; each says
    which. The instant's plan and the shutter's are the ones the renderer runs."""
    import json

    from viewer.cli import main
    from viewer.render.graph.pipeline import plan as make_plan
    from viewer.scene import gltf_builder, load_scene

    path = tmp_path / "tube.gltf"
    path.write_text(json.dumps(gltf_builder.skinned_tube()))
    sc = load_scene(str(path))
    size = (96, 54)
    for argv, motion, said in (([], False, "one instant, t = 0 s"),
                               (["--time", "1", "--shutter", "0.1"], True, "t = 1 s with the motion of the 0.1 s before it"),
                               (["--time", "1", "--shutter", "0"], False, "nothing moves in it"),
                               (["--playing"], True, "the window playing the clip")):
        assert main(["plan", str(path), "--size", "96x54", *argv]) == 0
        out = capsys.readouterr().out
        assert out.splitlines()[0].startswith("frame: ") and said in out.splitlines()[0], out.splitlines()[0]
        blur = next(l for l in out.splitlines() if l.startswith("motion_blur "))
        assert (" yes " in blur) == motion, blur
        if "--playing" in argv:
            continue
        t = float(argv[1]) if argv else 0.0
        shutter = float(argv[3]) if argv else None
        planned = make_plan(sc, Settings(), size, time=t, shutter=shutter, playing=False, camera=sc.default_camera(96 / 54, t))
        drawn = make_renderer(size).render(sc, sc.default_camera(96 / 54, t), Settings(), time=t, shutter=shutter).plan
        assert runs(planned) == runs(drawn), (argv, runs(planned) ^ runs(drawn))
