"""Bad input, case by case: one line naming the file and the problem and exit code 2, or, for
what can be worked around (a missing texture, points and lines, an empty scene), a scene that
loads with a warning. Declared sizes are refused before anything is allocated."""

from __future__ import annotations

import base64
import copy
import json
import struct
import time
import tracemalloc
import zlib

import numpy as np
import pytest

import fuzz_seeds as seeds
from viewer.cli import main
from viewer.errors import GLSetupError, SceneError
from viewer.scene import load_scene


def one_line_error(capsys, *argv) -> str:
    code = main(list(argv))
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("viewer: error: ") and "Traceback" not in err, err
    return lines[0]


def write_gltf(folder, tree, name="scene.gltf"):
    path = folder / name
    path.write_text(json.dumps(tree))
    return path


def with_external_buffer(folder, tree, declared=None, actual=None):
    """The seed with its buffer moved to scene.bin (optionally cut to `actual` bytes)."""
    t = copy.deepcopy(tree)
    blob = base64.b64decode(t["buffers"][0]["uri"].split(",", 1)[1])
    (folder / "scene.bin").write_bytes(blob[:actual] if actual is not None else blob)
    t["buffers"][0] = {"uri": "scene.bin", "byteLength": declared if declared is not None else len(blob)}
    return t


# ---- refused, with the reason -----------------------------------------------------------------
# A file is refused only when it cannot be drawn at all: its container, its JSON, a URI outside its
# folder, or geometry of which nothing can be read (the textured quad has one primitive, so a broken
# POSITION, index buffer or buffer leaves nothing). Everything else skips one object (below).

def _edit(fn):
    t = copy.deepcopy(seeds.textured_gltf())
    fn(t)
    return t


def _cases():
    return {
        "accessor beyond its view": (_edit(lambda t: t["accessors"][0].update(count=400)),
                                     "no readable geometry", "/accessors/0: needs 4800 bytes, bufferView 0 has 48"),
        "huge declared count": (_edit(lambda t: t["accessors"][3].update(count=2**40)),
                                "no readable geometry", "/accessors/3/count: 1099511627776 is more than the 134217728 elements"),
        "huge declared buffer": (_edit(lambda t: t["buffers"][0].update(byteLength=2**40)),
                                 "no readable geometry", "/buffers/0/byteLength: 1099511627776 is outside"),
        "view outside buffer": (_edit(lambda t: t["bufferViews"][0].update(byteOffset=10**6)),
                                "no readable geometry", "/bufferViews/0: bytes 1000000..1000048 lie outside buffer 0"),
        "position index out of range": (_edit(lambda t: t["meshes"][0]["primitives"][0]["attributes"].update(POSITION=9)),
                                        "no readable geometry", "/meshes/0/primitives/0/attributes/POSITION: 9 is not an index"),
        "not a list": (_edit(lambda t: t.update(meshes={"0": {}})), "/meshes: is not a list", ""),
        "no asset": (_edit(lambda t: t.pop("asset")), "is not glTF", ""),
        "version 3": (_edit(lambda t: t["asset"].update(version="3.0")), "/asset/version: '3.0' is not a glTF 2.x version", ""),
        "required extension": (_edit(lambda t: t.update(extensionsRequired=["KHR_made_up"])),
                               "requires the extension KHR_made_up", ""),
        "parent path URI": (_edit(lambda t: t["buffers"][0].update(uri="../scene.bin")), "refuses the path '../scene.bin' outside the scene's folder", ""),
        "absolute URI": (_edit(lambda t: t["buffers"][0].update(uri="/etc/passwd")), "refuses the path '/etc/passwd'", ""),
        "http URI": (_edit(lambda t: t["images"][0].update(uri="http://example.com/a.png")), "refuses the external URI 'http://example.com/a.png'", ""),
        "file URI": (_edit(lambda t: t["buffers"][0].update(uri="file:///etc/passwd")), "refuses the external URI", ""),
    }


