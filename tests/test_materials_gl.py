"""Materials on the GPU: normal maps with the right tangent frame, alpha MASK, double-sided
faces, and sRGB textures decoded before filtering."""

from __future__ import annotations

import numpy as np

from viewer.render.gpu.export import gbuffer_arrays
from viewer.render.settings import Settings
from viewer.scene.geometry import build_mesh
from viewer.scene.model import Camera, Instance, Material, Scene, Texture

SIZE = (64, 64)


def quad_scene(material: Material, uv_flip_u: bool = False) -> Scene:
    p = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    if uv_flip_u:
        uv[:, 0] = 1 - uv[:, 0]
    mesh = build_mesh("quad", p, [[0, 1, 2], [0, 2, 3]], None, uv)
    return Scene("quad", [mesh], [material], [Instance(0, np.eye(4))])


def solid(rgba) -> Texture:
    return Texture("solid", np.tile(np.array(rgba, np.uint8), (4, 4, 1)))


FRONT = Camera((0, 0, 3), (0, 0, 0), fov_y=40, near=0.1, far=10)
BACK = Camera((0, 0, -3), (0, 0, 0), fov_y=40, near=0.1, far=10)


def gbuffer(make_renderer, sc, camera, **settings):
    s = Settings()
    s.render.view = "albedo"
    for k, v in settings.items():
        setattr(s.materials, k, v)
    return gbuffer_arrays(make_renderer(SIZE).render(sc, camera, s))


def test_normal_map_uses_the_tangent_frame(make_renderer):
    tn = np.array([0.5, 0.3, 0.0])
    tn[2] = np.sqrt(1 - tn[0] ** 2 - tn[1] ** 2)
    tex = solid([*np.round((tn * 0.5 + 0.5) * 255), 255])
    decoded = tex.pixels[0, 0, :3] / 255.0 * 2 - 1
    expected = decoded / np.linalg.norm(decoded)
    g = gbuffer(make_renderer, quad_scene(Material(normal_texture=tex)), FRONT)
    n = g["normal"][32, 32]
    assert np.degrees(np.arccos(np.clip(n @ expected, -1, 1))) < 0.1
    # Mirrored u flips the tangent: the x component of the perturbation flips in world space.
    g2 = gbuffer(make_renderer, quad_scene(Material(normal_texture=tex), uv_flip_u=True), FRONT)
    n2 = g2["normal"][32, 32]
    assert np.degrees(np.arccos(np.clip(n2 @ (expected * [-1, 1, 1]), -1, 1))) < 0.1
    # With normal maps off, the geometric normal.
    g3 = gbuffer(make_renderer, quad_scene(Material(normal_texture=tex)), FRONT, normal_maps=False)
    assert np.allclose(g3["normal"][32, 32], [0, 0, 1], atol=1e-4)


def test_alpha_mask_discards_below_cutoff(make_renderer):
    px = np.full((4, 4, 4), 255, np.uint8)
    px[:, :2, 3] = 40  # left half nearly transparent
    mat = Material(base_color_texture=Texture("a", px), alpha_mode="MASK", alpha_cutoff=0.5)
    g = gbuffer(make_renderer, quad_scene(mat), FRONT)
    covered = np.isfinite(g["depth"])
    row = covered[32]
    assert row[16:28].sum() == 0 and row[36:48].all()
    opaque = gbuffer(make_renderer, quad_scene(Material(base_color_texture=Texture("a", px))), FRONT)
    assert np.isfinite(opaque["depth"][32, 16:48]).all()


def test_double_sided_back_faces_face_the_viewer(make_renderer):
    single = gbuffer(make_renderer, quad_scene(Material()), BACK)
    assert not np.isfinite(single["depth"]).any(), "single-sided back faces are culled"
    double = gbuffer(make_renderer, quad_scene(Material(double_sided=True)), BACK)
    assert np.allclose(double["normal"][32, 32], [0, 0, -1], atol=1e-4)


def test_srgb_texture_decodes_to_linear(make_renderer):
    g = gbuffer(make_renderer, quad_scene(Material(base_color_texture=solid([128, 128, 128, 255]))), FRONT)
    expected = ((128 / 255 + 0.055) / 1.055) ** 2.4  # 0.2158
    assert abs(float(g["albedo"][32, 32, 0]) - expected) < 0.004
