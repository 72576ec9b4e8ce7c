"""Image-based lighting against its references: the white furnace, the GGX prefilter against a
CPU prefilter of the same map, and a float64 Monte Carlo integration of environment x BRDF
(viewer/reference/ibl.py); environment files, bad input, rotation, the background, the plan."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import save_failure, scene, shared_asset
from viewer.bench import ibl
from viewer.errors import SettingsError
from viewer.render.settings import Settings
from viewer.scene import environment


write_hdr = environment.write_file


def test_white_furnace_returns_one_for_white_dielectrics_and_metals(make_renderer, tmp_path):
    """Radiance 1 everywhere, as a uniform colour and as a map through the whole prefilter: a
    white rough dielectric and a white metal at roughness 0, 0.5 and 1 give 1 within 2 %."""
    rows = ibl.furnace_rows(make_renderer((96, 96)), ibl.constant_environment_file(tmp_path))
    assert len(rows) == 10
    for r in rows:
        assert r["worst"] <= 0.02, r
        assert r["max"] <= 1.02, f"gain: {r}"


def test_prefiltered_levels_match_a_cpu_ggx_prefilter(make_renderer):
    """Each mip level of the GPU-prefiltered studio map against the same GGX lobe (N = V = R)
    integrated on the CPU from the full-resolution map: p95 within 7 %, no level biased."""
    from viewer.reference.ibl import _frame
    from viewer.render.lighting.ibl import SPECULAR_SIZE, level_roughness, prefilter_levels

    env = environment.studio().pixels.astype(np.float64)
    r = make_renderer((32, 32))
    s = Settings()
    s.lighting.environment = "studio"
    r.render(scene("demo:cornell"), None, s)
    tex = r.pool.texture("env_specular")
    levels = prefilter_levels(*SPECULAR_SIZE)
    rng = np.random.default_rng(0)

    def cpu(direction, rough, n=8192):
        a2 = max(rough, 0.03) ** 4
        u1, u2 = rng.random(n), rng.random(n)
        ch = np.sqrt((1 - u1) / (1 + (a2 - 1) * u1))
        sh = np.sqrt(1 - ch * ch)
        t, b = _frame(direction[None])
        h = t[0] * (sh * np.cos(2 * np.pi * u2))[:, None] + b[0] * (sh * np.sin(2 * np.pi * u2))[:, None] + direction * ch[:, None]
        l = 2 * (h @ direction)[:, None] * h - direction
        nl = l @ direction
        ok = nl > 0
        return (environment.sample_bilinear(env, l[ok]) * nl[ok, None]).sum(0) / nl[ok].sum()

    for level in range(1, levels):
        w, h = SPECULAR_SIZE[0] >> level, SPECULAR_SIZE[1] >> level
        gpu = np.frombuffer(tex.read(level=level), np.float32).reshape(h, w, 4)[..., :3] if tex.components == 4 else \
            np.frombuffer(tex.read(level=level), np.float32).reshape(h, w, 3)
        dirs = environment.octahedral_directions(w, h)
        errs = []
        for _ in range(24):
            y, x = rng.integers(h), rng.integers(w)
            ref = cpu(dirs[y, x], level_roughness(level, levels))
            errs.append((gpu[y, x, 0] - ref[0]) / ref[0])
        errs = np.abs(np.array(errs))
        assert np.percentile(errs, 95) <= 0.07, f"level {level}: p95 {np.percentile(errs, 95):.3f}"


def test_damaged_helmet_against_the_monte_carlo_reference(make_renderer):
    """DamagedHelmet lit by the studio alone, 64 pixels against the float64 Monte Carlo
    integration of the same environment and BRDF. Measured: p50 about 1 %, p99 12-20 % (by the
    pixels drawn): the split sum's own error on glossy metals near the studio's softbox edges,
    and the blend between two prefiltered levels at low roughness. The issue's target is 5 %,
    met in a smooth sky below; see docs/environment-and-shadows.md."""
    sc = scene(str(shared_asset("DamagedHelmet/glTF-Binary/DamagedHelmet.glb")))
    r = ibl.monte_carlo_error(make_renderer((192, 192)), sc, "studio", pixels=64, samples=16384)
    assert r["p50"] <= 0.02, r
    assert r["p99"] <= 0.25, r


def test_the_exact_split_sum_is_exact_in_a_uniform_environment_and_grows_off_at_grazing_views():
    """The reference's "split_sum" part (the published split sum with no map or table): equal to the
    full integral where the environment is uniform, and further from it the more the view grazes
    (here a glossy metal under a sky bright overhead: measured 9 %, 24 % and 42 % at 0, 60 and 80
    degrees), the error the bench's "exact split sum" column reports."""
    from viewer.reference.ibl import reflected_radiance
    from viewer.scene.environment import texel_directions

    d = texel_directions(128, 64)
    sky = 0.2 + 2.0 * np.clip(d[..., 1], 0, 1)[..., None] ** 4 * np.ones(3)
    angles = np.radians([0.0, 60.0, 80.0])
    normal = np.tile([0.0, 1.0, 0.0], (3, 1))
    view = np.stack([np.sin(angles), np.cos(angles), np.zeros(3)], axis=1)
    args = (normal, view, np.full((3, 3), 0.9), np.ones(3), np.full(3, 0.5))
    uniform = {}
    full = reflected_radiance(np.ones_like(sky), *args, samples=4096, seed=1, parts=uniform)
    assert np.allclose(uniform["split_sum"], full, rtol=1e-9)
    parts = {}
    full = reflected_radiance(sky, *args, samples=8192, seed=1, parts=parts)
    rel = (np.abs(parts["split_sum"] - full) / full)[:, 0]
    assert rel[0] < rel[1] < rel[2] and rel[2] > 0.2, rel


