"""Screen-space AO against the ray-traced reference (viewer.reference.ao), and its hard cases.

Bounds: a flat floor under open sky is 1 within 1e-3 at any view angle; at 16 samples with blur
GTAO's MAE is <= 0.06 and <= 40 % of the MAE of AO = 1 on four scenes (320x180, 256-ray
reference); error falls as samples rise; blur cuts pixel-to-pixel noise and moves the mean by
< 0.005; no AO target holds NaN or Inf for tiny or huge R or a near plane of 1e-4."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import scene, shared_asset
from viewer.bench.ao import ao_errors, ssao_frame
from viewer.bench.views import ao_camera
from viewer.reference.ao import reference_ao
from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.settings import Settings
from viewer.scene.geometry import build_mesh
from viewer.scene.model import Camera, Instance, Material, Scene

SIZE = (320, 180)
METHODS = ("gtao", "hemisphere")


def ao_settings(method="gtao", samples=16, blur=True, resolution="full", **ssao):
    """The estimators are judged at full resolution; the half-resolution path has tests of its own."""
    s = Settings()
    s.ssao.method, s.ssao.samples, s.ssao.blur, s.ssao.resolution = method, samples, blur, resolution
    for k, v in ssao.items():
        setattr(s.ssao, k, v)
    return s


def floor_scene(size=400.0) -> Scene:
    h = size / 2
    p = np.array([[-h, 0, h], [h, 0, h], [h, 0, -h], [-h, 0, -h]], float)
    mesh = build_mesh("floor", p, [[0, 1, 2], [0, 2, 3]], None, None)
    return Scene("floor", [mesh], [Material()], [Instance(0, np.eye(4))])


def box_in_front_of_wall() -> Scene:
    from viewer.scene import shapes
    from viewer.scene.geometry import merge

    wall = shapes.quad((-20, -10, -30), (40, 0, 0), (0, 20, 0))
    box = shapes.box((1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    p, n, uv, f = merge([wall, box])
    mesh = build_mesh("scene", p, f, n, uv)
    return Scene("halo", [mesh], [Material()], [Instance(0, np.eye(4))])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("eye,target", [((0, 5, 6), (0, 0, 0)), ((0, 0.15, 0), (0, 0, -30)), ((0, 0.02, 0), (3, 0, -60))],
                         ids=["45deg", "grazing", "very_grazing"])
def test_flat_floor_is_unoccluded(make_renderer, method, eye, target):
    sc = floor_scene()
    cam = Camera(eye, target, fov_y=60, near=0.01, far=500)
    r = make_renderer(SIZE)
    for blur in (False, True):
        ms, ao, covered = ssao_frame(r, sc, cam, ao_settings(method, 16, blur, radius=0.5), frames=1)
        assert covered.sum() > 0.3 * SIZE[0] * SIZE[1]
        assert float(ao[covered].min()) >= 1.0 - 1e-3, (method, blur, float(ao[covered].min()))


def _reference(sc, cam, size=SIZE, samples=256):
    return reference_ao(sc, cam, size, ssao_radius(sc, Settings()), samples, progress=False).ao


def _specs():
    return ["demo:atrium", "demo:cornell", "CornellBox/CornellBox-Original.obj", "DamagedHelmet/glTF-Binary/DamagedHelmet.glb"]


def _load(spec):
    return scene(spec) if spec.startswith("demo:") else scene(str(shared_asset(spec)))


@pytest.fixture(scope="module")
def references():
    """Reference AO per scene at SIZE, computed once per session (cached on disk between runs)."""
    return {}


def ref_for(references, spec):
    if spec not in references:
        sc = _load(spec)
        cam = ao_camera(sc, SIZE[0] / SIZE[1])
        references[spec] = (sc, cam, _reference(sc, cam))
    return references[spec]


@pytest.mark.parametrize("spec", _specs(), ids=lambda s: s.split("/")[-1])
def test_gtao_matches_the_reference(make_renderer, references, spec):
    sc, cam, ref = ref_for(references, spec)
    r = make_renderer(SIZE)
    _, ao, covered = ssao_frame(r, sc, cam, ao_settings("gtao", 16, True), frames=1)
    e = ao_errors(ao, ref, covered)
    print(spec, {k: round(v, 4) for k, v in e.items()})
    assert e["pixels"] > 0.25 * SIZE[0] * SIZE[1]
    assert e["trivial_mae"] > 0.02, "the camera must see real occlusion"
    assert e["mae"] <= 0.06 and e["ratio"] <= 0.40, e


@pytest.mark.parametrize("spec", ["demo:atrium", "demo:cornell"])
def test_half_resolution_with_the_upsample_stays_near_full_resolution(make_renderer, references, spec):
    """Software GL's default: a quarter of the pixels, upsampled by depth. At this small size
    (320x180) it loses most; the bench reports 1280x720 (docs/ambient-occlusion.md)."""
    sc, cam, ref = ref_for(references, spec)
    r = make_renderer(SIZE)
    err = {}
    for res in ("full", "half"):
        _, ao, covered = ssao_frame(r, sc, cam, ao_settings("gtao", 16, True, res), frames=1)
        assert ao.shape == ref.shape
        err[res] = ao_errors(ao, ref, covered)
    # 1.7: with ssao.power 1.25 the full-resolution error fell (cornell 0.0079 -> 0.0075), the half one did not.
    assert err["half"]["mae"] <= 1.7 * err["full"]["mae"] and err["half"]["ratio"] <= 0.5, err
    assert abs(err["half"]["bias"] - err["full"]["bias"]) < 0.005, err


def test_the_upsample_is_the_identity_at_full_resolution(make_renderer):
    """On a GPU, ssao.resolution = auto means full resolution: the upsample is not needed, and
    forced on (plan.prune = false) it changes nothing."""
    sc = scene("demo:cornell")
    s = ao_settings("gtao", 16, True, "auto")
    gpu_like = make_renderer((96, 54))
    gpu_like.software = False  # plan as on a GPU
    assert not gpu_like.render(sc, None, s).plan.step("ao_upsample").runs
    s.plan.prune = False
    frame = gpu_like.render(sc, None, s)
    assert frame.plan.step("ao_upsample").runs and frame.plan.produced("ao") == "ao_upsampled"
    assert np.array_equal(frame.target("ao_upsampled"), frame.target("ao_blurred"))


def test_gtao_beats_hemisphere_at_equal_samples(make_renderer, references):
    for spec in ("demo:atrium", "demo:cornell"):
        sc, cam, ref = ref_for(references, spec)
        r = make_renderer(SIZE)
        errs = {}
        for m in METHODS:
            _, ao, covered = ssao_frame(r, sc, cam, ao_settings(m, 16, True), frames=1)
            errs[m] = ao_errors(ao, ref, covered)["mae"]
        assert errs["gtao"] < errs["hemisphere"], (spec, errs)


@pytest.mark.parametrize("method,blur", [("gtao", True), ("hemisphere", False)])
def test_error_falls_as_samples_rise(make_renderer, references, method, blur):
    sc, cam, ref = ref_for(references, "demo:cornell")
    r = make_renderer(SIZE)
    maes = []
    for n in (4, 16, 64):
        _, ao, covered = ssao_frame(r, sc, cam, ao_settings(method, n, blur), frames=1)
        maes.append(ao_errors(ao, ref, covered)["mae"])
    assert maes[0] > maes[1] > maes[2], maes


@pytest.mark.parametrize("method", METHODS)
def test_blur_lowers_noise_without_moving_the_mean(make_renderer, references, method):
    sc, cam, _ = ref_for(references, "demo:atrium")
    r = make_renderer(SIZE)
    _, raw, covered = ssao_frame(r, sc, cam, ao_settings(method, 8, False), frames=1)
    _, blurred, _ = ssao_frame(r, sc, cam, ao_settings(method, 8, True), frames=1)

    def noise(a):
        both = covered[:, 1:] & covered[:, :-1]
        return float(np.mean(np.abs(a[:, 1:] - a[:, :-1])[both]))

    assert noise(blurred) < 0.5 * noise(raw), (noise(raw), noise(blurred))
    assert abs(float(blurred[covered].mean()) - float(raw[covered].mean())) < 0.005


def test_corner_matches_the_reference(make_renderer, references):
    """Where the floor meets the back and left walls of demo:cornell (the box's corner at
    (-1, 0, -1)), the screen-space AO and the reference agree on average."""
    sc, cam, ref = ref_for(references, "demo:cornell")
    r = make_renderer(SIZE)
    s = ao_settings("gtao", 16, True)
    frame = r.render(sc, cam, s)
    from viewer.render.gpu.export import gbuffer_arrays

    pos = gbuffer_arrays(frame)["position"]
    near = np.linalg.norm(pos - np.array([-1.0, 0.0, -1.0]), axis=-1) < 0.3
    near &= np.isfinite(ref)
    ao = frame.target(frame.plan.produced("ao")).astype(np.float64)
    assert near.sum() > 50
    assert float(ref[near].mean()) < 0.9, "the corner must be occluded in the reference"
    assert abs(float(ao[near].mean()) - float(ref[near].mean())) < 0.05


@pytest.mark.parametrize("method,resolution", [("gtao", "full"), ("hemisphere", "full"), ("gtao", "half")])
def test_no_halo_behind_a_silhouette(make_renderer, method, resolution):
    """A box 30 m in front of a wall, R = 0.3 m: the wall next to the box's outline gets no AO.
    At half resolution that is the depth-aware upsample's job: a plain bilinear one would bleed
    the box's occlusion onto the wall."""
    sc = box_in_front_of_wall()
    cam = Camera((0, 0, 4), (0, 0, -30), fov_y=50, near=0.1, far=100)
    r = make_renderer(SIZE)
    s = ao_settings(method, 16, True, resolution, radius=0.3)
    frame = r.render(sc, cam, s)
    depth = frame.target("vdepth")
    ao = frame.target(frame.plan.produced("ao"))  # what lighting multiplies by
    assert ao.shape == depth.shape
    wall = depth > 20.0
    from scipy import ndimage

    rim = wall & ndimage.binary_dilation(depth < 20.0, iterations=6)
    assert rim.sum() > 100
    assert float(ao[rim].min()) >= 0.98, float(ao[rim].min())


