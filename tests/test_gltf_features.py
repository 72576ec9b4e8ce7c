"""What the glTF loader reads besides plain triangles, each against a reference made another
way: vertex colours, sparse accessors (against the same data written dense), strips, fans and
non-indexed primitives (against a triangle list), TEXCOORD_1 with KHR_texture_transform and
the sampler wrap modes (against numpy sampling the same texture), cameras from the file,
extensions, framing over the clip, and what `viewer info` says."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import save_failure, shared_asset
from viewer.render.settings import Settings
from viewer.scene import gltf_builder, load_scene
from viewer.scene.gltf_builder import GltfBuilder
from viewer.scene.model import CLAMP_TO_EDGE, MIRRORED_REPEAT, NEAREST, REPEAT, Camera

QUAD = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
QUAD_FACES = np.array([[0, 1, 2], [0, 2, 3]])
SIZE = (64, 64)
# Looking at the quad head on: pixel centre (i + 0.5, j + 0.5) sees x, y = (i + 0.5) / 32 - 1, ...
ORTHO = {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}


def write(tmp_path, tree, name="scene.gltf"):
    path = tmp_path / name
    path.write_text(json.dumps(tree))
    return path


def quad_file(tmp_path, prim_extra=None, material=None, with_camera=True):
    b = GltfBuilder()
    extra = dict(prim_extra(b)) if prim_extra else {}
    attributes = extra.pop("attributes", {})
    if "POSITION" not in attributes:
        attributes = {"POSITION": b.accessor(QUAD), "NORMAL": b.accessor(np.tile([0.0, 0.0, 1.0], (4, 1))), **attributes}
    prim = {"attributes": attributes, "indices": b.indices(QUAD_FACES), **extra}
    if prim["indices"] is None:
        del prim["indices"]
    prim["material"] = b.material(**(material(b) if material else {"pbrMetallicRoughness": {"metallicFactor": 0.0}}))
    b.node(root=True, mesh=b.mesh([prim]))
    if with_camera:
        b.node(root=True, camera=b.camera(**ORTHO), translation=[0.0, 0.0, 5.0])
    return write(tmp_path, b.tree())


def albedo(make_renderer, path, size=SIZE):
    """The G-buffer's base colour as stored (sRGB, 8 bit), row 0 = top, with the file's camera."""
    s = Settings()
    s.render.view = "albedo"
    sc = load_scene(str(path))
    camera = sc.file_camera(0, 0.0, size[0] / size[1]) if sc.cameras else None
    frame = make_renderer(size).render(sc, camera, s)
    return frame.target("albedo")[..., :3].astype(int), frame


def pixel_xy(size=SIZE):
    """World x, y seen by each pixel centre of the head-on orthographic view (row 0 = top)."""
    w, h = size
    x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
    y = 1.0 - (np.arange(h) + 0.5) / h * 2.0
    return np.meshgrid(x, y)


# ---- vertex colours ----------------------------------------------------------------------------

@pytest.mark.parametrize("encoding", ["float_rgb", "unorm8_rgba", "unorm16_rgba"])
def test_vertex_colours_multiply_the_base_colour(make_renderer, tmp_path, encoding):
    colours = np.array([[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]])

    def extra(b):
        if encoding == "float_rgb":
            colour = b.accessor(colours[:, :3])
        elif encoding == "unorm8_rgba":
            colour = b.accessor(np.round(colours * 255), 5121, normalized=True)
        else:
            colour = b.accessor(np.round(colours * 65535), 5123, normalized=True)
        return {"attributes": {"COLOR_0": colour}}

    path = quad_file(tmp_path, extra, lambda b: {"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1.0, 1.0, 1.0],
                                                                          "metallicFactor": 0.0}})
    got, _ = albedo(make_renderer, path)
    x, y = pixel_xy()
    # Barycentric interpolation of the corner colours over the two triangles, in linear light.
    u, v = (x + 1) / 2, (y + 1) / 2
    lower = u >= v  # triangle (0, 1, 2)
    c = np.where(lower[..., None], (1 - u)[..., None] * colours[0] + (u - v)[..., None] * colours[1] + v[..., None] * colours[2],
                 (1 - v)[..., None] * colours[0] + (v - u)[..., None] * colours[3] + u[..., None] * colours[2])
    want_linear = c[..., :3] * np.array([0.5, 1.0, 1.0])
    want = np.where(want_linear <= 0.0031308, want_linear * 12.92, 1.055 * np.power(want_linear, 1 / 2.4) - 0.055) * 255
    inner = np.abs(u - v) > 0.05  # away from the diagonal, where the two triangles meet
    assert got[..., 0].std() > 20, "the colours must vary over the quad"
    err = np.abs(got - want)[inner]
    assert err.max() <= 2.0, err.max()


# ---- accessors and primitive modes ---------------------------------------------------------------

def grid(n=6):
    xs = np.linspace(-1.0, 1.0, n)
    pos = np.array([[x, y, 0.0] for y in xs for x in xs])
    faces = [(r * n + c, r * n + c + 1, (r + 1) * n + c + 1) for r in range(n - 1) for c in range(n - 1)]
    faces += [(r * n + c, (r + 1) * n + c + 1, (r + 1) * n + c) for r in range(n - 1) for c in range(n - 1)]
    return pos, np.array(faces)


def grid_file(tmp_path, name, positions_accessor):
    b = GltfBuilder()
    pos, faces = grid()
    acc = positions_accessor(b, pos)
    mat = b.material(pbrMetallicRoughness={"metallicFactor": 0.0}, doubleSided=True)
    b.node(root=True, mesh=b.mesh([{"attributes": {"POSITION": acc}, "indices": b.indices(faces), "material": mat}]))
    b.node(root=True, camera=b.camera(type="perspective", perspective={"yfov": 0.9, "znear": 0.1, "zfar": 20.0}),
           translation=[0.4, -0.6, 3.2], rotation=[0.17, 0.06, 0.0, 0.98])
    return write(tmp_path, b.tree(), name)


def test_a_sparse_accessor_equals_the_same_data_written_dense(make_renderer, tmp_path):
    pos, _ = grid()
    rows = np.array([7, 8, 14, 21, 22, 28])
    moved = pos[rows] + np.array([0.0, 0.0, 0.6])
    dense = pos.copy()
    dense[rows] = moved
    sparse_path = grid_file(tmp_path, "sparse.gltf", lambda b, p: b.accessor(p, sparse=(rows, moved)))
    dense_path = grid_file(tmp_path, "dense.gltf", lambda b, p: b.accessor(dense))
    flat_path = grid_file(tmp_path, "flat.gltf", lambda b, p: b.accessor(p))
    a, fa = albedo(make_renderer, sparse_path)
    depth = lambda f: f.target("vdepth")
    _, fd = albedo(make_renderer, dense_path)
    _, ff = albedo(make_renderer, flat_path)
    assert np.array_equal(depth(fa), depth(fd))
    assert np.abs(depth(fa) - depth(ff)).max() > 0.1, "the sparse values must move the surface"


# Corner orders of a strip and a fan that make the quad's two triangles, wound counter-clockwise.
STRIP_FAN = {"strip": [1, 2, 0, 3], "fan": [0, 1, 2, 3]}


@pytest.mark.parametrize("mode", ["strip", "fan", "non_indexed"])
def test_strips_fans_and_unindexed_triangles_equal_a_triangle_list(make_renderer, tmp_path, mode):
    reference, fr = albedo(make_renderer, quad_file(tmp_path, with_camera=True))

    def extra(b):
        if mode == "non_indexed":
            corners = QUAD[QUAD_FACES.reshape(-1)]
            return {"attributes": {"POSITION": b.accessor(corners), "NORMAL": b.accessor(np.tile([0.0, 0.0, 1.0], (6, 1)))},
                    "indices": None}
        return {"indices": b.indices(np.array(STRIP_FAN[mode])), "mode": 5 if mode == "strip" else 6}

    got, fg = albedo(make_renderer, quad_file(tmp_path / mode, extra) if (tmp_path / mode).mkdir() is None else None)
    assert (fr.target("vdepth") > 0).mean() > 0.9
    assert np.array_equal(fr.target("vdepth"), fg.target("vdepth"))


# ---- texture coordinates, transforms and samplers --------------------------------------------------

CHECKER = np.array([[[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [255, 255, 0, 255]],
                    [[0, 255, 255, 255], [255, 0, 255, 255], [255, 255, 255, 255], [40, 40, 40, 255]],
                    [[128, 0, 0, 255], [0, 128, 0, 255], [0, 0, 128, 255], [128, 128, 0, 255]],
                    [[0, 128, 128, 255], [128, 0, 128, 255], [200, 200, 200, 255], [90, 60, 30, 255]]], np.uint8)


def wrap(coord: np.ndarray, mode: int) -> np.ndarray:
    if mode == REPEAT:
        return coord - np.floor(coord)
    if mode == CLAMP_TO_EDGE:
        return np.clip(coord, 0.0, 1.0 - 1e-9)
    period = coord - 2.0 * np.floor(coord / 2.0)  # mirrored: 0..1 forward, 1..2 back
    return np.where(period < 1.0, period, 2.0 - period)


def sample_nearest(uv: np.ndarray, wrap_s: int, wrap_t: int) -> tuple[np.ndarray, np.ndarray]:
    """numpy's nearest-texel lookup of CHECKER at glTF UVs (v down the image), and how far each
    sample lies from a texel edge (in texels)."""
    s, t = wrap(uv[..., 0], wrap_s), wrap(uv[..., 1], wrap_t)
    n = CHECKER.shape[0]
    fx, fy = s * n, t * n
    ix, iy = np.clip(fx.astype(int), 0, n - 1), np.clip(fy.astype(int), 0, n - 1)
    ex, ey = np.abs(fx - np.round(fx)), np.abs(fy - np.round(fy))
    if wrap_s == CLAMP_TO_EDGE:  # beyond the edge every sample reads the edge texel: no ambiguity
        ex = np.where((uv[..., 0] < 0) | (uv[..., 0] > 1), 0.5, ex)
    if wrap_t == CLAMP_TO_EDGE:
        ey = np.where((uv[..., 1] < 0) | (uv[..., 1] > 1), 0.5, ey)
    return CHECKER[iy, ix, :3].astype(int), np.minimum(ex, ey)


def textured_quad(tmp_path, uv0, uv1=None, info=None, sampler=None):
    nearest = {"magFilter": NEAREST, "minFilter": NEAREST}

    def extra(b):
        attrs = {"POSITION": b.accessor(QUAD), "NORMAL": b.accessor(np.tile([0.0, 0.0, 1.0], (4, 1))), "TEXCOORD_0": b.accessor(uv0)}
        if uv1 is not None:
            attrs["TEXCOORD_1"] = b.accessor(uv1)
        return {"attributes": attrs}

    def material(b):
        tex = b.texture(CHECKER, {**nearest, **(sampler or {})})
        return {"pbrMetallicRoughness": {"baseColorTexture": {"index": tex, **(info or {})}, "metallicFactor": 0.0}}

    return quad_file(tmp_path, extra, material)


def check_texture(make_renderer, path, uv, wrap_s=REPEAT, wrap_t=REPEAT, name="texture"):
    got, _ = albedo(make_renderer, path)
    want, edge = sample_nearest(uv, wrap_s, wrap_t)
    away = edge > 0.1
    bad = (np.abs(got - want).max(axis=-1) > 2) & away
    if bad.any():
        save_failure(name, got=got.astype(np.uint8), want=want.astype(np.uint8))
    assert away.mean() > 0.5
    assert not bad.any(), f"{bad.sum()} pixels sample the wrong texel"


def quad_uv(scale=1.0, offset=(0.0, 0.0)):
    """UVs of the quad's corners (glTF convention: v down), and those of every pixel."""
    corners = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]) * scale + offset
    x, y = pixel_xy()
    per_pixel = np.stack([(x + 1) / 2, 1 - (y + 1) / 2], axis=-1) * scale + offset
    return corners, per_pixel