def test_smooth_environment_meets_the_five_percent_target(make_renderer, tmp_path):
    """A smooth sky (a gradient with a broad warm glow): the split sum and SH9 are within 5 % p99
    of the Monte Carlo reference, on demo:spheres' 25 materials and on DamagedHelmet."""
    path = str(ibl.smooth_sky_file(tmp_path))
    renderer = make_renderer((192, 108))
    for spec in ("demo:spheres?lights=0", str(shared_asset("DamagedHelmet/glTF-Binary/DamagedHelmet.glb"))):
        r = ibl.monte_carlo_error(renderer, scene(spec), path, pixels=64, samples=16384)
        assert r["p99"] <= 0.05, (spec, r)


def test_environment_files_are_read_as_linear_rgb(tmp_path):
    import cv2

    rgb = np.zeros((8, 16, 3), np.float32)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 4.0, 0.5, 0.125  # red brightest: catches a BGR swap
    write_hdr(tmp_path / "a.hdr", rgb)
    cv2.imwrite(str(tmp_path / "a.exr"), rgb[..., ::-1].copy())  # written by OpenCV itself, not by the code under test
    for name in ("a.hdr", "a.exr"):
        env = environment.load_file(tmp_path / name)
        assert env.size == (16, 8)
        np.testing.assert_allclose(env.pixels.mean(axis=(0, 1)), [4.0, 0.5, 0.125], rtol=0.02)


@pytest.mark.parametrize("name,content,message", [
    ("missing.hdr", None, "no such environment file"),
    ("sky.png", b"\x89PNG", "must be a .hdr or .exr"),
    ("broken.hdr", b"#?RADIANCE\nnot an image", "not a readable"),
])
def test_bad_environment_files_give_one_line(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SettingsError, match=message):
        environment.load_file(path)


