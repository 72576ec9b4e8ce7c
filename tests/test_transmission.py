"""Light through surfaces (KHR_materials_transmission, _volume, _dispersion), drawn after the
opaque frame over a mip-mapped copy of it (viewer/render/passes/transmission.py).

- The transmission furnace: in a uniform environment that is also the background, clear glass
  vanishes whatever its ior, because what it reflects and what it lets through share one Fresnel
  and add up to the background: within 2/255 on average and 12/255 at p99 (the issue's bound; the
  Khronos Sample Viewer gets 0.8 and 8).
- Beer-Lambert with the extension's units: thickness in the mesh's units (a node scaled 2x with
  thickness d is the unscaled mesh with 2d), attenuation distance in world units, and the
  transmittance of twice the path the square of once.
- A scene without transmissive materials plans none of it; bad values are refused or repaired
  with one line, and no target holds a NaN.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import diff_image, save_failure
from test_material_features import part_file, sphere_file
from viewer.bench.ibl import environment_only
from viewer.render.graph.framegraph import format_plan
from viewer.render.graph.pipeline import plan
from viewer.render.settings import Settings
from viewer.scene import load_scene
from viewer.scene.model import Camera
from viewer.render.settings import without_filters

SIZE = (128, 128)
GLASS = {"KHR_materials_transmission": {"transmissionFactor": 1.0}}


def glass_scene(tmp_path, extensions, name="glass.gltf", scale=None, **pbr):
    path = sphere_file(tmp_path, extensions, name, **{"baseColorFactor": [1, 1, 1, 1], "roughnessFactor": 0.0, **pbr})
    if scale is not None:
        tree = json.loads(path.read_text())
        tree["nodes"][0]["scale"] = [scale] * 3
        path.write_text(json.dumps(tree))
    sc = load_scene(str(path))
    sc.lights = []
    sc.ambient_color, sc.ambient_intensity = (1.0, 1.0, 1.0), 1.0
    sc.camera = Camera(position=(0.0, 0.0, 3.2 * (scale or 1.0)), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.05, far=20.0)
    return sc


def furnace_settings():
    """Only the uniform environment's light, and the environment drawn as the background."""
    return environment_only("uniform", lighting__environment_background=True)


def sphere_mask(make_renderer, tmp_path, scale=None):
    """The sphere's pixels: the same file drawn opaque (into the G-buffer), by its depth."""
    sc = glass_scene(tmp_path, None, "opaque.gltf", scale=scale)
    return make_renderer(SIZE).render(sc, None, furnace_settings()).target("vdepth") > 0


@pytest.mark.parametrize("ior", [1.0, 1.5, 2.4])
def test_clear_glass_vanishes_in_the_transmission_furnace(make_renderer, tmp_path, ior):
    sc = glass_scene(tmp_path, {**GLASS, "KHR_materials_ior": {"ior": ior}})
    frame = make_renderer(SIZE).render(sc, None, furnace_settings())
    assert "transmission_source" in frame.plan.targets
    image = frame.image()[..., :3].astype(int)
    inside = sphere_mask(make_renderer, tmp_path)
    assert inside.mean() > 0.2
    background = np.median(image[~inside], axis=0)
    d = np.abs(image[inside] - background).max(axis=-1)
    if d.mean() > 2 or np.percentile(d, 99) > 12:
        save_failure(f"transmission_furnace_{ior}", glass=image.astype(np.uint8),
                     diff=diff_image(image, np.broadcast_to(background, image.shape)))
    assert d.mean() <= 2.0 and np.percentile(d, 99) <= 12.0, (d.mean(), np.percentile(d, 99), d.max())
    assert np.isfinite(frame.target("hdr")).all()