@pytest.mark.parametrize("wrap_s,wrap_t", [(REPEAT, REPEAT), (CLAMP_TO_EDGE, REPEAT), (REPEAT, MIRRORED_REPEAT),
                                           (MIRRORED_REPEAT, CLAMP_TO_EDGE)])
def test_sampler_wrap_modes(make_renderer, tmp_path, wrap_s, wrap_t):
    corners, per_pixel = quad_uv(scale=2.5, offset=(-0.75, -0.25))
    path = textured_quad(tmp_path, corners, sampler={"wrapS": wrap_s, "wrapT": wrap_t})
    check_texture(make_renderer, path, per_pixel, wrap_s, wrap_t, f"wrap_{wrap_s}_{wrap_t}")


def test_texcoord_1_and_texture_transform(make_renderer, tmp_path):
    """The base colour reads TEXCOORD_1 (set through the transform's texCoord override) moved by
    offset, rotation and scale, in glTF's order: T * R * S."""
    corners0, _ = quad_uv()
    corners1, per_pixel1 = quad_uv(scale=0.8, offset=(0.1, 0.05))
    offset, rotation, scale = np.array([0.3, -0.2]), 0.6, np.array([1.7, 0.9])
    info = {"texCoord": 0, "extensions": {"KHR_texture_transform": {"offset": offset.tolist(), "rotation": rotation,
                                                                      "scale": scale.tolist(), "texCoord": 1}}}
    path = textured_quad(tmp_path, corners0, corners1, info)
    c, s = np.cos(rotation), np.sin(rotation)
    m = np.array([[1, 0, offset[0]], [0, 1, offset[1]], [0, 0, 1]]) @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) \
        @ np.diag([scale[0], scale[1], 1.0])
    uv = per_pixel1 @ m[:2, :2].T + m[:2, 2]
    check_texture(make_renderer, path, uv, name="texture_transform")


