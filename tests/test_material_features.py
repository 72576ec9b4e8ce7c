"""The glTF material extensions on the GPU: read from files, planned into the G-buffer only where
a drawn material uses them, shaded alike by every lighting path.

- A scene without them keeps the core G-buffer (28 bytes a pixel) and its pixels bit for bit (the
  golden views test that); an extension at its neutral value changes nothing.
- Deferred shading (light volumes, tiled) equals the forward pass on demo:materials, which has
  every feature: within 1/255 but at a handful of pixels on the iridescent spheres' rims, where the
  film's colours change fastest with the view angle and the deferred path's view direction is the
  one rebuilt from depth (at most 2/255 there).
- An unlit surface is its base colour, whatever the lights and environment.
- The white furnace: no pixel reflects more than 1, each within 2 % of the model's albedo.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import diff_image, save_failure, scene
from viewer.render import gbuffer
from viewer.render.graph.pipeline import plan
from viewer.render.settings import Settings, without_filters
from viewer.scene import load_scene
from viewer.scene.gltf_builder import GltfBuilder
from viewer.scene.model import Camera

SIZE = (192, 128)


def write(tmp_path, tree, name="scene.gltf"):
    path = tmp_path / name
    path.write_text(json.dumps(tree))
    return path


def sphere_file(tmp_path, extensions: dict | None, name="scene.gltf", textures: dict | None = None, **pbr) -> object:
    """One UV sphere with a material of `extensions` (and each `textures` slot key -> RGBA pixels
    as a texture of that extension's textureInfo), seen head-on by a perspective camera."""
    from viewer.scene import shapes

    return part_file(tmp_path, shapes.sphere(1.0, 48, 24), extensions, name, textures, **pbr)


def part_file(tmp_path, part, extensions: dict | None, name="scene.gltf", textures: dict | None = None,
              base_color=(0.7, 0.3, 0.2, 1.0), roughness=0.4, **pbr) -> object:
    """A glTF file of one shape (shapes.* part) with a material as sphere_file makes it."""
    b = GltfBuilder()
    ext = json.loads(json.dumps(extensions or {}))
    for (ext_name, key), pixels in (textures or {}).items():
        ext[ext_name][key] = {"index": b.texture(pixels)}
    material = {"pbrMetallicRoughness": {"baseColorFactor": list(base_color), "metallicFactor": 0.0,
                                         "roughnessFactor": roughness, **pbr}}
    if ext:
        material["extensions"] = ext
    b.shape(part, b.material(**material))
    tree = b.tree()
    if ext:
        tree["extensionsUsed"] = sorted(ext)
    return write(tmp_path, tree, name)


CAMERA = Camera((0.0, 0.4, 3.4), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 45.0, 0.1, 20.0)


def render(make_renderer, path_or_scene, **settings) -> np.ndarray:
    sc = load_scene(str(path_or_scene)) if not hasattr(path_or_scene, "meshes") else path_or_scene
    s = without_filters()
    for key, value in settings.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    return make_renderer(SIZE).render(sc, CAMERA, s).image()[..., :3].astype(int)


# ---- the material model ---------------------------------------------------------------------------

def test_every_extension_is_read_with_its_textures_and_transforms(tmp_path, capsys):
    from viewer.cli import main

    white = np.full((4, 4, 4), 255, np.uint8)
    ext = {"KHR_materials_clearcoat": {"clearcoatFactor": 0.8, "clearcoatRoughnessFactor": 0.2},
           "KHR_materials_sheen": {"sheenColorFactor": [0.5, 0.4, 0.3], "sheenRoughnessFactor": 0.6},
           "KHR_materials_specular": {"specularFactor": 0.7, "specularColorFactor": [1.0, 0.9, 0.8]},
           "KHR_materials_ior": {"ior": 1.8},
           "KHR_materials_iridescence": {"iridescenceFactor": 1.0, "iridescenceIor": 1.4,
                                         "iridescenceThicknessMinimum": 150, "iridescenceThicknessMaximum": 500},
           "KHR_materials_anisotropy": {"anisotropyStrength": 0.6, "anisotropyRotation": 0.5}}
    textures = {("KHR_materials_clearcoat", "clearcoatTexture"): white, ("KHR_materials_sheen", "sheenColorTexture"): white,
                ("KHR_materials_anisotropy", "anisotropyTexture"): white}
    path = sphere_file(tmp_path, ext, textures=textures)
    tree = json.loads(path.read_text())
    tree["materials"][0]["extensions"]["KHR_materials_sheen"]["sheenColorTexture"].update(
        texCoord=0, extensions={"KHR_texture_transform": {"offset": [0.5, 0.0]}})
    path.write_text(json.dumps(tree))
    m = load_scene(str(path)).materials[0]
    assert m.features() == ("specular", "clearcoat", "sheen", "iridescence", "anisotropy")
    assert (m.clearcoat.factor, m.clearcoat.roughness) == (0.8, 0.2)
    assert m.sheen.color == (0.5, 0.4, 0.3) and m.specular.ior == 1.8 and m.specular.factor == 0.7
    assert (m.iridescence.thickness_min, m.iridescence.thickness_max, m.iridescence.ior) == (150, 500, 1.4)
    assert m.anisotropy.rotation == 0.5
    assert set(m.feature_textures) == {"clearcoat", "sheen_color", "anisotropy"}
    assert "sheen_color" in m.uv_transforms and not np.allclose(m.uv_transform("sheen_color"), np.eye(3))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr()
    assert "features: specular, clearcoat, sheen, iridescence, anisotropy" in out.out
    assert "not implemented" not in out.out + out.err


def test_a_scene_without_features_keeps_the_core_gbuffer_and_one_with_them_lists_their_bytes():
    plain = plan(scene("demo:spheres"), Settings(), (320, 180))
    assert not set(plain.targets) & {"specular", "layers"}
    assert gbuffer.bytes_per_pixel(Settings(), plain.live) == 28
    rich = plan(scene("demo:materials"), Settings(), (320, 180))
    assert {"specular", "layers"} <= set(rich.targets)
    assert gbuffer.bytes_per_pixel(Settings(), rich.live) == 28 + 4 + 16
    assert rich.traits.material_features == {"specular", "clearcoat", "sheen", "iridescence", "anisotropy",
                                             "spec_gloss", "unlit"}
    # viewer plan says why each extra target is there; the plain scene's G-buffer needs no words
    from viewer.render.graph.framegraph import format_plan

    text = format_plan(rich)
    assert "specular (RGBA8, 4 B/px) for spec_gloss, specular" in text
    assert "layers (RGBA32UI, 16 B/px) for anisotropy, clearcoat, iridescence, sheen" in text
    assert "gbuffer: runs" not in format_plan(plain)


# ---- neutral values ------------------------------------------------------------------------------

NEUTRAL = {
    "clearcoat 0": {"KHR_materials_clearcoat": {"clearcoatFactor": 0.0, "clearcoatRoughnessFactor": 0.7}},
    "sheen colour 0": {"KHR_materials_sheen": {"sheenColorFactor": [0.0, 0.0, 0.0], "sheenRoughnessFactor": 0.5}},
    "specular 1, colour 1, ior 1.5": {"KHR_materials_specular": {"specularFactor": 1.0, "specularColorFactor": [1, 1, 1]},
                                      "KHR_materials_ior": {"ior": 1.5}},
    "iridescence 0": {"KHR_materials_iridescence": {"iridescenceFactor": 0.0}},
    "anisotropy 0": {"KHR_materials_anisotropy": {"anisotropyStrength": 0.0}},
}


@pytest.mark.parametrize("name", list(NEUTRAL))
def test_an_extension_at_its_neutral_value_changes_nothing(make_renderer, tmp_path, name):
    plain = render(make_renderer, sphere_file(tmp_path, None, "plain.gltf"))
    neutral = render(make_renderer, sphere_file(tmp_path, NEUTRAL[name]))
    assert np.abs(plain - neutral).max() <= 1, name


def test_the_layered_base_equals_the_core_one_where_it_is_neutral(make_renderer, tmp_path):
    """A white specular texture makes the extension active (its channel allocated, the layered base
    lobe compiled in) while changing nothing: the two lobes must agree within 1/255."""
    white = np.full((4, 4, 4), 255, np.uint8)
    ext = {"KHR_materials_specular": {"specularFactor": 1.0}}
    active = sphere_file(tmp_path, ext, textures={("KHR_materials_specular", "specularTexture"): white})
    assert load_scene(str(active)).materials[0].features() == ("specular",)
    plain = render(make_renderer, sphere_file(tmp_path, None, "plain.gltf"))
    layered = render(make_renderer, active)
    d = np.abs(plain - layered).max()
    if d > 1:
        save_failure("layered_base", plain=plain.astype(np.uint8), layered=layered.astype(np.uint8),
                     diff=diff_image(plain, layered))
    assert d <= 1


def spec_gloss_file(tmp_path, diffuse, specular, glossiness, name="sg.gltf"):
    ext = {"KHR_materials_pbrSpecularGlossiness": {"diffuseFactor": [*diffuse, 1.0], "specularFactor": list(specular),
                                                   "glossinessFactor": glossiness}}
    return sphere_file(tmp_path, ext, name)


def test_a_dielectric_in_specular_glossiness_renders_as_its_metallic_roughness_twin(make_renderer, tmp_path):
    """Specular 0.04, diffuse = base colour, glossiness = 1 - roughness: the extension's BRDF is the
    core one but for its c_diff = diffuse (1 - max(specular)), 4 % darker. So it equals the
    metallic-roughness file whose base colour is 0.96 x diffuse within 1/255, and the plain twin
    within the 4 % (measured over the frame: mean 0.85/255, max 4/255; the Khronos Sample Viewer's
    two paths differ by 4/255 on average on its own twins)."""
    diffuse = (0.7, 0.3, 0.2)
    sg = render(make_renderer, spec_gloss_file(tmp_path, diffuse, (0.04, 0.04, 0.04), 0.6))
    twin = render(make_renderer, sphere_file(tmp_path, None, "mr.gltf", baseColorFactor=[*diffuse, 1.0], roughnessFactor=0.4))
    exact = render(make_renderer, sphere_file(tmp_path, None, "mr96.gltf", baseColorFactor=[*(0.96 * c for c in diffuse), 1.0],
                                              roughnessFactor=0.4))
    assert twin.std() > 20
    d_exact, d_twin = np.abs(sg - exact).max(axis=-1), np.abs(sg - twin).max(axis=-1)
    if d_exact.max() > 1:
        save_failure("spec_gloss_dielectric", sg=sg.astype(np.uint8), mr=exact.astype(np.uint8), diff=diff_image(sg, exact))
    assert d_exact.max() <= 1
    assert d_twin.mean() <= 2.0 and d_twin.max() <= 6


def test_a_coloured_specular_weights_the_diffuse_per_channel(make_renderer, tmp_path):
    """The spec-gloss BRDF weights its diffuse by 1 - F per channel, KHR_materials_specular by
    1 - max(F). A specular that is red alone, (0.3, 0, 0), over a diffuse of 0.6 makes c_diff =
    0.42; its green channel (F0 = 0 there) is then that of a black specular over a diffuse of 0.42,
    pixel for pixel, under the light and the environment. With 1 - max(F) it would be about 30 %
    darker."""
    r = make_renderer(SIZE)

    def hdr(path):
        frame = r.render(load_scene(str(path)), CAMERA, without_filters())
        return frame.target("hdr")[..., :3].astype(np.float64), frame.target("vdepth") > 0

    red, _ = hdr(spec_gloss_file(tmp_path, (0.6, 0.6, 0.6), (0.3, 0.0, 0.0), 0.5, "red.gltf"))
    black, sphere = hdr(spec_gloss_file(tmp_path, (0.42, 0.42, 0.42), (0.0, 0.0, 0.0), 0.5, "black.gltf"))
    covered = sphere & (black[..., 1] > 0.02)
    assert covered.mean() > 0.2
    ratio = red[..., 1][covered] / black[..., 1][covered]
    assert np.percentile(ratio, 1) > 0.99 and np.percentile(ratio, 99) < 1.01, np.percentile(ratio, [1, 50, 99])
    assert (red[..., 0][covered] > red[..., 1][covered]).mean() > 0.5  # and the red specular shows


# ---- every path ----------------------------------------------------------------------------------

def test_deferred_tiled_and_forward_agree_on_every_feature(make_renderer):
    sc = scene("demo:materials")
    cam = sc.default_camera(SIZE[0] / SIZE[1])
    r = make_renderer(SIZE)
    images = {}
    for technique in ("volumes", "tiled", "forward"):
        s = without_filters()
        s.lighting.technique = technique
        images[technique] = r.render(sc, cam, s).image()[..., :3].astype(int)
    assert images["volumes"].std() > 20.0
    assert np.array_equal(images["volumes"], images["tiled"])
    d = np.abs(images["volumes"] - images["forward"]).max(axis=-1)
    if d.max() > 1:
        save_failure("materials_dvf", deferred=images["volumes"].astype(np.uint8), forward=images["forward"].astype(np.uint8),
                     diff=diff_image(images["volumes"], images["forward"]))
    assert d.max() <= 2 and (d > 1).mean() < 2e-4, (d.max(), int((d > 1).sum()))


def test_the_feature_mask_lights_each_pixel_with_its_own_program_and_changes_no_pixel(make_renderer):
    """Where the drawn materials mix features and none, the G-buffer pass writes a stencil bit (1
    where the material has a lighting feature) and every lighting path draws twice, stencil-tested:
    the core program on 0, the features' on 1. The stencil follows the materials (demo:materials'
    first column is the base material), the image is the one-program image for the screen pass, the
    light volumes and the tiled pass (additive: a pixel lit by both programs would be lit twice),
    and the plan says so. Where every drawn material has a feature, or none has, there is no
    stencil."""
    from viewer.bench.materials import COST, filled_scene
    from viewer.render.gpu.gl_raw import read_stencil
    from viewer.render.graph.framegraph import format_plan
    from viewer.scene import material_features as mf
    from viewer.scene.model import Light

    sc = scene("demo:materials")
    sc.lights = list(sc.lights) + [Light("point", (1.0, 0.8, 0.6), 6.0, position=(x, y, 1.2), range=2.5)
                                   for x in (-2.0, 0.0, 2.0) for y in (-1.5, 1.5)]
    cam = sc.default_camera(SIZE[0] / SIZE[1])
    for technique in ("volumes", "tiled"):
        s = without_filters()
        s.lighting.technique = technique
        r = make_renderer(SIZE)
        split = r.render(sc, cam, s)
        assert split.plan.targets["depth"].stencil
        if technique == "volumes":
            assert split.stats["light_volume_draws"] == 2  # the spheres' one instanced draw, per program
        text = format_plan(split.plan)
        assert "screen_lighting: runs: in two programs" in text
        assert f"{'light_volumes' if technique == 'volumes' else 'tiled_lighting'}: runs: in two programs" in text
        stencil = read_stencil(r.pool.framebuffer(("hdr",), "depth"), SIZE)[::-1]
        covered = split.target("vdepth") > 0
        assert set(np.unique(stencil[~covered])) == {0}
        ys, xs = np.nonzero(covered)
        first_column = covered & (np.arange(SIZE[0])[None, :] < xs.min() + (xs.max() - xs.min()) / 6)
        assert (stencil[first_column] == 0).all() and (stencil[covered & ~first_column] == 1).mean() > 0.99
        one = s.copy()
        one.materials.feature_mask = False
        whole = make_renderer(SIZE).render(sc, cam, one)  # a renderer of its own: a plan of its own
        assert not whole.plan.targets["depth"].stencil and "two programs" not in format_plan(whole.plan)
        a, b = split.image()[..., :3].astype(int), whole.image()[..., :3].astype(int)
        if np.abs(a - b).max() > 1:
            save_failure(f"feature_mask_{technique}", split=a.astype(np.uint8), whole=b.astype(np.uint8), diff=diff_image(a, b))
        assert np.abs(a - b).max() <= 1 and a.std() > 20.0
    base = dict(base_color=(0.6, 0.3, 0.2, 1.0), roughness=0.5)
    coat = {**base, **COST["clearcoat"](mf)}
    assert not plan(filled_scene(coat), Settings(), (64, 48)).targets["depth"].stencil  # every pixel has it
    assert not plan(filled_scene(base, plain_half=base), Settings(), (64, 48)).targets["depth"].stencil  # none has
    half = plan(filled_scene(coat, plain_half=base), Settings(), (64, 48))
    assert half.targets["depth"].stencil and gbuffer.bytes_per_pixel(Settings(), half.live, half.traits) == 28 + 16 + 4


def test_an_unlit_surface_is_its_base_colour_whatever_the_light(make_renderer, tmp_path):
    path = sphere_file(tmp_path, {"KHR_materials_unlit": {}})
    sc = load_scene(str(path))
    assert sc.materials[0].features() == ("unlit",)
    studio = render(make_renderer, sc, lighting__environment="studio")
    dark = render(make_renderer, sc, lighting__environment_intensity=0.0, lighting__intensity_scale=4.0)
    sphere = np.all(studio != studio[0, 0], axis=-1)
    assert sphere.mean() > 0.2
    assert np.array_equal(studio[sphere], dark[sphere])
    # sRGB of the linear base colour (0.7, 0.3, 0.2), through the default tone mapping of 1.0: the
    # picture's tone curve is applied to unlit colour too, as the Khronos Sample Viewer does.
    assert np.ptp(studio[sphere], axis=0).max() <= 1  # one flat colour


# ---- KHR_materials_variants ---------------------------------------------------------------------

def variants_file(tmp_path):
    path = sphere_file(tmp_path, None)
    tree = json.loads(path.read_text())
    tree["materials"] += [{"pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.8, 1.0], "metallicFactor": 0.0}},
                          {"pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.8, 1.0], "metallicFactor": 0.0},
                           "extensions": {"KHR_materials_sheen": {"sheenColorFactor": [1.0, 1.0, 1.0]}}}]
    tree["extensions"] = {"KHR_materials_variants": {"variants": [{"name": "blue"}, {"name": "velvet"}]}}
    tree["extensionsUsed"] = ["KHR_materials_variants", "KHR_materials_sheen"]
    tree["meshes"][0]["primitives"][0]["extensions"] = {"KHR_materials_variants": {"mappings": [
        {"material": 1, "variants": [0]}, {"material": 2, "variants": [1]}]}}
    path.write_text(json.dumps(tree))
    return path


def test_material_variants_are_listed_selected_and_replan_only_what_they_change(make_renderer, tmp_path, capsys):
    from viewer.cli import main

    path = variants_file(tmp_path)
    sc = load_scene(str(path))
    assert sc.variants == ["blue", "velvet"] and sc.warnings == []
    r = make_renderer(SIZE)
    s = without_filters()
    own_frame = r.render(sc, CAMERA, s)
    own = own_frame.image()[..., :3].astype(int)
    sc.select_variant("blue")
    blue_frame = r.render(sc, CAMERA, s)
    blue = blue_frame.image()[..., :3].astype(int)
    same = lambda a, b: ({x.name for x in a.plan.running}, set(a.plan.targets)) == ({x.name for x in b.plan.running}, set(b.plan.targets))
    assert same(own_frame, blue_frame)  # another colour: the same passes and targets
    sphere = np.any(own != own[0, 0], axis=-1)
    assert own[sphere].mean(axis=0)[0] > own[sphere].mean(axis=0)[2]  # reddish
    assert blue[sphere].mean(axis=0)[2] > blue[sphere].mean(axis=0)[0]
    sc.select_variant("velvet")
    velvet_frame = r.render(sc, CAMERA, s)
    assert "layers" in velvet_frame.plan.targets and "layers" not in blue_frame.plan.targets  # a sheen: its channels
    sc.select_variant(None)
    assert np.array_equal(r.render(sc, CAMERA, s).image()[..., :3].astype(int), own)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "material variants: 2" in out and "[1] velvet: 1 primitives" in out
    out_png = tmp_path / "v.png"
    assert main(["render", str(path), "--variant", "blue", "--size", "64x48", "-o", str(out_png)]) == 0
    assert main(["render", str(path), "--variant", "plaid", "--size", "64x48", "-o", str(out_png)]) == 2
    assert "has no material variant 'plaid' (its variants: 'blue', 'velvet')" in capsys.readouterr().err


# ---- energy ---------------------------------------------------------------------------------------------

def test_the_white_furnace_reflects_at_most_one_and_matches_the_model(make_renderer):
    """Radiance 1 everywhere, no lights: clearcoat over a rough white metal, sheen over a white
    Lambertian base, both. No pixel above 1 (a 1e-3 margin for the half-float target), and each
    sampled pixel within 2 % of the model's albedo at its normal and view: the float64 reference's
    layers over the base the renderer shades (bench/materials.py's furnace_reference)."""
    from viewer.bench.materials import furnace_rows

    rows = furnace_rows(make_renderer((96, 96)), pixels=60, samples=1024)
    assert [r["material"] for r in rows] == ["clearcoat over rough white metal", "sheen over white Lambertian",
                                            "clearcoat over sheen over Lambertian"]
    for r in rows:
        assert r["gpu_max"] <= 1.001, r
        assert r["rel_max"] <= 0.02, r
        assert r["gpu_mean"] > 0.9, r  # the layers lose little: a black frame would fail here


# ---- against the float64 reference ----------------------------------------------------------------------

# Bounds of |GPU - reference| / max(reference, 0.05) on demo:materials at 320x180 under the key light,
# per row (bench materials prints the same table; measured: p99 <= 0.0062, max <= 0.0147, the
# iridescent rims the largest). The G-buffer's 8-bit colours alone account for ~0.4 %.
DIRECT_BOUNDS = {"p99": 0.012, "max": 0.025}


def test_every_feature_matches_the_float64_reference_under_a_light(make_renderer):
    """Direct light on demo:materials, GPU HDR against viewer/reference/material_brdf.py at the
    ray-cast hits: every row present, each within the bounds. A failure writes the error map."""
    from viewer.bench.materials import ROWS, direct_light_rows

    r = make_renderer((320, 180))
    scene_ = load_scene("demo:materials")
    rows, maps = direct_light_rows(r, scene_, scene_.default_camera(320 / 180))
    by = {row["feature"]: row for row in rows}
    assert set(by) == set(ROWS)
    bad = [row for row in rows if row["p99"] > DIRECT_BOUNDS["p99"] or row["max"] > DIRECT_BOUNDS["max"]]
    if bad:
        save_failure("material_direct_error", error=(np.minimum(maps["error"] / 0.05, 1.0) * 255).astype(np.uint8))
    assert not bad, bad
    assert all(row["pixels"] > 100 for row in rows if row["feature"] != "unlit")
