"""The parts of a glTF file that trimesh does not read: the node tree, animations and
KHR_lights_punctual. Reads the JSON and buffers of .gltf and .glb, and accessors as numpy arrays,
checking every offset and count against the bytes that are really there.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

from viewer.errors import SceneError
from viewer.scene.uris import check_uri

COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
# Where a material names a texture: (group or None for the material itself, slot).
TEXTURE_SLOTS = (("pbrMetallicRoughness", "baseColorTexture"), ("pbrMetallicRoughness", "metallicRoughnessTexture"),
                 (None, "normalTexture"), (None, "occlusionTexture"), (None, "emissiveTexture"))
NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0, 5125: 4294967295.0}


class GltfDocument:
    """JSON and binary buffers of one glTF 2.0 file; only URIs inside its folder are read."""

    def __init__(self, path: Path, tree: dict | None = None, binary: bytes | None = None):
        """Reads the file, unless its JSON tree (and a GLB's binary chunk) are given already parsed."""
        self.path = Path(path)
        self.bin: bytes | None = binary
        if tree is not None:
            self.tree = tree
        elif self.path.suffix.lower() == ".glb":
            self.tree, self.bin = _split_glb(self.path.read_bytes(), self.path)
        else:
            self.tree = json.loads(self.path.read_bytes().decode("utf-8"))
        self._buffers: dict[int, bytes] = {}

    def fail(self, message: str):
        raise SceneError(message, str(self.path))

    def list(self, key: str) -> list:
        value = self.tree.get(key, [])
        if not isinstance(value, list):
            self.fail(f"'{key}' must be a list")
        return value

    # ---- images -----------------------------------------------------------------------------
    def image_bytes(self, index: int) -> bytes | None:
        """An image's encoded bytes, or None where its file is missing (validated first)."""
        im = self.list("images")[index]
        uri = im.get("uri")
        if uri is None:
            v = self.list("bufferViews")[im["bufferView"]]
            data = self.buffer(v["buffer"])
            return data[v.get("byteOffset", 0): v.get("byteOffset", 0) + v["byteLength"]]
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                return b""
        from urllib.parse import unquote

        try:
            return (self.path.parent / unquote(uri)).read_bytes()
        except OSError:
            return None

    def image_slots(self) -> dict[int, str]:
        """Image index -> the first material slot that uses it (baseColor, normal, ...)."""
        textures = self.list("textures")
        slots: dict[int, str] = {}
        for m in self.list("materials"):
            for group, slot in TEXTURE_SLOTS:
                holder = m.get(group, {}) if group else m
                info = holder.get(slot)
                if info is not None:
                    source = textures[info["index"]].get("source")
                    if source is not None:
                        slots.setdefault(source, slot.removesuffix("Texture"))
        return slots

    # ---- buffers and accessors ----------------------------------------------------------
    def buffer(self, index: int) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        buffers = self.list("buffers")
        if not (isinstance(index, int) and 0 <= index < len(buffers)):
            self.fail(f"buffer {index!r} does not exist")
        b = buffers[index]
        uri = b.get("uri")
        if uri is None:
            if self.bin is None:
                self.fail(f"buffer {index} has no uri and the file has no BIN chunk")
            data = self.bin
        elif uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                self.fail(f"buffer {index} has a malformed data: URI")
        else:
            check_uri(uri, self.path)
            try:
                data = (self.path.parent / uri).read_bytes()
            except OSError:
                self.fail(f"buffer {index} refers to '{uri[:60]}', which cannot be read")
        declared = b.get("byteLength")
        if not isinstance(declared, int) or declared < 0 or declared > len(data):
            self.fail(f"buffer {index} declares {declared!r} bytes but has {len(data)}")
        self._buffers[index] = data[:declared]
        return self._buffers[index]

    def accessor(self, index: int) -> np.ndarray:
        """(count, components) float64 (normalised integers scaled to [0, 1] or [-1, 1])."""
        accessors = self.list("accessors")
        if not (isinstance(index, int) and 0 <= index < len(accessors)):
            self.fail(f"accessor {index!r} does not exist")
        a = accessors[index]
        ctype, kind, count = a.get("componentType"), a.get("type"), a.get("count")
        if ctype not in DTYPES or kind not in COMPONENTS or not isinstance(count, int) or count < 0:
            self.fail(f"accessor {index} has a bad componentType, type or count")
        comps = COMPONENTS[kind]
        dtype = np.dtype(DTYPES[ctype]).newbyteorder("<")
        if "bufferView" in a:
            out = self._view_array(a, index, dtype, comps, count)
        else:
            out = np.zeros((count, comps), dtype=dtype)
        out = out.astype(np.float64)
        if "sparse" in a:  # replaces some elements (glTF 2.0, 3.6.2.3), before normalisation
            rows, values = self._sparse(a["sparse"], index, dtype, comps, count)
            out[rows] = values
        if a.get("normalized") and ctype in NORMALIZE:
            out = np.maximum(out / NORMALIZE[ctype], -1.0)
        return out

    def _sparse(self, s: dict, index: int, dtype: np.dtype, comps: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        n = s.get("count")
        ind, val = s.get("indices", {}), s.get("values", {})
        itype = DTYPES.get(ind.get("componentType"))
        if not isinstance(n, int) or n < 1 or itype not in (np.uint8, np.uint16, np.uint32):
            self.fail(f"accessor {index} has a bad sparse count or index type")
        rows = self._view_array({"bufferView": ind.get("bufferView"), "byteOffset": ind.get("byteOffset", 0)}, index,
                                np.dtype(itype).newbyteorder("<"), 1, n)[:, 0].astype(np.int64)
        if np.any(rows >= count) or np.any(np.diff(rows) <= 0):
            self.fail(f"accessor {index} has sparse indices that are out of range or not increasing")
        values = self._view_array({"bufferView": val.get("bufferView"), "byteOffset": val.get("byteOffset", 0)}, index,
                                  dtype, comps, n)
        return rows, values.astype(np.float64)

    def _view_array(self, a: dict, index: int, dtype: np.dtype, comps: int, count: int) -> np.ndarray:
        views = self.list("bufferViews")
        vi = a["bufferView"]
        if not (isinstance(vi, int) and 0 <= vi < len(views)):
            self.fail(f"accessor {index} refers to bufferView {vi!r}, which does not exist")
        v = views[vi]
        data = self.buffer(v.get("buffer", -1))
        view_offset, view_length = v.get("byteOffset", 0), v.get("byteLength")
        if not (isinstance(view_offset, int) and isinstance(view_length, int)) or view_offset < 0 or view_length < 0 \
                or view_offset + view_length > len(data):
            self.fail(f"bufferView {vi} lies outside its buffer")
        elem = dtype.itemsize * comps
        stride = v.get("byteStride") or elem
        offset = a.get("byteOffset", 0)
        if not isinstance(offset, int) or not isinstance(stride, int) or offset < 0 or stride < elem:
            self.fail(f"accessor {index} has a bad byteOffset or byteStride")
        if count and offset + stride * (count - 1) + elem > view_length:
            self.fail(f"accessor {index} needs {offset + stride * (count - 1) + elem} bytes, its bufferView has {view_length}")
        raw = np.frombuffer(data, dtype=np.uint8, count=view_length, offset=view_offset)
        if count == 0:
            return np.zeros((0, comps), dtype=dtype)
        rows = np.lib.stride_tricks.as_strided(raw[offset:], shape=(count, elem), strides=(stride, 1))
        return np.ascontiguousarray(rows).view(dtype).reshape(count, comps)


def _split_glb(data: bytes, path: Path) -> tuple[dict, bytes | None]:
    if len(data) < 20 or data[:4] != b"glTF":
        raise SceneError("is not a GLB file (no 'glTF' header)", str(path))
    offset, tree, bin_chunk = 12, None, None
    while offset + 8 <= len(data):
        length, kind = struct.unpack_from("<II", data, offset)
        body = data[offset + 8: offset + 8 + length]
        if len(body) != length:
            raise SceneError(f"GLB chunk at byte {offset} claims {length} bytes, {len(body)} remain", str(path))
        if kind == 0x4E4F534A and tree is None:  # JSON
            try:
                tree = json.loads(body.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
                raise SceneError(f"GLB JSON chunk is not valid JSON ({exc.__class__.__name__})", str(path)) from None
        elif kind == 0x004E4942 and bin_chunk is None:  # BIN
            bin_chunk = body
        offset += 8 + length + (-length % 4)
    if not isinstance(tree, dict):
        raise SceneError("GLB has no JSON chunk", str(path))
    return tree, bin_chunk