def centre_hdr(make_renderer, tmp_path, volume, name, scale=None):
    sc = glass_scene(tmp_path, {**GLASS, "KHR_materials_volume": volume}, name, scale=scale)
    hdr = make_renderer(SIZE).render(sc, None, furnace_settings()).target("hdr")
    c = SIZE[1] // 2
    return hdr[c - 1:c + 1, SIZE[0] // 2 - 1:SIZE[0] // 2 + 1, :3].astype(np.float64).mean(axis=(0, 1))


def test_a_volume_attenuates_by_beer_lambert_in_the_extensions_units(make_renderer, tmp_path):
    """Head-on at the sphere's centre the refracted ray goes straight through, `thickness` long (in
    the mesh's units, times the node's scale): what the attenuation takes is left * (1 - T), T =
    colour ** (path / distance), so that B - A(2d) = (B - A(d)) * (1 + T(d)), B without attenuation."""
    colour, distance = [0.2, 0.5, 1.0], 2.0
    attenuated = {"attenuationColor": colour, "attenuationDistance": distance}
    clear = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 0.8}, "clear.gltf")
    once = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 0.8, **attenuated}, "once.gltf")
    twice = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 1.6, **attenuated}, "twice.gltf")
    t = np.asarray(colour) ** (0.8 / distance)
    assert once[2] == pytest.approx(clear[2], abs=2e-3)  # blue is kept
    assert (once[:2] < clear[:2] - 0.05).all() and (twice[:2] < once[:2]).all()  # red and green are not
    np.testing.assert_allclose((clear - twice)[:2], ((clear - once) * (1.0 + t))[:2], rtol=0.03)
    # The same mesh scaled 2x, thickness 0.8, is the unscaled mesh with 1.6 (the attenuation
    # distance is in world units): a thickness read in world units would give `once` instead.
    scaled = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 0.8, **attenuated}, "scaled.gltf", scale=2.0)
    np.testing.assert_allclose(scaled, twice, atol=4e-3)
    assert np.abs(scaled - once)[:2].min() > 0.02


def test_a_thick_volume_that_keeps_only_blue_turns_the_object_blue_a_thin_one_less(make_renderer, tmp_path):
    """Attenuation distance a tenth of the thickness: red and green fall to 0.02 ** 10 of what
    enters; through a hundredth of it they keep 0.02 ** 0.1 = 0.68."""
    blue = {"attenuationColor": [0.02, 0.02, 1.0], "attenuationDistance": 0.1}
    thick = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 1.0, **blue}, "thick.gltf")
    thin = centre_hdr(make_renderer, tmp_path, {"thicknessFactor": 0.01, **blue}, "thin.gltf")
    assert thick[2] > 0.8 and thick[0] < 0.1 and thick[1] < 0.1  # only the reflection is left in red and green
    assert thin[0] > thick[0] + 0.3 and thin[2] == pytest.approx(thick[2], abs=2e-3)


def test_the_extensions_are_read_and_a_scene_without_them_plans_no_copy(tmp_path, capsys):
    from viewer.cli import main

    path = sphere_file(tmp_path, {**GLASS, "KHR_materials_volume": {"thicknessFactor": 0.5, "attenuationDistance": 3.0,
                                                                     "attenuationColor": [0.9, 0.5, 0.2]},
                                  "KHR_materials_dispersion": {"dispersion": 0.3}},
                       textures={("KHR_materials_transmission", "transmissionTexture"): np.full((3, 5, 4), 200, np.uint8)})
    m = load_scene(str(path)).materials[0]
    assert m.draw_mode == "TRANSMIT" and m.features()[-2:] == ("transmission", "volume")
    assert (m.volume.thickness, m.volume.attenuation_distance, m.volume.dispersion) == (0.5, 3.0, 0.3)
    assert "transmission" in m.feature_textures
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr()
    assert "features: transmission, volume" in out.out and "not implemented" not in out.out + out.err
    # on screen or not: the camera turned away from the glass plans no copy of the frame
    glass = glass_scene(tmp_path, GLASS, "seen.gltf")
    assert "transmission_source" in plan(glass, Settings(), (64, 48)).targets
    glass.camera = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 6.0), fov_y=45.0, near=0.05, far=20.0)
    away = plan(glass, Settings(), (64, 48))
    assert "transmission_source" not in away.targets and not away.traits.transmissive
    p = plan(load_scene("demo:spheres"), Settings(), (64, 48))
    assert "transmission_source" not in p.targets
    step = next(st for st in p.steps if st.name == "transmission_source")
    assert not step.runs and step.reason in ("not needed", "not consumed")  # (nothing else reads the frame's copy)
    assert "transmission_source" in format_plan(p)