CASES = _cases()


@pytest.mark.parametrize("name", list(CASES))
def test_bad_gltf_is_refused_with_its_reason(capsys, tmp_path, name):
    tree, needle, detail = CASES[name]
    path = write_gltf(tmp_path, tree)
    line = one_line_error(capsys, "info", str(path))
    assert str(path) in line and needle in line and detail in line, line


# ---- one object skipped, the rest drawn ----------------------------------------------------------

def _skips():
    return {
        "normal index out of range": (_edit(lambda t: t["meshes"][0]["primitives"][0]["attributes"].update(NORMAL=9)),
                                      "/meshes/0/primitives/0/attributes/NORMAL skipped: /meshes/0/primitives/0/attributes/NORMAL: "
                                      "9 is not an index into accessors", 2),
        "uv beyond its view": (_edit(lambda t: t["accessors"][2].update(byteOffset=40)),
                               "/meshes/0/primitives/0/attributes/TEXCOORD_0 skipped: /accessors/2: needs 72 bytes, bufferView 2 has 32", 2),
        "wrong type": (_edit(lambda t: t["materials"][0].update(alphaMode=7)),
                       "/materials/0 skipped: /materials/0/alphaMode: 7 is not one of OPAQUE, MASK, BLEND: the default material is drawn", 2),
        "texture index out of range": (_edit(lambda t: t["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"].update(index=5)),
                                       "/materials/0/pbrMetallicRoughness/baseColorTexture skipped: "
                                       "/materials/0/pbrMetallicRoughness/baseColorTexture/index: 5 is not an index into textures", 2),
        "null value": (_edit(lambda t: t["nodes"][0].update(translation=None)), "1 null value ignored, as if absent (first at /nodes/0/translation)", 2),
        "bad node transform": (_edit(lambda t: t.update(nodes=[{"mesh": 0, "scale": [1, "2", 1]}, {"mesh": 0}],
                                                         scenes=[{"nodes": [0, 1]}])),
                               "/nodes/0 and its children are skipped: /nodes/0/scale/1: '2' is not a finite number", 2),
        "cycle": (_edit(lambda t: t.update(nodes=[{"children": [1]}, {"children": [0], "mesh": 0}])),
                  "/nodes/1/children/0: node 0 is reached a second time (a second parent, or a cycle): ignored there", 2),
        "unused broken accessor": (_edit(lambda t: t["accessors"].append({"componentType": 1, "type": "NotaVEC3", "count": -1})), None, 2),
        "unused buffer without data": (_edit(lambda t: t["buffers"].append({"byteLength": 10})), None, 2),
    }


SKIPS = _skips()


@pytest.mark.parametrize("name", list(SKIPS))
def test_a_broken_object_is_skipped_and_the_rest_drawn(capsys, tmp_path, name):
    """One warning naming the object by its JSON pointer (None: an object nothing uses is not read,
    and says nothing), and the file's triangles are still there."""
    tree, needle, triangles = SKIPS[name]
    scene = load_scene(str(write_gltf(tmp_path, tree)))
    assert scene.triangle_count == triangles, (name, scene.warnings)
    if needle is None:
        assert scene.warnings == [], scene.warnings
    else:
        assert sum(needle in w for w in scene.warnings) == 1, scene.warnings


def chain_of_nodes(levels: int) -> dict:
    """The seed whose one mesh hangs at the end of a chain of `levels` nodes, each the next's parent."""
    tree = seeds.textured_gltf()
    tree["nodes"] = [{"children": [k + 1]} for k in range(levels - 1)] + [{"mesh": 0}]
    tree["scenes"] = [{"nodes": [0]}]
    return tree


