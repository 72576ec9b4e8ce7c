"""Alpha BLEND after the deferred composite: see-through, hidden behind opaque surfaces, composited
in the right order, lit by the same lights through the tile lists, and AlphaBlendModeTest."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from conftest import diff_image, save_failure, scene, shared_asset
from viewer.render.settings import without_filters
from viewer.render import blend_order
from viewer.scene import shapes
from viewer.scene.geometry import build_mesh, merge
from viewer.scene.model import Camera, Instance, Light, Material, Scene

SIZE = (160, 120)
CAMERA = Camera((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), fov_y=40.0, near=0.1, far=20.0)
WALL = Material(base_color=(0.8, 0.3, 0.2, 1.0), roughness=0.7)


def glass(color, alpha, mode="BLEND") -> Material:
    return Material(base_color=(*color, alpha), roughness=0.4, alpha_mode=mode, double_sided=True)


def quad(cx, cy, z, half):
    return shapes.quad((cx - half, cy - half, z), (2 * half, 0, 0), (0, 2 * half, 0))


def build(parts, lights=None) -> Scene:
    """parts: [(shape, material)] each its own mesh and instance, in that scene order."""
    meshes, mats, insts = [], [], []
    for i, ((p, n, uv, f), mat) in enumerate(parts):
        meshes.append(build_mesh(f"m{i}", p, f, n, uv, material=i))
        mats.append(mat)
        insts.append(Instance(i, np.eye(4)))
    default = [Light("directional", direction=(-0.3, -0.4, -1.0), intensity=2.0),
               Light("point", position=(0.3, 0.2, 1.5), color=(1.0, 0.9, 0.7), intensity=3.0, range=4.0)]
    sc = Scene("transparency", meshes, mats, insts, lights=default if lights is None else lights)
    sc.ambient_intensity = 0.3
    return sc


def hdr(make_renderer, sc, technique="volumes") -> np.ndarray:
    s = without_filters()
    s.lighting.technique = technique
    return make_renderer(SIZE).render(sc, CAMERA, s).target("hdr")[..., :3].astype(np.float64)


def inside(sc_opaque, make_renderer, z_max) -> np.ndarray:
    """Pixels whose nearest surface is nearer than z_max, one pixel in from every edge."""
    s = without_filters()
    depth = make_renderer(SIZE).render(sc_opaque, CAMERA, s).target("vdepth")
    m = (depth > 0) & (depth < z_max)
    return m & np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1)


def close(a, b, rel=0.02, abs_=2e-3) -> bool:
    return bool(np.all(np.abs(a - b) <= rel * np.abs(b) + abs_))


def test_blended_surface_shows_what_is_behind_it(make_renderer):
    wall = (quad(0, 0, -1.0, 3.0), WALL)
    alpha = 0.4
    behind = hdr(make_renderer, build([wall]))
    surface = hdr(make_renderer, build([wall, (quad(0, 0, 0.0, 0.8), glass((0.2, 0.4, 0.9), alpha, "OPAQUE"))]))
    blended = hdr(make_renderer, build([wall, (quad(0, 0, 0.0, 0.8), glass((0.2, 0.4, 0.9), alpha))]))
    m = inside(build([wall, (quad(0, 0, 0.0, 0.8), glass((0.2, 0.4, 0.9), 1.0, "OPAQUE"))]), make_renderer, 4.5)
    assert m.sum() > 1000
    expected = alpha * surface + (1 - alpha) * behind
    assert close(blended[m], expected[m]), np.abs(blended[m] - expected[m]).max()
    assert np.array_equal(blended[~m & (np.abs(surface - behind).max(axis=-1) == 0)],
                          behind[~m & (np.abs(surface - behind).max(axis=-1) == 0)])  # untouched elsewhere


def test_blended_surface_behind_an_opaque_one_is_hidden(make_renderer):
    wall = (quad(0, 0, -1.0, 3.0), WALL)
    behind = hdr(make_renderer, build([wall]))
    hidden = hdr(make_renderer, build([wall, (quad(0, 0, -2.0, 0.8), glass((0.2, 0.9, 0.2), 0.7))]))
    assert np.array_equal(hidden, behind)


def overlap_of(make_renderer, wall, *layers) -> np.ndarray:
    """Pixels where every layer (drawn opaque on its own) covers the image, edges excluded."""
    m = None
    for layer in layers:
        cover = inside(build([wall, (layer, WALL)]), make_renderer, 4.5)
        m = cover if m is None else m & cover
    return m


def composite(make_renderer, wall, layers) -> np.ndarray:
    """`over` of each layer, back to front, from renders with one layer drawn opaque: layers are
    (shape, material) with the farthest first."""
    out = hdr(make_renderer, build([wall]))
    for shape, mat in layers:
        lit = hdr(make_renderer, build([wall, (shape, dataclasses.replace(mat, alpha_mode="OPAQUE"))]))
        a = mat.base_color[3]
        out = a * lit + (1 - a) * out
    return out


FAR, NEAR = quad(-0.2, 0, 0.0, 0.7), quad(0.2, 0.1, 0.8, 0.6)


@pytest.mark.parametrize("near_first", [False, True], ids=["far-first", "near-first"])
def test_two_layers_composite_back_to_front_whatever_the_scene_order(make_renderer, near_first):
    wall = (quad(0, 0, -1.0, 3.0), WALL)
    layers = [(FAR, glass((0.1, 0.8, 0.2), 0.5)), (NEAR, glass((0.2, 0.3, 0.9), 0.6))]
    overlap = overlap_of(make_renderer, wall, FAR, NEAR)
    expected = composite(make_renderer, wall, layers)
    got = hdr(make_renderer, build([wall] + (layers[::-1] if near_first else layers)))
    assert overlap.sum() > 300
    if not close(got[overlap], expected[overlap]):
        save_failure(f"layers_{near_first}", got=_ldr(got), expected=_ldr(expected), diff=diff_image(_ldr(got), _ldr(expected)))
    assert close(got[overlap], expected[overlap]), np.abs(got[overlap] - expected[overlap]).max()


@pytest.mark.parametrize("near_first", [False, True], ids=["far-first", "near-first"])
def test_two_layers_in_one_mesh_are_sorted_per_triangle(make_renderer, near_first):
    """Both layers in one mesh with one BLEND material: only sorting the triangles gets it right."""
    wall = (quad(0, 0, -1.0, 3.0), WALL)
    mat = glass((0.6, 0.6, 0.1), 0.5)
    overlap = overlap_of(make_renderer, wall, FAR, NEAR)
    expected = composite(make_renderer, wall, [(FAR, mat), (NEAR, mat)])
    got = hdr(make_renderer, build([wall, (merge([NEAR, FAR] if near_first else [FAR, NEAR]), mat)]))
    assert close(got[overlap], expected[overlap]), np.abs(got[overlap] - expected[overlap]).max()


def test_each_instance_keeps_its_triangle_order_while_the_camera_is_still(make_renderer, monkeypatch):
    """One two-layer BLEND mesh drawn twice, side by side: each instance is sorted for its own eye,
    once, and a still camera re-sorts nothing (one shared order made them re-sort every frame)."""
    wall = (quad(0, 0, -1.0, 3.0), WALL)
    sc = build([wall, (merge([NEAR, FAR]), glass((0.6, 0.6, 0.1), 0.5))])
    sc.instances.append(Instance(1, np.array([[1, 0, 0, -1.2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])))
    sc.instances[1].matrix = np.array([[1, 0, 0, 1.2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    calls = []
    real = blend_order.triangle_order
    monkeypatch.setattr(blend_order, "triangle_order", lambda *a: calls.append(1) or real(*a))
    r = make_renderer(SIZE)
    first = r.render(sc, CAMERA, without_filters()).target("hdr")
    assert len(calls) == 2
    second = r.render(sc, CAMERA, without_filters()).target("hdr")
    assert len(calls) == 2
    assert np.array_equal(first, second)


def test_triangle_order_is_farthest_first():
    p = np.array([[0, 0, -5], [1, 0, -5], [0, 1, -5], [0, 0, -1], [1, 0, -1], [0, 1, -1]], float)
    order = blend_order.triangle_order(p, np.array([3, 4, 5, 0, 1, 2]), np.zeros(3))
    assert order.tolist() == [[0, 1, 2], [3, 4, 5]]
    assert blend_order.instance_order(np.array([[0, 0, -1.0], [0, 0, -9.0], [3, 0, 0.0]])).tolist() == [1, 2, 0]


def test_transparent_lighting_from_tile_lists_matches_all_lights(make_renderer):
    """64 point lights around a blended quad, some in front of it and some between it and the
    wall: shading from the transparent tile lists equals the forward reference's loop over all."""
    rng = np.random.default_rng(3)
    lights = [Light("point", position=tuple(rng.uniform((-2.5, -1.8, -0.9), (2.5, 1.8, 1.8))),
                    color=tuple(rng.uniform(0.3, 1.0, 3)), intensity=float(rng.uniform(0.3, 1.2)), range=1.2)
              for _ in range(64)]
    sc = build([(quad(0, 0, -1.0, 3.0), WALL), (quad(0, 0, 0.3, 1.2), glass((0.9, 0.9, 0.9), 0.5))], lights)
    deferred = hdr(make_renderer, sc, "volumes")
    tiled = hdr(make_renderer, sc, "tiled")
    forward = hdr(make_renderer, sc, "forward")
    for got in (deferred, tiled):
        assert close(got, forward, rel=0.02, abs_=3e-3), np.abs(got - forward).max()
    # The case a list of the opaque depth range would get wrong: lights in front of the quad.
    in_front = [l for l in lights if l.position[2] - l.range < 0.3 < l.position[2] and max(abs(l.position[0]), abs(l.position[1])) < 1.2]
    assert len(in_front) >= 3