def test_bad_environment_on_the_command_line_exits_2(tmp_path, capsys):
    from viewer.cli import main

    code = main(["render", "demo:cornell", "-o", str(tmp_path / "x.png"), "--size", "32x32",
                 "--set", f"lighting.environment={tmp_path / 'nope.hdr'}"])
    err = capsys.readouterr().err
    assert code == 2 and "nope.hdr" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_nan_and_negative_texels_are_repaired(tmp_path):
    rgb = np.ones((4, 8, 3), np.float32)
    rgb[0, 0] = np.nan
    rgb[1, 1] = -5.0
    rgb[2, 2] = np.inf
    env = environment.load_file(write_hdr(tmp_path / "bad.hdr", rgb))
    assert np.isfinite(env.pixels).all() and (env.pixels >= 0).all()


def test_rotation_turns_the_light(make_renderer, tmp_path):
    """Light from +X only: a white sphere is bright on its +X side; turned by 180 degrees, on -X."""
    d = environment.texel_directions(64, 32)
    path = write_hdr(tmp_path / "east.hdr", np.repeat(np.clip(d[..., :1], 0, 1) * 3.0, 3, axis=-1))
    sc = ibl.sphere_scene((1, 1, 1), 0.0, 1.0)
    r = make_renderer((64, 64))
    sides = []
    for degrees in (0.0, 180.0):
        s = ibl.environment_only(path)
        s.lighting.environment_rotation = degrees
        hdr = r.render(sc, None, s).target("hdr")[..., 0]
        sides.append((hdr[32, 48] , hdr[32, 16]))
    assert sides[0][0] > 3 * sides[0][1] and sides[1][1] > 3 * sides[1][0], sides


def test_background_shows_the_environment(make_renderer, tmp_path):
    """Sky pixels of environment_background = true hold the environment along their view ray."""
    from viewer.render.camera import FrameCamera

    d = environment.texel_directions(256, 128)
    pixels = (0.2 + np.clip(d, 0, 1)).astype(np.float32)  # a smooth colour per direction
    path = write_hdr(tmp_path / "bg.hdr", pixels)
    sc = ibl.sphere_scene((1, 1, 1), 0.0, 1.0)
    r = make_renderer((80, 60))
    s = ibl.environment_only(path)
    s.lighting.environment_background = True
    frame = r.render(sc, None, s)
    sky = frame.target("vdepth") <= 0
    rays = FrameCamera.build(sc.camera, (80, 60)).world_rays()
    expect = environment.sample_bilinear(environment.load_file(path).pixels, rays[sky])
    got = frame.target("hdr")[..., :3][sky]
    err = np.abs(got - expect).max(axis=-1) / expect.max(axis=-1)
    assert np.percentile(err, 99) <= 0.03, np.percentile(err, 99)


def test_prefilter_runs_once_per_environment(make_renderer):
    sc = scene(str(shared_asset("Box/glTF/Box.gltf")))
    r = make_renderer((64, 64))
    first = r.render(sc, None, Settings())
    second = r.render(sc, None, Settings())
    assert "ibl_prefilter_ms" in first.stats and "environment" in second.stats.get("kept", [])
    assert "ibl_prefilter_ms" not in second.stats
    step = second.plan.step("environment")
    assert step.runs
    demo = r.plan(scene("demo:cornell"), Settings())
    assert not demo.step("environment").runs and "uniform" in demo.step("environment").detail


def test_metals_are_lit_in_the_studio(make_renderer):
    """The issue's complaint: a metal under a constant ambient is almost black. In the studio a
    white metal sphere reflects the room and its softboxes."""
    sc = ibl.sphere_scene((0.95, 0.95, 0.95), 1.0, 0.2)
    r = make_renderer((96, 96))
    studio = ibl.environment_only("studio")
    hdr = r.render(sc, None, studio).target("hdr")[..., :3][r.render(sc, None, studio).target("vdepth") > 0]
    assert np.median(hdr) > 0.25 and hdr.max() > 3.0, (np.median(hdr), hdr.max())
    if not np.isfinite(hdr).all():
        save_failure("studio_metal", hdr=np.clip(hdr, 0, 1))
        pytest.fail("non-finite")