def test_a_deep_chain_of_nodes_is_cut_quickly_and_the_limit_loads(capsys, tmp_path):
    """A 100,000-node chain (2.3 MB) ran for more than a minute (the cycle check was quadratic);
    now it is walked at once and cut below MAX_NODE_DEPTH, with one warning, while a chain at
    the stated limit loads with its mesh."""
    from viewer.scene.gltf_checks import MAX_NODE_DEPTH

    t0 = time.perf_counter()
    scene = load_scene(str(write_gltf(tmp_path, chain_of_nodes(100_000))))
    assert time.perf_counter() - t0 < 20.0  # not a timing test: a hang guard (was > 60 s)
    assert scene.triangle_count == 0
    assert sum(f"levels deep in the node hierarchy (at most {MAX_NODE_DEPTH})" in w for w in scene.warnings) == 1
    scene = load_scene(str(write_gltf(tmp_path, chain_of_nodes(MAX_NODE_DEPTH), "limit.gltf")))
    assert len(scene.instances) == 1


def test_truncated_external_buffer(capsys, tmp_path):
    path = write_gltf(tmp_path, with_external_buffer(tmp_path, seeds.textured_gltf(), actual=100))
    assert "/buffers/0: declares 140 bytes but has 100" in one_line_error(capsys, "info", str(path))


def test_missing_external_buffer(capsys, tmp_path):
    tree = with_external_buffer(tmp_path, seeds.textured_gltf())
    (tmp_path / "scene.bin").unlink()
    assert "/buffers/0/uri: 'scene.bin' does not exist" in one_line_error(capsys, "info", str(write_gltf(tmp_path, tree)))


def test_glb_with_wrong_chunk_length(capsys, tmp_path):
    data = bytearray(seeds.glb_bytes())
    data[12:16] = struct.pack("<I", len(data))  # the JSON chunk claims the whole file
    path = tmp_path / "bad.glb"
    path.write_bytes(bytes(data))
    assert "GLB chunk at byte 12 claims" in one_line_error(capsys, "info", str(path))


def test_glb_truncated(capsys, tmp_path):
    path = tmp_path / "cut.glb"
    path.write_bytes(seeds.glb_bytes()[:-40])
    assert "is truncated: the header says" in one_line_error(capsys, "info", str(path))


def test_bytes_after_a_glb_are_ignored_with_a_warning(tmp_path):
    """glTF-Validator calls a GLB with bytes after its declared length valid (GLB_EXTRA_DATA)."""
    path = tmp_path / "padded.glb"
    path.write_bytes(seeds.glb_bytes() + b"\0")
    scene = load_scene(str(path))
    assert scene.triangle_count == 2 and any("1 byte after the GLB's declared" in w for w in scene.warnings)


def test_non_utf8_gltf(capsys, tmp_path):
    path = tmp_path / "latin1.gltf"
    path.write_bytes(json.dumps(seeds.textured_gltf()).replace("2.0", "2.0\u00e9").encode("latin-1"))
    assert "is not UTF-8 text" in one_line_error(capsys, "info", str(path))