@pytest.mark.parametrize("case", ["tiny_radius", "huge_radius", "near_1e-4", "half_resolution", "edges_and_sky"])
@pytest.mark.parametrize("method", METHODS)
def test_ao_targets_stay_finite(make_renderer, method, case):
    sc = scene("demo:cornell")
    cam = copy.copy(sc.camera)
    s = ao_settings(method, 16, True)
    if case == "tiny_radius":
        s.ssao.radius = 1e-6
    elif case == "huge_radius":
        s.ssao.radius = 1e6
    elif case == "near_1e-4":
        cam.near = 1e-4
    elif case == "half_resolution":
        s.ssao.resolution = "half"
    else:
        cam = Camera((0.8, 1.9, 0.9), (-3, 3.0, -4), fov_y=100, near=0.01, far=10)  # sky through the open front
    r = make_renderer((97, 61))  # odd sizes: half resolution rounds
    for view in ("ao", "ao_blurred", "final"):
        s.render.view = view
        frame = r.render(sc, cam, s)
        for name in ("ao", "ao_blurred", "hdr") if view == "final" else (view,):
            a = frame.target(name).astype(np.float32)
            assert np.isfinite(a).all(), (case, name)
            if name != "hdr":
                assert a.min() >= 0.0 and a.max() <= 1.0