def test_texture_settings_test_shows_every_row_passing(make_renderer):
    """Khronos TextureSettingsTest: a failing row shows a red cross, a passing one a green tick."""
    sc = load_scene(str(shared_asset("TextureSettingsTest/glTF-Binary/TextureSettingsTest.glb")))
    s = Settings()
    s.render.view = "albedo"
    img = make_renderer((480, 480)).render(sc, Camera.framing(sc.bounds(), direction=(0, 0, 1), aspect=1.0), s).image().astype(int)
    red = (img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)
    green = (img[..., 1] > 120) & (img[..., 0] < 100) & (img[..., 2] < 100)
    assert green.sum() > 2000, "the ticks must be seen"
    assert red.sum() < 20, f"{red.sum()} red (failing) pixels"


# ---- cameras, extensions, framing ------------------------------------------------------------------

def test_file_cameras_are_listed_and_picked_and_the_default_view_frames_the_scene(make_renderer, tmp_path, capsys):
    from viewer.cli import main

    persp = {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}  # no zfar: infinite
    tree = gltf_builder.camera_scene(persp)
    tree["cameras"].append({"type": "orthographic", "orthographic": {"xmag": 2.0, "ymag": 1.5, "znear": 0.05, "zfar": 30.0}})
    tree["nodes"].append({"camera": 1, "translation": [0.0, 1.0, 6.0]})
    tree["scenes"][0]["nodes"].append(len(tree["nodes"]) - 1)
    path = write(tmp_path, tree)
    sc = load_scene(str(path))
    assert [c.projection for c in sc.cameras] == ["perspective", "orthographic"]
    assert np.isinf(sc.cameras[0].far)
    cam = sc.file_camera(0, 0.0, 1.5)
    assert np.allclose(cam.position, [2.5, 2.4, 4.3]) and cam.far == np.inf
    framing = sc.default_camera(1.5)  # every peer viewer opens on a camera that frames the scene
    assert np.allclose(framing.position, Camera.framing(sc.clip_bounds(), aspect=1.5).position)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "[0] " in out and "zfar infinite" in out and "[1] " in out and "orthographic, ymag 1.5" in out
    a = tmp_path / "a.png"
    assert main(["render", str(path), "--camera", "1", "--size", "96x64", "-o", str(a)]) == 0
    assert main(["render", str(path), "--camera", "2", "--size", "96x64", "-o", str(a)]) == 2
    assert "has 2 cameras" in capsys.readouterr().err