def test_huge_declared_sizes_are_skipped_before_allocating(tmp_path):
    tree = seeds.textured_gltf()
    tree["accessors"].append({"componentType": 5126, "count": 2**40, "type": "MAT4"})  # no bufferView: zeros
    tree["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = len(tree["accessors"]) - 1
    path = write_gltf(tmp_path, tree)
    tracemalloc.start()
    scene = load_scene(str(path))  # the attribute is skipped, with its reason
    assert any("more than the 134217728 elements" in w for w in scene.warnings), scene.warnings
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 32 << 20, f"{peak / 2**20:.0f} MiB allocated before refusing"


# ---- loaded anyway, with a warning -----------------------------------------------------------


def huge_png_header(width=100_000, height=100_000) -> bytes:
    """A PNG whose header claims a huge image (and whose data is one empty deflate block)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


@pytest.mark.parametrize("image,needle", [
    (None, "is missing"),
    (b"\x89PNG\r\n\x1a\nnot really", "is not a readable image"),
    (huge_png_header(), "is 100000x100000, beyond the 16384 px side"),
])
def test_bad_texture_gets_a_placeholder_and_a_warning(tmp_path, image, needle):
    tree = seeds.textured_gltf()
    tree["images"][0] = {"uri": "albedo.png"}
    if image is not None:
        (tmp_path / "albedo.png").write_bytes(image)
    tracemalloc.start()
    sc = load_scene(str(write_gltf(tmp_path, tree)))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 64 << 20
    assert any(needle in w and "baseColor placeholder" in w for w in sc.warnings), sc.warnings
    tex = sc.materials[0].base_color_texture
    assert tex is not None and tex.size == (8, 8)
    assert tuple(tex.pixels[0, 0, :3]) == (255, 0, 255)  # the magenta checker


def test_corrupt_embedded_glb_texture_gets_a_placeholder(tmp_path):
    data = bytearray(seeds.glb_bytes())
    png_at = bytes(data).rfind(b"\x89PNG")
    data[png_at + 20: png_at + 40] = b"\xff" * 20  # break the image inside the BIN chunk
    path = tmp_path / "broken_texture.glb"
    path.write_bytes(bytes(data))
    sc = load_scene(str(path))
    assert any("placeholder" in w for w in sc.warnings), sc.warnings
    assert sc.materials[0].base_color_texture.size == (8, 8)


def test_obj_with_missing_texture_gets_a_placeholder(tmp_path):
    path = seeds.write_obj(tmp_path)
    (tmp_path / "box.png").unlink()
    sc = load_scene(str(path))
    assert any("texture 'box.png' is missing: a placeholder is used" in w for w in sc.warnings), sc.warnings
    assert sc.materials[0].base_color_texture is not None


def test_obj_mtllib_outside_the_folder_is_refused(capsys, tmp_path):
    folder = tmp_path / "scene"
    folder.mkdir()
    path = seeds.write_obj(folder, seeds.OBJ_TEXT.replace("mtllib box.mtl", "mtllib ../box.mtl"))
    (tmp_path / "box.mtl").write_text(seeds.MTL_TEXT)
    line = one_line_error(capsys, "info", str(path))
    assert f"{path}: refuses the path '../box.mtl'" in line, line


def test_data_uris_are_read(tmp_path):
    sc = load_scene(str(write_gltf(tmp_path, seeds.textured_gltf())))  # buffer and image are data: URIs
    assert sc.triangle_count == 2 and sc.materials[0].base_color_texture.size == (8, 8) and not sc.warnings


def test_points_and_lines_are_skipped_with_a_warning(tmp_path):
    tree = seeds.textured_gltf()
    prim = tree["meshes"][0]["primitives"][0]
    tree["meshes"] += [{"primitives": [dict(prim, mode=0)]}, {"primitives": [dict(prim, mode=1)]}]
    tree["nodes"] += [{"mesh": 1}, {"mesh": 2}]
    tree["scenes"][0]["nodes"] = [0, 1, 2]
    sc = load_scene(str(write_gltf(tmp_path, tree)))
    assert sc.triangle_count == 2
    skipped = [w for w in sc.warnings if w.endswith(("points are not drawn", "lines are not drawn"))]
    assert len(skipped) == 2, sc.warnings


def test_empty_scene_renders_the_background_and_says_so(capfd, tmp_path):
    tree = {"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}
    path = write_gltf(tmp_path, tree, "empty.gltf")
    out = tmp_path / "empty.png"
    assert main(["render", str(path), "--size", "32x18", "-o", str(out)]) == 0
    err = capfd.readouterr().err
    assert "no triangles to draw: only the background is rendered" in err
    from PIL import Image

    pixels = np.asarray(Image.open(out))[..., :3].reshape(-1, 3)
    assert (pixels == pixels[0]).all()  # one colour: the background



def test_lights_without_geometry_render_the_background(capfd, tmp_path):
    """glTF-Validator's KHR_lights_punctual/data/node/valid.gltf: one node with a point light and
    no mesh. The light passes read the G-buffer's depth, which the G-buffer pass clears to sky
    (it once skipped itself and the light pass failed on the missing target)."""
    tree = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 5.0},
                                                              {"type": "spot", "intensity": 5.0},
                                                              {"type": "directional"}]}},
            "nodes": [{"extensions": {"KHR_lights_punctual": {"light": k}}} for k in range(3)],
            "scenes": [{"nodes": [0, 1, 2]}]}
    out = tmp_path / "lights.png"
    for technique in ("volumes", "tiled"):
        assert main(["render", str(write_gltf(tmp_path, tree, "lights.gltf")), "--size", "32x18", "-o", str(out),
                     "--set", f"lighting.technique={technique}"]) == 0
        assert "only the background is rendered" in capfd.readouterr().err
        from PIL import Image

        pixels = np.asarray(Image.open(out))[..., :3].reshape(-1, 3)
        assert (pixels == pixels[0]).all(), technique

# ---- the GL layer ----------------------------------------------------------------------------


def test_shader_error_names_the_file_the_line_and_the_driver_message(gl, tmp_path):
    from viewer.render.gpu.shaders import ShaderLibrary

    (tmp_path / "common").mkdir()
    (tmp_path / "common" / "helper.glsl").write_text("float helper() { return 1.0; }\n")
    (tmp_path / "ok.vert").write_text("#version 430 core\nvoid main() { gl_Position = vec4(0.0); }\n")
    (tmp_path / "broken.frag").write_text('#version 430 core\n#include "common/helper.glsl"\nout vec4 c;\n'
                                          "void main() {\n    c = vec4(helper()) + undefined_thing;\n}\n")
    lib = ShaderLibrary(gl, tmp_path)
    with pytest.raises(GLSetupError) as info:
        lib.program("ok.vert", "broken.frag")
    text = str(info.value)
    assert "broken.frag:5" in text and "undefined_thing" in text, text
    lib.release()


def test_no_gl_43_context_says_which_package_is_missing():
    from viewer.render.gpu.context import create_headless_context

    with pytest.raises(GLSetupError) as info:
        create_headless_context(require=990)  # no driver offers OpenGL 9.9
    text = str(info.value)
    assert "\n" not in text and "OpenGL 9.9" in text and "libegl-mesa0" in text


# ---- skins, morph targets and cameras: refused or repaired, one line each ----------------------

def skinned_quad(joints, weights, inverse_binds=True, joint_count=2) -> dict:
    """A quad skinned to `joint_count` joints, with the JOINTS_0 / WEIGHTS_0 rows given."""
    from viewer.scene.gltf_builder import GltfBuilder

    b = GltfBuilder()
    pos = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    attrs = {"POSITION": b.accessor(pos), "NORMAL": b.accessor(np.tile([0.0, 0.0, 1.0], (4, 1))),
             "JOINTS_0": b.accessor(np.asarray(joints), 5121), "WEIGHTS_0": b.accessor(np.asarray(weights, float))}
    mesh = b.mesh([{"attributes": attrs, "indices": b.indices([[0, 1, 2], [0, 2, 3]])}])
    nodes = [b.node(translation=[0.0, 0.5 * k, 0.0]) for k in range(joint_count)]
    skin = b.skin(nodes, np.tile(np.eye(4), (joint_count, 1, 1)) if inverse_binds else None)
    b.node(root=True, mesh=mesh, skin=skin)
    b.node(root=True, children=nodes)
    return b.tree()


def render_warnings(capsys, tmp_path, tree) -> list[str]:
    """Render the file (it must work) and return its warning lines."""
    path = write_gltf(tmp_path, tree)
    assert main(["render", str(path), "--size", "48x32", "-o", str(tmp_path / "out.png")]) == 0
    return [l for l in capsys.readouterr().err.splitlines() if "warning" in l]


GOOD_JOINTS = [[0, 1, 0, 0]] * 4
GOOD_WEIGHTS = [[0.5, 0.5, 0.0, 0.0]] * 4


@pytest.mark.parametrize("joints,weights,needle", [
    ([[0, 7, 0, 0]] + GOOD_JOINTS[1:], GOOD_WEIGHTS, "1 skinned vertices with joint indices beyond the skin (weights dropped)"),
    (GOOD_JOINTS, [[0.3, 0.3, 0.0, 0.0]] * 2 + GOOD_WEIGHTS[2:], "2 skinned vertices whose weights did not sum to 1 (renormalised)"),
    (GOOD_JOINTS, [[0.0, 0.0, 0.0, 0.0]] + GOOD_WEIGHTS[1:], "1 skinned vertices without weight (bound to their first joint)"),
])
def test_bad_skin_weights_are_repaired_with_one_line(capsys, tmp_path, joints, weights, needle):
    lines = render_warnings(capsys, tmp_path, skinned_quad(joints, weights))
    assert len(lines) == 1 and needle in lines[0], lines
    sc = load_scene(str(tmp_path / "scene.gltf"))
    assert np.allclose(sc.meshes[0].skin_weights.sum(axis=1), 1.0)
    assert sc.meshes[0].joints.max() < 2


def test_a_skin_without_inverse_bind_matrices_uses_identities_and_says_so(capsys, tmp_path):
    lines = render_warnings(capsys, tmp_path, skinned_quad(GOOD_JOINTS, GOOD_WEIGHTS, inverse_binds=False))
    assert len(lines) == 1 and "/skins/0 has no inverseBindMatrices: identity matrices are used" in lines[0], lines


def test_morph_targets_whose_count_differs_from_the_base_are_skipped(capsys, tmp_path):
    from viewer.scene.gltf_builder import morphed_grid

    tree = morphed_grid()
    target = tree["meshes"][0]["primitives"][0]["targets"][1]
    tree["accessors"][target["POSITION"]]["count"] = 40  # 81 vertices in the base
    scene = load_scene(str(write_gltf(tmp_path, tree)))
    assert scene.meshes[0].morph_targets == 0 and scene.triangle_count == 128  # drawn, unmorphed
    assert any("/meshes/0/primitives/0/targets skipped (drawn unmorphed): /meshes/0/primitives/0/targets/1/POSITION"
               ": has 40 values, POSITION has 81" in w for w in scene.warnings), scene.warnings


def test_morph_weights_of_the_wrong_length_are_repaired_with_one_line(capsys, tmp_path):
    from viewer.scene.gltf_builder import morphed_grid

    tree = morphed_grid(animated=False)
    tree["meshes"][0]["weights"] = [0.5]
    lines = render_warnings(capsys, tmp_path, tree)
    assert len(lines) == 1 and "/meshes/0 has 1 morph weights for 2 targets: the rest are 0" in lines[0], lines


@pytest.mark.parametrize("camera,needle", [
    ({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.0, "zfar": 40.0}},
     "/cameras/0/perspective/znear is 0.0, not above 0: 0.04 is used"),
    ({"type": "perspective", "perspective": {"yfov": 0.8, "znear": -1.0}}, "/cameras/0/perspective/znear is -1.0, not above 0: 1 is used"),
    ({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1, "aspectRatio": 0.0}},
     "/cameras/0/perspective/aspectRatio is 0: ignored (the image's aspect ratio is used)"),
])
def test_camera_repairs_take_one_line(capsys, tmp_path, camera, needle):
    from viewer.scene.gltf_builder import camera_scene

    lines = render_warnings(capsys, tmp_path, camera_scene(camera))
    assert len(lines) == 1 and needle in lines[0], lines


@pytest.mark.parametrize("camera,needle", [
    ({"type": "orthographic", "orthographic": {"xmag": 0.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}},
     "/cameras/0/orthographic: xmag 0.0 and ymag 1.0 must both be non-zero"),
    ({"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 5.0, "zfar": 1.0}},
     "must satisfy 0 <= znear < zfar"),
    ({"type": "perspective", "perspective": {"yfov": 0.0, "znear": 0.1}}, "/cameras/0/perspective/yfov: 0.0 is not between 0 and pi"),
    ({"type": "fisheye"}, "/cameras/0/type: 'fisheye' is not perspective or orthographic"),
])
def test_degenerate_cameras_are_skipped(capsys, tmp_path, camera, needle):
    from viewer.scene.gltf_builder import camera_scene

    lines = render_warnings(capsys, tmp_path, camera_scene(camera))
    assert len(lines) == 1 and "/nodes/" in lines[0] and "/camera skipped: " in lines[0] and needle in lines[0], lines
    assert load_scene(str(tmp_path / "scene.gltf")).cameras == []


def test_thousands_of_broken_objects_print_twenty_warnings(capfd, tmp_path):
    """Each of 500 primitives has a broken NORMAL: the file is drawn, `render` prints the first
    20 warnings and how many more there are, and `viewer info` lists them all."""
    tree = seeds.textured_gltf()
    prim = tree["meshes"][0]["primitives"][0]
    tree["meshes"] = [{"primitives": [dict(prim, attributes=dict(prim["attributes"], NORMAL=99))]} for _ in range(500)]
    tree["nodes"] = [{"mesh": k, "translation": [k % 25, 0, k // 25]} for k in range(500)]
    tree["scenes"] = [{"nodes": list(range(500))}]
    path = write_gltf(tmp_path, tree)
    assert main(["render", str(path), "--size", "32x18", "-o", str(tmp_path / "a.png")]) == 0
    err = [l for l in capfd.readouterr().err.splitlines() if "warning" in l]
    assert len(err) == 21 and err[-1].endswith("480 more warnings (`viewer info` lists them all)"), err[-2:]
    assert main(["info", str(path)]) == 0
    assert sum(l.startswith("warning: /meshes/") for l in capfd.readouterr().out.splitlines()) == 500


# ---- malformed values anywhere: a warning or a clean refusal, never an unexpected exception ------

def _tri() -> dict:
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, {"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "buffers": [{"uri": "data:application/octet-stream;base64," + base64.b64encode(pos).decode(), "byteLength": 36}]}


def _pointer_to(t, target: str):
    t["accessors"].append({"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR"})
    t["animations"] = [{"channels": [{"sampler": 0, "target": {"path": "pointer", "extensions": {
        "KHR_animation_pointer": {"pointer": target}}}}], "samplers": [{"input": 1, "output": 0}]}]


MALFORMED = {  # found by a review: each once ended in "could not be read: unexpected ..."
    "node extensions a list": lambda t: t["nodes"][1].update(extensions=[1]),
    "node extensions a number": lambda t: t["nodes"][1].update(extensions=5),
    "primitive extensions a list": lambda t: t["meshes"][0]["primitives"].append(
        {"attributes": {"POSITION": 0}, "extensions": ["KHR_draco_mesh_compression"]}),
    "buffer extensions a list": lambda t: (t["buffers"].append({"byteLength": 4, "extensions": [1]}),
                                           t["bufferViews"].append({"buffer": 1, "byteLength": 4}),
                                           t["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 1, "type": "SCALAR"}),
                                           t["meshes"][0]["primitives"].append({"attributes": {"POSITION": 0, "TEXCOORD_0": 1}})),
    "an integer beyond any float": lambda t: t["nodes"][1].update(translation=[10**400, 0, 0]),
    "a pointer index that is not ASCII digits": lambda t: _pointer_to(t, "/nodes/\u00b2/translation"),
    "a NUL in a buffer uri": lambda t: (t["buffers"].append({"uri": "a\u0000.bin", "byteLength": 4})),
    "targets a number, weights animated": lambda t: (t["meshes"][0]["primitives"][0].update(targets=5),
                                                     _pointer_to(t, "/meshes/0/weights")),
    "extensionsUsed holding a list": lambda t: t.update(extensionsUsed=[["x"], "KHR_texture_transform"]),
    "metadata nested 970 deep": lambda t: (t.update(extensions={"KHR_xmp_json_ld": {"packets": [{"dc:title": "@DEEP@"}]}}),
                                           t["asset"].update(extensions={"KHR_xmp_json_ld": {"packet": 0}})),
    "a meshopt view that would decode to 32 GiB": lambda t: (
        t["buffers"].append({"byteLength": 1 << 30, "extensions": {"EXT_meshopt_compression": {"fallback": True}}}),
        t["bufferViews"].append({"buffer": 1, "byteLength": 1 << 30, "byteStride": 256, "extensions": {
            "EXT_meshopt_compression": {"buffer": 0, "byteLength": 36, "byteStride": 256, "count": 1 << 27, "mode": "ATTRIBUTES"}}}),
        t["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 1000, "type": "VEC2"}),
        t["meshes"][0]["primitives"][0]["attributes"].update(TEXCOORD_0=1)),
    "16 GiB of zeros declared in 500 bytes": lambda t: (
        t["accessors"].append({"componentType": 5126, "count": 1 << 27, "type": "MAT4"}),
        t.update(skins=[{"joints": [0], "inverseBindMatrices": 1}]), t["nodes"][1].update(skin=0)),
}


@pytest.mark.parametrize("name", list(MALFORMED))
def test_a_malformed_value_is_a_warning_or_a_clean_refusal(tmp_path, name):
    tree = _tri()
    MALFORMED[name](tree)
    path = write_gltf(tmp_path, tree)
    path.write_text(path.read_text().replace('"@DEEP@"', "[" * 970 + '"x"' + "]" * 970))  # json.dumps cannot nest so deep
    t0 = time.perf_counter()
    try:
        scene = load_scene(str(path))
    except SceneError as exc:
        assert "unexpected" not in str(exc), exc
        return
    finally:
        assert time.perf_counter() - t0 < 10.0
    assert scene.triangle_count >= 1, scene.warnings  # the rest is drawn


@pytest.mark.parametrize("uri", ["%2e%2e/outside.bin", "..%2foutside.bin", "%2Ftmp%2Foutside.bin", "link/outside.bin"])
def test_no_uri_reaches_outside_the_folder_encoded_or_through_a_link(capsys, tmp_path, uri):
    outside = tmp_path / "outside.bin"
    outside.write_bytes(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes())
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "link").symlink_to(tmp_path, target_is_directory=True)
    tree = _tri()
    tree["buffers"][0] = {"uri": uri, "byteLength": 36}
    line = one_line_error(capsys, "info", str(write_gltf(folder, tree)))
    assert "refuses the" in line and "outside the scene's folder" in line, line


def test_smallest_objects_for_weights_and_texture_sources(tmp_path):
    """A bad weights list is dropped (zeros), not its mesh or node; a texture whose extension
    source does not exist is drawn from its core source."""
    tree = seeds.textured_gltf()
    tree["nodes"][0]["weights"] = ["a"]
    tree["textures"][0]["extensions"] = {"EXT_texture_webp": {"source": 7}}
    tree["extensionsUsed"] = ["EXT_texture_webp"]
    scene = load_scene(str(write_gltf(tmp_path, tree)))
    assert scene.triangle_count == 2 and scene.materials[0].base_color_texture.size == (8, 8)
    assert any("/nodes/0/weights skipped" in w for w in scene.warnings), scene.warnings
    assert any("/textures/0/extensions/EXT_texture_webp/source: 7 is not an index into images" in w for w in scene.warnings)


def test_statically_hidden_nodes_are_not_framed(tmp_path):
    tree = _tri()
    tree["nodes"][1].update(translation=[100.0, 0.0, 0.0], extensions={"KHR_node_visibility": {"visible": False}})
    scene = load_scene(str(write_gltf(tmp_path, tree)))
    lo, hi = scene.bounds()
    assert hi[0] == pytest.approx(1.0), (lo, hi)