def test_default_radius_follows_scene_size():
    base = scene("demo:cornell")
    big = copy.copy(base)
    big.instances = [Instance(i.mesh, np.diag([1e3, 1e3, 1e3, 1.0]) @ i.matrix) for i in base.instances]
    assert ssao_radius(big, Settings()) == pytest.approx(1e3 * ssao_radius(base, Settings()), rel=1e-9)
    s = Settings()
    s.ssao.radius = 0.25
    assert ssao_radius(big, s) == 0.25


def test_reference_is_deterministic_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("VIEWER_CACHE", str(tmp_path))
    sc = scene("demo:cornell")
    cam = ao_camera(sc, 1.0)
    a = reference_ao(sc, cam, (40, 40), 0.2, 16, progress=False)
    b = reference_ao(sc, cam, (40, 40), 0.2, 16, progress=False)
    c = reference_ao(sc, cam, (40, 40), 0.2, 16, use_cache=False, progress=False)
    assert not a.cached and b.cached
    assert np.array_equal(a.ao, b.ao, equal_nan=True) and np.array_equal(a.ao, c.ao, equal_nan=True)
    assert len(list(tmp_path.rglob("*.npy"))) == 1


def test_reference_of_a_wall_corner_is_analytic():
    """A point on a floor at distance x from a wall: the reference equals a fine quadrature of
    the defining integral, (1/pi) int W(d/R) cos(theta) dw over the directions that hit the wall."""
    from viewer.reference.ao import falloff

    x, R = 0.1, 0.5
    # Quadrature of (1/pi) int W(d/R) cos(theta) over directions towards the wall (w . wall_n < 0).
    th = np.linspace(0, np.pi / 2, 801)
    ph = np.linspace(0, 2 * np.pi, 1601)
    T, P = np.meshgrid(th, ph, indexing="ij")
    dirs = np.stack([np.sin(T) * np.cos(P), np.cos(T), np.sin(T) * np.sin(P)], -1)  # y up, wall at z = -x
    toward = dirs[..., 2] < 0
    d = np.where(toward, x / np.maximum(-dirs[..., 2], 1e-12), np.inf)
    integrand = falloff(d / R) * np.cos(T) * np.sin(T)
    expected = 1 - np.trapezoid(np.trapezoid(integrand, ph, axis=1), th) / np.pi
    from viewer.scene import shapes
    from viewer.scene.geometry import merge

    floor = shapes.quad((-5, 0, 5), (10, 0, 0), (0, 0, -10))
    wall = shapes.quad((-5, 0, -x), (10, 0, 0), (0, 5, 0))
    p, n, uv, f = merge([floor, wall])
    sc = Scene("corner", [build_mesh("c", p, f, n, uv)], [Material()], [Instance(0, np.eye(4))])
    cam = Camera((0, 2.0, 0), (0, 0, 0), up=(0, 0, -1), fov_y=1.0, near=0.1, far=10)  # straight down at the origin
    ao = reference_ao(sc, cam, (3, 3), R, 4096, use_cache=False, progress=False).ao
    assert abs(float(ao[1, 1]) - expected) < 0.01, (float(ao[1, 1]), expected)
