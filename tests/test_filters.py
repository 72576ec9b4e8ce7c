"""Filters on the finished image: bloom, antialiasing and motion blur, each against a reference
or a property it must have, and all of them finite at degenerate sizes."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import scene
from viewer.bench.filters import AA, edge_mask, errors
from viewer.bench.references import supersampled
from viewer.reference.bloom import bloom_added, bloom_reference, bloom_top_level
from viewer.reference.tonemap import display
from viewer.render.renderer import refine_limit
from viewer.render.settings import Settings, without_filters
from viewer.scene import shapes, transforms
from viewer.scene.animation import Channel, NodeGraph, Sampler
from viewer.scene.geometry import build_mesh
from viewer.scene.model import Camera, Instance, Light, Material, Scene, Texture


def lit(parts_and_materials, lights=None, ambient=0.3) -> Scene:
    meshes, mats, insts = [], [], []
    for i, (part, mat) in enumerate(parts_and_materials):
        p, n, uv, f = part
        meshes.append(build_mesh(f"m{i}", p, f, n, uv, material=i))
        mats.append(mat)
        insts.append(Instance(i, np.eye(4)))
    default = [Light("directional", direction=(-0.3, -0.5, -1.0), intensity=2.0)]
    sc = Scene("test", meshes, mats, insts, lights=default if lights is None else lights)
    sc.ambient_intensity = ambient
    return sc


def tilted_box(deg: float) -> Scene:
    m = transforms.rotation_axis_angle((0, 0, 1), np.radians(deg)) @ transforms.rotation_axis_angle((0, 1, 0), np.radians(30))
    return lit([(shapes.place(shapes.box((1, 1, 1)), m), Material(base_color=(1, 1, 1, 1), roughness=0.6))], ambient=0.2)


BOX_CAMERA = Camera((0, 0, 3.2), (0, 0, 0), fov_y=35, near=0.1, far=10)


def dark(s):
    s.render.background = (0.0, 0.0, 0.0)
    return s


# ---- bloom ----------------------------------------------------------------------------------


def bloom_frames(make_renderer, sc, cam, size=(96, 64), **bloom):
    """(hdr, the GPU's glow, emissive, settings, the frame with bloom): `hdr` holds the light before
    the glow; the glow is the GPU chain's top level brought to the image by the float64 tent,
    the same last step the tone map takes."""
    r = make_renderer(size)
    on = without_filters(keep=AA, aa__mode="none")
    on.bloom.enabled = True
    for k, v in bloom.items():
        setattr(on.bloom, k, v)
    frame = r.render(sc, cam, on)
    hdr = frame.target("hdr")[..., :3].astype(np.float64)
    emissive = frame.target("emissive")[..., :3].astype(np.float64)
    top = frame.target("bloom_0")[..., :3].astype(np.float64)
    glow = bloom_added(top, size, on.bloom, on.render.exposure)
    return hdr, glow, emissive, on, frame


def test_bloom_of_a_black_frame_is_black(make_renderer):
    sc = lit([(shapes.quad((-5, -5, 0), (10, 0, 0), (0, 10, 0)), Material(base_color=(0, 0, 0, 1)))], lights=[], ambient=0.0)
    r = make_renderer((96, 64))
    s = dark(without_filters(keep=AA, aa__mode="none"))
    s.bloom.enabled = True
    s.plan.prune = False  # the plan would skip bloom here: nothing can be bright (see test_plan)
    f = r.render(sc, Camera((0, 0, 3), (0, 0, 0), near=0.1, far=10), s)
    assert f.plan.step("bloom").runs
    assert f.target("hdr")[..., :3].astype(np.float32).max() == 0.0
    assert f.target("bloom_0")[..., :3].astype(np.float32).max() == 0.0
    assert f.image().max() == 0  # the tone map's composite adds nothing either


def test_bloom_adds_a_bounded_share_of_energy(make_renderer):
    """Total added <= intensity x bright-pass energy, and it matches a float64 CPU run."""
    glow = Material(base_color=(0.1, 0.1, 0.1, 1), emissive=(1.0, 0.8, 0.5), emissive_strength=20.0)
    sc = lit([(shapes.box((0.3, 0.3, 0.3)), glow), (shapes.quad((-3, -3, -1), (6, 0, 0), (0, 6, 0)), Material())])
    cam = Camera((0, 0, 3), (0, 0, 0), near=0.1, far=10)
    hdr0, added, emissive, s, frame = bloom_frames(make_renderer, sc, cam)
    ref = bloom_reference(hdr0, emissive, s.bloom, s.render.exposure)
    # The bright pass's energy: what the soft-knee threshold keeps, plus all emission.
    e = emissive
    c = np.maximum(hdr0 - e, 0)
    b = c.max(axis=-1)
    k, t = s.bloom.knee, s.bloom.threshold
    soft = np.clip(b - t + k, 0, 2 * k) ** 2 / (4 * k + 1e-5)
    bright = c * (np.maximum(soft, b - t) / np.maximum(b, 1e-5))[..., None] + e
    assert added.min() >= -1e-3
    assert added.sum() <= s.bloom.intensity * bright.sum() * 1.001
    assert added.sum() > 0.3 * s.bloom.intensity * bright.sum()  # and it is not nothing
    # Against the CPU chain, within the fp16 storage of the levels (2^-11 relative).
    top = frame.target("bloom_0")[..., :3].astype(np.float64)
    top_ref = bloom_top_level(hdr0, emissive, s.bloom, s.render.exposure)
    assert (np.abs(top - top_ref) <= 1e-3 * np.abs(top_ref) + 2e-3 * top_ref.max()).all()
    assert (np.abs(added - ref) <= 1e-3 * np.abs(ref) + 2e-3 * ref.max()).all()
    # The tone map's composite (the last upsample, fused there) gives the image of the unfused
    # chain: the displayed picture of hdr + the glow, within 8-bit rounding.
    want = display(hdr0 + ref, s.render.exposure, s.render.tonemap) * 255.0
    assert np.abs(frame.image().astype(np.float64) - want).max() <= 1.0


@pytest.mark.parametrize("what", ["emissive", "light"])
def test_bloom_of_extreme_hdr_is_finite(make_renderer, what):
    if what == "emissive":
        mat = Material(emissive=(1.0, 1.0, 1.0), emissive_strength=1e6)
        sc = lit([(shapes.sphere(0.3), mat), (shapes.quad((-3, -3, -1), (6, 0, 0), (0, 6, 0)), Material())])
    else:
        sc = lit([(shapes.quad((-3, -3, -1), (6, 0, 0), (0, 6, 0)), Material())],
                 lights=[Light("point", (1, 1, 1), 1e6, (0, 0, -0.5), range=3.0)])
    r = make_renderer((96, 64))
    s = Settings()
    s.render.view = "bloom"
    f = r.render(sc, Camera((0, 0, 3), (0, 0, 0), near=0.1, far=10), s)
    for name in ("hdr", "bloom_0", "bloom_3"):
        a = f.target(name).astype(np.float32)
        assert np.isfinite(a).all() and a.max() <= 65504, name


# ---- antialiasing ---------------------------------------------------------------------------


@pytest.mark.parametrize("mode", ["fxaa", "mask"])
def test_aa_leaves_flat_colour_and_gradients(make_renderer, mode):
    ramp = np.zeros((4, 256, 4), np.uint8)
    ramp[..., :3] = np.arange(256, dtype=np.uint8)[None, :, None]
    ramp[..., 3] = 255
    flat = Material(base_color=(0.5, 0.4, 0.3, 1))
    grad = Material(base_color_texture=Texture("ramp", ramp))
    cam = Camera((0, 0, 2.0), (0, 0, 0), fov_y=50, near=0.1, far=10)
    for mat in (flat, grad):
        # The ramp spans the quad once (u from 0 to 1), and the quad fills the view.
        sc = lit([(shapes.quad((-1.5, -1.5, 0), (3, 0, 0), (0, 3, 0), uv_scale=1 / 3), mat)], lights=[], ambient=1.0)
        r = make_renderer((128, 96))
        a = r.render(sc, cam, without_filters(keep=AA, aa__mode="none")).image().astype(int)
        b = r.render(sc, cam, without_filters(keep=AA, aa__mode=mode)).image().astype(int)
        assert a.std() > (0 if mat is flat else 20)
        assert np.abs(a - b).max() <= 1


@pytest.mark.parametrize("deg", [7, 17])
@pytest.mark.parametrize("mode", ["fxaa", "mask"])
def test_aa_reduces_edge_error_against_supersampling(make_renderer, mode, deg):
    """Edge error (RMS, the error PSNR measures) against the 4x-pixel reference falls >= 30 %."""
    sc = tilted_box(deg)
    size = (160, 120)
    ref = supersampled(make_renderer, sc, BOX_CAMERA, dark(without_filters(keep=AA)), size, 2, 2)
    probe = dark(without_filters(render__view="albedo"))
    r = make_renderer(size)
    edges = edge_mask(r.render(sc, BOX_CAMERA, probe))
    rms = {}
    for m in ("none", mode):
        img = r.render(sc, BOX_CAMERA, dark(without_filters(keep=AA, aa__mode=m))).image() / 255.0
        d = np.abs(img - ref).mean(axis=-1)[edges]
        rms[m] = float(np.sqrt(np.mean(d * d)))
    assert edges.sum() > 300
    assert rms[mode] <= 0.7 * rms["none"], rms


def test_mask_mode_keeps_textures_sharp_away_from_edges(make_renderer):
    checker = (np.indices((64, 64)).sum(axis=0) % 2 * 255).astype(np.uint8)
    tex = Texture("checker", np.dstack([checker] * 3 + [np.full_like(checker, 255)]))
    sc = lit([(shapes.quad((-1, -1, 0), (2, 0, 0), (0, 2, 0)), Material(base_color_texture=tex))], lights=[], ambient=1.0)
    cam = Camera((0, 0, 2.6), (0, 0, 0), fov_y=50, near=0.1, far=10)  # the quad's border is in view
    r = make_renderer((160, 120))
    none = r.render(sc, cam, without_filters(keep=AA, aa__mode="none")).image().astype(int)
    fxaa = r.render(sc, cam, without_filters(keep=AA, aa__mode="fxaa")).image().astype(int)
    s = without_filters(keep=AA, aa__mode="mask")
    masked_frame = r.render(sc, cam, s)
    masked = masked_frame.image().astype(int)
    edges = masked_frame.target("aa_edges") > 127
    from scipy import ndimage

    away = ~ndimage.binary_dilation(edges, iterations=2)
    assert edges.sum() > 50 and away.sum() > 5000
    assert np.array_equal(masked[away], none[away])  # the texture is untouched
    assert np.abs(fxaa - none)[away].max() > 50  # while plain FXAA smears it


@pytest.mark.parametrize("depth,technique", [("reversed", "volumes"), ("standard", "volumes"), ("reversed", "forward"),
                                             ("standard", "forward")])
def test_edge_mask_runs_on_geometry_and_the_grown_mask_still_takes_the_sky_side(make_renderer, depth, technique):
    """The edge mask is depth-tested to the G-buffer's geometry (llvmpipe skips sky pixels only
    so), in either depth convention and with the forward technique's depth: it marks a silhouette
    on the geometry side and nothing in the sky, and the AA pass's grown mask still takes in the
    sky side. Over a uniform sky and a uniform quad, FXAA changes only pixels by the silhouette,
    so the masked image must equal FXAA on every pixel."""
    sc = lit([(shapes.quad((-1, -1, 0), (2, 0, 0), (0, 2, 0)), Material(base_color=(1, 1, 1, 1)))], lights=[], ambient=1.0)
    cam = Camera((0.3, 0.2, 2.6), (0, 0, 0), fov_y=50, near=0.1, far=10, up=(0.2, 1.0, 0.0))  # rolled: slanted borders
    r = make_renderer((160, 120))

    def settings(mode):
        s = dark(without_filters(keep=AA, aa__mode=mode))
        s.gbuffer.depth, s.lighting.technique = depth, technique
        return s

    none = r.render(sc, cam, settings("none")).image().astype(int)
    fxaa = r.render(sc, cam, settings("fxaa")).image().astype(int)
    frame = r.render(sc, cam, settings("mask"))
    masked = frame.image().astype(int)
    sky = frame.target("vdepth") <= 0
    edges = frame.target("aa_edges") > 127
    from scipy import ndimage

    assert edges.sum() > 50 and sky.sum() > 1000
    assert not edges[sky].any()
    beside = sky & ndimage.binary_dilation(edges)  # sky pixels next to a silhouette
    assert (np.abs(masked - none).max(axis=-1) > 0)[beside].sum() > 20  # FXAA did reach them
    assert np.array_equal(masked, fxaa)


# ---- motion blur ----------------------------------------------------------------------------


def moving_box_scene(speed: float) -> Scene:
    """A box moving along +X at `speed` m/s in front of a wall, on an animated node. Its tests
    turn shadows off: a velocity buffer gives no motion to a moving shadow on a still wall,
    which the shutter average blurs (a limit of the technique, not of the filter)."""
    box = shapes.box((0.5, 0.5, 0.5))
    wall = shapes.quad((-4, -3, -1), (8, 0, 0), (0, 6, 0))
    sc = lit([(box, Material(base_color=(1, 0.9, 0.2, 1))), (wall, Material(base_color=(0.2, 0.3, 0.6, 1)))])
    times = np.array([0.0, 10.0])
    values = np.array([[0.0, 0, 0], [10.0 * speed, 0, 0]])
    sc.node_graph = NodeGraph([-1], [(np.zeros(3), np.array([0, 0, 0, 1.0]), np.ones(3))],
                              [Channel(0, "translation", Sampler(times, values, "LINEAR"))])
    sc.instances[0].gltf_node = 0
    sc.instances[0].offset = np.eye(4)
    return sc


def test_static_scene_is_bit_identical(make_renderer):
    sc = scene("demo:cornell")
    r = make_renderer((128, 96))
    s = Settings()
    s.motion_blur.samples = 16
    a = r.render(sc, None, s, time=1.0).image().copy()
    b = r.render(sc, None, s, time=1.0, shutter=0.5).image().copy()
    plan = r.plan(sc, s)
    assert np.array_equal(a, b)
    assert plan.step("motion_blur").reason == "not needed"
    s.plan.prune = False  # forced on: the filter runs and still changes nothing
    c = r.render(sc, None, s, time=1.0, shutter=0.5)
    assert c.plan.step("motion_blur").runs
    assert np.array_equal(a, c.image())


def test_object_moving_right_smears_horizontally(make_renderer):
    sc = moving_box_scene(speed=2.0)
    cam = Camera((0, 0, 4), (0, 0, 0), fov_y=40, near=0.1, far=20)
    r = make_renderer((192, 128))
    s = without_filters(keep=AA, aa__mode="none", shadows__enabled=False)
    s.motion_blur.enabled = True
    s.motion_blur.samples = 16
    s.motion_blur.max_length = 64
    sharp = r.render(sc, cam, without_filters(keep=AA, aa__mode="none", shadows__enabled=False), time=1.0).image().astype(int)
    frame = r.render(sc, cam, s, time=1.0, shutter=0.1)
    blurred = frame.image().astype(int)
    v = frame.target("velocity").astype(np.float32)
    box = frame.target("vdepth") < 3.9  # the box is nearer than the wall
    speed = float(np.median(v[box][:, 0]))
    assert speed > 5 and np.abs(np.median(v[box][:, 1])) < 0.2, "moves right on screen"
    changed = np.abs(blurred - sharp).max(axis=-1) > 8
    rows = np.nonzero(box.any(axis=1))[0]
    cols = np.nonzero(box.any(axis=0))[0]
    ys, xs = np.nonzero(changed)
    # Only rows the box covers change (no vertical smear), ...
    assert ys.min() >= rows.min() - 1 and ys.max() <= rows.max() + 1
    # ... and the smear trails the box to the left by about its screen velocity.
    assert xs.min() < cols.min() - 0.6 * speed and xs.min() > cols.min() - 1.4 * speed - 2
    assert xs.max() <= cols.max() + 2


def test_motion_blur_approaches_the_shutter_average(make_renderer):
    from viewer.bench.references import shutter_average

    sc = moving_box_scene(speed=2.0)
    cam = Camera((0, 0, 4), (0, 0, 0), fov_y=40, near=0.1, far=20)
    r = make_renderer((128, 96))
    ref = shutter_average(r, sc, cam, without_filters(keep=AA, shadows__enabled=False), 1.0, 0.1, None, 32)
    edges = np.ones(ref.shape[:2], bool)
    maes = []
    for n in (0, 4, 16):
        s = without_filters(keep=AA, aa__mode="none", shadows__enabled=False)
        s.motion_blur.enabled = n > 0
        s.motion_blur.samples = max(n, 1)
        f = r.render(sc, cam, s, time=1.0, shutter=0.1)
        img = display(f.target("hdr")[..., :3].astype(np.float64), s.render.exposure, s.render.tonemap)
        maes.append(errors(img, ref, edges)["mae_all"])
    assert maes[0] > maes[1] > maes[2] and maes[2] < 0.5 * maes[0], maes


# ---- degenerate sizes -----------------------------------------------------------------------


@pytest.mark.parametrize("size", [(1, 1), (1, 4096), (4096, 1), (3, 5)])
def test_every_target_finite_at_degenerate_sizes(make_renderer, size):
    sc = scene("demo:atrium?lights=16")
    r = make_renderer(size)
    s = Settings()
    cam = sc.default_camera(16 / 9)
    prev = copy.copy(cam)
    prev.position = tuple(np.add(cam.position, (0.1, 0.0, 0.0)))
    f = r.render(sc, cam, s, time=0.5, shutter=0.05, previous_camera=prev)
    assert f.plan.step("motion_blur").runs and f.plan.step("bloom").runs
    for name in f.plan.targets:
        if name in ("depth",):
            continue
        a = f.target(name)
        assert np.isfinite(a.astype(np.float32)).all(), (size, name)


# ---- still-frame refinement ------------------------------------------------------------------


@pytest.mark.parametrize("deg", [7, 17])
def test_refinement_converges_to_the_supersampled_image(make_renderer, deg):
    """Still frames at Halton (2, 3) sub-pixel positions average towards the 8 x 8 supersampled
    image (64 samples of each pixel's box): edge RMS error against it falls with the frame count,
    to 0.15x of no AA by 64 frames (the issue's bound). The ordered 2 x 2 grid it replaced stopped
    at four frames, 0.44x of no AA against such a reference."""
    sc = tilted_box(deg)
    size = (160, 120)
    ref = supersampled(make_renderer, sc, BOX_CAMERA, dark(without_filters(keep=AA)), size, 8, 8)
    r = make_renderer(size)
    edges = edge_mask(r.render(sc, BOX_CAMERA, dark(without_filters(render__view="albedo"))))

    def rms(img):
        d = np.abs(img / 255.0 - ref).mean(axis=-1)[edges]
        return float(np.sqrt(np.mean(d * d)))

    s = dark(without_filters(keep=AA))
    none = rms(r.render(sc, BOX_CAMERA, dark(without_filters(keep=AA, aa__mode="none"))).image())
    errors_by_count = {}
    for n in range(1, 65):
        frame = r.render(sc, BOX_CAMERA, s, refine=True)
        assert frame.refined == n
        errors_by_count[n] = rms(frame.image())
    ratios = {n: round(errors_by_count[n] / none, 3) for n in (4, 16, 64)}
    assert ratios[4] <= 0.6 and ratios[16] <= 0.3 and ratios[64] <= 0.15, ratios
    assert ratios[64] < ratios[16] < ratios[4], ratios


def test_a_complete_refinement_stays_as_it_is(make_renderer):
    """Past render.refine_frames a still frame adds nothing: the image after 12 frames is the one
    after 8 (it once kept adding to the sum and grew brighter with every frame)."""
    sc = tilted_box(7)
    r = make_renderer((64, 48))
    s = without_filters(keep=AA)
    s.render.refine_frames = 8
    images = [r.render(sc, BOX_CAMERA, s, refine=True).image().astype(int) for _ in range(12)]
    assert refine_limit(s) == 8
    assert np.abs(images[11] - images[7]).max() == 0
    assert np.abs(images[7] - images[3]).max() > 0  # frames 5 to 8 still changed it
    s.render.refine_frames = 1  # one frame is the whole image: the next ones show it as it is
    first = r.render(sc, BOX_CAMERA, s, refine=True).image().astype(int)
    for _ in range(3):
        assert np.abs(r.render(sc, BOX_CAMERA, s, refine=True).image().astype(int) - first).max() == 0
    assert first.max() > 0


def test_halton_offsets_cover_the_pixel():
    """The first N offsets spread over the pixel: the first 16 fall in at least 14 of its 4 x 4
    cells (16 random points fill 10 on average) and the mean of the first 64 is within 1/64 of
    the centre."""
    from viewer.render.graph.jitter import halton_jitter

    points = np.array([halton_jitter(k) for k in range(64)])
    assert (np.abs(points) < 0.5).all()
    cells = {(int((x + 0.5) * 4), int((y + 0.5) * 4)) for x, y in points[:16]}
    assert len(cells) >= 14
    assert np.abs(points.mean(axis=0)).max() < 1 / 64


def test_any_change_starts_the_refinement_over(make_renderer):
    sc = tilted_box(7)
    r = make_renderer((64, 48))
    s = without_filters(keep=AA)
    assert [r.render(sc, BOX_CAMERA, s, refine=True).refined for _ in range(3)] == [1, 2, 3]
    moved = BOX_CAMERA.translated((0.01, 0.0, 0.0))
    assert r.render(sc, moved, s, refine=True).refined == 1  # the camera moved
    assert r.render(sc, moved, s, refine=True).refined == 2
    s2 = s.copy()
    s2.render.exposure = 1.1
    assert r.render(sc, moved, s2, refine=True).refined == 1  # a setting changed
    assert r.render(sc, moved, s2, refine=True, time=0.5).refined == 1  # the time changed
    assert r.render(sc, moved, s2, time=0.5).refined == 0  # not refining: a frame as it is
    assert r.render(sc, moved, s2, refine=True, time=0.5).refined == 1


def test_refinement_jitter_is_not_motion(make_renderer):
    """The sub-pixel jitter of refinement frames moves no pixel by motion blur's measure: no
    velocity target and no motion blur while refining, and antialiasing gives way to it."""
    sc = tilted_box(7)
    r = make_renderer((64, 48))
    s = Settings()
    for _ in range(3):
        frame = r.render(sc, BOX_CAMERA, s, refine=True)
        assert not frame.plan.step("motion_blur").runs and "velocity" not in frame.plan.targets
        assert not frame.plan.step("antialias").runs and frame.plan.step("accumulate").runs
    plain = r.render(sc, BOX_CAMERA, s)
    assert not plain.plan.step("accumulate").runs and plain.plan.step("antialias").runs
