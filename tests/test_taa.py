"""Temporal AA (aa.mode = taa, viewer/render/passes/taa.py): against the 8 x 8 supersampled image
of the same pose, still and moving; no ghost after a disocclusion (and a ghost without the
history's rejection, so that the test can fail); the history's resets; no NaN or Inf surviving
in the history; upsampling from a lower render size; bloom and motion blur after it."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scene
from test_filters import BOX_CAMERA, dark, lit, moving_box_scene, tilted_box
from viewer.bench.filters import AA, edge_mask
from viewer.bench.references import orbit_camera, supersampled
from viewer.render.passes import taa
from viewer.render.settings import Settings, without_filters
from viewer.scene import shapes
from viewer.scene.model import Camera, Material, Texture

SIZE = (160, 120)


def edge_rms(image, ref, edges) -> float:
    d = np.abs(image / 255.0 - ref).mean(axis=-1)[edges]
    return float(np.sqrt(np.mean(d * d)))


def taa_settings(**changes):
    return dark(without_filters(keep=AA, aa__mode="taa", **changes))


def none_settings():
    return dark(without_filters(keep=AA, aa__mode="none"))


def test_still_view_converges_towards_the_supersampled_image(make_renderer):
    """With the camera still, jittered frames resolve towards the 8 x 8 supersampled image: edge
    RMSE at most 0.4x of no AA after 24 frames (0.25-0.3x measured), and lower than after 2."""
    sc = tilted_box(7)
    ref = supersampled(make_renderer, sc, BOX_CAMERA, taa_settings(), SIZE, 8, 8)
    r = make_renderer(SIZE)
    edges = edge_mask(r.render(sc, BOX_CAMERA, without_filters(render__view="albedo")))
    none = edge_rms(r.render(sc, BOX_CAMERA, none_settings()).image(), ref, edges)
    r2 = make_renderer(SIZE)
    errors = [edge_rms(r2.render(sc, BOX_CAMERA, taa_settings()).image(), ref, edges) / none for _ in range(24)]
    assert errors[-1] <= 0.4 and errors[-1] < errors[1], np.round(errors, 3)


def test_orbit_beats_no_aa_at_every_frame(make_renderer):
    """An orbit of 0.5 degree per frame (the scene moves about half a pixel per frame): after the
    first frames, TAA's edge error against each pose's 8 x 8 image is below no AA's, and over the
    orbit at most 0.8x of it (0.6-0.7x measured; see viewer bench filters for atrium)."""
    sc = tilted_box(7)
    cams = [orbit_camera(BOX_CAMERA, 0.5 * k) for k in range(16)]
    big = make_renderer((SIZE[0] * 8, SIZE[1] * 8))
    small, r_none, r_taa = make_renderer(SIZE), make_renderer(SIZE), make_renderer(SIZE)
    sq_taa = sq_none = 0.0
    for k, cam in enumerate(cams):
        ref = supersampled(lambda size: big, sc, cam, taa_settings(), SIZE, 8, 8)
        edges = edge_mask(small.render(sc, cam, without_filters(render__view="albedo")))
        e_none = edge_rms(r_none.render(sc, cam, none_settings()).image(), ref, edges)
        frame = r_taa.render(sc, cam, taa_settings())
        e_taa = edge_rms(frame.image(), ref, edges)
        if k > 0:
            assert frame.stats["taa_history"] == "kept" and "velocity" in frame.plan.step("taa").reads
        if k >= 3:
            assert e_taa < e_none, (k, e_taa, e_none)
        sq_taa, sq_none = sq_taa + e_taa ** 2, sq_none + e_none ** 2
    assert np.sqrt(sq_taa / sq_none) <= 0.8



def test_resolve_skipped_only_where_it_would_change_little(make_renderer):
    """The resolve runs only where the frame's luma varies by aa.taa_skip_contrast or more over the
    texels it reads; elsewhere the current sample is kept. Over an orbit against each pose's 8 x 8
    image: with the skip, the edge error is within 5 % of the resolve run everywhere (measured:
    equal to 0.1 %) and the pictures are within 0.25/255 on average (0.02/255), while the resolve
    runs on a small part of the image (2 % here); with a skip of 1 (nothing is resolved: the plain
    jittered frame) the edge error is far higher (2.3x). (Pixel by pixel the two runs' histories drift
    apart: where the clip restarts a pixel's history depends on the frames before.)"""
    sc = tilted_box(7)
    big = make_renderer((SIZE[0] * 8, SIZE[1] * 8))
    small = make_renderer(SIZE)
    runs = {skip: make_renderer(SIZE) for skip in (0.0, 0.02, 1.0)}
    sq = {skip: 0.0 for skip in runs}
    mean = 0.0
    for k in range(10):
        cam = orbit_camera(BOX_CAMERA, 0.5 * k)
        ref = supersampled(lambda size: big, sc, cam, taa_settings(), SIZE, 8, 8)
        edges = edge_mask(small.render(sc, cam, without_filters(render__view="albedo")))
        frames = {skip: r.render(sc, cam, taa_settings(aa__taa_skip_contrast=skip)) for skip, r in runs.items()}
        for skip, frame in frames.items():
            sq[skip] += edge_rms(frame.image(), ref, edges) ** 2
        mean = max(mean, float(np.abs(frames[0.0].image().astype(float) - frames[0.02].image()).mean()))
    resolved = float((frames[0.02].target("taa_mask_depth") > 0.5).mean())
    assert 0.005 < resolved < 0.5, resolved
    assert sq[0.02] <= 1.05 ** 2 * sq[0.0] and mean <= 0.25, (sq, mean)
    assert sq[1.0] > 2.0 * sq[0.0], sq


def checker_wall_scene(speed: float):
    """moving_box_scene's yellow box sliding in front of a checkered wall (squares of about 12 px)."""
    sc = moving_box_scene(speed)
    squares = (np.indices((64, 64)) // 32).sum(axis=0) % 2
    texels = np.where(squares[..., None] > 0, [230, 230, 230, 255], [30, 60, 140, 255]).astype(np.uint8)
    sc.materials[1] = Material(base_color_texture=Texture("checker", texels))
    return sc


def disocclusion_errors(make_renderer, tolerance=None, clip=None, skip=None) -> tuple[float, float]:
    """The box moves right 3.3 px a frame over the checkered wall. Against the 4 x 4 supersampled
    image of the last frame: TAA's mean error on the wall the box uncovered two and three frames
    before, and on the wall far from the box (the texture's own error, the level to return to)."""
    from scipy import ndimage

    sc = checker_wall_scene(speed=3.0)
    cam = Camera((0, 0, 4), (0, 0, 0), fov_y=40, near=0.1, far=20)
    size, dt, frames = (128, 96), 1.0 / 30.0, 12
    s = without_filters(keep=AA, aa__mode="taa", shadows__enabled=False)
    if clip is not None:
        s.aa.taa_clip = clip
    if skip is not None:
        s.aa.taa_skip_contrast = skip
    r, probe = make_renderer(size), make_renderer(size)
    saved = taa.DEPTH_TOLERANCE
    try:
        if tolerance is not None:
            taa.DEPTH_TOLERANCE = tolerance
        for k in range(frames):
            frame = r.render(sc, cam, s, time=k * dt)
        image = frame.image() / 255.0
    finally:
        taa.DEPTH_TOLERANCE = saved
    t = (frames - 1) * dt
    plain = without_filters(keep=AA, aa__mode="none", shadows__enabled=False)
    box_at = lambda when: probe.render(sc, cam, plain, time=when).target("vdepth") < 3.9
    now = ndimage.binary_dilation(box_at(t), iterations=2)
    uncovered = box_at(t - 3 * dt) & ~box_at(t - dt) & ~now  # wall again for two and three frames
    far = ~ndimage.binary_dilation(box_at(t), iterations=12)
    assert uncovered.sum() > 60
    ref = supersampled(make_renderer, sc, cam, plain, size, 4, 4, time=t)
    err = lambda mask: float(np.abs(image - ref).mean(axis=-1)[mask].mean())
    return err(uncovered), err(far)


def test_no_ghost_after_a_disocclusion(make_renderer):
    """Two and three frames after the box uncovered the wall, the wall there is as close to the
    supersampled image as the wall far from the box, within 2/255 on average (measured: 2-2.5/255
    there, 1.4/255 far; one frame after, 11/255, while the current frame alone fills it in), with
    the resolve run everywhere and with it skipped where the frame is flat. With the history kept
    there (no depth rejection, no clip, resolved everywhere) the box's yellow trails behind it."""
    for skip in (0.0, None):
        uncovered, far = disocclusion_errors(make_renderer, skip=skip)
        assert uncovered <= far + 2 / 255, (skip, uncovered, far)
    ghost, _ = disocclusion_errors(make_renderer, tolerance=1e30, clip=0.0, skip=0.0)
    assert ghost > 3 * uncovered and ghost > 8 / 255, (ghost, uncovered)


def test_history_resets(make_renderer):
    """A new history after: the first frame, a settings change, a camera cut (turned 90
    degrees), a frame that is not the next one (refinement came between), reset_history(); kept
    between consecutive frames of one view, and across a render-size change (dynamic resolution)."""
    sc = tilted_box(7)
    r = make_renderer((64, 48))
    s = taa_settings()
    states = lambda: r.render(sc, BOX_CAMERA, s).stats["taa_history"]
    assert [states() for _ in range(3)] == ["reset", "kept", "kept"]
    s2 = s.copy()
    s2.render.exposure = 1.5
    assert r.render(sc, BOX_CAMERA, s2).stats["taa_history"] == "reset"
    assert r.render(sc, BOX_CAMERA, s2).stats["taa_history"] == "kept"
    turned = orbit_camera(BOX_CAMERA, 90.0)
    assert r.render(sc, turned, s2).stats["taa_history"] == "reset"
    r.render(sc, turned, s2, refine=True)  # a still frame: refinement, not TAA
    assert r.render(sc, turned.translated((0.01, 0, 0)), s2).stats["taa_history"] == "reset"
    r.reset_history()
    assert r.render(sc, turned, s2).stats["taa_history"] == "reset"
    r.resize((64, 48), (32, 24))  # render below the output size: the history is at the output size
    assert r.render(sc, turned, s2).stats["taa_history"] == "kept"


def test_nan_in_the_history_does_not_survive(make_renderer):
    """NaN and Inf written into both history targets: the history each frame writes (the next
    one's) and the picture are finite from the first frame on."""
    sc = tilted_box(7)
    r = make_renderer((64, 48))
    s = taa_settings()
    for k in range(3):
        r.render(sc, orbit_camera(BOX_CAMERA, 0.5 * k), s)
    poison = np.full((48, 64, 4), np.nan, np.float16)
    poison[::2] = np.inf
    for name in taa.HISTORY:
        r.pool.texture(name).write(poison.tobytes())
    resolve = next(p for p in r.passes if p.name == "taa")
    for k in range(2):  # each frame writes one of the two targets: the history the next frame reads
        frame = r.render(sc, orbit_camera(BOX_CAMERA, 1.5 + 0.5 * k), s)
        for name in (taa.HISTORY[resolve._parity], "taa_out"):
            assert np.isfinite(frame.target(name).astype(np.float32)).all(), (k, name)
        assert frame.image().max() > 0


@pytest.mark.parametrize("size", [(1, 1), (3, 5), (1, 64)])
def test_degenerate_sizes_with_taa(make_renderer, size):
    sc = scene("demo:atrium?lights=8")
    r = make_renderer(size)
    s = Settings()
    s.aa.mode = "taa"
    cam = sc.default_camera(16 / 9)
    for k in range(3):
        f = r.render(sc, cam.translated((0.05 * k, 0, 0)), s, time=0.1 * k)
        assert f.plan.step("taa").runs
    for name in f.plan.targets:
        if name != "depth":
            assert np.isfinite(f.target(name).astype(np.float32)).all(), (size, name)


def test_upsampling_resolves_to_the_output_size(make_renderer):
    """Rendered at half the output size per axis, the history and the picture are at the output
    size, and over a still view the resolved edges come closer to the 8 x 8 image than the half-size
    frame resampled up by the present pass (0.8x measured: each output pixel also takes the samples
    up to a render pixel away, so the picture converges to a box wider than its pixel)."""
    sc = tilted_box(7)
    ref = supersampled(make_renderer, sc, BOX_CAMERA, taa_settings(), SIZE, 8, 8)
    edges = edge_mask(make_renderer(SIZE).render(sc, BOX_CAMERA, without_filters(render__view="albedo")))
    half = (SIZE[0] // 2, SIZE[1] // 2)
    up = make_renderer(SIZE)
    up.resize(SIZE, half)
    plain = edge_rms(up.render(sc, BOX_CAMERA, none_settings()).image(), ref, edges)
    for _ in range(16):
        frame = up.render(sc, BOX_CAMERA, taa_settings())
    assert frame.target("taa_out").shape[:2] == (SIZE[1], SIZE[0]) and frame.size == half
    assert edge_rms(frame.image(), ref, edges) < 0.85 * plain


def test_bloom_and_motion_blur_after_taa(make_renderer):
    """Bloom is drawn on each frame before TAA: over a still view the glow around an emissive
    sphere, away from its silhouette, is the glow without TAA (within 2/255 on average). Motion blur before it keeps its
    streak: with the box moving 10 px a frame, TAA's picture is as far from the sharp frame as
    motion blur's alone is (within 25 %)."""
    glow = lit([(shapes.sphere(0.5, 24, 12), Material(base_color=(0, 0, 0, 1), emissive=(8.0, 6.0, 2.0)))],
               lights=[], ambient=0.0)
    cam = Camera((0, 0, 3), (0, 0, 0), fov_y=40, near=0.1, far=20)
    s_bloom = dark(without_filters(keep=("bloom",), aa__mode="none"))
    r = make_renderer((96, 64))
    first = r.render(glow, cam, s_bloom)
    plain = first.image().astype(float)
    from scipy import ndimage

    near_sphere = ndimage.binary_dilation(first.target("vdepth") > 0, iterations=3)  # where AA itself differs
    s_taa = s_bloom.copy()
    s_taa.aa.mode = "taa"
    r2 = make_renderer((96, 64))
    for _ in range(16):
        resolved = r2.render(glow, cam, s_taa).image().astype(float)
    halo = (plain.max(axis=-1) > 10) & ~near_sphere
    assert halo.sum() > 50 and np.abs(resolved - plain)[halo].mean() < 2.0

    sc = moving_box_scene(speed=6.0)
    box_cam = Camera((0, 0, 4), (0, 0, 0), fov_y=40, near=0.1, far=20)
    base = without_filters(keep=("motion_blur",), aa__mode="none", shadows__enabled=False)
    with_taa = base.copy()
    with_taa.aa.mode = "taa"
    r_mb, r_taa, r_sharp = make_renderer((128, 96)), make_renderer((128, 96)), make_renderer((128, 96))
    sharp_s = without_filters(aa__mode="none", shadows__enabled=False)
    for k in range(8):
        t = k / 30.0
        mb = r_mb.render(sc, box_cam, base, time=t).image().astype(float)
        both = r_taa.render(sc, box_cam, with_taa, time=t).image().astype(float)
    assert r_mb.render(sc, box_cam, base, time=8 / 30.0).plan.step("motion_blur").runs
    sharp = r_sharp.render(sc, box_cam, sharp_s, time=7 / 30.0).image().astype(float)
    streak_mb = np.abs(mb - sharp).mean()
    streak_taa = np.abs(both - sharp).mean()
    assert streak_mb > 0.3 and abs(streak_taa - streak_mb) <= 0.25 * streak_mb, (streak_mb, streak_taa)


def test_history_floor_reprojection_oracle():
    """viewer/bench/reprojection.py, the bench's floor of an output-size history (numpy, float64):
    Catmull-Rom reproduces a linear ramp at any sub-pixel offset and an image moved by whole
    pixels exactly; the nearest surface's velocity moves an edge with the object in front; the
    depth test holds a surface seen in both frames and the background, and rejects a point that an
    occluder hid the frame before."""
    from viewer.bench.reprojection import holds, nearest_surface_velocity, reproject, resample

    h, w = 12, 16
    y, x = np.mgrid[0:h, 0:w].astype(np.float64) + 0.5
    ramp = np.stack([x / w, y / h, 0.5 + 0 * x], axis=-1)
    inner = np.s_[3:-3, 3:-3]  # away from the repeated border
    moved = resample(ramp, x - 0.37, y + 0.81)
    assert np.allclose(moved[..., 0][inner], (x - 0.37)[inner] / w) and np.allclose(moved[..., 1][inner], (y + 0.81)[inner] / h)
    rng = np.random.default_rng(3)
    image = rng.random((h, w, 3))
    assert np.allclose(resample(image, x - 2, y + 1)[inner], image[4:-2, 1:-5])  # rows are top-down

    depth = np.full((h, w), 5.0)
    depth[:, 8:] = 1.0  # an object in front on the right
    velocity = np.zeros((h, w, 2))
    velocity[:, 8:, 0] = 1.5
    dilated = nearest_surface_velocity(velocity, depth)
    assert np.all(dilated[:, 7, 0] == 1.5) and np.all(dilated[:, 5, 0] == 0.0)  # the edge's pixel moves with it

    sx = x - dilated[..., 0]
    previous = depth.copy()
    assert holds(previous, depth, sx, y, 0.05)[:, 2:6].all()  # the wall, seen in both frames
    background = np.zeros((h, w))
    assert holds(background, background, x, y, 0.05).all()
    occluded = np.full((h, w), 1.0)  # the frame before, an occluder covered the whole wall
    assert not holds(occluded, depth, x, y, 0.05)[:, 2:6].any()
    out, valid = reproject(np.full((h, w, 3), 0.5), velocity, depth, previous)
    assert np.allclose(out, 0.5, atol=1e-9) and valid[:, 2:6].all()
