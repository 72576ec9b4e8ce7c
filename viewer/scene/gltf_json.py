"""A glTF file's JSON and bytes: reads the JSON and buffers of .gltf and .glb, and accessors as
numpy arrays, checking every offset and count against the bytes that are really there.
"""

from __future__ import annotations

import base64
import json
import struct
import time
from pathlib import Path

import numpy as np

from viewer.errors import SceneError
from viewer.scene.gltf_checks import COMPONENTS, MAX_FILE_BYTES, MESHOPT, Absent, Broken, ObjectChecks
from viewer.scene.uris import file_in_folder

DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0, 5125: 4294967295.0}


class GltfDocument:
    """JSON and binary buffers of one glTF 2.0 file; only URIs inside its folder are read.

    Objects are checked when first read (viewer/scene/gltf_checks.py): a broken one raises
    Broken naming it by its JSON pointer; nothing unused is read. A bufferView compressed with
    EXT_meshopt_compression or KHR_meshopt_compression is decoded once, the first time an
    accessor reads it (its own buffer is the extension's fallback, which is never read)."""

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
        self.checks = ObjectChecks(self)
        self._buffers: dict[int, bytes] = {}
        self._views: dict[int, bytes] = {}
        self.decode_seconds: dict[str, float] = {}  # codec -> time spent decoding at load (viewer info)

    def refuse(self, message: str):
        """The whole file cannot be read."""
        raise SceneError(message, str(self.path))

    def list(self, key: str) -> list:
        value = self.tree.get(key, [])
        return value if isinstance(value, list) else []  # check_document refused other types

    def timed(self, codec: str, seconds: float) -> None:
        self.decode_seconds[codec] = self.decode_seconds.get(codec, 0.0) + seconds

    # ---- images -----------------------------------------------------------------------------
    def image_bytes(self, index: int) -> bytes | None:
        """An image's encoded bytes, or None where its file is missing (Broken where the image
        object or its bufferView is)."""
        im = self.checks.image(index)
        uri = im.get("uri")
        if uri is None:
            return self.view_bytes(im["bufferView"])
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                return b""
        target = file_in_folder(uri, self.path)
        try:
            if target.stat().st_size > MAX_FILE_BYTES:
                raise Broken(f"/images/{index}/uri", f"'{uri[:60]}' is more than the {MAX_FILE_BYTES} bytes a file may have")
            return target.read_bytes()
        except (OSError, ValueError):
            return None

    # ---- buffers and accessors ----------------------------------------------------------
    def buffer(self, index: int) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        b = self.checks.buffer(index)
        where = f"/buffers/{index}"
        uri = b.get("uri")
        if uri is None:
            if any(isinstance(e, dict) and e.get("fallback") for e in (b.get("extensions") or {}).values()):
                raise Absent(where, "is a meshopt fallback buffer, which holds no data")
            if self.bin is None or index != 0:
                raise Absent(where, "has no uri and is not the GLB's BIN chunk: its bytes are not in the file")
            data = self.bin
        elif uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                raise Broken(f"{where}/uri", "is a malformed data: URI") from None
        else:
            target = file_in_folder(uri, self.path)
            try:
                size = target.stat().st_size
                if size > MAX_FILE_BYTES:
                    raise Broken(f"{where}/uri", f"'{uri[:60]}' is {size} bytes, more than the {MAX_FILE_BYTES} allowed")
                data = target.read_bytes()
            except (OSError, ValueError):
                raise Broken(f"{where}/uri", f"'{uri[:60]}' does not exist in the scene's folder") from None
        declared = b["byteLength"]
        if declared > len(data):
            raise Broken(where, f"declares {declared} bytes but has {len(data)}")
        self._buffers[index] = data[:declared]
        return self._buffers[index]

    def view_bytes(self, index: int) -> bytes:
        """The bytes of bufferViews[index], decoded where they are meshopt-compressed."""
        if index in self._views:
            return self._views[index]
        v = self.checks.buffer_view(index)
        ext = v.get("extensions") or {}
        compressed = next((ext[name] for name in MESHOPT if name in ext), None)
        if compressed is not None:
            from viewer.scene.meshopt_codec import decode_view

            source = self.buffer(compressed["buffer"])
            off, length = compressed.get("byteOffset", 0), compressed["byteLength"]
            if off + length > len(source):
                raise Broken(f"/bufferViews/{index}", f"its compressed bytes {off}..{off + length} lie outside buffer "
                             f"{compressed['buffer']} ({len(source)} bytes)")
            t0 = time.perf_counter()
            data = decode_view(source[off: off + length], compressed, f"/bufferViews/{index}")
            self.timed("meshopt", time.perf_counter() - t0)
        else:
            source = self.buffer(v["buffer"])
            off, length = v.get("byteOffset", 0), v["byteLength"]
            if off + length > len(source):
                raise Broken(f"/bufferViews/{index}", f"bytes {off}..{off + length} lie outside buffer {v['buffer']} "
                             f"({len(source)} bytes)")
            data = source[off: off + length]
        self._views[index] = data[: v["byteLength"]]
        return self._views[index]

    def accessor(self, index: int) -> np.ndarray:
        """(count, components) float64 (normalised integers scaled to [0, 1] or [-1, 1])."""
        a = self.checks.accessor(index)
        ctype, kind, count = a["componentType"], a["type"], a["count"]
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
        n = s["count"]
        ind, val = s["indices"], s["values"]
        itype = DTYPES[ind["componentType"]]
        rows = self._view_array({"bufferView": ind["bufferView"], "byteOffset": ind.get("byteOffset", 0)}, index,
                                np.dtype(itype).newbyteorder("<"), 1, n, packed=True)[:, 0].astype(np.int64)
        if np.any(rows >= count) or np.any(np.diff(rows) <= 0):
            raise Broken(f"/accessors/{index}/sparse/indices", "are out of range or not increasing")
        values = self._view_array({"bufferView": val["bufferView"], "byteOffset": val.get("byteOffset", 0)}, index,
                                  dtype, comps, n, packed=True)
        return rows, values.astype(np.float64)

    def _view_array(self, a: dict, index: int, dtype: np.dtype, comps: int, count: int, packed: bool = False) -> np.ndarray:
        vi = a["bufferView"]
        v = self.checks.buffer_view(vi)
        raw = np.frombuffer(self.view_bytes(vi), dtype=np.uint8)
        elem = dtype.itemsize * comps
        stride = elem if packed else (v.get("byteStride") or elem)
        offset = a.get("byteOffset", 0)
        if count and offset + stride * (count - 1) + elem > len(raw):
            raise Broken(f"/accessors/{index}", f"needs {offset + stride * (count - 1) + elem} bytes, bufferView {vi} has {len(raw)}")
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
            except (UnicodeDecodeError, ValueError, RecursionError) as exc:  # ValueError: JSONDecodeError, huge integers
                raise SceneError(f"GLB JSON chunk is not valid JSON ({exc.__class__.__name__})", str(path)) from None
        elif kind == 0x004E4942 and bin_chunk is None:  # BIN
            bin_chunk = body
        offset += 8 + length + (-length % 4)
    if not isinstance(tree, dict):
        raise SceneError("GLB has no JSON chunk", str(path))
    return tree, bin_chunk
