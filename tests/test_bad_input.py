"""Bad input, case by case: one line naming the file and the problem and exit code 2, or, for
what can be worked around (a missing texture, points and lines, an empty scene), a scene that
loads with a warning. Declared sizes are refused before anything is allocated."""

from __future__ import annotations

import base64
import copy
import json
import struct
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

def _cases():
    base = seeds.textured_gltf()

    def edit(fn):
        t = copy.deepcopy(base)
        fn(t)
        return t

    return {
        "index out of range": (edit(lambda t: t["meshes"][0]["primitives"][0]["attributes"].update(NORMAL=9)),
                               "meshes[0].primitives[0].attributes.NORMAL: 9 is not an index into accessors"),
        "accessor beyond its view": (edit(lambda t: t["accessors"][0].update(count=400)), "accessors[0]: needs 4800 bytes, bufferView 0 has 48"),
        "huge declared count": (edit(lambda t: t["accessors"][3].update(count=2**40)), "more than the 134217728 elements"),
        "huge declared buffer": (edit(lambda t: t["buffers"][0].update(byteLength=2**40)), "buffers[0].byteLength"),
        "view outside buffer": (edit(lambda t: t["bufferViews"][1].update(byteOffset=10**6)), "bufferViews[1]: bytes 1000000..1000048 lie outside"),
        "wrong type": (edit(lambda t: t["materials"][0].update(alphaMode=7)), "materials[0].alphaMode: 7 is not one of OPAQUE, MASK, BLEND"),
        "null value": (edit(lambda t: t["nodes"][0].update(mesh=None)), "nodes[0].mesh: is null"),
        "cycle": (edit(lambda t: t.update(nodes=[{"children": [1]}, {"children": [0]}])), "nodes[0]: is part of a cycle of children"),
        "parent path URI": (edit(lambda t: t["buffers"][0].update(uri="../scene.bin")), "refuses the path '../scene.bin' outside the scene's folder"),
        "absolute URI": (edit(lambda t: t["buffers"][0].update(uri="/etc/passwd")), "refuses the path '/etc/passwd'"),
        "http URI": (edit(lambda t: t["images"][0].update(uri="http://example.com/a.png")), "refuses the external URI 'http://example.com/a.png'"),
        "file URI": (edit(lambda t: t["buffers"][0].update(uri="file:///etc/passwd")), "refuses the external URI"),
    }


CASES = _cases()


@pytest.mark.parametrize("name", list(CASES))
def test_bad_gltf_is_refused_with_its_reason(capsys, tmp_path, name):
    tree, needle = CASES[name]
    path = write_gltf(tmp_path, tree)
    line = one_line_error(capsys, "info", str(path))
    assert str(path) in line and needle in line, line


def test_truncated_external_buffer(capsys, tmp_path):
    path = write_gltf(tmp_path, with_external_buffer(tmp_path, seeds.textured_gltf(), actual=100))
    assert "buffers[0]: declares 140 bytes but has 100" in one_line_error(capsys, "info", str(path))


def test_missing_external_buffer(capsys, tmp_path):
    tree = with_external_buffer(tmp_path, seeds.textured_gltf())
    (tmp_path / "scene.bin").unlink()
    assert "buffers[0].uri: 'scene.bin' does not exist" in one_line_error(capsys, "info", str(write_gltf(tmp_path, tree)))


def test_glb_with_wrong_chunk_length(capsys, tmp_path):
    data = bytearray(seeds.glb_bytes())
    data[12:16] = struct.pack("<I", len(data))  # the JSON chunk claims the whole file
    path = tmp_path / "bad.glb"
    path.write_bytes(bytes(data))
    assert "GLB chunk at byte 12 claims" in one_line_error(capsys, "info", str(path))


def test_glb_truncated(capsys, tmp_path):
    path = tmp_path / "cut.glb"
    path.write_bytes(seeds.glb_bytes()[:-40])
    assert "is truncated or padded" in one_line_error(capsys, "info", str(path))


def test_non_utf8_gltf(capsys, tmp_path):
    path = tmp_path / "latin1.gltf"
    path.write_bytes(json.dumps(seeds.textured_gltf()).replace("2.0", "2.0\u00e9").encode("latin-1"))
    assert "is not UTF-8 text" in one_line_error(capsys, "info", str(path))


def test_huge_declared_sizes_are_refused_before_allocating(tmp_path):
    tree = seeds.textured_gltf()
    tree["accessors"].append({"componentType": 5126, "count": 2**40, "type": "MAT4"})  # no bufferView: zeros
    tree["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = len(tree["accessors"]) - 1
    path = write_gltf(tmp_path, tree)
    tracemalloc.start()
    with pytest.raises(SceneError, match="more than the 134217728 elements"):
        load_scene(str(path))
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


# ---- the GL layer ----------------------------------------------------------------------------


def test_shader_error_names_the_file_the_line_and_the_driver_message(gl, tmp_path):
    from viewer.render.shaders import ShaderLibrary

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
    from viewer.render.context import create_headless_context

    with pytest.raises(GLSetupError) as info:
        create_headless_context(require=990)  # no driver offers OpenGL 9.9
    text = str(info.value)
    assert "\n" not in text and "OpenGL 9.9" in text and "libegl-mesa0" in text
