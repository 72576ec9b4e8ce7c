"""Compressed versions of a glTF file, made in the tests with the codecs' own encoders: Draco
(DracoPy), meshopt (meshopt, every mode and filter, with KHR_mesh_quantization types), KTX2
(alktx2, ETC1S and UASTC), WebP and AVIF (Pillow). Each function takes the JSON tree of an
uncompressed file with one embedded buffer (viewer.scene.gltf_builder) and returns a new tree.

Nothing here is the viewer's: the viewer only decodes. These are the test's independent makers."""

from __future__ import annotations

import base64
import copy
import io

import numpy as np
from PIL import Image

from viewer.scene.gltf_json import GltfDocument

DATA = "data:application/octet-stream;base64,"


def _doc(tree: dict) -> GltfDocument:
    return GltfDocument("/nonexistent/scene.gltf", copy.deepcopy(tree))


class Writer:
    """Appends bufferViews to a tree: plain ones into its buffer 0, compressed ones into a second."""

    def __init__(self, tree: dict):
        self.t = copy.deepcopy(tree)
        self.blob = bytearray(base64.b64decode(self.t["buffers"][0]["uri"].split(",", 1)[1]))
        self.packed = bytearray()

    def view(self, data: bytes) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.t["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)})
        self.blob += data
        return len(self.t["bufferViews"]) - 1

    def meshopt_view(self, encoded: bytes, count: int, stride: int, mode: str, filter_: str, ext: str) -> int:
        """A compressed view: its bytes in buffer 1, its own range in buffer 2, the fallback, which
        holds nothing (glTF Transform's and gltfpack's layout)."""
        self.packed += b"\0" * (-len(self.packed) % 4)
        info = {"buffer": 1, "byteOffset": len(self.packed), "byteLength": len(encoded), "byteStride": stride,
                "count": count, "mode": mode}
        if filter_ != "NONE":
            info["filter"] = filter_
        self.packed += encoded
        fallback = self.t.setdefault("_fallback_bytes", 0)
        self.t["_fallback_bytes"] = fallback + count * stride + (-(count * stride) % 4)
        self.t["bufferViews"].append({"buffer": 2, "byteOffset": fallback, "byteLength": count * stride,
                                      "byteStride": stride if mode == "ATTRIBUTES" else None, "extensions": {ext: info}})
        if mode != "ATTRIBUTES":
            del self.t["bufferViews"][-1]["byteStride"]
        return len(self.t["bufferViews"]) - 1

    def tree(self, meshopt_ext: str | None = None) -> dict:
        t = self.t
        fallback = t.pop("_fallback_bytes", 0)
        t["buffers"] = [{"byteLength": len(self.blob), "uri": DATA + base64.b64encode(bytes(self.blob)).decode()}]
        if meshopt_ext is not None:
            t["buffers"].append({"byteLength": len(self.packed), "uri": DATA + base64.b64encode(bytes(self.packed)).decode()})
            t["buffers"].append({"byteLength": max(fallback, 4), "extensions": {meshopt_ext: {"fallback": True}}})
            for key in ("extensionsUsed", "extensionsRequired"):
                t[key] = sorted(set(t.get(key, [])) | {meshopt_ext, "KHR_mesh_quantization"})
        return t


# ---- Draco ------------------------------------------------------------------------------------------

def draco(tree: dict, position_bits: int = 14, normal_bits: int = 10, uv_bits: int = 12) -> dict:
    """Every primitive as KHR_draco_mesh_compression, as glTF Transform's `draco` writes it: its
    accessors keep only their description, the values are in the Draco bytes."""
    import DracoPy

    doc = _doc(tree)
    w = Writer(tree)
    for mesh in w.t["meshes"]:
        for p in mesh["primitives"]:
            attrs = p["attributes"]
            values = {name: doc.accessor(a) for name, a in attrs.items()}
            faces = doc.accessor(p["indices"])[:, 0].astype(np.uint32).reshape(-1, 3)
            colors = None
            if "COLOR_0" in values:  # Draco keeps colours as 8-bit integers: the accessor says so
                colors = np.round(np.clip(values["COLOR_0"], 0.0, 1.0) * 255.0).astype(np.uint8)
                w.t["accessors"][attrs["COLOR_0"]].update(componentType=5121, normalized=True)
            # Joints and weights go in as generic attributes, as glTF Transform writes them; joint
            # indices stay integers, weights floats (Draco quantises them like any float).
            generic = {name: (values[name].astype(np.uint16) if name.startswith("JOINTS") else values[name])
                       for name in attrs if name.startswith(("JOINTS_", "WEIGHTS_"))}
            for name in generic:
                if name.startswith("JOINTS"):
                    w.t["accessors"][attrs[name]].update(componentType=5123)
            encoded = DracoPy.encode(values["POSITION"], faces, quantization_bits=position_bits,
                                     normals=values.get("NORMAL"), tex_coord=values.get("TEXCOORD_0"), colors=colors,
                                     normal_quantization_bits=normal_bits, tex_coord_quantization_bits=uv_bits,
                                     generic_attributes=generic or None, preserve_order=False)
            decoded = DracoPy.decode(encoded)
            ids = {}
            for a in decoded.attributes:  # DracoPy's attribute types: 0 position, 1 normal, 2 colour, 3 tex coord
                name = a["name"] if a["attribute_type"] == 4 else {0: "POSITION", 1: "NORMAL", 2: "COLOR_0", 3: "TEXCOORD_0"}.get(a["attribute_type"])
                if name in attrs:
                    ids[name] = a["unique_id"]
            for name in list(attrs):
                if name not in ids:
                    del attrs[name]
            for name, acc in attrs.items():
                a = w.t["accessors"][acc] = copy.deepcopy(w.t["accessors"][acc])
                a.pop("bufferView", None)
                a.pop("byteOffset", None)
                a["count"] = len(decoded.points)
            p["indices"] = len(w.t["accessors"])
            w.t["accessors"].append({"componentType": 5125, "count": int(decoded.faces.size), "type": "SCALAR"})
            p["extensions"] = {"KHR_draco_mesh_compression": {"bufferView": w.view(encoded), "attributes": ids}}
    out = w.tree()
    for key in ("extensionsUsed", "extensionsRequired"):
        out[key] = sorted(set(out.get(key, [])) | {"KHR_draco_mesh_compression"})
    return out


# ---- meshopt ----------------------------------------------------------------------------------------

def meshopt(tree: dict, ext: str = "EXT_meshopt_compression", index_mode: str = "TRIANGLES") -> dict:
    """Every attribute, index buffer and animation output compressed with meshopt, quantised the
    way gltfpack does it: positions exponential-filtered floats, normals and tangents octahedral
    int8, UVs uint16, colours with the COLOR filter (KHR only: EXT gets uint8), rotations
    quaternion int16, other animation data exponential."""
    import meshopt as mo

    doc = _doc(tree)
    w = Writer(tree)

    def attribute(acc_index: int, kind: str) -> None:
        values = doc.accessor(acc_index).astype(np.float32)
        a = w.t["accessors"][acc_index]
        n = len(values)
        for key in ("byteOffset", "sparse", "normalized"):
            a.pop(key, None)
        if kind in ("NORMAL", "TANGENT"):
            four = np.concatenate([values, np.ones((n, 1), np.float32)], axis=1) if values.shape[1] == 3 else values
            rows = mo.encode_filter_oct(four, 4, 8)
            view = w.meshopt_view(mo.encode_gltf_buffer(rows, "ATTRIBUTES"), n, 4, "ATTRIBUTES", "OCTAHEDRAL", ext)
            a.update(componentType=5120, normalized=True)
        elif kind == "COLOR_0" and ext == "KHR_meshopt_compression":
            four = np.concatenate([values, np.ones((n, 1), np.float32)], axis=1) if values.shape[1] == 3 else values
            rows = mo.encode_filter_color(four, 4, 8)
            view = w.meshopt_view(mo.encode_gltf_buffer(rows, "ATTRIBUTES", version=1), n, 4, "ATTRIBUTES", "COLOR", ext)
            a.update(componentType=5121, normalized=True, type="VEC4")
        elif kind == "COLOR_0" or kind.startswith("TEXCOORD"):
            comps = values.shape[1]
            q = np.round(np.clip(values, 0.0, 1.0) * 65535.0).astype(np.uint16)
            q = np.concatenate([q, np.zeros((n, (-comps) % 2), np.uint16)], axis=1)  # rows of 4-byte multiples
            view = w.meshopt_view(mo.encode_gltf_buffer(q, "ATTRIBUTES"), n, q.shape[1] * 2, "ATTRIBUTES", "NONE", ext)
            a.update(componentType=5123, normalized=True)
        elif kind.startswith("JOINTS_"):
            q = np.round(values).astype(np.uint16)
            view = w.meshopt_view(mo.encode_gltf_buffer(q, "ATTRIBUTES"), n, 8, "ATTRIBUTES", "NONE", ext)
            a.update(componentType=5123)
        elif kind.startswith("WEIGHTS_"):  # 8-bit unsigned normalised, each row still summing to ~1
            q = np.round(np.clip(values, 0.0, 1.0) * 255.0).astype(np.uint8)
            view = w.meshopt_view(mo.encode_gltf_buffer(q, "ATTRIBUTES"), n, 4, "ATTRIBUTES", "NONE", ext)
            a.update(componentType=5121, normalized=True)
        elif kind == "ROTATION":
            rows = mo.encode_filter_quat(values.reshape(n, 4), 8, 16)
            view = w.meshopt_view(mo.encode_gltf_buffer(rows, "ATTRIBUTES"), n, 8, "ATTRIBUTES", "QUATERNION", ext)
            a.update(componentType=5122, normalized=True)
        else:  # POSITION, animation times and values: floats with 15-bit mantissas
            rows = mo.encode_filter_exp(values, 15, "SharedComponent" if kind == "POSITION" else "Separate")
            view = w.meshopt_view(mo.encode_gltf_buffer(rows, "ATTRIBUTES"), n, rows.shape[1], "ATTRIBUTES", "EXPONENTIAL", ext)
            a.update(componentType=5126)
        a["bufferView"] = view
        a.pop("min", None), a.pop("max", None)

    def indices(acc_index: int, mode: str) -> None:
        values = doc.accessor(acc_index)[:, 0].astype(np.uint32)
        a = w.t["accessors"][acc_index]
        a.pop("byteOffset", None)
        small = values.max() < 65536
        data = values.astype(np.uint16 if small else np.uint32)
        view = w.meshopt_view(mo.encode_gltf_buffer(data, mode), len(values), 2 if small else 4, mode, "NONE", ext)
        a.update(bufferView=view, componentType=5123 if small else 5125)

    done = set()
    for mesh in w.t["meshes"]:
        for p in mesh["primitives"]:
            for name, acc in p["attributes"].items():
                if acc not in done:
                    attribute(acc, name)
                    done.add(acc)
            if "indices" in p and p["indices"] not in done:
                indices(p["indices"], index_mode)
                done.add(p["indices"])
    for anim in w.t.get("animations", []):
        for c in anim["channels"]:
            s = anim["samplers"][c["sampler"]]
            for acc, kind in ((s["input"], "TIME"), (s["output"], "ROTATION" if c["target"].get("path") == "rotation" else "VALUE")):
                if acc not in done:
                    attribute(acc, kind)
                    done.add(acc)
    return w.tree(ext)


# ---- images -----------------------------------------------------------------------------------------

def _images(tree: dict, encode, extension: str | None, mime: str, keep_fallback: bool) -> dict:
    doc = _doc(tree)
    w = Writer(tree)
    for t in w.t.get("textures", []):
        src = t["source"]
        pixels = np.asarray(Image.open(io.BytesIO(doc.image_bytes(src))).convert("RGBA"))
        w.t["images"].append({"bufferView": w.view(encode(pixels)), "mimeType": mime})
        new = len(w.t["images"]) - 1
        if extension is None:
            t["source"] = new
        else:
            t.setdefault("extensions", {})[extension] = {"source": new}
            if not keep_fallback:
                del t["source"]
    out = w.tree()
    if extension is not None:
        out["extensionsUsed"] = sorted(set(out.get("extensionsUsed", [])) | {extension})
        if not keep_fallback:
            out["extensionsRequired"] = sorted(set(out.get("extensionsRequired", [])) | {extension})
    return out


def pil_bytes(pixels: np.ndarray, fmt: str, **options) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, fmt, **options)
    return buf.getvalue()


def webp(tree: dict, keep_fallback: bool = False, **options) -> dict:
    return _images(tree, lambda px: pil_bytes(px, "WEBP", **options), "EXT_texture_webp", "image/webp", keep_fallback)


def avif(tree: dict, keep_fallback: bool = False, **options) -> dict:
    return _images(tree, lambda px: pil_bytes(px, "AVIF", **options), "EXT_texture_avif", "image/avif", keep_fallback)


def ktx2_bytes(pixels: np.ndarray, codec: str) -> bytes:
    import alktx2

    return alktx2.encode_raw_rgba_to_ktx2(np.ascontiguousarray(pixels).tobytes(), pixels.shape[1], pixels.shape[0],
                                          True, codec=codec, quality=255 if codec == "etc1s" else 128, effort=4,
                                          srgb=True)


def ktx2(tree: dict, codec: str = "uastc", keep_fallback: bool = False, corrupt: bool = False) -> dict:
    def encode(px):
        data = ktx2_bytes(px, codec)
        return data[:40] + b"\x17" * 64 if corrupt else data

    return _images(tree, encode, "KHR_texture_basisu", "image/ktx2", keep_fallback)