BAD = {
    "negative thickness": ({"KHR_materials_volume": {"thicknessFactor": -1.0}}, "thicknessFactor"),
    "NaN thickness": ({"KHR_materials_volume": {"thicknessFactor": float("nan")}}, "thicknessFactor"),
    "attenuation distance 0": ({"KHR_materials_volume": {"thicknessFactor": 1.0, "attenuationDistance": 0.0}},
                               "attenuationDistance"),
    "ior below 1": ({"KHR_materials_ior": {"ior": 0.5}}, "ior"),
    "NaN ior": ({"KHR_materials_ior": {"ior": float("nan")}}, "ior"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_transmission_input_is_repaired_or_refused_with_one_line(make_renderer, tmp_path, case):
    ext, key = BAD[case]
    path = sphere_file(tmp_path, {**GLASS, **ext})
    text = path.read_text().replace("NaN", "NaN")  # json.dumps writes NaN, as a broken exporter would
    path.write_text(text)
    sc = load_scene(str(path))
    lines = [w for w in sc.warnings if key in w]
    assert len(lines) == 1 and "\n" not in lines[0], sc.warnings
    frame = make_renderer((64, 64)).render(sc, None, furnace_settings())
    for name in ("hdr", "transmission_source"):
        assert np.isfinite(frame.target(name)).all(), name


# ---- against the float64 ray tracer (viewer/reference/transmission.py) ----------------------------

def test_the_ray_tracer_refracts_through_the_real_geometry():
    """The reference's own checks, without the renderer: straight through an untilted slab (its
    path is the slab's thickness, Beer-Lambert over it), and a glass ball is a lens that turns
    the backdrop over (a ray right of the centre sees the backdrop left of it)."""
    import trimesh

    from viewer.bench.transmission import case_scene
    from viewer.reference.transmission import Glass, transmitted_radiance

    _, sphere, backdrop = case_scene("sphere", 0.0, True)
    slab = Glass(trimesh.creation.box((2.0, 2.0, 0.5)), ior=1.5, thin=False, absorption=(0.4, 0.0, 0.0), flat=True)
    origin = np.array([[0.3, 0.2, 4.0]])
    down = np.array([[0.0, 0.0, -1.0]])
    hit, through = transmitted_radiance(slab, backdrop, origin, down)
    thin = Glass(slab.mesh, ior=1.5, thin=True, flat=True)
    _, straight = transmitted_radiance(thin, backdrop, origin, down)
    assert hit[0]
    # (and the exit's Fresnel, head-on 1 - 0.04: the thin-walled model has one interface)
    np.testing.assert_allclose(through[0], straight[0] * [np.exp(-0.4 * 0.5), 1.0, 1.0] * 0.96, rtol=1e-9)
    # The ball: which backdrop point a ray 0.3 right of the centre sees, found by probing the
    # backdrop along straight rays from the eye-side exit: its colour matches a point left of centre.
    eye = np.array([[0.0, 0.0, 4.0]])
    right = np.array([[0.3, 0.0, -4.0]]) / np.linalg.norm([0.3, 0.0, -4.0])
    _, seen = transmitted_radiance(sphere, backdrop, eye, right)
    left_of_centre = backdrop.radiance(np.array([[-0.6, 0.0, 0.0]]), down)
    right_of_centre = backdrop.radiance(np.array([[0.6, 0.0, 0.0]]), down)
    assert np.abs(seen / seen.sum() - left_of_centre / left_of_centre.sum()).sum() < \
        np.abs(seen / seen.sum() - right_of_centre / right_of_centre.sum()).sum()


# Bounds of |GPU - ref| / max(ref, 0.05) at 300 sampled interior pixels at 320x180 (bench
# transmission prints every case; measured 0.3 % / 0.9 %, 3.0 % at roughness 0.1, 8 % for the slab).
GPU_BOUNDS = {("sphere, thin", 0.0): ("p99", 0.03), ("slab, thin", 0.0): ("p99", 0.03),
              ("sphere, thin", 0.1): ("p50", 0.06), ("slab, volume", 0.0): ("p50", 0.15),
              ("slab, volume, attenuated", 0.0): ("p50", 0.15)}


def test_screen_space_transmission_against_the_ray_tracer(make_renderer):
    from viewer.bench.transmission import error_rows

    only = {}
    for label, rough in GPU_BOUNDS:
        only.setdefault(label, []).append(rough)
    rows = error_rows(make_renderer((320, 180)), pixels=200, samples=32, only=only)
    assert len(rows) == len(GPU_BOUNDS)
    for r in rows:
        stat, bound = GPU_BOUNDS[(r["case"], r["roughness"])]
        assert r[stat] <= bound, r
        # and no light lost or made on average: thin-walled glass has one interface in both; through a
        # volume the reference also loses the exit's Fresnel (4 % head-on, more at the slab's 35
        # degrees), which the renderer's model leaves out
        assert abs(r["mean_gpu"] - r["mean_ref"]) < (0.03 if "thin" in r["case"] else 0.2 * r["mean_ref"]), r


# ---- diffuse transmission (KHR_materials_diffuse_transmission) ------------------------------------

def leaf_scene(tmp_path, dt: dict | None, name="leaf.gltf", behind=True, **pbr):
    """A quad facing the camera, a white directional light of irradiance pi from behind it (or in
    front), nothing else."""
    from viewer.scene import shapes
    from viewer.scene.model import Light

    quad = shapes.quad((-1, -1, 0), (2, 0, 0), (0, 2, 0), 1.0, (1, 1))
    path = part_file(tmp_path, quad, {"KHR_materials_diffuse_transmission": dt} if dt is not None else None, name,
                     base_color=(0.6, 0.5, 0.4, 1.0), roughness=0.6, **pbr)
    sc = load_scene(str(path))
    sc.lights = [Light("directional", (1.0, 1.0, 1.0), float(np.pi), direction=(0.0, 0.0, 1.0 if behind else -1.0))]
    sc.ambient_color, sc.ambient_intensity = (0.0, 0.0, 0.0), 0.0
    sc.camera = Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.1, far=10.0)
    return sc


def lit_settings(technique="volumes"):
    s = without_filters(lighting__environment="uniform", shadows__enabled=False)
    s.lighting.technique = technique
    return s


def test_a_thin_surface_lit_from_behind_shows_its_diffuse_transmission(make_renderer, tmp_path):
    """Head-on, the light straight behind: the BTDF c_dt / pi times the irradiance pi, after the
    interface's Fresnel at normal incidence (1 - 0.04), for the part dt of the diffuse; the
    front-lit diffuse keeps 1 - dt of itself. Without the extension no light comes through."""
    colour, dt = [0.2, 0.8, 0.3], 0.7
    ext = {"diffuseTransmissionFactor": dt, "diffuseTransmissionColorFactor": colour}
    c = (SIZE[1] // 2, SIZE[0] // 2)
    back = make_renderer(SIZE).render(leaf_scene(tmp_path, ext), None, lit_settings()).target("hdr")[c][:3]
    np.testing.assert_allclose(back, dt * 0.96 * np.asarray(colour), rtol=0.01)
    none = make_renderer(SIZE).render(leaf_scene(tmp_path, None, "plain.gltf"), None, lit_settings()).target("hdr")[c][:3]
    assert np.abs(none).max() == 0.0
    front = make_renderer(SIZE).render(leaf_scene(tmp_path, ext, "front.gltf", behind=False), None, lit_settings()).target("hdr")[c][:3]
    plain = make_renderer(SIZE).render(leaf_scene(tmp_path, None, "plain_front.gltf", behind=False), None,
                                       lit_settings()).target("hdr")[c][:3]
    diffuse = 0.96 * np.array([0.6, 0.5, 0.4])  # (the GGX highlight adds the same to both)
    np.testing.assert_allclose(plain - front, dt * diffuse, rtol=0.02)


@pytest.mark.parametrize("technique", ["tiled", "forward"])
def test_diffuse_transmission_is_the_same_in_every_lighting_path(make_renderer, tmp_path, technique):
    """Light volumes, the tiled pass and the forward pass agree on a leaf lit from behind by point
    lights and the environment (the G-buffer's packed specular target carries it)."""
    from viewer.scene.model import Light

    ext = {"diffuseTransmissionFactor": 0.8, "diffuseTransmissionColorFactor": [0.3, 0.9, 0.2]}
    images = {}
    for t in ("volumes", technique):
        sc = leaf_scene(tmp_path, ext, f"leaf_{t}.gltf")
        sc.lights += [Light("point", (1.0, 0.9, 0.8), 4.0, position=(x, 0.3, -0.8), range=3.0) for x in (-0.6, 0.6)]
        sc.ambient_color, sc.ambient_intensity = (0.2, 0.3, 0.4), 1.0
        frame = make_renderer(SIZE).render(sc, None, lit_settings(t))
        if t == "volumes":
            assert frame.plan.targets["specular"].format_name == "RGBA16"
        images[t] = frame.image()[..., :3].astype(int)
    d = np.abs(images["volumes"] - images[technique]).max(axis=-1)
    if d.max() > 1:
        save_failure(f"diffuse_transmission_{technique}", deferred=images["volumes"].astype(np.uint8),
                     other=images[technique].astype(np.uint8), diff=diff_image(images["volumes"], images[technique]))
    assert d.max() <= 1 and images["volumes"].std() > 5


def test_diffuse_transmission_keeps_the_white_furnace(make_renderer, tmp_path):
    """Radiance 1 from everywhere: a white surface that transmits all its diffuse (colour white)
    reflects and transmits what a plain white one reflects, and no pixel exceeds 1."""
    ext = {"KHR_materials_diffuse_transmission": {"diffuseTransmissionFactor": 1.0}}
    s = environment_only("uniform")
    frames = {}
    for name, e in (("through", ext), ("plain", None)):
        sc = glass_scene(tmp_path, e, f"{name}.gltf", roughnessFactor=0.5)
        frame = make_renderer(SIZE).render(sc, None, s)
        frames[name] = frame.target("hdr")[..., :3]
        inside = frame.target("vdepth") > 0
    assert inside.mean() > 0.2
    assert frames["through"].max() <= 1.001
    np.testing.assert_allclose(frames["through"][inside], frames["plain"][inside], atol=2e-3)


def test_a_blended_transmissive_material_looks_through_the_frame_too(make_renderer):
    """alphaMode BLEND with transmission (the extensions allow both): drawn in the same sorted pass
    with the same light through it, blended by its alpha. Before the emitting backdrop in the dark
    (bench transmission's scene), at alpha 1 it shows what the opaque-alpha glass shows; a blended
    surface without transmission would show only its (black-lit) diffuse."""
    from viewer.bench.transmission import case_scene

    images = {}
    for mode in ("OPAQUE", "BLEND"):
        scene, _, _ = case_scene("sphere", 0.0, True)
        glass = next(m for m in scene.materials if m.name == "glass")
        glass.alpha_mode = mode
        assert glass.transmissive and glass.draw_mode == ("TRANSMIT" if mode == "OPAQUE" else "BLEND")
        frame = make_renderer(SIZE).render(scene, None, without_filters(lighting__environment="uniform"))
        assert "transmission_source" in frame.plan.targets
        images[mode] = frame.target("hdr")[..., :3]
    c = SIZE[1] // 2
    assert images["BLEND"][c, c].max() > 0.1  # the backdrop, seen through it
    np.testing.assert_allclose(images["BLEND"], images["OPAQUE"], atol=1e-5)

