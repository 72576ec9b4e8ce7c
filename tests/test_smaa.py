"""SMAA 1x (aa.mode = smaa, issue 16 part 3): the area table against exact integrals, the three
GPU stages on synthetic slanted edges against their exact coverage, and a rendered scene against
the 4x supersampled reference, beside FXAA."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from conftest import save_failure, scene
from viewer.render.camera import FrameCamera
from viewer.render.graph.frame_context import FrameContext
from viewer.render.graph.fullscreen import ScreenResources
from viewer.render.passes.antialias import AntialiasPass
from viewer.render.settings import Settings, without_filters
from viewer.render.gpu.shaders import ShaderLibrary
from viewer.render.gpu.smaa_area import CODES, MAX_DISTANCE, SIDE_HEIGHT, area_table, pixel_areas
from viewer.render.graph.targets import TargetDesc, TargetPool
from viewer.scene.model import Camera


# ---- the area table -----------------------------------------------------------------------------

def exact_z_areas(d_a: int, d_b: int) -> tuple[float, float]:
    """The straight line from half a pixel on p's side at end a to half a pixel on the other side at
    end b, integrated with scipy (not the module's sampling)."""
    length = d_a + d_b + 1.0
    h = lambda x: -0.5 + x / length
    take = integrate.quad(lambda x: max(-h(x), 0.0), d_a, d_a + 1, points=[length / 2])[0]
    give = integrate.quad(lambda x: max(h(x), 0.0), d_a, d_a + 1, points=[length / 2])[0]
    return take, give


@pytest.mark.parametrize("d_a,d_b", [(0, 0), (0, 3), (2, 2), (5, 1), (7, 9), (MAX_DISTANCE, 0)])
def test_z_areas_are_the_exact_areas_under_the_line(d_a, d_b):
    assert np.allclose(pixel_areas(d_a, d_b, 1, 2), exact_z_areas(d_a, d_b), atol=1e-6)


def test_area_table_is_bounded_symmetric_and_conserves_the_z_triangles():
    table = area_table(MAX_DISTANCE).astype(np.float64)
    n = MAX_DISTANCE + 1
    assert table.shape == (CODES * n, CODES * n, 2) and table.min() >= 0.0 and table.max() <= 0.5 + 1e-6
    for code_a in range(CODES):
        for code_b in range(CODES):
            for d_a, d_b in ((0, 4), (3, 8), (11, 2)):
                a = table[code_b * n + d_b, code_a * n + d_a]
                b = table[code_a * n + d_a, code_b * n + d_b]  # the same pixel seen from the other end
                assert np.allclose(a, b, atol=1e-6), (code_a, code_b, d_a, d_b)
                if SIDE_HEIGHT[code_a] == SIDE_HEIGHT[code_b] == 0.0:
                    assert np.all(a == 0.0)  # a straight edge or both crossings: nothing to blend
    for length in (1, 4, 9, 20):  # a Z edge's two triangles: 2 x (1/2 x L/2 x 1/2) = L / 4 in all
        total = sum(sum(pixel_areas(d, length - 1 - d, 1, 2)) for d in range(length))
        assert total == pytest.approx(length / 4.0, rel=1e-6)


# ---- the three stages on synthetic edges ----------------------------------------------------------

def smaa_of(gl, image: np.ndarray) -> np.ndarray:
    """Run the pass's three stages on an sRGB uint8 image (H, W, 3), row 0 at the top."""
    h, w = image.shape[:2]
    pool = TargetPool(gl)
    pool.resize((w, h))
    aa, shaders, screen = AntialiasPass(), ShaderLibrary(gl), ScreenResources(gl)
    try:
        pool.realize({"ldr": TargetDesc(4, "f1"), **aa.targets(Settings(), None)})
        rgba = np.concatenate([image, np.full((h, w, 1), 255, np.uint8)], axis=-1)[::-1]
        pool.texture("ldr").write(np.ascontiguousarray(rgba).tobytes())
        settings = Settings()
        settings.aa.mode = "smaa"
        frame = FrameContext(gl, shaders, pool, None, FrameCamera.build(Camera(), (w, h)), settings,
                             np.zeros((0, 16), np.float32), None, 0.0, (w, h), screen, None)
        gl.viewport = (0, 0, w, h)
        aa.smaa(frame, "ldr")
        return np.frombuffer(pool.texture("ldr_aa").read(), np.uint8).reshape(h, w, 4)[::-1, :, :3].copy()
    finally:
        aa.release()
        pool.release_all()
        screen.release()
        shaders.release()


def coverage(w: int, h: int, boundary, ss: int = 1) -> np.ndarray:
    """Share of each pixel below the line row = boundary(x) (rows grow downwards), ss x ss samples."""
    ys, xs = np.mgrid[0:h * ss, 0:w * ss] + 0.5
    return ((ys / ss) > boundary(xs / ss)).reshape(h, ss, w, ss).mean(axis=(1, 3))


def srgb(c):
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.maximum(c, 0.0) ** (1 / 2.4) - 0.055)


