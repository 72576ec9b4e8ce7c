"""Directional shadows against ray-traced shadows (Embree shadow rays from the ray-cast G-buffer,
viewer/reference/shadows.py): the share of light-facing pixels whose shadow state differs, away
from shadow edges and near them; cascades; the plan; deferred equals forward with shadows."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import save_failure, scene, shared_asset
from viewer.bench import stability_lighting
from viewer.bench.stability_checks import Session
from viewer.reference.shadows import compare, reference_shadows
from viewer.render.settings import Settings, without_filters
from viewer.scene.model import Camera

SIZE = (240, 135)


def key_direction(sc):
    lights = [l for l in sc.lights_at(0.0) if l.type == "directional" and l.intensity > 0]
    return max(lights, key=lambda l: max(l.color) * l.intensity).direction


def shadow_state(make_renderer, sc, cam=None, size=SIZE, **changes):
    s = Settings()
    s.render.view = "shadow"
    for key, value in changes.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    frame = make_renderer(size).render(sc, cam, s)
    cam = cam or sc.default_camera(size[0] / size[1])
    ref = reference_shadows(sc, cam, size, key_direction(sc))
    result = compare(frame.target("shadow_visibility"), ref, frame.target("vdepth"))
    return frame, ref, result


def check(name, frame, ref, result, interior=0.01, edges=0.15):
    ok = result["wrong_interior"] <= interior and result["wrong_edges"] <= edges and result["interior_pixels"] > 500
    if not ok:
        vis = frame.target("shadow_visibility")
        save_failure(f"shadows_{name}", gpu=(vis * 255).astype(np.uint8), reference=(ref["lit"] * 255).astype(np.uint8))
    assert ok, result


@pytest.mark.parametrize("spec", ["demo:atrium", "demo:spheres"])
def test_shadow_state_matches_ray_tracing(make_renderer, spec):
    check(spec, *shadow_state(make_renderer, scene(spec)))


@pytest.mark.parametrize("path", ["CornellBox/CornellBox-Original.obj", "DamagedHelmet/glTF-Binary/DamagedHelmet.glb"])
def test_shadow_state_matches_ray_tracing_on_real_scenes(make_renderer, path):
    check(path.split("/")[0], *shadow_state(make_renderer, scene(str(shared_asset(path)))))


def test_bigger_maps_get_edges_righter(make_renderer):
    """Error near shadow edges falls with the map size (atrium: 4.5 % at 512, 1.5 % at 2048)."""
    sc = scene("demo:atrium")
    edges = [shadow_state(make_renderer, sc, shadows__map_size=n)[2]["wrong_edges"] for n in (512, 2048)]
    assert edges[1] < edges[0] * 0.6, edges


def test_cascades_keep_the_error_bounded(make_renderer):
    """The atrium with 1 to 4 cascades: each stays right away from edges."""
    sc = scene("demo:atrium")
    for n in (1, 2, 4):
        frame, ref, result = shadow_state(make_renderer, sc, shadows__cascades=n, shadows__map_size=1024)
        assert frame.stats["shadow_cascades"] == n
        check(f"cascades{n}", frame, ref, result)


def test_shadow_pass_fails_without_its_bias_fixes(make_renderer):
    """The test can fail: with no normal offset and no slope bias, a grazing light makes acne."""
    sc = stability_lighting._box_on_floor((0.3, -np.tan(np.radians(2.0)), -1.0))
    cam = Camera((0.0, 2.0, 2.0), (0.0, 0.3, -6.0), fov_y=50, near=0.05, far=120)
    good = shadow_state(make_renderer, sc, cam)[2]
    bad = shadow_state(make_renderer, sc, cam, shadows__slope_bias=0.0, shadows__normal_offset=0.0)[2]
    assert good["wrong_interior"] <= 0.01 < bad["wrong_interior"], (good, bad)


def test_shadow_hard_cases(gl):
    """Grazing light, the light along the view, far and huge: the stability cases, run here."""
    session = Session(gl)
    try:
        for fn in (stability_lighting.shadow_grazing, stability_lighting.shadow_light_along_view,
                   stability_lighting.shadow_far_and_huge):
            err, frames, note = fn(session)
            assert err <= 0.01, (fn.__name__, err, note)
    finally:
        session.release()


def test_deferred_equals_forward_with_shadows(make_renderer):
    sc = scene("demo:atrium")
    r = make_renderer((160, 90))
    a = r.render(sc, None, without_filters(lighting__technique="forward")).image().astype(int)
    b = r.render(sc, None, without_filters()).image().astype(int)
    assert np.abs(a - b).max() <= 1


def test_shadows_darken_the_cornell_box_floor(make_renderer):
    """The issue's complaint: the key light lit the box's inside through its walls."""
    sc = scene(str(shared_asset("CornellBox/CornellBox-Original.obj")))
    r = make_renderer((96, 96))
    on = r.render(sc, None, without_filters()).target("hdr")[..., :3].mean()
    off = r.render(sc, None, without_filters(shadows__enabled=False)).target("hdr")[..., :3].mean()
    assert on < off * 0.97, (on, off)


def test_plan_says_why_shadows_run_or_not(make_renderer):
    r = make_renderer((64, 36))
    cornell = r.plan(scene("demo:cornell"), Settings()).step("shadow_map")
    assert not cornell.runs and "no directional light" in cornell.detail
    off = Settings()
    off.shadows.enabled = False
    assert "shadows.enabled = false" in r.plan(scene("demo:atrium"), off).step("shadow_map").detail
    albedo = Settings()
    albedo.render.view = "albedo"
    step = r.plan(scene("demo:atrium"), albedo).step("shadow_map")
    assert not step.runs and step.reason == "not consumed"
    assert r.plan(scene("demo:atrium"), Settings()).step("shadow_map").runs


def test_below_full_resolution_one_scene_wide_map_is_drawn_once_and_stays_right(gl):
    """Dynamic resolution: while the view moves (render scale < 1) a still scene's map covers the
    whole scene, independent of the camera, so it is drawn on the first such frame and kept; from
    every camera it still agrees with ray-traced shadows."""
    from viewer.render.renderer import Renderer

    sc = scene("demo:atrium")
    r = Renderer(gl, (SIZE[0] * 2, SIZE[1] * 2), render_size=SIZE)
    try:
        s = Settings()
        s.render.view = "shadow"
        step = r.plan(sc, s).step("shadow_map")
        assert step.runs and "whole scene" in step.detail and "kept" in step.detail, step.detail
        base = sc.default_camera(SIZE[0] / SIZE[1])
        moved = Camera(tuple(np.asarray(base.position) + (2.0, 0.5, -1.0)), base.target, fov_y=base.fov_y,
                       near=base.near, far=base.far)
        draws = []
        for cam in (base, moved):
            frame = r.render(sc, cam, s)
            draws.append(frame.stats["shadow_draws"])
            assert frame.stats["shadow_cascades"] == 1
            ref = reference_shadows(sc, cam, SIZE, key_direction(sc))
            check(f"scene_wide_{len(draws)}", frame, ref, compare(frame.target("shadow_visibility"), ref,
                                                                  frame.target("vdepth")))
        assert draws[0] > 0 and draws[1] == 0, draws  # drawn once, then kept for the moved camera
    finally:
        r.release()


def test_scene_wide_fit_does_not_depend_on_the_camera():
    """Its light-space matrix, applied to camera-relative points, gives the same map coordinates
    from any camera position (the map can be kept), even 1e5 from the origin."""
    from viewer.render.lighting.shadow_fit import fit_scene

    lo, hi = np.array([1e5 - 5.0, -1.0, 2.0]), np.array([1e5 + 7.0, 4.0, 9.0])
    anchor = 0.5 * (lo + hi)
    world = np.array([1e5 + 1.25, 0.5, 3.0])
    coords = []
    for eye in (np.array([1e5, 2.0, 20.0]), np.array([1e5 - 30.0, 10.0, -4.0])):
        fit = fit_scene((0.3, -1.0, -0.2), (lo, hi), 1024, True, eye, anchor)
        c = fit.cascades[0]
        p = fit.light_view @ np.append(world - eye, 1.0)
        coords.append((p[0] * c.uv[0] + c.uv[2], p[1] * c.uv[1] + c.uv[3], p[2]))
    assert np.allclose(coords[0], coords[1], atol=1e-9), coords
    assert all(0.0 < v < 1.0 for v in coords[0]), coords