def test_an_unknown_required_extension_is_refused_and_a_used_one_warned(tmp_path, capsys):
    from viewer.cli import main

    tree = json.loads(quad_file(tmp_path).read_text())
    tree["extensionsUsed"] = ["KHR_materials_made_up_used", "KHR_texture_transform"]
    used = write(tmp_path, tree, "used.gltf")
    assert main(["info", str(used)]) == 0
    captured = capsys.readouterr()
    assert "extensions used: KHR_materials_made_up_used (ignored), KHR_texture_transform (supported)" in captured.out
    assert sum("KHR_materials_made_up_used" in line for line in captured.out.splitlines() if line.startswith("warning")) == 1
    tree["extensionsRequired"] = ["KHR_materials_made_up"]
    required = write(tmp_path, tree, "required.gltf")
    assert main(["info", str(required)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "KHR_materials_made_up" in err[0] and "required.gltf" in err[0]


def test_framing_keeps_the_whole_clip_in_the_picture(tmp_path):
    """The default camera of an animated file without cameras sees every vertex at every time."""
    path = write(tmp_path, gltf_builder.skinned_tube())
    sc = load_scene(str(path))
    cam = sc.default_camera(16 / 9)
    from viewer.render.camera import FrameCamera

    fc = FrameCamera.build(cam, (160, 90))
    for t in np.linspace(0.0, sc.node_graph.duration, 9):
        p = sc.pose(float(t)).world_positions(sc, 0)
        clip = (fc.view_proj_rel @ np.c_[p - fc.position, np.ones(len(p))].T).T
        ndc = clip[:, :3] / clip[:, 3:]
        assert np.all(np.abs(ndc[:, :2]) <= 1.0), t
    rest = type(cam).framing(sc.pose(0.0).world_positions(sc, 0).min(axis=0)[None].repeat(2, 0), aspect=16 / 9)
    assert rest.position != cam.position


def test_info_lists_animations_and_what_they_drive(tmp_path, capsys):
    from viewer.cli import main

    assert main(["info", str(write(tmp_path, gltf_builder.skinned_tube(), "tube.gltf"))]) == 0
    out = capsys.readouterr().out
    assert "skins: 1" in out and "3 joints" in out and "drives 2 nodes (2 joints)" in out
    assert main(["info", str(write(tmp_path, gltf_builder.morphed_grid(), "grid.gltf"))]) == 0
    out = capsys.readouterr().out
    assert "grid: 2 targets" in out and "morph weights of 1 node" in out


def test_viewer_info_shows_the_files_title_creator_and_licence(tmp_path, capsys):
    """KHR_xmp_json_ld: the asset's packet, in XMP's JSON-LD shapes (a language alternative, an
    ordered list); and the core asset.copyright. A packet index that does not exist says nothing."""
    from viewer.cli import main
    from viewer.scene.gltf_builder import camera_scene

    tree = camera_scene({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}})
    tree["extensionsUsed"] = ["KHR_xmp_json_ld"]
    tree["extensions"] = {"KHR_xmp_json_ld": {"packets": [
        {"@context": {"dc": "http://purl.org/dc/elements/1.1/"},
         "dc:title": {"@type": "rdf:Alt", "rdf:_1": {"@language": "en-us", "@value": "A quad"}},
         "dc:creator": {"@list": ["Ada", "Grace"]},
         "xmpRights:UsageTerms": {"@type": "rdf:Alt", "rdf:_1": {"@value": "CC-BY 4.0"}}}]}}
    tree["asset"].update(copyright="2026 the authors", extensions={"KHR_xmp_json_ld": {"packet": 0}})
    path = write(tmp_path, tree, "xmp.gltf")
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    for line in ("title: A quad", "creator: Ada; Grace", "licence: CC-BY 4.0", "copyright: 2026 the authors"):
        assert line in out, out
    tree["asset"]["extensions"]["KHR_xmp_json_ld"]["packet"] = 5
    assert main(["info", str(write(tmp_path, tree, "xmp.gltf"))]) == 0
    assert not any(l.startswith("title:") for l in capsys.readouterr().out.splitlines())


def test_a_file_cameras_shot_is_kept_whole_in_a_picture_of_another_shape(tmp_path):
    """A camera's aspectRatio is its shot: in a narrower picture the view widens vertically until
    the shot's full width fits; in a wider one the shot's full height stays (more on the sides)."""
    yfov = np.radians(18.0)
    sc = load_scene(str(write(tmp_path, gltf_builder.camera_scene(
        {"type": "perspective", "perspective": {"yfov": yfov, "znear": 0.1, "aspectRatio": 1.0}}))))
    wide, square, tall = (sc.file_camera(0, 0.0, a) for a in (16 / 9, 1.0, 9 / 16))
    assert wide.fov_y == pytest.approx(18.0) and square.fov_y == pytest.approx(18.0)
    half_width = np.tan(np.radians(tall.fov_y) / 2.0) * (9 / 16)  # the tall picture's horizontal half-extent
    assert half_width == pytest.approx(np.tan(yfov / 2.0) * 1.0)  # ... is the shot's
    ortho = load_scene(str(write(tmp_path, gltf_builder.camera_scene(
        {"type": "orthographic", "orthographic": {"xmag": 2.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}), "o.gltf")))
    assert ortho.file_camera(0, 0.0, 1.0).ortho_height == pytest.approx(2.0)  # half-width 2 kept in a square
    assert ortho.file_camera(0, 0.0, 3.0).ortho_height == pytest.approx(1.0)


def test_2cylinderengine_opens_whole_not_in_its_close_up():
    """Its camera is a narrow close-up (yfov 18 deg, aspect 1); the default view frames it all."""
    from viewer.render.camera import FrameCamera

    sc = load_scene(str(shared_asset("2CylinderEngine/glTF-Binary/2CylinderEngine.glb")))
    assert sc.cameras and sc.cameras[0].fov_y == pytest.approx(18.0, abs=0.5)
    lo, hi = sc.bounds()
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    cam = FrameCamera.build(sc.default_camera(16 / 9), (320, 180), 16 / 9)
    clip = corners @ (cam.projection @ cam.view).T
    ndc = clip[:, :2] / clip[:, 3:4]
    assert np.all(np.abs(ndc) <= 1.0), ndc
