"""Many animated lights: three techniques that agree, hard cases that stay finite, lights from
glTF (KHR_lights_punctual) with their units, the overlap measure, and the light path's cost."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from conftest import REPO, diff_image, save_failure, scene
from viewer.render.settings import without_filters
from viewer.bench.lights import overlap
from viewer.render.lighting.lights import effective_range
from viewer.render.settings import Settings
from viewer.scene.lightset import ProceduralLights
from viewer.scene.model import Light

SIZE = (192, 108)
TECHNIQUES = ("volumes", "tiled", "forward")


def render_all(make_renderer, sc, camera=None, time=0.0, size=SIZE):
    r = make_renderer(size)
    out = {}
    for t in TECHNIQUES:
        s = without_filters()
        s.lighting.technique = t
        f = r.render(sc, camera, s, time=time)
        out[t] = (f.image().copy(), f.target("hdr").astype(np.float32))
    return out


@pytest.mark.parametrize("count", [1, 64, 512])
def test_three_techniques_agree(make_renderer, count):
    sc = scene(f"demo:atrium?lights={count}")
    images = render_all(make_renderer, sc, time=1.3)
    ref = images["forward"][0].astype(int)
    for t in ("volumes", "tiled"):
        img = images[t][0]
        d = np.abs(img.astype(int) - ref)
        if d.max() > 1:
            save_failure(f"lights_{t}_{count}", deferred=img, forward=images["forward"][0], diff=diff_image(img, images["forward"][0]))
        assert d.max() <= 1, (t, count, int(d.max()))
    # The punctual lights really contribute: with them off the image is darker.
    s = without_filters()
    s.lighting.punctual = False
    dark = make_renderer(SIZE).render(sc, None, s, time=1.3).image().astype(int)
    lit = ((ref - dark).max(axis=-1) > 2).mean()
    assert lit > {1: 0.0003, 64: 0.05, 512: 0.3}[count], lit


def with_lights(lights, base="demo:cornell"):
    sc = copy.copy(scene(base))
    sc.lights = [l for l in sc.lights if l.type == "directional"] + lights
    sc.light_rig = None
    return sc


HARD = {
    "on_the_floor": [Light("point", (1, 1, 1), 3.0, (0.1, 0.0, 0.2), range=1.5)],
    "inside_the_tall_box": [Light("point", (1, 0.5, 0.2), 5.0, (-0.35, 0.6, -0.3), range=2.0)],
    "on_a_wall_spot": [Light("spot", (1, 1, 1), 4.0, (0.0, 1.0, -1.0), (0, 0, 1), 3.0, 0.2, 0.4)],
    "zero_range": [Light("point", (1, 1, 1), 3.0, (0.0, 1.0, 0.0), range=0.0)],
    "zero_intensity": [Light("point", (1, 1, 1), 0.0, (0.0, 1.0, 0.0), range=2.0),
                       Light("spot", (1, 1, 1), 0.0, (0.0, 1.5, 0.0), (0, -1, 0), 2.0, 0.1, 0.3)],
    "huge_intensity": [Light("point", (1, 1, 1), 1e6, (0.0, 1.5, 0.0), range=3.0)],
}


@pytest.mark.parametrize("case", list(HARD))
def test_hard_lights_stay_finite(make_renderer, case):
    sc = with_lights(HARD[case])
    for t, (img, hdr) in render_all(make_renderer, sc).items():
        assert np.isfinite(hdr).all(), (case, t)
        assert hdr.max() <= 65504
    if case in ("zero_range", "zero_intensity"):
        base = render_all(make_renderer, with_lights([]))
        for t in TECHNIQUES:
            assert np.array_equal(render_all(make_renderer, sc)[t][0], base[t][0]), t


def test_ten_thousand_lights(make_renderer):
    sc = copy.copy(scene("demo:atrium"))
    sc.lights = [l for l in sc.lights if l.type == "directional"]
    sc.light_rig = ProceduralLights.make(10_000, (-11.5, 0.2, -8.8), (11.5, 10.5, 8.8), seed=5, radius=(0.5, 1.5))
    for t in ("volumes", "tiled"):
        s = Settings()
        s.lighting.technique = t
        f = make_renderer(SIZE).render(sc, None, s, time=0.7)
        assert np.isfinite(f.target("hdr").astype(np.float32)).all()
        assert f.stats["lights_total"] == 10_000 and f.stats["lights_visible"] > 1000
        assert f.stats.get("lights_dropped", 0) == 0


def test_lights_outside_the_frustum_are_culled_and_change_nothing(make_renderer):
    inside = [Light("point", (1, 0.8, 0.6), 2.0, (0.0, 1.8, 0.0), range=3.0)]
    far = [Light("point", (1, 1, 1), 50.0, (1000.0 + 3 * i, 5.0, -2000.0), range=10.0) for i in range(200)]
    behind = [Light("spot", (1, 1, 1), 50.0, (0.0, 1.0, 40.0), (0, 0, 1), 5.0, 0.2, 0.4)]  # behind the camera
    a = with_lights(inside)
    b = with_lights(inside + far + behind)
    r = make_renderer(SIZE)
    for t in ("volumes", "tiled"):
        s = Settings()
        s.lighting.technique = t
        fa = r.render(a, None, s)
        ia = fa.image().copy()
        fb = r.render(b, None, s)
        assert fb.stats["lights_total"] == 202 and fb.stats["lights_visible"] == 1
        assert np.array_equal(fb.image(), ia), t


@pytest.mark.parametrize("technique", ["volumes", "tiled"])
def test_same_time_same_image(make_renderer, technique):
    sc = scene("demo:atrium?lights=256")
    r = make_renderer(SIZE)
    s = Settings()
    s.lighting.technique = technique
    a = r.render(sc, None, s, time=2.5).image().copy()
    b = r.render(sc, None, s, time=2.5).image().copy()
    c = r.render(sc, None, s, time=4.0).image().copy()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c), "the lights move"


def test_rig_is_deterministic_and_stays_in_its_box():
    a = scene("demo:atrium?lights=64").light_rig
    from viewer.scene import load_scene

    b = load_scene("demo:atrium?lights=64").light_rig
    for t in (0.0, 3.3, 100.0):
        ca, cb = a.at(t), b.at(t)
        assert np.array_equal(ca.position, cb.position)
        assert (ca.position >= a.lo).all() and (ca.position <= a.hi).all()
        assert np.allclose(np.linalg.norm(ca.direction, axis=1), 1.0)


def test_overlap_against_brute_force():
    rng = np.random.default_rng(2)
    pos = rng.random((30, 40, 3)) * 4
    pos[:5] = np.nan
    lights = ProceduralLights.make(40, (0, 0, 0), (4, 4, 4), seed=3, radius=(0.5, 1.5)).at(0.0)
    p = pos[np.isfinite(pos[..., 0])]
    rng_ = effective_range((lights.color * lights.intensity[:, None]).max(axis=1), lights.range)
    v = p[:, None, :] - lights.position[None]
    dist = np.linalg.norm(v, axis=-1)
    inside = dist <= rng_[None]
    cosang = np.einsum("pld,ld->pl", v / np.maximum(dist[..., None], 1e-30), lights.direction)
    inside &= ~lights.is_spot[None] | (cosang >= np.cos(lights.outer)[None])
    assert overlap(pos, lights) == pytest.approx(inside.sum() / len(p))


def test_default_rig_overlap_is_in_range(make_renderer):
    """At 1,024 lights the atrium's default view has 4 to 8 lights in range per surface point
    (at the benchmark's 1280x720 it is 5.0; a coarser grid samples the same surfaces)."""
    from viewer.render.gpu.export import gbuffer_arrays

    sc = scene("demo:atrium?lights=1024")
    s = Settings()
    s.render.view = "albedo"
    frame = make_renderer((320, 180)).render(sc, None, s)
    assert 4.0 <= overlap(gbuffer_arrays(frame)["position"], sc.punctual_at(0.0)) <= 8.0


# ---- KHR_lights_punctual ------------------------------------------------------------------


@pytest.fixture(scope="module")
def light_file(tmp_path_factory):
    from viewer.scene.gltf_writer import write_light_test_scene

    return write_light_test_scene(tmp_path_factory.mktemp("gltf") / "lights.gltf")


def test_shipped_light_scene_is_what_the_writer_makes(light_file):
    assert (REPO / "assets" / "scenes" / "lights.gltf").read_text() == light_file.read_text()


def test_gltf_lights_import_with_units(light_file):
    from viewer.scene import load_scene
    from viewer.scene.gltf_writer import TEST_LIGHTS

    sc = load_scene(str(light_file))
    tree = json.loads(light_file.read_text())
    stored = {d["name"]: d for d in tree["extensions"]["KHR_lights_punctual"]["lights"]}
    got = {l.name: l for l in sc.lights}
    assert set(got) == {d["name"] for d in TEST_LIGHTS}
    for d in TEST_LIGHTS:
        l = got[d["name"]]
        assert l.type == d["type"] and l.color == pytest.approx(tuple(d["color"]))
        # The file holds candela / lux; the renderer gets W/sr, W/m^2 (/ 683 lm/W).
        assert stored[d["name"]]["intensity"] == pytest.approx(683.0 * d["intensity"])
        assert l.intensity == pytest.approx(d["intensity"])
        assert l.range == (d["range"] if "range" in d else float("inf"))
    spot = got["spot"]
    assert (spot.inner_cone, spot.outer_cone) == pytest.approx((0.2, 0.5))
    # -60 degrees about X: the spot's -Z axis points down and forward.
    assert spot.direction == pytest.approx((0.0, -np.sin(np.radians(60)), -np.cos(np.radians(60))), abs=1e-9)
    assert spot.position == pytest.approx((2.0, 4.0, 2.0))
    sun = got["sun"]
    assert sun.direction == pytest.approx((0.0, -np.sqrt(0.5), -np.sqrt(0.5)), abs=1e-9)
    # Unbounded light: a finite volume radius from the intensity cut-off.
    r = effective_range(np.array([0.5]), np.array([np.inf]))[0]
    assert np.isfinite(r) and 10.0 < r < 100.0


def test_gltf_light_follows_its_animated_node(light_file):
    from viewer.scene import load_scene
    from viewer.scene.gltf_writer import LAMP_PATH, LAMP_TIMES

    sc = load_scene(str(light_file))
    assert sc.animated
    for t, p in zip(LAMP_TIMES, LAMP_PATH):
        lamp = next(l for l in sc.lights_at(t) if l.name == "lamp")
        assert lamp.position == pytest.approx(tuple(p), abs=1e-6)
    lamp = next(l for l in sc.lights_at(0.5) if l.name == "lamp")
    assert lamp.position == pytest.approx((1.0, 2.0, 0.0), abs=1e-6)


def test_light_columns_follow_the_animated_node_frame_after_frame(light_file):
    """The renderer reads lights as columns, cached for static lights. Asked at one time after
    another with nothing kept alive in between (as the frame loop does), the animated lamp must
    move each time: a cache keyed by a freed list's id() once handed back the first frame's."""
    from viewer.scene import load_scene
    from viewer.scene.gltf_writer import LAMP_PATH, LAMP_TIMES

    sc = load_scene(str(light_file))
    lamp = next(i for i, l in enumerate(sc.lights) if l.type != "directional" and l.name == "lamp")
    row = sum(1 for l in sc.lights[:lamp] if l.type != "directional")
    for _ in range(3):
        for t, p in zip(LAMP_TIMES, LAMP_PATH):
            assert sc.punctual_at(t).position[row] == pytest.approx(tuple(p), abs=1e-6)


def test_gltf_light_scene_renders_with_all_techniques(make_renderer, light_file):
    from viewer.scene import load_scene

    sc = load_scene(str(light_file))
    images = render_all(make_renderer, sc, time=1.0)
    for t in ("volumes", "tiled"):
        assert np.abs(images[t][0].astype(int) - images["forward"][0].astype(int)).max() <= 1, t


# ---- plan and cost ------------------------------------------------------------------------


def test_plan_for_tiled_and_the_tiles_view():
    from viewer.render.graph.pipeline import plan

    s = Settings()
    s.lighting.technique = "tiled"
    p = plan(scene("demo:atrium?lights=64"), s)
    runs = {x.name for x in p.running}
    assert {"light_tiles", "tiled_lighting"} <= runs and "light_volumes" not in runs
    s = Settings()
    s.render.view = "tiles"
    p = plan(scene("demo:atrium?lights=64"), s)
    assert {x.name for x in p.running} == {"gbuffer", "light_tiles", "debug_view"}


def test_light_path_cost_is_measured_and_printed(tmp_path, capsys):
    from viewer.cli import main

    assert main(["render", "demo:atrium?lights=1024", "-o", str(tmp_path / "a.png"), "--size", "64x36", "--stats"]) == 0
    out = capsys.readouterr().out
    assert "light_cpu_ms=" in out and "lights_total=1024" in out