@pytest.mark.parametrize("slope", [1 / 5, -1 / 5, 1 / 12, -1 / 12, 1 / 2])
@pytest.mark.parametrize("transpose", [False, True])
def test_slanted_edges_get_their_coverage(gl, slope, transpose):
    """A hard black/white edge of the given slope (and its transpose: near-vertical), against the
    16 x 16 supersampled coverage: SMAA removes most of the error away from the image's border,
    where an edge's end is cut off."""
    size = 96
    line = lambda x: 48.3 + slope * (x - 48.0)
    hard, exact = coverage(size, size, line), coverage(size, size, line, ss=16)
    if transpose:
        hard, exact = hard.T.copy(), exact.T.copy()
    out = smaa_of(gl, (np.repeat(hard[..., None], 3, axis=-1) * 255).astype(np.uint8))[..., 0] / 255.0
    band = np.abs(exact - hard) > 1e-6
    band[:, :6] = band[:, -6:] = band[:6] = band[-6:] = False
    ref = srgb(exact)
    ratio = np.sqrt(np.mean((out - ref)[band] ** 2)) / np.sqrt(np.mean((hard - ref)[band] ** 2))
    if ratio > (0.3 if abs(slope) < 0.3 else 0.6):
        save_failure(f"smaa_slope{slope:+.3f}{'_t' if transpose else ''}", smaa=(out * 255).astype(np.uint8),
                     reference=(ref * 255).astype(np.uint8))
    assert ratio <= (0.3 if abs(slope) < 0.3 else 0.6), ratio


def test_an_edge_that_ends_at_another_object_is_no_staircase(gl):
    """A straight, pixel-aligned column edge whose end touches a disc (as the atrium's light
    spheres touch its columns): the crossing there is a pixel long, but no edge goes on one column
    over, so it is not a step of a slanted boundary. The straight run next to it takes at most half
    a step's blend (0.25, what a possible corner gets); read as a step it took up to 0.5."""
    h, w, column = 64, 48, 24
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    disc = ((xs - 17.0) ** 2 + (ys - 44.0) ** 2 < 7.2 ** 2) & (xs < column)
    image = np.where(xs >= column, 1.0, np.where(disc, 0.5, 0.0))
    out = smaa_of(gl, (np.repeat(image[..., None], 3, axis=-1) * 255).astype(np.uint8))[..., 0] / 255.0
    top = int(np.argmax(disc[:, column - 1]))  # the first row where the disc meets the column
    taken = np.where(out <= 0.04045, out / 12.92, ((out + 0.055) / 1.055) ** 2.4)[4:top, column - 1]  # linear light
    assert taken.max() > 0.05  # the run is blended (it is an L shape) ...
    if taken.max() > 0.26:
        save_failure("smaa_edge_ends_at_disc", smaa=(out * 255).astype(np.uint8), image=(image * 255).astype(np.uint8))
    assert taken.max() <= 0.26, taken.max()  # ... by half a step at most
    assert np.all(out[:, column:] == 1.0)  # the bright side is not touched


def test_flat_images_and_one_pixel_pass_through_unchanged(gl):
    rng = np.random.default_rng(5)
    flat = np.full((17, 23, 3), 90, np.uint8)
    assert np.array_equal(smaa_of(gl, flat), flat)
    one = rng.integers(0, 256, (1, 1, 3)).astype(np.uint8)
    assert np.array_equal(smaa_of(gl, one), one)
    noise = rng.integers(0, 256, (3, 2, 3)).astype(np.uint8)
    out = smaa_of(gl, noise)
    assert out.shape == noise.shape and np.abs(out.astype(int) - noise).max() <= 255


# ---- a rendered scene -------------------------------------------------------------------------

def test_smaa_on_a_scene_beats_no_aa_and_fxaa_where_it_counts(make_renderer):
    """demo:atrium at 320x180 against its 2 x 2 supersampled image (box filter in linear light):
    SMAA's edge RMSE is below no AA's and its edge MAE below FXAA's (FXAA blurs straight edges,
    which lowers RMSE but not MAE); away from luma edges the image is untouched."""
    from viewer.bench.filters import edge_mask, errors
    from viewer.bench.references import supersampled

    sc = scene("demo:atrium")
    size = (320, 180)
    cam = sc.default_camera(size[0] / size[1])
    ref = supersampled(make_renderer, sc, cam, without_filters(keep=("aa",)), size, 2, 2)
    edges = edge_mask(make_renderer(size).render(sc, cam, without_filters(render__view="albedo")))
    r = make_renderer(size)
    result = {}
    images = {}
    for mode in ("none", "fxaa", "smaa"):
        frame = r.render(sc, cam, without_filters(keep=("aa",), aa__mode=mode))
        images[mode] = frame.image()
        result[mode] = errors(images[mode] / 255.0, ref, edges)
    assert result["smaa"]["rmse_edges"] < 0.9 * result["none"]["rmse_edges"], result
    assert result["smaa"]["mae_edges"] < result["fxaa"]["mae_edges"], result
    changed = np.any(images["smaa"] != images["none"], axis=-1)
    assert 0.01 < changed.mean() < 0.2, changed.mean()  # it works on edges, and only there
    plan = r.plan(sc, without_filters(keep=("aa",), aa__mode="smaa"))
    step = plan.step("antialias")
    assert step.runs and "SMAA" in step.detail and not plan.step("edge_mask").runs