def _ldr(h):
    return (np.clip(h / (1 + h), 0, 1) * 255).astype(np.uint8)


# ---- AlphaBlendModeTest -----------------------------------------------------------------------

ABM = "AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb"
# Close on the "Opaque" and "Blend" panels. The Blend label's red cross sits behind the panel's
# fully transparent part: drawn right, it cannot be seen, and the green tick next to it can.
ABM_CAMERA = Camera(position=(-1.5, 1.3, 4.0), target=(-1.8, 1.1, 0.0), fov_y=40.0, near=0.05, far=30.0)


def red_pixels(image) -> int:
    a = image.astype(int)
    return int(((a[..., 0] > a[..., 1] + 60) & (a[..., 0] > a[..., 2] + 60)).sum())


def test_alpha_blend_mode_test_hides_the_red_cross(make_renderer):
    sc = scene(str(shared_asset(ABM)))
    s = without_filters()
    size = (400, 225)
    good = make_renderer(size).render(sc, ABM_CAMERA, s).image()
    opaque = copy.copy(sc)
    opaque.materials = [dataclasses.replace(m, alpha_mode="OPAQUE") if m.alpha_mode == "BLEND" else m for m in sc.materials]
    wrong = make_renderer(size).render(opaque, ABM_CAMERA, s).image()
    assert red_pixels(wrong) > 30  # the check can fail: BLEND drawn opaque shows the cross
    if red_pixels(good) > 0:
        save_failure("alpha_blend_mode", good=good, wrong=wrong)
    assert red_pixels(good) == 0


def test_alpha_blend_mode_test_matches_the_forward_reference(make_renderer):
    sc = scene(str(shared_asset(ABM)))
    images = {}
    for technique in ("volumes", "forward"):
        s = without_filters()
        s.lighting.technique = technique
        images[technique] = make_renderer((320, 180)).render(sc, None, s).image()
    d = np.abs(images["volumes"].astype(int) - images["forward"].astype(int)).max(axis=-1)
    if d.max() > 2:
        save_failure("alpha_blend_vs_forward", deferred=images["volumes"], forward=images["forward"],
                     diff=diff_image(images["volumes"], images["forward"]))
    assert d.max() <= 2 and (d > 1).mean() < 0.001
