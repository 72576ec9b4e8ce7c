"""Seed files for the loader fuzzers, made by this project's own code (CI has no ../shared)."""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import numpy as np
from PIL import Image

REPO = Path(__file__).resolve().parent.parent


def png_bytes(size=8, colour=(200, 120, 40, 255)) -> bytes:
    buf = io.BytesIO()
    Image.new("RGBA", (size, size), colour).save(buf, "PNG")
    return buf.getvalue()


def textured_gltf() -> dict:
    """A textured quad with every attribute, its buffer and its image embedded as data: URIs."""
    pos = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], np.float32)
    nrm = np.tile(np.array([[0, 1, 0]], np.float32), (4, 1))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    idx = np.array([0, 2, 1, 0, 3, 2], np.uint16)
    blob = pos.tobytes() + nrm.tobytes() + uv.tobytes() + idx.tobytes()
    return {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0, 0.5, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(png_bytes()).decode()}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 32}, {"buffer": 0, "byteOffset": 128, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1]},
                      {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
                      {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}],
    }


def glb_bytes() -> bytes:
    """The textured quad as GLB: JSON chunk plus one BIN chunk holding buffer and image."""
    tree = textured_gltf()
    blob = base64.b64decode(tree["buffers"][0]["uri"].split(",", 1)[1])
    image = png_bytes()
    pad = (-len(blob)) % 4
    tree["bufferViews"].append({"buffer": 0, "byteOffset": len(blob) + pad, "byteLength": len(image)})
    tree["images"] = [{"bufferView": 4, "mimeType": "image/png"}]
    binary = blob + b"\0" * pad + image
    binary += b"\0" * ((-len(binary)) % 4)
    tree["buffers"] = [{"byteLength": len(binary)}]
    js = json.dumps(tree).encode()
    js += b" " * ((-len(js)) % 4)
    chunks = len(js).to_bytes(4, "little") + b"JSON" + js + len(binary).to_bytes(4, "little") + b"BIN\0" + binary
    return b"glTF" + (2).to_bytes(4, "little") + (12 + len(chunks)).to_bytes(4, "little") + chunks


OBJ_TEXT = """mtllib box.mtl
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 1 0
usemtl boxmat
f 1/1/1 3/3/1 2/2/1
f 1/1/1 4/4/1 3/3/1
f 1/1 2/2 5/3
f -5 -2 -1
"""
MTL_TEXT = """newmtl boxmat
Kd 0.8 0.6 0.4
map_Kd box.png
"""


def write_obj(folder: Path, text: str = OBJ_TEXT, mtl: str = MTL_TEXT) -> Path:
    (folder / "box.mtl").write_text(mtl)
    (folder / "box.png").write_bytes(png_bytes())
    path = folder / "box.obj"
    path.write_text(text)
    return path


def lights_gltf() -> dict:
    return json.loads((REPO / "assets" / "scenes" / "lights.gltf").read_text())


def deformed_and_camera_gltfs() -> dict:
    """Seeds with a skin, morph targets and cameras (made by viewer.scene.gltf_builder)."""
    from viewer.scene import gltf_builder

    return {"skinned": gltf_builder.skinned_tube(two_sets=True), "morphed": gltf_builder.morphed_grid(),
            "camera": gltf_builder.camera_scene({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}})}
